//! The flow front: how far the mortar has spread, per direction.
//!
//! For each of `bins` directions θ_k = k·360°/bins (θ_0 along +x) the front radius is the
//! largest projection p·u_k over the element centres lying within one element diameter of the
//! ray (|p·u_k⊥| ≤ 2r, p·u_k > 0), plus r; with `stray_elements` = k > 0 the (k+1)-th largest is
//! used. In the full model d1 is the largest diameter over all directions (R(θ) + R(θ + π)) and
//! d2 the diameter perpendicular to it; in a quarter model (elements in x, y ≥ 0) d1 and d2 are
//! the two axis diameters, 2 R(0°) and 2 R(90°), the larger first. Γm = (d1 d2 − d0²) / d0²
//! (paper eq. 10).
//!
//! Elements that have broken away from the spread (without rolling resistance, single elements
//! roll off across the plate and never stop) are not part of it: [`main_body`] keeps only the
//! largest connected cluster of elements (centres closer than `link`, by default 3 r: a gap of
//! less than one radius counts as continuous), as an operator measures the continuous spread
//! and ignores loose grains.

use crate::math::{Real, Vector};

/// The front at one instant \[m\].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Front {
    /// Front radius per direction over the full circle (a quarter model's are mirrored).
    pub radii: Vec<Real>,
    /// Largest diameter (full) or larger axis diameter (quarter) \[m\].
    pub d1: Real,
    /// Diameter perpendicular to d1 (full) or the other axis diameter (quarter) \[m\].
    pub d2: Real,
    /// Mean front radius over the bins \[m\].
    pub mean_radius: Real,
}

/// Relative flow area Γm = (d1 d2 − d0²) / d0² \[-\].
pub fn gamma_m(d1: Real, d2: Real, d0: Real) -> Real {
    (d1 * d2 - d0 * d0) / (d0 * d0)
}

/// Compute the front of the elements at `positions` (radius `r`). `bins` is over the full circle
/// and must be a multiple of 4.
pub fn front<'a>(
    positions: impl Iterator<Item = &'a Vector>,
    r: Real,
    quarter: bool,
    bins: usize,
    stray_elements: usize,
) -> Front {
    front_dropping(positions, r, quarter, bins, stray_elements, 0.0)
}

/// As [`front`], and also ignoring the outermost `drop_fraction` of the elements in each
/// direction's strip (used when the flow has broken up and no main body is left).
pub fn front_dropping<'a>(
    positions: impl Iterator<Item = &'a Vector>,
    r: Real,
    quarter: bool,
    bins: usize,
    stray_elements: usize,
    drop_fraction: Real,
) -> Front {
    assert!(bins >= 4 && bins % 4 == 0, "bins must be a multiple of 4");
    let keep = stray_elements + 1;
    let q = bins / 4;
    // Directions measured: the first quadrant inclusive of both axes in a quarter model.
    let measured = if quarter { q + 1 } else { bins };
    let dirs: Vec<(Real, Real)> = (0..measured)
        .map(|k| {
            let t = k as Real * std::f64::consts::TAU / bins as Real;
            (t.cos(), t.sin())
        })
        .collect();
    let strip = 2.0 * r;
    // Per direction, every projection within the strip.
    let mut top: Vec<Vec<Real>> = vec![Vec::new(); measured];
    for p in positions {
        for (k, &(c, s)) in dirs.iter().enumerate() {
            let along = p.x * c + p.y * s;
            if along <= 0.0 || (p.y * c - p.x * s).abs() > strip {
                continue;
            }
            top[k].push(along);
        }
    }
    let radius_of = |t: &mut Vec<Real>| -> Real {
        if t.is_empty() {
            return 0.0;
        }
        t.sort_unstable_by(|a, b| b.total_cmp(a));
        let skip = keep - 1 + (drop_fraction * t.len() as Real).ceil() as usize;
        t[skip.min(t.len() - 1)] + r
    };
    let measured_r: Vec<Real> = top.iter_mut().map(radius_of).collect();
    let radii: Vec<Real> = if quarter {
        // Mirror the first quadrant into the others.
        (0..bins)
            .map(|k| {
                let m = k % (2 * q);
                let m = if m > q { 2 * q - m } else { m };
                measured_r[m]
            })
            .collect()
    } else {
        measured_r
    };
    let (d1, d2) = if quarter {
        let (dx, dy) = (2.0 * radii[0], 2.0 * radii[q]);
        (dx.max(dy), dx.min(dy))
    } else {
        let half = bins / 2;
        let mut best = 0;
        let mut d1 = -1.0;
        for k in 0..half {
            let d = radii[k] + radii[k + half];
            if d > d1 {
                d1 = d;
                best = k;
            }
        }
        let k2 = (best + q) % bins;
        (d1, radii[k2] + radii[(k2 + half) % bins])
    };
    let mean_radius = radii.iter().sum::<Real>() / bins as Real;
    Front {
        radii,
        d1,
        d2,
        mean_radius,
    }
}

/// Mask of the largest cluster of elements whose centres are closer than `link`. Ties go to
/// the cluster of the lowest index.
///
/// Neighbours are found on a grid of cells of edge `link`: the elements sorted by cell (z, y,
/// x), each cell's members are compared with the nine x-runs of cells around it, each run one
/// range of the sorted list (found once per cell). It replaced a `HashMap` of cells (27
/// hashed lookups an element, a vector per cell), which was ≈ 1.5 % of a pipe run: 2.1×
/// faster on a block of 5,400 centres (3.5 against 7.3 ms a call). Which
/// pairs are joined, and so the mask, does not depend on the order they are found in: a
/// cluster's root is always its lowest index.
pub fn main_body(positions: &[Vector], link: Real) -> Vec<bool> {
    let n = positions.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    // Cells clamped far beyond any apparatus, so that a neighbour's cell is never out of
    // range: clamping moves no two cells further apart, so no pair closer than `link` is
    // missed (a NaN coordinate falls in cell 0 and is close to nothing).
    const FAR: i64 = 1 << 40;
    let cell = |p: &Vector| [p.z, p.y, p.x].map(|c| ((c / link).floor() as i64).clamp(-FAR, FAR));
    let mut order: Vec<([i64; 3], usize)> = positions
        .iter()
        .enumerate()
        .map(|(i, p)| (cell(p), i))
        .collect();
    order.sort_unstable();
    let l2 = link * link;
    let mut start = 0;
    while start < order.len() {
        let c = order[start].0;
        let end = start + order[start..].partition_point(|e| e.0 == c);
        for dz in -1..=1 {
            for dy in -1..=1 {
                let (lo, hi) = (
                    [c[0] + dz, c[1] + dy, c[2] - 1],
                    [c[0] + dz, c[1] + dy, c[2] + 1],
                );
                let run = &order
                    [order.partition_point(|e| e.0 < lo)..order.partition_point(|e| e.0 <= hi)];
                for &(_, i) in &order[start..end] {
                    let p = positions[i];
                    for &(_, j) in run {
                        if j > i && (positions[j] - p).norm_squared() < l2 {
                            let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                            if a != b {
                                let (lo, hi) = if a < b { (a, b) } else { (b, a) };
                                parent[hi] = lo;
                            }
                        }
                    }
                }
            }
        }
        start = end;
    }
    let mut size = vec![0usize; n];
    for i in 0..n {
        let r = find(&mut parent, i);
        size[r] += 1;
    }
    let best = (0..n).max_by(|&a, &b| size[a].cmp(&size[b]).then(b.cmp(&a)));
    match best {
        Some(b) => (0..n).map(|i| find(&mut parent, i) == b).collect(),
        None => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disc(radius: Real, spacing: Real, quarter: bool) -> Vec<Vector> {
        let mut v = Vec::new();
        let n = (radius / spacing) as i64 + 1;
        for i in -n..=n {
            for j in -n..=n {
                let p = Vector::new(i as Real * spacing, j as Real * spacing, 0.0025);
                if p.x.hypot(p.y) <= radius && (!quarter || (p.x >= 0.0 && p.y >= 0.0)) {
                    v.push(p);
                }
            }
        }
        v
    }

    /// A disc of element centres of radius R gives d = 2 (R + r) within one element diameter.
    #[test]
    fn disc_gives_its_diameter() {
        let r = 0.0025;
        for quarter in [false, true] {
            let pts = disc(0.12, 0.005, quarter);
            let f = front(pts.iter(), r, quarter, 36, 0);
            let d = 2.0 * (0.12 + r);
            assert!((f.d1 - d).abs() < 2.0 * r, "{quarter}: d1 {} vs {d}", f.d1);
            assert!((f.d2 - d).abs() < 2.0 * r, "{quarter}: d2 {} vs {d}", f.d2);
            let g = gamma_m(f.d1, f.d2, 0.1);
            assert!((g - (d * d / 0.01 - 1.0)).abs() < 0.3, "{g}");
        }
    }

    /// With `stray_elements = 1` a single stray element far out along a direction does not move
    /// that direction's front: it reads the disc's own outermost element.
    #[test]
    fn strays_are_ignored() {
        let r = 0.0025;
        let mut pts = disc(0.1, 0.005, false);
        let base = front(pts.iter(), r, false, 36, 0);
        pts.push(Vector::new(0.5, 0.0, 0.0025));
        let f = front(pts.iter(), r, false, 36, 1);
        assert!((f.radii[0] - base.radii[0]).abs() < 1e-12);
        let g = front(pts.iter(), r, false, 36, 0);
        assert!(g.radii[0] > 0.5, "without the allowance the stray counts");
    }

    /// A loose element far from the body is not in the main body.
    #[test]
    fn main_body_drops_loose_elements() {
        let pts = vec![
            Vector::new(0.0, 0.0, 0.0),
            Vector::new(0.005, 0.0, 0.0),
            Vector::new(0.010, 0.0, 0.0),
            Vector::new(0.3, 0.0, 0.0),
        ];
        let m = main_body(&pts, 0.0075);
        assert_eq!(m, vec![true, true, true, false]);
    }

    /// The cell grid finds exactly the clusters of a comparison of every pair: on clouds of
    /// clumps of every density (points on cell edges, coincident points, clumps that touch
    /// only across a cell corner, equal-sized clusters that tie), with negative coordinates,
    /// a NaN and points far out.
    #[test]
    fn main_body_is_the_largest_cluster_of_all_pairs() {
        fn brute(pts: &[Vector], link: Real) -> Vec<bool> {
            let n = pts.len();
            let mut label: Vec<usize> = (0..n).collect();
            // Relabel to the lowest index until nothing changes (no union-find to share bugs).
            loop {
                let mut changed = false;
                for i in 0..n {
                    for j in 0..n {
                        if (pts[i] - pts[j]).norm_squared() < link * link && label[j] < label[i] {
                            label[i] = label[j];
                            changed = true;
                        }
                    }
                }
                if !changed {
                    break;
                }
            }
            let mut size = vec![0usize; n];
            for &l in &label {
                size[l] += 1;
            }
            let best = (0..n).max_by(|&a, &b| size[a].cmp(&size[b]).then(b.cmp(&a)));
            best.map_or(Vec::new(), |b| label.iter().map(|&l| l == b).collect())
        }
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as Real / (1u64 << 53) as Real
        };
        let link = 0.0075;
        let mut sizes = std::collections::BTreeSet::new();
        for case in 0..60 {
            let clumps = 1 + case % 7;
            let spread = link * (0.5 + (case % 5) as Real);
            let mut pts = Vec::new();
            for _ in 0..clumps {
                let c = Vector::new(next() - 0.5, next() - 0.5, next() * 0.05) * 0.1;
                for _ in 0..(5 + (next() * 40.0) as usize) {
                    let p = c + Vector::new(next() - 0.5, next() - 0.5, next() - 0.5) * spread;
                    pts.push(p);
                }
            }
            // On a cell edge, coincident, and two equal clusters far apart (a tie).
            pts.push(Vector::new(link, -2.0 * link, 0.0));
            pts.push(Vector::new(link, -2.0 * link, 0.0));
            pts.push(Vector::new(1.0, 1.0, 1.0));
            pts.push(Vector::new(1.0 + 0.9 * link, 1.0, 1.0));
            pts.push(Vector::new(-1.0, -1.0, 1.0));
            pts.push(Vector::new(-1.0 - 0.9 * link, -1.0, 1.0));
            if case % 10 == 0 {
                pts.push(Vector::new(Real::NAN, 0.0, 0.0));
                pts.push(Vector::new(1e300, 0.0, 0.0));
                pts.push(Vector::new(-1e300, 0.0, 0.0));
            }
            let got = main_body(&pts, link);
            assert_eq!(got, brute(&pts, link), "case {case}");
            sizes.insert(got.iter().filter(|&&b| b).count());
        }
        assert_eq!(main_body(&[], link), Vec::<bool>::new());
        // Not every case a single clump: the largest cluster varies.
        assert!(sizes.len() > 10, "{sizes:?}");
    }

    /// An ellipse: d1 along its long axis, d2 along the short one.
    #[test]
    fn ellipse_axes() {
        let r = 0.0025;
        let pts: Vec<Vector> = disc(0.1, 0.004, false)
            .into_iter()
            .map(|p| Vector::new(p.x * 1.5, p.y, p.z))
            .collect();
        let f = front(pts.iter(), r, false, 36, 0);
        assert!((f.d1 - 2.0 * (0.15 + r)).abs() < 2.0 * r, "{}", f.d1);
        assert!((f.d2 - 2.0 * (0.1 + r)).abs() < 2.0 * r, "{}", f.d2);
    }
}
