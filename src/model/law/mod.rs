//! The paper's contact law, composed of sub-models (eqs. 3–8), one file each.
//!
//! A contact is evaluated in a fixed order of sub-models, each with an "off" variant that does
//! nothing (so a switched-off sub-model is the base model bit for bit):
//!
//! | order | sub-model | file | off when |
//! |---|---|---|---|
//! | 1 | normal: spring k_n δ_n plus dashpot c_n v_n, the tensile joint | [`normal`] | never (cohesionless on symmetry planes) |
//! | 2 | shear: incremental spring k_s δ_s with history, slider cap A_m f_s, dashpot c_s | [`shear`] | `friction = false` |
//! | 3 | viscosity: −c_v (v_i − v_j)_t on the centres, outside the cap, no torque | [`viscosity`] | c_v = 0 |
//! | 4 | pair terms of the effect library, in registration order (rolling resistance, surface tension, …) | [`terms`] | the effect's value is its off value |
//!
//! [`evaluate`] composes 1–3, for element–element and element–wall contacts alike; the pair
//! pass (`crate::model::World`) adds the pair terms of [`terms::active`] to a holding
//! element–element contact. Geometry (sphere–sphere, sphere–wall) is computed elsewhere and
//! arrives as a unit normal and an overlap; the law never knows which shape produced them.
//! Wall modifiers (slip at the plate, adhesion of the mould) scale a wall's own
//! [`ContactParams`] (`crate::model::Wall::f_s_factor`); procedure hooks (thixotropy, the lift)
//! act on the apparatus, not on a contact.
//!
//! Sign conventions: `n` points from element i to its partner j; `overlap` > 0 is penetration;
//! `v_rel` is the velocity of i's contact point minus j's. A positive normal force pushes i away
//! from j (along −n).

pub mod lanes;
pub mod normal;
pub mod shear;
pub mod terms;
pub mod viscosity;

pub use normal::normal_force;
pub use shear::shear_force;
pub use viscosity::viscous_force;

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

/// Evaluate one contact: the normal, shear and viscous sub-models, in that order.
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
}
