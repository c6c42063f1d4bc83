//! The flow front: how far the mortar has spread, per direction.
//!
//! Elements are binned by azimuth θ = atan2(y, x). In each bin the front radius is the radius
//! of the (k+1)-th outermost element centre plus r, with k = `stray_elements`: a few elements
//! that broke away do not set the spread. In the full model d1 is the largest diameter over all
//! directions (R(θ) + R(θ + π)) and d2 the diameter perpendicular to it; in a quarter model
//! (elements in x, y ≥ 0) d1 and d2 are the two axis diameters, 2 R along x and along y, the
//! larger first. Γm = (d1 d2 − d0²) / d0² (paper eq. 10).
//!
//! Elements that have broken away from the spread (without rolling resistance, single elements
//! roll off across the plate and never stop) are not part of it: [`main_body`] keeps only the
//! largest connected cluster of elements (centres closer than `link` count as connected), as
//! an operator measures the continuous spread and ignores loose grains.

use crate::math::{Real, Vector};

/// The front at one instant \[m\].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Front {
    /// Front radius per angular bin over the full circle (a quarter model's bins are mirrored).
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
    assert!(bins >= 4 && bins % 4 == 0, "bins must be a multiple of 4");
    let keep = stray_elements + 1;
    // Per bin, the `keep` largest radii in descending order.
    let mut top: Vec<Vec<Real>> = vec![Vec::with_capacity(keep + 1); bins];
    let width = std::f64::consts::TAU / bins as Real;
    for p in positions {
        let rho = (p.x * p.x + p.y * p.y).sqrt();
        let mut theta = p.y.atan2(p.x);
        if quarter {
            theta = theta.clamp(0.0, std::f64::consts::FRAC_PI_2 - 1e-12);
        }
        if theta < 0.0 {
            theta += std::f64::consts::TAU;
        }
        let b = ((theta / width) as usize).min(bins - 1);
        let t = &mut top[b];
        let pos = t.partition_point(|&v| v >= rho);
        if pos < keep {
            t.insert(pos, rho);
            t.truncate(keep);
        }
    }
    let radius_of = |t: &Vec<Real>| -> Real {
        match t.len() {
            0 => 0.0,
            n => t[(keep - 1).min(n - 1)] + r,
        }
    };
    let mut radii: Vec<Real> = top.iter().map(radius_of).collect();
    let q = bins / 4;
    if quarter {
        // Mirror the first quadrant into the others.
        for k in 0..q {
            let v = radii[k];
            radii[2 * q - 1 - k] = v;
            radii[2 * q + k] = v;
            radii[4 * q - 1 - k] = v;
        }
    }
    let (d1, d2) = if quarter {
        let (dx, dy) = (2.0 * radii[0], 2.0 * radii[q - 1]);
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

/// Mask of the largest cluster of elements connected through `pairs` (index pairs whose centres
/// are closer than `link`). Ties go to the cluster of the lowest index.
pub fn main_body(
    positions: &[Vector],
    pairs: impl Iterator<Item = (usize, usize)>,
    link: Real,
) -> Vec<bool> {
    let n = positions.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let l2 = link * link;
    for (i, j) in pairs {
        if (positions[i] - positions[j]).norm_squared() < l2 {
            let (a, b) = (find(&mut parent, i), find(&mut parent, j));
            if a != b {
                let (lo, hi) = if a < b { (a, b) } else { (b, a) };
                parent[hi] = lo;
            }
        }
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
            let f = front(pts.iter(), r, quarter, 36, 2);
            let d = 2.0 * (0.12 + r);
            assert!((f.d1 - d).abs() < 2.0 * r, "{quarter}: d1 {} vs {d}", f.d1);
            assert!((f.d2 - d).abs() < 2.0 * r, "{quarter}: d2 {} vs {d}", f.d2);
            let g = gamma_m(f.d1, f.d2, 0.1);
            assert!((g - (d * d / 0.01 - 1.0)).abs() < 0.3, "{g}");
        }
    }

    /// Two stray elements far away do not move the front.
    #[test]
    fn strays_are_ignored() {
        let r = 0.0025;
        let mut pts = disc(0.1, 0.005, false);
        let base = front(pts.iter(), r, false, 36, 2);
        pts.push(Vector::new(0.5, 0.0, 0.0025));
        pts.push(Vector::new(0.45, 0.01, 0.0025));
        let f = front(pts.iter(), r, false, 36, 2);
        assert!((f.d1 - base.d1).abs() < 1e-12);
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
        let pairs = vec![(0, 1), (1, 2), (2, 3)];
        let m = main_body(&pts, pairs.into_iter(), 0.0055);
        assert_eq!(m, vec![true, true, true, false]);
    }

    /// An ellipse: d1 along its long axis, d2 along the short one.
    #[test]
    fn ellipse_axes() {
        let r = 0.0025;
        let pts: Vec<Vector> = disc(0.1, 0.004, false)
            .into_iter()
            .map(|p| Vector::new(p.x * 1.5, p.y, p.z))
            .collect();
        let f = front(pts.iter(), r, false, 36, 2);
        assert!((f.d1 - 2.0 * (0.15 + r)).abs() < 2.0 * r, "{}", f.d1);
        assert!((f.d2 - 2.0 * (0.1 + r)).abs() < 2.0 * r, "{}", f.d2);
    }
}
