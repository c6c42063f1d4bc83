//! Numerical candidates: what the discretisation, not the physics, may add to the gap.
//!
//! - **Element size** (`material.radius` \[m\]): the paper's 5 mm elements are coarse against a
//!   final thickness of a few element diameters; the spread of a thin final layer depends on how
//!   many elements make its thickness. Expected direction: either.
//! - **Stiffness reading** (`model.stiffness`): the units of the paper's eq. (1) are ambiguous;
//!   the readings differ by orders of magnitude (see `docs/reproduction-notes.md`: the literal
//!   reading spread 16 % wider than `mm`).
//! - **Symmetry** (`apparatus.symmetry`): a quarter model with mirror planes against the full
//!   model (tested equal within 2 % on the axes; the full model's d1 picks the lattice diagonal).
//!
//! Only the element size is a continuous parameter a fit can search; the stiffness reading and
//! the symmetry are discrete options compared as alternatives.

/// The element-size entry (its grid for the diagnosis is in `crate::gap::catalogue`).
pub const ELEMENT_SIZE: super::Effect = super::Effect {
    name: "element_size",
    path: "material.radius",
    unit: "m",
    off: 0.0025,
    range: [0.0015, 0.004],
    physical: false,
    relative_to: None,
    direction: super::Direction::Either,
    summary: "element radius (the paper's 2.5 mm)",
    pair: None,
    wall: None,
    strength: None,
};

/// The discrete numerical alternatives: (name, scenario assignment).
pub const ALTERNATIVES: &[(&str, &str)] = &[
    ("stiffness_literal", "model.stiffness=\"literal\""),
    ("symmetry_full", "apparatus.symmetry=\"full\""),
];
