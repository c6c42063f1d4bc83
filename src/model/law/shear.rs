//! The shear sub-model (eqs. 7–8): an incremental spring k_s δ_s with history, the slider cap
//! and the shear dashpot c_s.
//!
//! | variant | selected by | behaviour |
//! |---|---|---|
//! | dashpot inside the cap (the default reading) | `dashpot_inside_cap = true` | the whole tangential force is capped at A_m f_s |
//! | dashpot parallel to the slider | `dashpot_inside_cap = false` | the spring force is capped; −c_s v_t is added beyond the cap |
//! | Coulomb cap (the peer law) | `coulomb = μ > 0` | the cap is μ \|f_n\| instead of A_m f_s (the caller passes it) |
//! | frictionless (off) | `friction = false` (symmetry planes) | no tangential force, no history |

use crate::math::{Real, Vector};
use crate::model::params::ContactParams;

/// Tangential force on i \[N\]; updates the shear-spring history `shear` δ_s \[m\] in place.
///
/// `n` is the current unit normal, `v_t` the tangential relative velocity of the contact points
/// over the step (it increments the spring) and `v_t_damp` the one the dashpot sees \[m/s\],
/// `dt` \[s\]. The history is first rotated into the current tangent plane (keeping its
/// length), then incremented by `v_t dt`. Slider (eq. 7): with a parallel dashpot the spring
/// force is capped, `|k_s δ_s| ≤ cap`, and `−c_s v_t` is added; with the dashpot inside the
/// cap the whole force is capped and δ_s set consistently with it. `cap` is `A_m f_s` in the
/// paper's law (μ |f_n| in the Coulomb law of [`ContactParams::coulomb`]).
#[inline(always)]
pub fn shear_force(
    p: &ContactParams,
    n: &Vector,
    v_t: &Vector,
    v_t_damp: &Vector,
    shear: &mut Vector,
    dt: Real,
    cap: Real,
) -> Vector {
    if !p.friction {
        *shear = Vector::zeros();
        return Vector::zeros();
    }
    // Rotate the history into the tangent plane, preserving its magnitude.
    let old2 = shear.norm_squared();
    if old2 > 0.0 {
        let proj = *shear - n * n.dot(shear);
        let new2 = proj.norm_squared();
        *shear = if new2 > 0.0 {
            proj * (old2 / new2).sqrt()
        } else {
            proj
        };
    }
    *shear += v_t * dt;
    if p.dashpot_inside_cap {
        let trial = -p.k_s * *shear - p.c_s * v_t_damp;
        let mag = trial.norm();
        if mag > cap {
            let f = trial * (cap / mag);
            *shear = -(f + p.c_s * v_t_damp) / p.k_s;
            f
        } else {
            trial
        }
    } else {
        let s2 = shear.norm_squared();
        if p.k_s * p.k_s * s2 > cap * cap {
            *shear *= cap / (p.k_s * s2.sqrt());
        }
        -p.k_s * *shear - p.c_s * v_t_damp
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::MaterialParams;

    fn params() -> ContactParams {
        MaterialParams::paper().contact(10.0, 0.5)
    }

    /// The spring force of a sliding contact saturates at A_m f_s.
    #[test]
    fn slider_caps_shear_spring() {
        let mut p = params();
        p.dashpot_inside_cap = false;
        let n = Vector::z();
        let v_t = Vector::new(0.1, 0.0, 0.0);
        let mut s = Vector::zeros();
        for _ in 0..10_000 {
            shear_force(&p, &n, &v_t, &v_t, &mut s, 1e-5, p.shear_cap);
        }
        assert!((p.k_s * s.norm() - p.shear_cap).abs() < 1e-12 * p.shear_cap);
        // Parallel dashpot: total = cap + c_s v.
        let f = shear_force(&p, &n, &v_t, &v_t, &mut s, 1e-5, p.shear_cap);
        assert!((f.norm() - (p.shear_cap + p.c_s * 0.1)).abs() < 1e-9);
        // Inside the cap: the total is capped.
        let mut q = p;
        q.dashpot_inside_cap = true;
        let f = shear_force(&q, &n, &v_t, &v_t, &mut s, 1e-5, q.shear_cap);
        assert!((f.norm() - q.shear_cap).abs() < 1e-12);
    }

    /// History is rotated into the new tangent plane with its length kept.
    #[test]
    fn history_rotates_into_tangent_plane() {
        let mut p = params();
        p.c_s = 0.0;
        p.shear_cap = 1e9;
        let mut s = Vector::new(1e-6, 0.0, 0.0);
        let n = Vector::new(1.0, 0.0, 1.0).normalize();
        shear_force(
            &p,
            &n,
            &Vector::zeros(),
            &Vector::zeros(),
            &mut s,
            1e-5,
            p.shear_cap,
        );
        assert!(s.dot(&n).abs() < 1e-20);
        assert!((s.norm() - 1e-6).abs() < 1e-18);
    }
}
