//! Pair terms: the contact sub-models an effect file brings (rolling resistance, surface
//! tension, …), added to every holding element–element contact after the law's own force.
//!
//! An effect that acts on element–element contacts declares one [`PairTerm`] in its own file
//! and names it in its [`crate::effects::Effect::pair`]; the effect's one registration line in
//! `crate::effects` then makes it part of the law. Nothing else is edited: its value comes
//! from the scenario's `[effects]` table (`MaterialParams::effect`), the pair pass calls the
//! terms whose value is not their off value ([`active`]), in registration order, and a
//! switched-off term costs nothing and changes no bit.
//!
//! A term sees the contact ([`PairContext`]: normal, overlap, the law's force, the relative
//! velocities, the neighbour counts when it asks for them) and adds to it through
//! [`PairOut`]: a force on i (the opposite on j, so momentum is conserved) and torques on i
//! and on j.

use crate::math::{Real, Vector};
use crate::model::params::MaterialParams;

/// One holding element–element contact, as a pair term sees it.
#[derive(Clone, Copy, Debug)]
pub struct PairContext<'a> {
    /// Unit normal from i to j.
    pub n: &'a Vector,
    /// Overlap δ_n \[m\] (> 0 penetration).
    pub overlap: Real,
    /// The law's force on i (normal, shear and viscous parts) \[N\].
    pub force: &'a Vector,
    /// Relative angular velocity ω_i − ω_j \[rad/s\].
    pub w_rel: &'a Vector,
    /// Relative velocity of the centres v_i − v_j \[m/s\].
    pub v_centre: &'a Vector,
    /// Touching neighbours of i and of j, walls counted (zero unless the term sets
    /// [`PairTerm::coordination`]).
    pub coordination: (u16, u16),
    /// Moment of inertia of an element \[kg m²\].
    pub inertia: Real,
    /// Time step \[s\].
    pub dt: Real,
}

/// What a pair term adds to its contact.
#[derive(Debug)]
pub struct PairOut<'a> {
    force: &'a mut Vector,
    torque: &'a mut Vector,
    torque_j: &'a mut Vector,
}

impl<'a> PairOut<'a> {
    /// The contact's force and torque on i, and the extra torque on j (beyond the torque on i,
    /// which j gets as well); the pair pass's own storage.
    pub(crate) fn new(
        force: &'a mut Vector,
        torque: &'a mut Vector,
        torque_j: &'a mut Vector,
    ) -> Self {
        Self {
            force,
            torque,
            torque_j,
        }
    }

    /// A force `f` on i and −`f` on j \[N\].
    #[inline(always)]
    pub fn add_force(&mut self, f: Vector) {
        *self.force += f;
    }

    /// A torque `t_i` on i and `t_j` on j \[N m\] (a moment between the two: `t_j = −t_i`).
    #[inline(always)]
    pub fn add_torques(&mut self, t_i: Vector, t_j: Vector) {
        *self.torque += t_i;
        *self.torque_j += t_j - t_i;
    }
}

/// A contact sub-model of the effect library.
#[derive(Clone, Copy, Debug)]
pub struct PairTerm {
    /// The contact coefficient for the effect's value `v` (in its own unit) and the element
    /// radius `r` \[m\]: computed once per step, passed to [`PairTerm::apply`].
    pub coefficient: fn(v: Real, r: Real) -> Real,
    /// Add the term to one holding contact, with its coefficient.
    pub apply: fn(c: Real, cx: &PairContext, out: &mut PairOut),
    /// Whether the term needs the neighbour counts ([`PairContext::coordination`]).
    pub coordination: bool,
    /// Whether the term adds torques (the pair pass then keeps the torques on j).
    pub torques: bool,
}

/// A pair term that is on, with its coefficient.
#[derive(Clone, Copy, Debug)]
pub struct ActiveTerm {
    /// The term.
    pub term: &'static PairTerm,
    /// Its coefficient.
    pub c: Real,
}

/// The pair terms of the effect library that are on for `material`, in registration order.
pub fn active(material: &MaterialParams) -> Vec<ActiveTerm> {
    crate::effects::on(|e| e.pair, |key| material.effect(key))
        .map(|(_, term, v)| ActiveTerm {
            term,
            c: (term.coefficient)(v, material.radius),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Off is off: the paper's material has no pair term; a value switches its term on with
    /// the effect's coefficient, in registration order.
    #[test]
    fn terms_follow_the_effect_values() {
        let mut m = MaterialParams::paper();
        assert!(active(&m).is_empty());
        m.surface_tension = 0.05;
        m.rolling_resistance = 0.1;
        let a = active(&m);
        assert_eq!(a.len(), 2);
        assert!(
            a[0].term.torques && !a[0].term.coordination,
            "rolling first"
        );
        assert!((a[0].c - 0.1 * 0.5 * m.radius).abs() < 1e-18);
        assert!(a[1].term.coordination, "then surface tension");
        assert!((a[1].c - 0.05 * 2.0 * m.radius).abs() < 1e-18);
    }
}
