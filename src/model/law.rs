//! The paper's contact law as pure kernel functions (eqs. 3–8).
//!
//! A contact is evaluated in a fixed order of sub-models, each a function of its own:
//! 1. [`normal_force`]: spring k_n δ_n plus dashpot c_n v_n, with the tensile joint test;
//! 2. [`shear_force`]: incremental spring k_s δ_s with history, slider cap A_m f_s, dashpot c_s;
//! 3. [`viscous_force`]: the plastic viscosity's term −c_v (v_i − v_j)_t on the relative
//!    velocity of the centres, outside the cap and without torque
//!    (`crate::effects::plastic_viscosity`; c_v = 0 in the paper's model).
//!
//! [`evaluate`] composes them. Geometry (sphere–sphere, sphere–wall) is computed elsewhere and
//! arrives as a unit normal and an overlap; the law never knows which shape produced them.
//!
//! Sign conventions: `n` points from element i to its partner j; `overlap` > 0 is penetration;
//! `v_rel` is the velocity of i's contact point minus j's. A positive normal force pushes i away
//! from j (along −n).

use super::params::ContactParams;
use crate::math::{Real, Vector};

/// Result of one contact evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactOutcome {
    /// The contact holds. `force` acts on element i (j gets −force); `tangential` is its
    /// tangential part, which produces the torques.
    Holds {
        /// Total force on i \[N\].
        force: Vector,
        /// Tangential part of `force` \[N\].
        tangential: Vector,
    },
    /// The joint failed in tension (or a cohesionless contact opened): all forces vanish, the
    /// contact record is dropped and a new one forms at the next touch.
    Parted,
}

/// Normal force magnitude (positive = repulsive) \[N\], or `None` when the joint parts.
///
/// `overlap` δ_n \[m\] (> 0 penetration), `v_n` \[m/s\] approach speed (> 0 approaching).
/// The joint parts when `k_n δ_n < −A_m f_n` (eq. 6; with `tensile_dashpot`, when the spring
/// plus dashpot force is below −A_m f_n). A cohesionless contact parts as soon as it opens,
/// and never pulls.
#[inline(always)]
pub fn normal_force(p: &ContactParams, overlap: Real, v_n: Real) -> Option<Real> {
    let spring = p.k_n * overlap;
    let total = spring + p.c_n * v_n;
    if !p.cohesion {
        if overlap <= 0.0 {
            return None;
        }
        return Some(total.max(0.0));
    }
    let tested = if p.tensile_dashpot { total } else { spring };
    if tested < -p.tensile_cap {
        None
    } else {
        Some(total)
    }
}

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

/// The plastic viscosity's force on i \[N\]: its kernel is
/// [`crate::effects::plastic_viscosity::force`], with the contact's c_v (zero when off).
#[inline(always)]
pub fn viscous_force(p: &ContactParams, n: &Vector, v_centre: &Vector) -> Vector {
    crate::effects::plastic_viscosity::force(p.c_v, n, v_centre)
}

/// Evaluate one contact: normal then tangential sub-model.
///
/// `v_centre` is the relative velocity of the centres (the viscous term's); `v_rel` is the
/// relative contact-point velocity at the middle of the step (velocity Verlet's
/// half-step velocity, as in LAMMPS): it integrates the shear displacement and drives the
/// dashpots. (Predicting the end-of-step velocity for the dashpots would make the damping
/// second-order accurate but is unstable in dense packings, where the prediction feeds back
/// through a dozen contacts.)
#[inline(always)]
pub fn evaluate(
    p: &ContactParams,
    n: &Vector,
    overlap: Real,
    v_rel: &Vector,
    v_centre: &Vector,
    shear: &mut Vector,
    dt: Real,
) -> ContactOutcome {
    let v_n = v_rel.dot(n);
    let Some(f_n) = normal_force(p, overlap, v_n) else {
        return ContactOutcome::Parted;
    };
    let v_t = v_rel - n * v_n;
    let cap = if p.coulomb > 0.0 {
        p.coulomb * f_n.abs()
    } else {
        p.shear_cap
    };
    let tangential = shear_force(p, n, &v_t, &v_t, shear, dt, cap);
    ContactOutcome::Holds {
        force: -f_n * n + tangential + viscous_force(p, n, v_centre),
        tangential,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::MaterialParams;

    fn params() -> ContactParams {
        MaterialParams::paper().contact(10.0, 0.5)
    }

    #[test]
    fn normal_force_is_spring_plus_dashpot() {
        let p = params();
        let f = normal_force(&p, 1e-5, 0.01).unwrap();
        assert!((f - (p.k_n * 1e-5 + p.c_n * 0.01)).abs() < 1e-15);
    }

    /// The joint carries tension down to exactly k_n δ_n = −A_m f_n and parts beyond it.
    #[test]
    fn joint_parts_at_tensile_strength() {
        let p = params();
        let limit = -p.tensile_cap / p.k_n;
        assert!(normal_force(&p, limit * 0.999, 0.0).is_some());
        assert!(normal_force(&p, limit * 1.001, 0.0).is_none());
        // Without cohesion an open contact carries nothing.
        assert!(normal_force(&p.symmetry(), -1e-9, 0.0).is_none());
        assert_eq!(normal_force(&p.symmetry(), 1e-9, -10.0), Some(0.0));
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

    /// The viscous term: −c_v times the tangential part of the centres' relative velocity,
    /// added beyond the capped force in both readings and kept out of `tangential` (no
    /// torque). It sees the centres: with them at rest relative to each other (pure rolling)
    /// it gives nothing, whatever the contact points do.
    #[test]
    fn viscous_term_acts_outside_the_cap_on_the_centres() {
        let mut p = params();
        p.c_v = 0.02;
        let n = Vector::z();
        let v = Vector::new(0.1, 0.0, 0.05);
        for inside in [true, false] {
            p.dashpot_inside_cap = inside;
            let mut s = Vector::zeros();
            let mut out = None;
            for _ in 0..10_000 {
                out = Some(evaluate(&p, &n, 1e-5, &v, &v, &mut s, 1e-5));
            }
            let Some(ContactOutcome::Holds { force, tangential }) = out else {
                panic!("parted")
            };
            let capped = if inside {
                p.shear_cap
            } else {
                p.shear_cap + p.c_s * 0.1
            };
            assert!((tangential.norm() - capped).abs() < 1e-9, "{inside}");
            let t = force - n * force.dot(&n);
            assert!((t.norm() - (capped + 0.02 * 0.1)).abs() < 1e-9, "{inside}");
        }
        assert_eq!(viscous_force(&p, &n, &Vector::zeros()), Vector::zeros());
        // Normal relative motion is not the term's business.
        assert_eq!(
            viscous_force(&p, &n, &Vector::new(0.0, 0.0, 3.0)),
            Vector::zeros()
        );
    }

    /// The Coulomb law of the peer benchmark: a sliding contact carries μ |f_n| (spring plus
    /// dashpot), whatever f_s is, and an open contact carries nothing.
    #[test]
    fn coulomb_law_caps_at_mu_times_normal_force() {
        let p = params().coulomb(0.5);
        let n = Vector::z();
        // Approaching at 0.01 m/s with overlap 1e-5 m, sliding at 0.1 m/s.
        let v = Vector::new(0.1, 0.0, 0.01);
        let f_n = p.k_n * 1e-5 + p.c_n * 0.01;
        let mut s = Vector::zeros();
        let mut out = None;
        for _ in 0..10_000 {
            out = Some(evaluate(&p, &n, 1e-5, &v, &v, &mut s, 1e-5));
        }
        let Some(ContactOutcome::Holds { tangential, .. }) = out else {
            panic!("parted")
        };
        assert!((tangential.norm() - 0.5 * f_n).abs() < 1e-12 * f_n);
        assert_eq!(
            evaluate(&p, &n, -1e-9, &v, &v, &mut s, 1e-5),
            ContactOutcome::Parted
        );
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
