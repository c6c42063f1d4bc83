//! Mould friction or adhesion while lifting.
//!
//! **Physics.** The paper lifts the cone or pipe without saying how the mortar and the mould
//! interact; in the base model the mould's contacts follow the element law. A real mould drags
//! mortar up as it is lifted (adhesion of the paste film, friction of the grains against the
//! wall), which holds the column back at the start of the flow and lifts some material. Here the
//! mould's shear strength and joint become `(1 + a) f_s`.
//!
//! **Parameter.** `effects.mould_adhesion = a` \[-\] in [0, 100]; 0 = off (the diagnosis tries
//! up to 50: a mould wall that holds fifty times the mortar's own strength). An explicit
//! `apparatus.mould_f_s` overrides it.
//!
//! **Expected direction.** More adhesion → more material held back and dragged up → a smaller
//! spread, most in the tall pipes.
//!
//! Reference: N. Roussel, "Correlation between yield stress and slump: comparison between
//! numerical simulations and concrete rheometers results", Materials and Structures 39 (2006)
//! 501–509 (the lifting procedure's influence on slump).

/// The effect's entry in the library (its grid for the diagnosis is in `crate::gap::catalogue`).
pub const EFFECT: super::Effect = super::Effect {
    name: "mould_adhesion",
    path: "effects.mould_adhesion",
    unit: "1",
    off: 0.0,
    range: [0.0, 100.0],
    physical: true,
    relative_to: None,
    direction: super::Direction::Narrower,
    summary: "stronger mould contact (1 + a) f_s while the mould is lifted",
    pair: None,
    wall: Some(&WALLS),
    strength: None,
};

/// The effect's wall modifier: the mould at `(1 + a) f_s`.
pub const WALLS: crate::apparatus::WallModifier = crate::apparatus::WallModifier {
    on: crate::apparatus::WallSet::Mould,
    factor,
};

/// The mould's shear-strength factor for adhesion `a`.
pub fn factor(a: f64) -> f64 {
    1.0 + a
}
