//! Thixotropic build-up during rest, broken down by flow.
//!
//! **Physics.** The paper's f_s is constant. Fresh cement-based materials structure at rest
//! (flocculation, early hydration: the static yield stress grows roughly linearly with rest
//! time) and lose that structure when they flow. Here, following Roussel's linear build-up
//! model, the shear strength at release is `f_s (1 + A t_rest)`; once the material moves, the
//! extra strength decays with the distance the flow front has travelled,
//! `λ ← 1 + (λ − 1) exp(−Δr_front / L_b)`, applied at every metrics sample. With
//! `rest_time = 0` the effect does nothing.
//!
//! **Parameters.** `effects.thixotropy_buildup = A` \[1/s\] ≥ 0, 0 = off;
//! `effects.thixotropy_breakdown_length = L_b` \[m\] (default 0.02 m).
//!
//! **Expected direction.** More build-up (with a rest before release) → a smaller spread.
//!
//! Reference: N. Roussel, "A thixotropy model for fresh fluid concretes: theory, validation and
//! applications", Cement and Concrete Research 36 (2006) 1797–1806.

use crate::math::Real;

/// The effect's entry in the library (its grid for the diagnosis is in `crate::gap::catalogue`).
pub const EFFECT: super::Effect = super::Effect {
    name: "thixotropy",
    path: "effects.thixotropy_buildup",
    unit: "1/s",
    off: 0.0,
    range: [0.0, 2.0],
    physical: true,
    relative_to: None,
    direction: super::Direction::Narrower,
    summary: "f_s built up by 1 + A t_rest at rest, broken down as the front travels",
    pair: None,
    wall: None,
    strength: Some(&STRENGTH),
};

/// The effect's procedure hook: the build-up over the scenario's rest time at release, and the
/// breakdown over its breakdown length as the front travels.
pub const STRENGTH: super::StrengthHook = super::StrengthHook {
    at_release: |buildup, cfg| at_release(buildup, cfg.procedure.rest_time),
    as_front_travels: |factor, dr, cfg| broken_down(factor, dr, cfg.effects.breakdown_length()),
};

/// Strength factor at release after `rest` seconds.
pub fn at_release(buildup: Real, rest: Real) -> Real {
    1.0 + buildup * rest
}

/// The factor after the front moved by `dr` \[m\].
pub fn broken_down(factor: Real, dr: Real, length: Real) -> Real {
    1.0 + (factor - 1.0) * (-dr.abs() / length).exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builds_up_linearly_and_breaks_down_with_flow() {
        assert_eq!(at_release(0.0, 30.0), 1.0);
        assert!((at_release(0.1, 30.0) - 4.0).abs() < 1e-12);
        let f = broken_down(4.0, 0.02, 0.02);
        assert!((f - (1.0 + 3.0 / std::f64::consts::E)).abs() < 1e-12);
        assert_eq!(broken_down(4.0, 0.0, 0.02), 4.0);
    }
}
