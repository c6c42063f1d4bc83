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
//!
//! **Lanes.** The pair pass evaluates the law on [`LANES`] contacts at once
//! (`crate::model::law::lanes`). A term may say the same on lanes ([`PairTerm::lanes`]:
//! [`PairLanes`] in, [`LanesOut`] out): the pass then calls it once per set of lanes, and the
//! term's square roots and divisions for four contacts run side by side instead of one
//! contact's chain after another's (a rolling-resistance run took 1.8× a plain one's time
//! with the scalar form alone). The lanes form must give the scalar form's bits in every
//! lane (the same IEEE operations in the same order); each term's tests check it on random
//! contacts. A term without one is applied lane by lane through [`PairTerm::apply`].

use super::lanes::{Lanes, LANES};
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

/// [`LANES`] holding element–element contacts, as a pair term's lanes form sees them: the
/// fields of [`PairContext`], one per lane. Lanes the pass does not write back (beyond the
/// last pending contact, or parted) carry copies or stale values; their results are
/// discarded, so a term may compute NaN there.
#[derive(Clone, Copy, Debug)]
pub struct PairLanes<'a> {
    /// Unit normals from i to j.
    pub n: &'a Lanes<LANES>,
    /// Overlaps δ_n \[m\].
    pub overlap: &'a [Real; LANES],
    /// The law's force on i \[N\].
    pub force: &'a Lanes<LANES>,
    /// ω_i − ω_j \[rad/s\].
    pub w_rel: &'a Lanes<LANES>,
    /// v_i − v_j \[m/s\].
    pub v_centre: &'a Lanes<LANES>,
    /// Touching neighbours of i (zero unless [`PairTerm::coordination`]).
    pub coordination_i: &'a [u16; LANES],
    /// Touching neighbours of j (zero unless [`PairTerm::coordination`]).
    pub coordination_j: &'a [u16; LANES],
    /// Moment of inertia of an element \[kg m²\].
    pub inertia: Real,
    /// Time step \[s\].
    pub dt: Real,
}

impl PairLanes<'_> {
    /// Lane `l` as the scalar form sees it; `vectors` holds its vectors (n, force, w_rel,
    /// v_centre).
    fn context<'v>(&self, l: usize, vectors: &'v [Vector; 4]) -> PairContext<'v> {
        PairContext {
            n: &vectors[0],
            overlap: self.overlap[l],
            force: &vectors[1],
            w_rel: &vectors[2],
            v_centre: &vectors[3],
            coordination: (self.coordination_i[l], self.coordination_j[l]),
            inertia: self.inertia,
            dt: self.dt,
        }
    }
}

/// What pair terms add to [`LANES`] contacts: running sums per lane, which start at the law's
/// force and torque on i and at −0 (nothing) for the extra torque on j, as [`PairOut`]'s.
#[derive(Clone, Copy, Debug)]
pub struct LanesOut {
    /// Force on i \[N\].
    pub force: Lanes<LANES>,
    /// Torque on i \[N m\].
    pub torque: Lanes<LANES>,
    /// Torque on j beyond the torque on i \[N m\].
    pub torque_j: Lanes<LANES>,
}

impl LanesOut {
    /// The sums before any term: the law's force and torque on i, and nothing (−0, the
    /// identity of `+`) for the extra torque on j.
    #[inline(always)]
    pub fn new(force: Lanes<LANES>, torque: Lanes<LANES>) -> Self {
        LanesOut {
            force,
            torque,
            torque_j: Lanes {
                x: [-0.0; LANES],
                y: [-0.0; LANES],
                z: [-0.0; LANES],
            },
        }
    }

    /// [`PairOut::add_force`] in every lane.
    #[inline(always)]
    pub fn add_force(&mut self, f: &Lanes<LANES>) {
        self.force = super::lanes::add(&self.force, f);
    }

    /// [`PairOut::add_torques`] in every lane.
    #[inline(always)]
    pub fn add_torques(&mut self, t_i: &Lanes<LANES>, t_j: &Lanes<LANES>) {
        self.torque = super::lanes::add(&self.torque, t_i);
        self.torque_j = super::lanes::add(&self.torque_j, &super::lanes::sub(t_j, t_i));
    }

    /// Apply `terms` in order: each by its lanes form, or lane by lane by its scalar form.
    #[inline(always)]
    pub fn apply(&mut self, terms: &[ActiveTerm], cx: &PairLanes) {
        for t in terms {
            match t.term.lanes {
                Some(f) => f(t.c, cx, self),
                None => {
                    for l in 0..LANES {
                        let vectors = [
                            cx.n.get(l),
                            cx.force.get(l),
                            cx.w_rel.get(l),
                            cx.v_centre.get(l),
                        ];
                        let (mut f, mut ti, mut tj) =
                            (self.force.get(l), self.torque.get(l), self.torque_j.get(l));
                        (t.term.apply)(
                            t.c,
                            &cx.context(l, &vectors),
                            &mut PairOut::new(&mut f, &mut ti, &mut tj),
                        );
                        self.force.set(l, &f);
                        self.torque.set(l, &ti);
                        self.torque_j.set(l, &tj);
                    }
                }
            }
        }
    }
}

/// A contact sub-model of the effect library.
#[derive(Clone, Copy, Debug)]
pub struct PairTerm {
    /// The contact coefficient for the effect's value `v` (in its own unit) and the element
    /// radius `r` \[m\]: computed once per step, passed to [`PairTerm::apply`].
    pub coefficient: fn(v: Real, r: Real) -> Real,
    /// Add the term to one holding contact, with its coefficient: the reference form.
    pub apply: fn(c: Real, cx: &PairContext, out: &mut PairOut),
    /// The same on [`LANES`] contacts at once, bit for bit `apply` in every lane (optional:
    /// without it the pass calls `apply` lane by lane).
    pub lanes: Option<fn(c: Real, cx: &PairLanes, out: &mut LanesOut)>,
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

    use crate::model::law::lanes::testing::{bits, Rng};

    /// Every pair term of the effect library, on its lanes form and on the lane-by-lane
    /// fallback (the form a term without one gets), against its scalar form on random
    /// contacts: rolling and sticking, with and without relative rotation (the rolling
    /// torque's zero case), few and many neighbours, and running sums that already hold a
    /// term before it. Force, torque and j's torque agree bit for bit in every lane.
    #[test]
    fn lanes_forms_equal_the_scalar_forms_bit_for_bit() {
        let m = MaterialParams::paper();
        let mut rng = Rng(0x2545_F491_4F6C_DD1D);
        let mut checked = 0;
        for e in crate::effects::EFFECTS.iter().filter_map(|e| e.pair) {
            let value = 0.01 + 0.3 * rng.next().abs();
            let term = ActiveTerm {
                term: e,
                c: (e.coefficient)(value, m.radius),
            };
            // A term's static record, without its lanes form (leaked: terms are 'static).
            let fallback: &'static PairTerm = Box::leak(Box::new(PairTerm { lanes: None, ..*e }));
            let fallback = ActiveTerm {
                term: fallback,
                c: term.c,
            };
            for trial in 0..2000 {
                let mut n = Lanes::default();
                let (mut force, mut w, mut vc) = (n, n, n);
                let mut overlap = [0.0; LANES];
                let (mut ci, mut cj) = ([0u16; LANES], [0u16; LANES]);
                for l in 0..LANES {
                    n.set(l, &rng.vector(1.0).normalize());
                    force.set(l, &rng.vector(0.05));
                    // Every fourth contact has no relative rotation, every fourth after
                    // that a rotation about the normal only (no rolling part).
                    let wl = match (trial + l) % 4 {
                        0 => Vector::zeros(),
                        1 => n.get(l) * 3.0,
                        _ => rng.vector(if trial % 2 == 0 { 1e-3 } else { 30.0 }),
                    };
                    w.set(l, &wl);
                    vc.set(l, &rng.vector(0.1));
                    overlap[l] = 1e-4 * rng.next();
                    ci[l] = ((rng.next().abs() * 10.0) as u16).min(9);
                    cj[l] = ((rng.next().abs() * 10.0) as u16).min(9);
                }
                let cx = PairLanes {
                    n: &n,
                    overlap: &overlap,
                    force: &force,
                    w_rel: &w,
                    v_centre: &vc,
                    coordination_i: &ci,
                    coordination_j: &cj,
                    inertia: 1e-9,
                    dt: 2e-5,
                };
                let mut torque = Lanes::default();
                for l in 0..LANES {
                    torque.set(l, &rng.vector(1e-4));
                }
                let start = LanesOut::new(force, torque);
                let mut by_lanes = start;
                by_lanes.apply(&[term], &cx);
                let mut by_fallback = start;
                by_fallback.apply(&[fallback], &cx);
                for l in 0..LANES {
                    let vectors = [n.get(l), force.get(l), w.get(l), vc.get(l)];
                    let (mut f, mut t, mut tj) = (
                        start.force.get(l),
                        start.torque.get(l),
                        start.torque_j.get(l),
                    );
                    (e.apply)(
                        term.c,
                        &cx.context(l, &vectors),
                        &mut PairOut::new(&mut f, &mut t, &mut tj),
                    );
                    for got in [&by_lanes, &by_fallback] {
                        assert_eq!(bits(&got.force.get(l)), bits(&f), "force, lane {l}");
                        assert_eq!(bits(&got.torque.get(l)), bits(&t), "torque, lane {l}");
                        assert_eq!(
                            bits(&got.torque_j.get(l)),
                            bits(&tj),
                            "torque on j, lane {l}"
                        );
                    }
                    checked += 1;
                }
            }
        }
        // Rolling resistance and surface tension at least.
        assert!(checked >= 2 * 2000 * LANES, "{checked}");
    }
}
