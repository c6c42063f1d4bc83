//! The contact law alone, on contacts held in cache: how much of the pair pass is the law's
//! arithmetic and how much is everything around it (the sweep over candidate pairs, fetching
//! the partners, the history, storing the loads, the row sums).
//!
//! The contacts are the real ones of a bench problem: its world is stepped `warm_steps`, and
//! every pair that holds then is copied, four to a group, into the lanes the pair pass
//! evaluates ([`crate::model::law::lanes`]). The kernel then evaluates all of them again and
//! again from those copies (a few hundred kB, in L2), with the same instruction set as the
//! pair pass ([`crate::model::isa`]); the pair pass of the same world, over the same steps,
//! is timed per holding contact beside it. Their ratio is the share of the pair stage that
//! no cheaper data path could remove while each contact keeps its IEEE operations (the
//! results bit for bit).

use super::{BenchError, Law, Problem, PEER_MU};
use crate::apparatus;
use crate::math::{Real, Vector};
use crate::model::law::lanes::{self, evaluate_lanes, Lanes, LANES};
use serde::Serialize;
use std::time::Instant;

/// What [`law_kernel`] measured.
#[derive(Clone, Debug, Serialize)]
pub struct KernelTiming {
    /// The problem (A or B).
    pub name: String,
    /// The contact law.
    pub law: Law,
    /// The instruction set of the kernel and of the pair pass.
    pub isa: crate::model::isa::Isa,
    /// Steps run before the contacts were taken.
    pub warm_steps: u64,
    /// Elements.
    pub elements: usize,
    /// Candidate pairs per element (the Verlet list) at the sample.
    pub candidates_per_element: f64,
    /// Holding contacts per element at the sample (the ones the law is evaluated on).
    pub contacts_per_element: f64,
    /// The law alone, per contact, from lanes in cache \[ns\] (median of the repetitions);
    /// None when no contact holds.
    pub kernel_ns_per_contact: Option<f64>,
    /// The pair stage of the world's own steps, per holding contact \[ns\] (median); None
    /// when no contact holds.
    pub pair_stage_ns_per_contact: Option<f64>,
    /// The pair stage per candidate pair \[ns\] (median).
    pub pair_stage_ns_per_candidate: f64,
    /// The whole step, per particle-step, over the same steps \[ns\] (median).
    pub step_ns_per_particle: f64,
}

/// One group of four contacts as the pair pass hands them to the law.
#[derive(Clone, Copy)]
struct Group {
    n: Lanes<LANES>,
    overlap: [Real; LANES],
    v_rel: Lanes<LANES>,
    v_centre: Lanes<LANES>,
    shear: Lanes<LANES>,
}

/// Step `problem` under `law` for `warm_steps`, take its holding contacts, and time the law
/// on them (`reps` repetitions of ≥ 2 × 10⁶ contact evaluations) and the pair stage of
/// `reps` × 50 further steps of the world, one thread.
pub fn law_kernel(
    problem: &Problem,
    law: Law,
    warm_steps: u64,
    reps: usize,
) -> Result<KernelTiming, BenchError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| BenchError::Pool(e.to_string()))?;
    pool.install(|| {
        let mut app = apparatus::build(problem.scenario()?.config())?;
        let w = &mut app.world;
        if law == Law::Coulomb {
            w.map_contact_laws(|c| c.coulomb(PEER_MU));
        }
        w.steps(warm_steps.max(1))?;
        let (groups, held) = holding_groups(w);
        let contacts = groups.len() * LANES;
        let n = w.len();
        let candidates_per_element = w.pair_count() as f64 / n as f64;
        let (p, dt) = (w.ee, w.params.dt);
        let rounds = (2_000_000 / contacts.max(1)).max(1);
        let mut sink = 0.0;
        let kernel: Vec<f64> = (0..if groups.is_empty() { 0 } else { reps.max(1) })
            .map(|_| {
                let t = Instant::now();
                for _ in 0..rounds {
                    sink += crate::model::isa::dispatch!(evaluate_all(&p, &groups, dt));
                }
                t.elapsed().as_secs_f64() * 1e9 / (rounds * contacts) as f64
            })
            .collect();
        std::hint::black_box(sink);
        // The world's own pair stage over the next steps, per holding contact.
        let (mut pair_ns, mut cand_ns, mut step_ns) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..reps.max(1) {
            let steps = 50;
            let held = w.contact_count();
            let cands = w.pair_count();
            w.stage_times = Default::default();
            let t = Instant::now();
            w.steps(steps)?;
            let wall = t.elapsed().as_secs_f64();
            let held = (held + w.contact_count()) as f64 / 2.0;
            let cands = (cands + w.pair_count()) as f64 / 2.0;
            if held > 0.0 {
                pair_ns.push(w.stage_times.pairs_s * 1e9 / (steps as f64 * held));
            }
            cand_ns.push(w.stage_times.pairs_s * 1e9 / (steps as f64 * cands.max(1.0)));
            step_ns.push(wall * 1e9 / (steps as f64 * w.len() as f64));
        }
        Ok(KernelTiming {
            name: problem.name.to_string(),
            law,
            isa: crate::model::isa::current(),
            warm_steps,
            elements: n,
            candidates_per_element,
            contacts_per_element: held as f64 / n as f64,
            kernel_ns_per_contact: (!kernel.is_empty()).then(|| super::median(kernel)),
            pair_stage_ns_per_contact: (!pair_ns.is_empty()).then(|| super::median(pair_ns)),
            pair_stage_ns_per_candidate: super::median(cand_ns),
            step_ns_per_particle: super::median(step_ns),
        })
    })
}

/// The holding contacts of `w` (joined pairs after its last step), four to a group (the last
/// group is filled up with repeats of its first contact), and how many there are.
fn holding_groups(w: &crate::model::World) -> (Vec<Group>, usize) {
    let r = w.radius;
    let mut flat: Vec<(Vector, Real, Vector, Vector, Vector)> = Vec::new();
    for i in 0..w.bodies.len() {
        let bi = &w.bodies[i];
        for pr in &w.pairs[w.row_start[i] as usize..w.row_start[i + 1] as usize] {
            if !pr.bonded {
                continue;
            }
            let bj = &w.bodies[pr.j as usize];
            let d = crate::model::world::nearest_image(bj.pos - bi.pos, &w.period);
            let dist = d.norm();
            let n = d / dist;
            let v_centre = bi.vel - bj.vel;
            let v_rel = v_centre + (bi.omega + bj.omega).cross(&n) * r;
            flat.push((n, 2.0 * r - dist, v_rel, v_centre, pr.shear));
        }
    }
    let groups = flat
        .chunks(LANES)
        .map(|c| {
            let mut g = Group {
                n: Lanes::default(),
                overlap: [0.0; LANES],
                v_rel: Lanes::default(),
                v_centre: Lanes::default(),
                shear: Lanes::default(),
            };
            for l in 0..LANES {
                let (n, ov, v, vc, s) = c.get(l).unwrap_or(&c[0]);
                g.n.set(l, n);
                g.overlap[l] = *ov;
                g.v_rel.set(l, v);
                g.v_centre.set(l, vc);
                g.shear.set(l, s);
            }
            g
        })
        .collect();
    (groups, flat.len())
}

/// Every group once, each from its own copy of the history (so that every round starts from
/// the same contacts); returns a sum of the results, so that none is optimised away.
#[inline(always)]
fn evaluate_all(p: &crate::model::params::ContactParams, groups: &[Group], dt: Real) -> Real {
    let mut acc = 0.0;
    for g in groups {
        let mut shear = g.shear;
        let out = evaluate_lanes(p, &g.n, &g.overlap, &g.v_rel, &g.v_centre, &mut shear, dt);
        let s = lanes::add(&out.force, &shear);
        acc += s.x[0] + s.y[1] + s.z[2] + s.x[3];
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The kernel takes every holding contact of the world, and times something.
    #[test]
    fn the_kernel_takes_the_worlds_holding_contacts() {
        let problem = Problem {
            name: "small",
            counts: [8, 8, 6],
            steps: 0,
        };
        let k = law_kernel(&problem, Law::Paper, 3000, 1).unwrap();
        assert_eq!(k.elements, 8 * 8 * 6);
        // After 0.06 s the block's lower layers have landed: some contacts hold, never more
        // than there are candidates.
        assert!(
            k.contacts_per_element > 0.2 && k.contacts_per_element <= k.candidates_per_element,
            "{k:?}"
        );
        let law = k.kernel_ns_per_contact.unwrap();
        assert!(law > 0.0 && law.is_finite(), "{k:?}");
        assert!(k.pair_stage_ns_per_contact.unwrap() > 0.0);
        assert!(k.pair_stage_ns_per_candidate > 0.0);
        // Before the block has touched anything (the lattice is wider than an element), no
        // contact holds: nothing to time the law on, and the table says so.
        let k = law_kernel(&problem, Law::Paper, 1, 1).unwrap();
        assert_eq!(k.contacts_per_element, 0.0, "{k:?}");
        assert!(k.kernel_ns_per_contact.is_none() && k.pair_stage_ns_per_contact.is_none());
    }
}
