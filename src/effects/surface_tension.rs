//! Surface tension at the free edge.
//!
//! **Physics.** The paper's elements have no surface energy: an element at the free surface
//! or at the spreading edge is held only by its joints. A real mortar's paste has a surface
//! tension γ (≈ 0.03–0.07 N/m for cement pastes) that pulls the free surface in and resists the
//! thinning of the spreading layer; it matters when the final layer is only a few grains
//! thick (Roussel, Stefani & Leroy 2005 correct slump-flow spreads for it). In a DEM of
//! spheres it is modelled as an extra attraction between touching elements that are short of
//! neighbours, i.e. at the free surface: for a contact between i and j the pull is
//! `γ · 2r · (w_i + w_j) / 2` along the line of centres, with the surface weight
//! `w = max(0, 1 − c / 6)` of an element with c touching neighbours (an element with six or
//! more is in the bulk and feels nothing). A wall contact counts as three neighbours (the
//! plate, the mould and the symmetry planes are not free surfaces). The coordination is taken
//! at the start of each step from the pairs that touch or are joined, so the force is
//! deterministic and the same with any thread count. Equal and opposite on i and j: momentum
//! is conserved.
//!
//! **Parameter.** `effects.surface_tension = γ` \[N/m\], 0 = off (the paper's model).
//!
//! **Expected direction.** Larger γ → the edge is held back → a smaller spread.
//!
//! Reference: N. Roussel, C. Stefani, R. Leroy, "From mini-cone test to Abrams cone test:
//! measurement of cement-based materials yield stress using slump tests", Cement and Concrete
//! Research 35 (2005) 817–822 (the surface-tension correction of the spread).

use crate::math::Real;
use crate::model::law::lanes::{self, LANES};

/// Neighbours of an element in the bulk (no surface weight at or above this).
pub const BULK_COORDINATION: Real = 6.0;

/// Neighbours a wall contact counts for.
pub const WALL_COORDINATION: u16 = 3;

/// Surface weight of an element with `c` touching neighbours: 1 alone, 0 in the bulk.
#[inline]
pub fn surface_weight(c: u16) -> Real {
    (1.0 - Real::from(c) / BULK_COORDINATION).max(0.0)
}

/// The pull between two touching elements \[N\] (toward each other): `gamma_d = γ · 2r` \[N\].
#[inline]
pub fn pull(gamma_d: Real, c_i: u16, c_j: u16) -> Real {
    gamma_d * 0.5 * (surface_weight(c_i) + surface_weight(c_j))
}

/// The effect's contact sub-model: the force scale γ · 2r, and the pull of i toward j (+n on
/// i, −n on j) weighted by both elements' missing neighbours.
pub const TERM: crate::model::law::terms::PairTerm = crate::model::law::terms::PairTerm {
    coefficient: |gamma, r| gamma * 2.0 * r,
    apply: |gamma_d, cx, out| {
        let (c_i, c_j) = cx.coordination;
        out.add_force(cx.n * pull(gamma_d, c_i, c_j));
    },
    lanes: Some(|gamma_d, cx, out| {
        let p: [Real; LANES] = std::array::from_fn(|l| {
            pull(gamma_d, cx.coordination_i[l], cx.coordination_j[l])
        });
        out.add_force(&lanes::scale(cx.n, &p));
    }),
    coordination: true,
    torques: false,
};

/// The effect's entry in the library (its grid for the diagnosis is in `crate::gap::catalogue`).
pub const EFFECT: super::Effect = super::Effect {
    name: "surface_tension",
    path: "effects.surface_tension",
    unit: "N/m",
    off: 0.0,
    range: [0.0, 0.5],
    physical: true,
    relative_to: None,
    direction: super::Direction::Narrower,
    summary: "surface tension gamma pulling free-surface elements together (gamma 2r per contact, weighted by missing neighbours)",
    pair: Some(&TERM),
    wall: None,
    strength: None,
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_elements_short_of_neighbours_are_pulled() {
        assert_eq!(surface_weight(0), 1.0);
        assert_eq!(surface_weight(6), 0.0);
        assert_eq!(surface_weight(12), 0.0);
        assert!((surface_weight(3) - 0.5).abs() < 1e-15);
        assert_eq!(pull(1e-3, 8, 9), 0.0);
        assert!((pull(1e-3, 0, 6) - 0.5e-3).abs() < 1e-18);
    }
}
