//! The normal sub-model (eqs. 3–6): spring k_n δ_n plus dashpot c_n v_n, and the tensile joint.
//!
//! | variant | selected by | behaviour |
//! |---|---|---|
//! | joint (the paper's) | `cohesion = true` | pulls in tension down to −A_m f_n, then parts |
//! | joint with the dashpot in the test | `cohesion`, `tensile_dashpot = true` | the spring *plus* dashpot force is tested against −A_m f_n |
//! | cohesionless (off) | `cohesion = false` (symmetry planes, the Coulomb peer law) | never pulls; parts as soon as it opens |

use crate::math::Real;
use crate::model::params::ContactParams;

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
}
