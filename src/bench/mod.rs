//! Throughput on the peer problem of `shared/peers` (decks in `benches/peers`).
//!
//! A block of spheres on a simple cubic lattice (spacing 5.25 mm, jitter ±0.1 mm) collapsing on
//! a plate, at the peers' k_n = 5196 N/m, k_s = k_n/3, normal dashpot c_n = 2·0.5·√(m k_n) and
//! dt = 2e-5 s. A: 20×20×12 = 4,800 elements, 20,000 steps; B: 46×46×24 = 50,784, 5,000 steps.
//! The figure is particle-steps per second of the stepping loop (N × steps / wall seconds),
//! as the peers' "Loop time" gives it.
//!
//! Two contact laws: [`Law::Coulomb`] is LAMMPS' `gran/hooke/history` (Coulomb friction
//! μ = 0.5, no cohesion, no tangential dashpot), the same physics as the peers, so kinetic
//! energy and runout can be compared with theirs; [`Law::Paper`] is scmflow's own contact law
//! (tensile joint, slider A_m f_s, tangential dashpot) at the same springs, what every mortar
//! run pays.

pub mod kernel;
pub mod machine;
pub mod peers;
pub mod placement;
pub mod size;

pub use placement::core_round_trip_ns;
pub use size::{compare_sizes, SizeComparison, SizeRow};

use crate::apparatus;
use crate::math::{Real, Vector};
use crate::scenario::{Scenario, ScenarioError};
use serde::Serialize;
use std::time::Instant;

/// Why a benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// An unknown problem name.
    #[error("unknown bench case `{0}` (use A or B, or A-tall or B-short)")]
    UnknownCase(String),
    /// An unknown law name.
    #[error("unknown contact law `{0}` (use coulomb or paper)")]
    UnknownLaw(String),
    /// The block scenario did not build or run.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The world refused a step.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// The thread pool could not be made.
    #[error("thread pool: {0}")]
    Pool(String),
    /// A peer run failed.
    #[error(transparent)]
    Peer(#[from] peers::PeerError),
}

/// One problem of the peer benchmark.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Problem {
    /// A or B.
    pub name: &'static str,
    /// Lattice sites along x, y, z.
    pub counts: [u32; 3],
    /// Steps of a full run.
    pub steps: u64,
}

/// Problem A: 4,800 elements, 20,000 steps (0.4 s).
pub const A: Problem = Problem {
    name: "A",
    counts: [20, 20, 12],
    steps: 20_000,
};
/// Problem B: 50,784 elements, 5,000 steps (0.1 s).
pub const B: Problem = Problem {
    name: "B",
    counts: [46, 46, 24],
    steps: 5_000,
};

/// A's footprint at B's height: 20 × 20 × 24 = 9,600 elements, 5,000 steps (0.1 s). With
/// [`B_SHORT`] it separates what B's size costs from what its taller column does (more
/// contacts per element at the same time).
pub const A_TALL: Problem = Problem {
    name: "A-tall",
    counts: [20, 20, 24],
    steps: 5_000,
};
/// B's footprint at A's height: 46 × 46 × 12 = 25,392 elements, 5,000 steps (0.1 s).
pub const B_SHORT: Problem = Problem {
    name: "B-short",
    counts: [46, 46, 12],
    steps: 5_000,
};

/// A formwork-scale block, ten times B: 100 × 100 × 52 = 520,000 elements at B's proportions,
/// 5,000 steps (B's 0.1 s of collapse). Not one of the peer benchmark's problems
/// (issue 16's targets are set on A and B); it says whether the engine's cost per
/// particle-step, its memory and its two-thread speed-up hold at the 10⁵–10⁶ elements of a
/// formwork model, where the hot arrays are ten times the last-level cache.
pub const C: Problem = Problem {
    name: "C",
    counts: [100, 100, 52],
    steps: 5_000,
};

/// The bench's block of `counts` lattice sites on its plate, built and not yet stepped, with
/// `sets` (`KEY=VALUE`) applied to its scenario: the small worlds the passes' tests run.
#[cfg(test)]
pub(crate) fn small_world(counts: [u32; 3], sets: &[&str]) -> crate::model::World {
    let problem = Problem {
        name: "small",
        counts,
        steps: 0,
    };
    let mut sc = problem.scenario().unwrap();
    for set in sets {
        sc.apply_set(set).unwrap();
    }
    crate::apparatus::build(sc.config()).unwrap().world
}

impl Problem {
    /// A, B or C (in either case), or A-tall or B-short.
    pub fn named(name: &str) -> Result<Problem, BenchError> {
        match name {
            "A" | "a" => Ok(A),
            "B" | "b" => Ok(B),
            "A-tall" | "a-tall" => Ok(A_TALL),
            "B-short" | "b-short" => Ok(B_SHORT),
            "C" | "c" => Ok(C),
            other => Err(BenchError::UnknownCase(other.to_string())),
        }
    }

    /// The block scenario of this problem.
    pub fn scenario(&self) -> Result<Scenario, BenchError> {
        let mut sc = Scenario::builtin("block-collapse")?;
        sc.apply_set(&format!(
            "apparatus.counts=[{}, {}, {}]",
            self.counts[0], self.counts[1], self.counts[2]
        ))?;
        Ok(sc)
    }
}

/// The contact law a benchmark runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Law {
    /// LAMMPS' `gran/hooke/history` (μ = 0.5): the peers' physics.
    Coulomb,
    /// scmflow's contact law at the peers' springs and damping.
    Paper,
}

impl Law {
    /// `coulomb` or `paper`.
    pub fn named(name: &str) -> Result<Law, BenchError> {
        match name {
            "coulomb" | "peer" => Ok(Law::Coulomb),
            "paper" | "scmflow" => Ok(Law::Paper),
            other => Err(BenchError::UnknownLaw(other.to_string())),
        }
    }
    /// Its name.
    pub fn name(&self) -> &'static str {
        match self {
            Law::Coulomb => "coulomb",
            Law::Paper => "paper",
        }
    }
}

/// The peers' friction coefficient.
pub const PEER_MU: Real = 0.5;

/// One measured run of scmflow on a problem.
#[derive(Clone, Debug, Serialize)]
pub struct Throughput {
    /// A or B.
    pub name: String,
    /// Contact law.
    pub law: Law,
    /// Elements.
    pub elements: usize,
    /// Rayon threads.
    pub threads: usize,
    /// The instruction set of the hot passes (`crate::model::isa`): `generic` or `avx2`.
    pub isa: crate::model::isa::Isa,
    /// Steps run (the first, which builds the lists and forces of the initial state, is not
    /// timed).
    pub steps: u64,
    /// Wall seconds of the timed loop.
    pub wall_s: f64,
    /// Particle-steps per second.
    pub particle_steps_per_s: f64,
    /// Nanoseconds per particle-step.
    pub ns_per_particle_step: f64,
    /// Bytes per element of the world's arrays, contacts included, and of the per-thread
    /// buffers its lists ask of the pool's threads (`World::scratch_bytes`).
    pub bytes_per_element: f64,
    /// Candidate pairs per element at the end.
    pub pairs_per_element: f64,
    /// Holding (joined) contacts per element, the mean over the run (counted every 100
    /// steps, outside the timing): the pairs the law is evaluated on.
    pub contacts_per_element: f64,
    /// Neighbour-list rebuilds.
    pub rebuilds: u64,
    /// Measures of the watched gaps between rebuilds (`numerics.watch_ratio`), counted in the
    /// rebuild stage's time.
    pub watches: u64,
    /// Share of the loop's time per stage: integrate, rebuild, pairs, elements, checks.
    pub stage_fraction: [f64; 5],
    /// Nanoseconds per particle-step per stage, in the same order.
    pub stage_ns: [f64; 5],
    /// Peak resident memory of the process so far \[B\].
    pub peak_rss_bytes: u64,
    /// Translational kinetic energy at the end \[J\] (LAMMPS' `ke`).
    pub kinetic_translational_j: f64,
    /// Rotational kinetic energy at the end \[J\] (LAMMPS' `erotate/sphere`).
    pub kinetic_rotational_j: f64,
    /// Largest x of an element centre at the end \[m\] (the peers' `c_xmax`).
    pub max_x_m: f64,
    /// Largest horizontal distance of an element centre from the axis at the end \[m\].
    pub runout_m: f64,
    /// Fingerprint of the final state (`World::state_digest`): equal for every thread count.
    pub state_digest: String,
    /// On more than one thread, the core-to-core round trip \[ns\] measured just before and
    /// just after the run ([`placement`]): the host's placement of the cores, which sets what
    /// a two-thread figure can be compared with.
    pub core_round_trip_ns: Option<[f64; 2]>,
    /// On more than one thread, how busy the threads were in the kick-drift and in the pair
    /// and element passes (one run): the time spent in their blocks over threads × the
    /// passes' wall time (1 = no thread ever waited for another).
    pub thread_busy: Option<[f64; 2]>,
    /// On more than one thread, where the threads' time in the pair and element passes went
    /// (in their blocks, waiting, handed the pass late, idle at its end while another thread
    /// went on, handing it back; shares of threads × the passes' wall time) and how often the
    /// cut between them moved.
    pub thread_time: Option<crate::model::ThreadTime>,
    /// The share of the element pass's blocks that made their pair sums again from the pairs'
    /// loads, because a pair of another thread's run reached them (`World::rev_cross`): 0 on
    /// one thread.
    pub regathered_blocks: f64,
}

/// Peak resident memory of this process \[B\] (0 where /proc is missing).
pub fn peak_rss() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|v| v.parse::<u64>().ok())
            })
        })
        .map(|kb| kb * 1024)
        .unwrap_or(0)
}

/// The initial element centres of a problem \[m\] (what the peers' data file holds).
pub fn initial_positions(problem: &Problem) -> Result<Vec<Vector>, BenchError> {
    let app = apparatus::build(problem.scenario()?.config())?;
    let w = &app.world;
    let mut by_id: Vec<(u32, Vector)> = w
        .ids()
        .iter()
        .copied()
        .zip(w.bodies().iter().map(|b| b.pos))
        .collect();
    by_id.sort_by_key(|e| e.0);
    Ok(by_id.into_iter().map(|e| e.1).collect())
}

/// Run `steps` steps of `problem` under `law` on `threads` rayon threads and measure them.
pub fn run(
    problem: &Problem,
    steps: u64,
    threads: usize,
    law: Law,
) -> Result<Throughput, BenchError> {
    let steps = steps.max(2);
    let sc = problem.scenario()?;
    let probe = || (threads > 1).then(core_round_trip_ns).flatten();
    let before = probe();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| BenchError::Pool(e.to_string()))?;
    pool.install(|| {
        let mut app = apparatus::build(sc.config())?;
        let w = &mut app.world;
        if law == Law::Coulomb {
            w.map_contact_laws(|c| c.coulomb(PEER_MU));
        }
        w.step()?; // set-up: first neighbour list and forces
        w.reset_timers();
        // Timed in chunks of 100 steps; between them (untimed) the holding contacts are
        // counted, for their mean over the run.
        let (mut wall, mut done) = (0.0, 1);
        let (mut held, mut samples) = (0usize, 0usize);
        while done < steps {
            let chunk = (steps - done).min(100);
            let start = Instant::now();
            w.steps(chunk)?;
            wall += start.elapsed().as_secs_f64();
            done += chunk;
            held += w.contact_count();
            samples += 1;
        }
        let n = w.len();
        let (m, inertia) = (w.element_mass(), w.params().material.inertia());
        let mut ke = (0.0, 0.0);
        let (mut max_x, mut runout) = (Real::NEG_INFINITY, 0.0);
        for b in w.bodies() {
            ke.0 += 0.5 * m * b.vel.norm_squared();
            ke.1 += 0.5 * inertia * b.omega.norm_squared();
            max_x = max_x.max(b.pos.x);
            runout = Real::max(runout, b.pos.xy().norm());
        }
        let ps = n as f64 * (steps - 1) as f64 / wall;
        let t = w.stage_times;
        let busy = w.thread_busy();
        Ok(Throughput {
            name: problem.name.to_string(),
            law,
            elements: n,
            threads,
            isa: crate::model::isa::current(),
            steps,
            wall_s: wall,
            particle_steps_per_s: ps,
            ns_per_particle_step: 1e9 / ps,
            bytes_per_element: (w.memory_bytes() + w.scratch_bytes(threads)) as f64 / n as f64,
            pairs_per_element: w.pair_count() as f64 / n as f64,
            contacts_per_element: held as f64 / (samples.max(1) * n) as f64,
            rebuilds: w.rebuilds,
            watches: w.watches,
            stage_fraction: t.named().map(|(_, s)| s / t.total()),
            stage_ns: t
                .named()
                .map(|(_, s)| s * 1e9 / (n as f64 * (steps - 1) as f64)),
            peak_rss_bytes: peak_rss(),
            kinetic_translational_j: ke.0,
            kinetic_rotational_j: ke.1,
            max_x_m: max_x,
            runout_m: runout,
            state_digest: format!("{:016x}", w.state_digest()),
            core_round_trip_ns: None,
            thread_busy: (threads > 1).then_some(busy),
            thread_time: w.thread_time(),
            regathered_blocks: w.rev_gathered as f64
                / (n.div_ceil(crate::model::world::BLOCK) as f64 * w.steps.max(1) as f64),
        })
    })
    .map(|mut r: Throughput| {
        r.core_round_trip_ns = before.zip(probe()).map(|(a, b)| [a, b]);
        r
    })
}

/// The median of some numbers (the upper one of an even count).
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// A thread-count speed-up measured from paired repetitions: in each repetition the runs at
/// every thread count were made back to back, so the machine's drift (±15 % over minutes on a
/// shared machine) falls on both sides of each ratio alike.
#[derive(Serialize, Debug, Clone)]
pub struct Scaling {
    /// The problem's name.
    pub case: String,
    /// The contact law.
    pub law: Law,
    /// The instruction set of the hot passes.
    pub isa: crate::model::isa::Isa,
    /// The thread count the ratios are taken from.
    pub from_threads: usize,
    /// ... and the one they are taken to.
    pub to_threads: usize,
    /// Particle-steps per second at `to_threads` over those at `from_threads`, repetition by
    /// repetition.
    pub ratios: Vec<f64>,
    /// Their median.
    pub median: f64,
}

impl Scaling {
    /// The speed-up from `from` to `to`, two series of runs of one configuration in
    /// repetition order (`from[k]` and `to[k]` made back to back). None without a pair.
    pub fn paired(from: &[Throughput], to: &[Throughput]) -> Option<Scaling> {
        let (a, b) = (from.first()?, to.first()?);
        let ratios: Vec<f64> = from
            .iter()
            .zip(to)
            .map(|(x, y)| y.particle_steps_per_s / x.particle_steps_per_s)
            .collect();
        Some(Scaling {
            case: a.name.clone(),
            law: a.law,
            isa: a.isa,
            from_threads: a.threads,
            to_threads: b.threads,
            median: median(ratios.clone()),
            ratios,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paired speed-up is taken repetition by repetition, from the first series to the
    /// second, on a small lattice run for a few steps.
    #[test]
    fn the_speed_up_pairs_each_repetition_with_its_own() {
        let p = Problem {
            name: "tiny",
            counts: [6, 6, 4],
            steps: 3,
        };
        let one: Vec<Throughput> = (0..3).map(|_| run(&p, 3, 1, Law::Paper).unwrap()).collect();
        let two: Vec<Throughput> = (0..3).map(|_| run(&p, 3, 2, Law::Paper).unwrap()).collect();
        let s = Scaling::paired(&one, &two).unwrap();
        assert_eq!(
            (s.case.as_str(), s.from_threads, s.to_threads),
            ("tiny", 1, 2)
        );
        assert_eq!(s.ratios.len(), 3);
        for (k, r) in s.ratios.iter().enumerate() {
            assert_eq!(
                *r,
                two[k].particle_steps_per_s / one[k].particle_steps_per_s
            );
        }
        let mut sorted = s.ratios.clone();
        sorted.sort_by(f64::total_cmp);
        assert_eq!(s.median, sorted[1]);
        assert!(Scaling::paired(&one, &[]).is_none());
        // The digest does not depend on the thread count.
        assert_eq!(one[0].state_digest, two[0].state_digest);
    }
}
