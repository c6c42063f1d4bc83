//! Finite lift speed.
//!
//! **Physics.** The paper does not state how fast its cones and pipes were lifted; a model
//! that lifts at one speed compares against tests lifted by hand at another. A slow lift lets
//! the column spread while the mould still holds part of it and drags on it; a fast one
//! releases it at once (Tanigawa and Mori's and Roussel's slump studies show the lifting time
//! matters for tall, fluid samples). The candidate's parameter is the lift speed as a fraction
//! of the lab's own (its procedure's `lift_speed`, so the base model lifts as the lab says it
//! did and the candidate asks whether the lab really lifted slower).
//!
//! **Parameter.** `procedure.lift_speed` as a fraction \[-\] of each test's own lift speed
//! (1 = off; the built-in scenarios lift at 0.15 m/s).
//!
//! **Expected direction.** Slower lift → a smaller spread for the tall pipes (the diagnosis
//! fits it in either direction).
//!
//! Reference: N. Roussel, P. Coussot, "Fifty-cent rheometer for yield stress measurements:
//! from slump to spreading flow", J. Rheol. 49 (2005) 705–718.

/// The effect's entry in the library (its grid for the diagnosis is in `crate::gap::catalogue`).
pub const EFFECT: super::Effect = super::Effect {
    name: "lift_speed",
    path: "procedure.lift_speed",
    unit: "x the lab's lift speed",
    off: 1.0,
    range: [0.1, 1.0],
    physical: true,
    relative_to: Some(lab_lift_speed),
    direction: super::Direction::Wider,
    summary: "the mould's lift speed (the paper does not state it)",
    pair: None,
    wall: None,
    strength: None,
};

/// A test's own lift speed \[m/s\].
fn lab_lift_speed(c: &crate::scenario::ScenarioConfig) -> f64 {
    c.procedure.lift_speed
}
