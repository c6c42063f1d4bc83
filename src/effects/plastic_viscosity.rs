//! Plastic viscosity of the mortar: a viscous shear term set from a target η_p in Pa·s.
//!
//! **Physics.** Fresh mortar is a Bingham material: it yields at τ0 and then flows with a
//! stress that grows with the shear rate, τ = τ0 + η_p γ̇ (η_p ≈ 1–20 Pa·s for SCC mortars).
//! The paper's contact law models τ0 with the slider (f_s) and means h to model η_p, but under
//! the `inside_cap` reading the whole tangential force is capped at A_m f_s: a sliding contact
//! resists with the same force at any speed, so the material has a yield stress and no plastic
//! viscosity (see `docs/rheology.md`, where the virtual rheometer measures it). Under the
//! `parallel` reading the shear dashpot c_s = 2h√(m k_s) is tied to the spring stiffness and
//! gives a viscosity of order 10² Pa·s for any useful h.
//!
//! This effect adds a viscous tangential force **in parallel with the slider** (outside its
//! cap), `F_v = −c_v (v_i − v_j)_t`, on every element–element and element–wall contact, with
//! a coefficient set from the target plastic viscosity and independent of the stiffness (so
//! the time step and the viscosity are no longer coupled). It acts on the relative velocity of
//! the **centres**, not of the contact points, and exerts no torque (as the transverse
//! dissipative force of DPD): two elements rolling on each other still shear the paste between
//! them. A first version on the contact points (measured in `studies/viscosity-probe`) let
//! the material flow round it by rolling: from η_p = 30 to 100 Pa·s the funnel time moved
//! only from 3.9 to 4.2 s.
//!
//! `c_v = η_p ℓ_v`,  `ℓ_v = (5π/4) · 2r / (Z0 φ0)`, Z0 = 6, φ0 = 0.6  (ℓ_v = 1.09 · 2r).
//!
//! The length ℓ_v is the micromechanical estimate for an isotropic fabric: in simple shear at
//! rate γ̇ the centres of a contact of normal n and length 2r move apart tangentially at
//! γ̇ 2r n_z (x̂ − n_x n), and the
//! Love–Weber stress σ_xz = (1/V) Σ f_x l_z averages ⟨n_z² (1 − n_x²)⟩ = 4/15 over Z0 φ0 /
//! (2 V_p) contacts per unit volume, so η = c_v (2/15) Z0 φ0 (2r)² / V_p. The real fabric of a
//! sheared packing differs, so the virtual rheometer (`scmflow rheometer`) measures the η_p
//! that a given target actually produces; `docs/rheology.md` states the ratio.
//!
//! **Parameter.** `effects.plastic_viscosity = η_p` \[Pa·s\], 0 = off (the paper's model).
//!
//! **Expected direction.** Larger η_p → the flow is slower and loses more energy to viscous
//! work → a smaller spread from the tall pipe columns (whose spread is inertial) and a longer
//! funnel time.
//!
//! References: E. C. Bingham, "Fluidity and plasticity" (McGraw-Hill, 1922); N. Roussel (ed.),
//! "Understanding the rheology of concrete" (Woodhead, 2012) for the η_p of mortars.

use crate::math::Real;

/// Coordination number Z0 of the isotropic estimate of ℓ_v \[-\].
pub const Z0: Real = 6.0;
/// Solid fraction φ0 of the isotropic estimate of ℓ_v \[-\] (the paper's packing: 1 − 0.3424
/// = 0.66; 0.6 for a sheared, dilated packing).
pub const PHI0: Real = 0.6;

/// The length ℓ_v \[m\] that turns a plastic viscosity η_p \[Pa·s\] into a contact coefficient
/// c_v = η_p ℓ_v \[N·s/m\], for elements of radius `r` \[m\].
pub fn viscous_length(r: Real) -> Real {
    1.25 * std::f64::consts::PI * 2.0 * r / (Z0 * PHI0)
}

/// The contact coefficient c_v \[N·s/m\] for a target plastic viscosity `eta_p` \[Pa·s\].
pub fn coefficient(eta_p: Real, r: Real) -> Real {
    eta_p * viscous_length(r)
}

/// The viscous force on element i \[N\] of a contact with coefficient `c_v` \[N·s/m\] and
/// unit normal `n` (i to j): `−c_v` times the tangential part of the relative velocity of the
/// centres `v_centre = v_i − v_j` \[m/s\] (not of the contact points: two elements rolling on
/// each other still shear the paste between them, so rolling is no way round the viscosity).
/// It acts at the centres and adds no torque, like the transverse dissipative force of DPD;
/// momentum is conserved. Zero when c_v = 0 (off).
#[inline(always)]
pub fn force(
    c_v: Real,
    n: &crate::math::Vector,
    v_centre: &crate::math::Vector,
) -> crate::math::Vector {
    if c_v == 0.0 {
        return crate::math::Vector::zeros();
    }
    -(v_centre - n * n.dot(v_centre)) * c_v
}

/// The effect's entry in the library (its grid for the diagnosis is in `crate::gap::catalogue`).
pub const EFFECT: super::Effect = super::Effect {
    name: "plastic_viscosity",
    path: "effects.plastic_viscosity",
    unit: "Pa s",
    off: 0.0,
    range: [0.0, 100.0],
    physical: true,
    relative_to: None,
    direction: super::Direction::Narrower,
    summary: "viscous shear force -c_v v_t parallel to the slider, c_v = eta_p l_v (Bingham plastic viscosity)",
    pair: None,
    wall: None,
    strength: None,
};

#[cfg(test)]
mod tests {
    use super::*;

    /// ℓ_v of the paper's 2.5 mm elements: (5π/4)(5 mm)/3.6 = 5.454 mm.
    #[test]
    fn viscous_length_of_the_paper_elements() {
        let l = viscous_length(0.0025);
        assert!((l - 5.4542e-3).abs() < 1e-6, "{l}");
        assert!((coefficient(10.0, 0.0025) - 10.0 * l).abs() < 1e-15);
    }
}
