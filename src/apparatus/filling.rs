//! Packing at the paper's void ratio, jittered from a seed.
//!
//! The paper (after Obara) packs elements as an orthorhombic body-centred structure with void
//! ratio 0.3424 and chooses the element density so that the packed elements weigh what the
//! mortar in the mould weighs. A BCC lattice at that void ratio has a = 5.84 mm for r = 2.5 mm
//! ([`bcc_spacing`]), but a lattice cannot follow a curved or inclined wall: next to the wall a
//! layer of voids opens and a mould filled that way holds only ≈ 85 % of the intended mass (a
//! mortar cone 15 % light spreads ≈ 6 % less). So the fill is built to the *mass*:
//! [`fill_to_count`] uses a face-centred lattice whose spacing is searched so that the
//! levelled mould holds exactly the number of elements of its volume at the paper's bulk
//! density (the denser interior makes up for the wall layer). Sites are jittered by at most the
//! gap between neighbours, so the fill starts without significant overlaps and settles into
//! contact — but never by less than [`MIN_JITTER`]·r: where the mould can only be filled at the
//! densest spacing (neighbours touching), a zero jitter would make every seed give the same run.
//! The floor costs overlaps of at most ≈ 0.4 % of r, which the settling phase absorbs.

use crate::math::{Real, Vector};

/// A small, fast, seedable generator (SplitMix64): the same seed gives the same fill on every
/// platform.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> Real {
        (self.next_u64() >> 11) as Real / (1u64 << 53) as Real
    }
}

/// Lattice constant of a BCC packing of radius `r` with porosity `void_ratio` \[m\].
pub fn bcc_spacing(r: Real, void_ratio: Real) -> Real {
    let v = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    (2.0 * v / (1.0 - void_ratio)).cbrt()
}

/// Smallest jitter of a site, as a fraction of r: enough for different seeds to give different
/// realisations of a chaotic flow.
pub const MIN_JITTER: Real = 1e-3;

/// Sites of a face-centred cubic lattice with nearest-neighbour distance `nn` in the quadrant
/// x, y ≥ r, kept where `inside` holds, up to `extent` (x, y half-extents and the top z),
/// mirrored into four quadrants for a full model (with the same jitter: the full fill is exactly
/// four mirrored quarter fills).
pub fn fcc_fill(
    nn: Real,
    r: Real,
    extent: Vector,
    quarter: bool,
    rng: &mut Rng,
    inside: &dyn Fn(&Vector) -> bool,
) -> Vec<Vector> {
    let a = nn * std::f64::consts::SQRT_2;
    // Two neighbours moved within cubes of half-width J close by at most 2√3 J: J ≤ gap / (2√3).
    let jitter = (0.04 * r).min(0.28 * (nn - 2.0 * r)).max(MIN_JITTER * r);
    let basis = [
        (0.0, 0.0, 0.0),
        (0.5, 0.5, 0.0),
        (0.5, 0.0, 0.5),
        (0.0, 0.5, 0.5),
    ];
    let (nx, ny, nz) = (
        (extent.x / a) as i64 + 2,
        (extent.y / a) as i64 + 2,
        (extent.z / a) as i64 + 2,
    );
    let mut out = Vec::new();
    let signs: &[(Real, Real)] = if quarter {
        &[(1.0, 1.0)]
    } else {
        &[(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)]
    };
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                for b in basis {
                    let mut p = Vector::new(
                        r + (i as Real + b.0) * a,
                        r + (j as Real + b.1) * a,
                        r + (k as Real + b.2) * a,
                    );
                    // Draw the jitter for every site, kept or not, so the sequence is stable.
                    let j3 = [rng.uniform(), rng.uniform(), rng.uniform()];
                    if p.x > extent.x + r || p.y > extent.y + r || p.z > extent.z {
                        continue;
                    }
                    p.x = (p.x + jitter * (2.0 * j3[0] - 1.0)).max(r);
                    p.y = (p.y + jitter * (2.0 * j3[1] - 1.0)).max(r);
                    p.z += jitter * (2.0 * j3[2] - 1.0);
                    for &(sx, sy) in signs {
                        let q = Vector::new(sx * p.x, sy * p.y, p.z);
                        if inside(&q) {
                            out.push(q);
                        }
                    }
                }
            }
        }
    }
    out
}

/// Fill so that the sites at or below `level` number `target` (the mould's volume at the bulk
/// density of the paper, per modelled part): the FCC spacing is bisected between touching
/// (`2r`) and `1.3 · 2r`. Returns the sites (including the overfill above `level`, which
/// settling and levelling strike off) and the spacing used.
pub fn fill_to_count(
    r: Real,
    target: usize,
    level: Real,
    extent: Vector,
    quarter: bool,
    seed: u64,
    inside: &dyn Fn(&Vector) -> bool,
) -> (Vec<Vector>, Real) {
    let count = |nn: Real| {
        let pts = fcc_fill(nn, r, extent, quarter, &mut Rng::new(seed), inside);
        let n = pts.iter().filter(|p| p.z <= level).count();
        (pts, n)
    };
    let (mut lo, mut hi) = (2.0 * r, 2.6 * r);
    let mut best = count(lo);
    if best.1 > target {
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            let c = count(mid);
            if c.1 >= target {
                lo = mid;
                best = c;
            } else {
                hi = mid;
            }
        }
    }
    (best.0, lo)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bcc_spacing_matches_void_ratio() {
        let a = bcc_spacing(0.0025, 0.3424);
        assert!((a - 5.84e-3).abs() < 0.01e-3, "{a}");
        // Nearest neighbours are clear of each other.
        assert!(3f64.sqrt() / 2.0 * a > 0.005);
    }

    /// The mass-targeted fill of a cylinder holds the intended count within one layer's worth
    /// and no two sites overlap by more than the jitter floor allows (2·√3·MIN_JITTER·r).
    #[test]
    fn fill_hits_target_without_overlap() {
        let r = 0.0025;
        let (rad, h) = (0.12, 0.06);
        let inside = |p: &Vector| (p.x.hypot(p.y)) <= rad - r && p.z >= r && p.z <= h + 0.01;
        let vol = std::f64::consts::PI * rad * rad * h / 4.0;
        let target =
            (vol * (1.0 - 0.3424) / (4.0 / 3.0 * std::f64::consts::PI * r.powi(3))) as usize;
        let (pts, nn) = fill_to_count(
            r,
            target,
            h,
            Vector::new(rad, rad, h + 0.01),
            true,
            5,
            &inside,
        );
        let n = pts.iter().filter(|p| p.z <= h).count();
        assert!(
            n >= target && n <= target + target / 10,
            "{n} vs {target} (nn {nn})"
        );
        for (k, a) in pts.iter().enumerate() {
            for b in &pts[k + 1..] {
                let floor = 2.0 * 3f64.sqrt() * MIN_JITTER * r;
                assert!((a - b).norm() >= 2.0 * r - floor - 1e-12, "overlap");
            }
        }
    }

    /// Different seeds give different fills even at the densest spacing (the jitter floor).
    #[test]
    fn seeds_differ_at_the_densest_spacing() {
        let r = 0.0025;
        let inside = |p: &Vector| p.x.hypot(p.y) <= 0.02 && p.z <= 0.02;
        let a = fcc_fill(
            2.0 * r,
            r,
            Vector::new(0.02, 0.02, 0.02),
            true,
            &mut Rng::new(1),
            &inside,
        );
        let b = fcc_fill(
            2.0 * r,
            r,
            Vector::new(0.02, 0.02, 0.02),
            true,
            &mut Rng::new(2),
            &inside,
        );
        assert_eq!(a.len(), b.len());
        assert!(a.iter().zip(&b).any(|(p, q)| p != q));
    }

    #[test]
    fn rng_is_reproducible() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        for _ in 0..100 {
            assert_eq!(a.next_u64(), b.next_u64());
        }
        let u = Rng::new(3).uniform();
        assert!((0.0..1.0).contains(&u));
    }
}
