//! The viscous sub-model: the plastic viscosity's term −c_v (v_i − v_j)_t on the relative
//! velocity of the centres, in parallel with the slider (outside its cap) and without torque.
//! The physics, the coefficient c_v = η_p ℓ_v and the references are the effect's,
//! [`crate::effects::plastic_viscosity`].
//!
//! | variant | selected by | behaviour |
//! |---|---|---|
//! | Bingham viscosity | `c_v > 0` | `−c_v` times the tangential part of the centres' relative velocity |
//! | off (the paper's model, symmetry planes, the Coulomb peer law) | `c_v = 0` | no force, no arithmetic |

use crate::math::Vector;
use crate::model::params::ContactParams;

/// The plastic viscosity's force on i \[N\] with the contact's c_v: `v_centre = v_i − v_j`,
/// `n` the unit normal (i to j). Zero when c_v = 0 (off).
#[inline(always)]
pub fn viscous_force(p: &ContactParams, n: &Vector, v_centre: &Vector) -> Vector {
    crate::effects::plastic_viscosity::force(p.c_v, n, v_centre)
}
