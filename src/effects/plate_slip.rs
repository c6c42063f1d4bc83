//! Wall and plate slip.
//!
//! **Physics.** The paper's base plate holds the mortar with the element law itself (the same
//! f_s and joint as between elements): no slip at the wall. Fresh mortar on a wetted plate
//! slips — a lubricating paste layer forms at smooth walls (wall slip is well documented in
//! rheometry of pastes and concrete). Here the plate's contacts keep their stiffness and
//! damping but their shear strength (slider) and tensile joint are reduced to `(1 − s) f_s`.
//!
//! **Parameter.** `effects.plate_slip = s` \[-\] in [0, 0.99]; 0 = off. An explicit
//! `apparatus.plate_f_s` overrides it.
//!
//! **Expected direction.** More slip → the base of the flow moves more freely → a wider spread.
//!
//! Reference: H. A. Barnes, "A review of the slip (wall depletion) of polymer solutions,
//! emulsions and particle suspensions in viscometers", J. Non-Newtonian Fluid Mech. 56 (1995)
//! 221–251; N. Roussel (ed.), "Understanding the rheology of concrete", Woodhead (2012), ch. 5.

/// The effect's entry in the library (its grid for the diagnosis is in `crate::gap::catalogue`).
pub const EFFECT: super::Effect = super::Effect {
    name: "plate_slip",
    path: "effects.plate_slip",
    unit: "1",
    off: 0.0,
    range: [0.0, 0.9],
    physical: true,
    relative_to: None,
    direction: super::Direction::Wider,
    summary: "reduced shear strength (1 - s) f_s at the base plate (wall slip)",
    pair: None,
    wall: Some(&WALLS),
    strength: None,
};

/// The effect's wall modifier: every wall but the mould (the plate, the funnel's walls) at
/// `(1 − s) f_s`.
pub const WALLS: crate::apparatus::WallModifier = crate::apparatus::WallModifier {
    on: crate::apparatus::WallSet::AllButMould,
    factor,
};

/// The plate's shear-strength factor for slip `s`.
pub fn factor(s: f64) -> f64 {
    1.0 - s
}
