//! Cost against problem size: issue 16's "cost per particle-step from A to B within ±10 %,
//! over the same 0.1 s of collapse", in one command (`scmflow bench --sizes`).
//!
//! Every case runs the same span of its collapse, the shortest full run's steps (B's 5,000,
//! 0.1 s: A's 20,000-step run is cut to it), on the same thread count, the cases interleaved
//! within each repetition so that the machine's drift falls on all of them alike; each ratio
//! to the first case is taken within one repetition and the median of them is reported.
//!
//! Two costs are compared. Per particle-step is the target's. Per holding contact (the cost of
//! a particle-step over the holding contacts an element has, their mean over the run) takes
//! out what the problem itself asks: B's wider block holds ≈ 1.23× A's contacts per element
//! over the same 0.1 s, and the pair stage's work follows the contacts (docs/performance.md,
//! "A against B"). A cost per contact that stays flat from A to B says the engine's memory
//! use does not grow dearer with size; a cost per particle-step that grows says the mortar
//! holds more.
//!
//! With peers (LAMMPS, LIGGGHTS; [`super::peers`]) each case is also run by each of them on its
//! ranks, right after ours in the same repetition, over the same steps from the same initial
//! positions: whether a cost that grows from A to B is ours or the problem's.

use super::peers::{self, Peer};
use super::{median, run, BenchError, Law, Problem, Throughput};
use serde::Serialize;
use std::path::Path;

/// One case of a size comparison.
#[derive(Clone, Debug, Serialize)]
pub struct SizeRow {
    /// The problem's name.
    pub case: String,
    /// Elements.
    pub elements: usize,
    /// Nanoseconds per particle-step, the median of the repetitions.
    pub ns_per_particle_step: f64,
    /// Holding contacts per element, the mean over the run (the same in every repetition:
    /// the run is the same bits).
    pub contacts_per_element: f64,
    /// Nanoseconds per particle-step over the holding contacts per element: the cost of a
    /// holding contact's step, the median of the repetitions (NaN, in JSON null, where no
    /// contact held).
    pub ns_per_holding_contact: f64,
    /// This case's cost per particle-step over the first case's, repetition by repetition.
    pub per_step_ratios: Vec<f64>,
    /// Their median.
    pub per_step_ratio: f64,
    /// The same per holding contact, repetition by repetition.
    pub per_contact_ratios: Vec<f64>,
    /// Their median.
    pub per_contact_ratio: f64,
    /// Fingerprint of the final state (equal in every repetition, and for every thread
    /// count).
    pub state_digest: String,
}

/// A size comparison: every case over the same span on the same threads.
#[derive(Clone, Debug, Serialize)]
pub struct SizeComparison {
    /// The contact law.
    pub law: Law,
    /// Rayon threads of every run.
    pub threads: usize,
    /// Steps each case ran (the shortest full run's, divided by the caller's divisor).
    pub steps: u64,
    /// Repetitions.
    pub repeat: usize,
    /// The cases in the order given; the ratios are to the first.
    pub rows: Vec<SizeRow>,
    /// The peers' costs of the same cases, in the order they were asked for.
    pub peers: Vec<PeerSizes>,
}

/// A peer's cost of each case of a size comparison (per particle-step only: its log does not
/// count the contacts held).
#[derive(Clone, Debug, Serialize)]
pub struct PeerSizes {
    /// Which peer.
    pub peer: Peer,
    /// MPI ranks of every run.
    pub processes: usize,
    /// The cases in the order of [`SizeComparison::rows`].
    pub rows: Vec<PeerSizeRow>,
}

/// One case of a peer's size comparison.
#[derive(Clone, Debug, Serialize)]
pub struct PeerSizeRow {
    /// The problem's name.
    pub case: String,
    /// Nanoseconds per particle-step of its loop, the median of the repetitions.
    pub ns_per_particle_step: f64,
    /// This case's cost over the peer's first case's, repetition by repetition.
    pub per_step_ratios: Vec<f64>,
    /// Their median.
    pub per_step_ratio: f64,
}

/// Run `problems` over the same span (the shortest of their full runs, divided by `divide`)
/// on `threads` threads, `repeat` times interleaved, and compare each one's costs with the
/// first's. `each` sees every run as it ends (progress).
pub fn compare_sizes(
    problems: &[Problem],
    law: Law,
    threads: usize,
    divide: u64,
    repeat: usize,
    each: impl FnMut(&Throughput),
) -> Result<SizeComparison, BenchError> {
    compare_sizes_with_peers(problems, law, threads, divide, repeat, None, each, |_| {})
}

/// [`compare_sizes`], with each case also run by each peer of `with` on `threads` MPI ranks in
/// its folder (the peers' work folder: decks, data files, logs), right after ours in each
/// repetition; `each_peer` sees every peer run as it ends. The peers' physics is the Coulomb
/// law, so `law` should be [`Law::Coulomb`] for a like comparison.
#[allow(clippy::too_many_arguments)]
pub fn compare_sizes_with_peers(
    problems: &[Problem],
    law: Law,
    threads: usize,
    divide: u64,
    repeat: usize,
    with: Option<(&[Peer], &Path)>,
    mut each: impl FnMut(&Throughput),
    mut each_peer: impl FnMut(&peers::PeerRun),
) -> Result<SizeComparison, BenchError> {
    let (with, dir) = match with {
        Some((w, d)) if !w.is_empty() => (w, Some(d)),
        _ => (&[][..], None),
    };
    let span = problems
        .iter()
        .map(|p| p.steps)
        .min()
        .ok_or_else(|| BenchError::UnknownCase("(no case given)".to_string()))?;
    let steps = (span / divide.max(1)).max(2);
    let repeat = repeat.max(1);
    // runs[case][repetition]
    let mut runs: Vec<Vec<Throughput>> = vec![Vec::with_capacity(repeat); problems.len()];
    // theirs[peer][case][repetition]: ns per particle-step
    let mut theirs: Vec<Vec<Vec<f64>>> = vec![vec![Vec::new(); problems.len()]; with.len()];
    if let Some(dir) = dir {
        for p in problems {
            peers::write_data(p, dir)?;
        }
    }
    for _ in 0..repeat {
        for (k, p) in problems.iter().enumerate() {
            let r = run(p, steps, threads, law)?;
            each(&r);
            runs[k].push(r);
            if let Some(dir) = dir {
                for (q, &peer) in with.iter().enumerate() {
                    let pr = peers::run(peer, p, dir, steps, threads)?;
                    each_peer(&pr);
                    theirs[q][k].push(1e9 / pr.particle_steps_per_s);
                }
            }
        }
    }
    Ok(SizeComparison {
        law,
        threads,
        steps,
        repeat,
        rows: rows_of(&runs),
        peers: with
            .iter()
            .zip(&theirs)
            .map(|(&peer, cases)| PeerSizes {
                peer,
                processes: threads,
                rows: peer_rows(problems, cases),
            })
            .collect(),
    })
}

/// A peer's rows from its costs case by case (`ns[case][repetition]`), the ratios to case 0
/// taken within each repetition.
fn peer_rows(problems: &[Problem], ns: &[Vec<f64>]) -> Vec<PeerSizeRow> {
    problems
        .iter()
        .zip(ns)
        .map(|(p, reps)| {
            let per_step_ratios: Vec<f64> = reps.iter().zip(&ns[0]).map(|(x, a)| x / a).collect();
            PeerSizeRow {
                case: p.name.to_string(),
                ns_per_particle_step: median(reps.clone()),
                per_step_ratio: median(per_step_ratios.clone()),
                per_step_ratios,
            }
        })
        .collect()
}

/// Nanoseconds per particle-step over holding contacts per element (NaN, JSON's null,
/// where none hold: a run too short for the block to land).
fn per_contact(r: &Throughput) -> f64 {
    if r.contacts_per_element > 0.0 {
        r.ns_per_particle_step / r.contacts_per_element
    } else {
        f64::NAN
    }
}

/// The rows of runs made case by case (`runs[case][repetition]`), the ratios to case 0 taken
/// within each repetition.
fn rows_of(runs: &[Vec<Throughput>]) -> Vec<SizeRow> {
    let Some(first) = runs.first() else {
        return Vec::new();
    };
    runs.iter()
        .map(|reps| {
            let per_step_ratios: Vec<f64> = reps
                .iter()
                .zip(first)
                .map(|(r, a)| r.ns_per_particle_step / a.ns_per_particle_step)
                .collect();
            let per_contact_ratios: Vec<f64> = reps
                .iter()
                .zip(first)
                .map(|(r, a)| per_contact(r) / per_contact(a))
                .collect();
            let r0 = &reps[0];
            SizeRow {
                case: r0.name.clone(),
                elements: r0.elements,
                ns_per_particle_step: median(reps.iter().map(|r| r.ns_per_particle_step).collect()),
                contacts_per_element: r0.contacts_per_element,
                ns_per_holding_contact: median(reps.iter().map(per_contact).collect()),
                per_step_ratio: median(per_step_ratios.clone()),
                per_step_ratios,
                per_contact_ratio: median(per_contact_ratios.clone()),
                per_contact_ratios,
                state_digest: r0.state_digest.clone(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every case runs the same span, the ratios are taken within each repetition from the
    /// measured runs, and the first case's are 1: on two small lattices of different
    /// heights.
    #[test]
    fn every_case_runs_the_same_span_and_is_compared_within_its_repetition() {
        let low = Problem {
            name: "low",
            counts: [6, 6, 3],
            steps: 3_000,
        };
        let high = Problem {
            name: "high",
            counts: [6, 6, 6],
            steps: 2_000,
        };
        let mut seen = Vec::new();
        let c = compare_sizes(&[low, high], Law::Paper, 1, 2, 3, |r| seen.push(r.clone())).unwrap();
        // The shortest full run (2,000 steps) halved, for both, interleaved low, high, low,
        // ...: long enough for the lattice to land and hold contacts.
        assert_eq!(c.steps, 1_000);
        assert_eq!(seen.len(), 6);
        let names: Vec<&str> = seen.iter().map(|r| r.name.as_str()).collect();
        assert_eq!(names, ["low", "high", "low", "high", "low", "high"]);
        assert!(seen.iter().all(|r| r.steps == 1_000 && r.threads == 1));
        let (a, b) = (&c.rows[0], &c.rows[1]);
        assert_eq!((a.case.as_str(), b.case.as_str()), ("low", "high"));
        assert_eq!(a.per_step_ratios, [1.0; 3]);
        assert_eq!(a.per_contact_ratios, [1.0; 3]);
        assert!(b.elements == 2 * a.elements && b.contacts_per_element > 0.0);
        for k in 0..3 {
            let (x, y) = (&seen[2 * k], &seen[2 * k + 1]);
            assert_eq!(
                b.per_step_ratios[k],
                y.ns_per_particle_step / x.ns_per_particle_step
            );
            let want = (y.ns_per_particle_step / y.contacts_per_element)
                / (x.ns_per_particle_step / x.contacts_per_element);
            assert_eq!(b.per_contact_ratios[k], want);
            // The same run each time: the same bits.
            assert_eq!(y.state_digest, b.state_digest);
        }
        let mut sorted = b.per_step_ratios.clone();
        sorted.sort_by(f64::total_cmp);
        assert_eq!(b.per_step_ratio, sorted[1]);
        assert!(compare_sizes(&[], Law::Paper, 1, 1, 1, |_| {}).is_err());
    }

    /// A peer's ratios are its own cases' costs within each repetition, whatever ours are.
    #[test]
    fn a_peers_ratios_are_taken_within_its_own_repetitions() {
        let cases = [super::super::A, super::super::B];
        let ns = vec![vec![50.0, 40.0, 60.0], vec![65.0, 48.0, 90.0]];
        let rows = peer_rows(&cases, &ns);
        assert_eq!(rows[0].per_step_ratios, [1.0; 3]);
        assert_eq!(rows[1].case, "B");
        assert_eq!(rows[1].per_step_ratios, [1.3, 1.2, 1.5]);
        assert_eq!(rows[1].per_step_ratio, 1.3);
        assert_eq!(rows[1].ns_per_particle_step, 65.0);
    }
}
