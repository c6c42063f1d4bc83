//! The peers of the throughput benchmark: LAMMPS (`lmp`) and LIGGGHTS (`liggghts`) run on the
//! same problem, from the same initial positions, with the decks of `benches/peers`.
//!
//! A peer run writes its deck and the problem's data file into a work folder, runs the program
//! (under `mpirun` for more than one rank) and reads its log: the loop time ("Loop time of T
//! on P procs for S steps with N atoms") and the last thermo row (kinetic energy, rotational
//! energy, highest and farthest centre), so that its physics can be checked against ours; and
//! the peer's own timers (Pair, Neigh, Modify, …) and neighbour-list builds, so that its stages
//! can be set beside ours.

use super::Problem;
use crate::math::Vector;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A peer code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Peer {
    /// LAMMPS, `lmp`.
    Lammps,
    /// LIGGGHTS, `liggghts`.
    Liggghts,
}

/// Both peers, in the order they are run.
pub const ALL: [Peer; 2] = [Peer::Lammps, Peer::Liggghts];

impl Peer {
    /// Its program's name on PATH.
    pub fn program(&self) -> &'static str {
        match self {
            Peer::Lammps => "lmp",
            Peer::Liggghts => "liggghts",
        }
    }
    /// Its name.
    pub fn name(&self) -> &'static str {
        match self {
            Peer::Lammps => "LAMMPS",
            Peer::Liggghts => "LIGGGHTS",
        }
    }
    fn deck(&self) -> (&'static str, &'static str) {
        match self {
            Peer::Lammps => (
                "in.lammps_collapse",
                include_str!("../../benches/peers/in.lammps_collapse"),
            ),
            Peer::Liggghts => (
                "in.liggghts_collapse",
                include_str!("../../benches/peers/in.liggghts_collapse"),
            ),
        }
    }
}

/// Why a peer run failed.
#[derive(Debug, thiserror::Error)]
pub enum PeerError {
    /// Writing the work folder failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What failed.
        source: std::io::Error,
    },
    /// The program could not be started.
    #[error("could not start `{program}`: {source}")]
    Spawn {
        /// The command.
        program: String,
        /// What failed.
        source: std::io::Error,
    },
    /// The program ran and failed.
    #[error("`{command}` exited with {status}; its log ends:\n{tail}")]
    Failed {
        /// The command line.
        command: String,
        /// Its exit status.
        status: String,
        /// The last lines of its log.
        tail: String,
    },
    /// The log lacks what a finished run prints.
    #[error("{path}: no {what} in the log")]
    Log {
        /// The log.
        path: PathBuf,
        /// What is missing.
        what: &'static str,
    },
}

/// A program on PATH, if there is one.
pub fn find(program: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(program))
        .find(|p| p.is_file())
}

/// The problem's initial state as a LAMMPS data file (`atom_style sphere`: id type diameter
/// density x y z), in the box of `shared/peers/gen_data.py` (±0.3 m, 0–0.2 m) where the
/// centres lie 0.1 m inside it across and 0.05 m below its top (A and B), and otherwise in a
/// box 0.1 m beyond the farthest centre across and above (C). The peers' box is fixed, and an
/// atom that leaves it is lost, which their decks count as an error.
pub fn data_file(centres: &[Vector], diameter: f64, density: f64) -> String {
    use std::fmt::Write;
    let across = centres
        .iter()
        .fold(0.0_f64, |m, c| m.max(c.x.abs()).max(c.y.abs()));
    let top = centres.iter().fold(0.0_f64, |m, c| m.max(c.z));
    let half = 0.3_f64.max(across + 0.1);
    let high = if top + 0.05 <= 0.2 { 0.2 } else { top + 0.1 };
    let mut s = format!(
        "column collapse: {} spheres d={diameter} rho={density} (written by scmflow bench)\n\n\
         {} atoms\n1 atom types\n\n-{half} {half} xlo xhi\n-{half} {half} ylo yhi\n0.0 {high} zlo zhi\n\nAtoms\n\n",
        centres.len(),
        centres.len()
    );
    for (k, c) in centres.iter().enumerate() {
        // 17 significant digits: the peers start from our positions to the last bit.
        let _ = writeln!(
            s,
            "{} 1 {diameter} {density} {:.17e} {:.17e} {:.17e}",
            k + 1,
            c.x,
            c.y,
            c.z
        );
    }
    s
}

/// One measured peer run.
#[derive(Clone, Debug, Serialize)]
pub struct PeerRun {
    /// Which peer.
    pub peer: Peer,
    /// A or B.
    pub name: String,
    /// MPI ranks.
    pub processes: usize,
    /// Steps.
    pub steps: u64,
    /// Atoms at the end.
    pub atoms: u64,
    /// The loop time the peer reports \[s\].
    pub loop_s: f64,
    /// Particle-steps per second of the loop.
    pub particle_steps_per_s: f64,
    /// Translational kinetic energy at the end \[J\].
    pub kinetic_translational_j: f64,
    /// Rotational kinetic energy at the end \[J\].
    pub kinetic_rotational_j: f64,
    /// Largest x of a centre at the end \[m\].
    pub max_x_m: f64,
    /// On more than one rank, the core-to-core round trip \[ns\] just before and just after
    /// the run (`super::placement`).
    pub core_round_trip_ns: Option<[f64; 2]>,
    /// The peer's own timer breakdown of the loop (empty where its log has none).
    pub timers: Vec<Timer>,
    /// Neighbour-list builds in the loop, as the log counts them.
    pub neighbor_builds: Option<u64>,
}

impl PeerRun {
    /// One line of the peer's own timers in ns per particle-step (`Pair 52.4, Neigh 13.6, …`)
    /// and its neighbour-list builds; None where the log had no timers.
    pub fn timers_line(&self) -> Option<String> {
        if self.timers.is_empty() {
            return None;
        }
        let per = 1e9 / (self.atoms as f64 * self.steps as f64);
        let mut line = self
            .timers
            .iter()
            .map(|t| format!("{} {:.1}", t.section, t.seconds * per))
            .collect::<Vec<_>>()
            .join(", ");
        if let Some(n) = self.neighbor_builds {
            line += &format!("; {n} neighbour-list builds");
        }
        Some(line)
    }
}

/// One section of a peer's own timer breakdown.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Timer {
    /// The section as the log names it (`Pair`, `Neigh`, `Comm`, `Modify`, `Other`, …).
    pub section: String,
    /// Its seconds of the loop (the mean over ranks).
    pub seconds: f64,
}

/// What a finished log says.
#[derive(Clone, Debug, PartialEq)]
pub struct LogSummary {
    /// Loop seconds.
    pub loop_s: f64,
    /// Processes.
    pub processes: usize,
    /// Steps.
    pub steps: u64,
    /// Atoms.
    pub atoms: u64,
    /// The last thermo row as (column, value).
    pub thermo: Vec<(String, f64)>,
    /// The timer breakdown after the loop line ([`parse_timers`]).
    pub timers: Vec<Timer>,
    /// "Neighbor list builds = N" after the loop line.
    pub neighbor_builds: Option<u64>,
}

impl LogSummary {
    /// A thermo column of the last row, by its LAMMPS name (`c_erot`) or its LIGGGHTS one
    /// (`erot`: LIGGGHTS drops the `c_` of a compute).
    pub fn column(&self, name: &str) -> Option<f64> {
        let bare = name.strip_prefix("c_").unwrap_or(name);
        self.thermo
            .iter()
            .find(|c| c.0 == name || c.0 == bare)
            .map(|c| c.1)
    }
}

/// Read a LAMMPS or LIGGGHTS log: the first "Loop time" line and the thermo row before it.
pub fn parse_log(text: &str) -> Option<LogSummary> {
    let lines: Vec<&str> = text.lines().collect();
    let at = lines.iter().position(|l| l.starts_with("Loop time of "))?;
    // "Loop time of 10.5955 on 1 procs for 20000 steps with 4800 atoms"
    let w: Vec<&str> = lines[at].split_whitespace().collect();
    let num = |k: usize| w.get(k).and_then(|v| v.parse::<f64>().ok());
    let (loop_s, procs, steps, atoms) = (num(3)?, num(5)?, num(8)?, num(11)?);
    let header = lines[..at]
        .iter()
        .rposition(|l| l.trim_start().starts_with("Step "))?;
    let names: Vec<&str> = lines[header].split_whitespace().collect();
    let row = lines[header + 1..at]
        .iter()
        .rev()
        .map(|l| l.split_whitespace().collect::<Vec<_>>())
        .find(|v| v.len() == names.len() && v.iter().all(|x| x.parse::<f64>().is_ok()))?;
    let after = &lines[at + 1..];
    Some(LogSummary {
        loop_s,
        processes: procs as usize,
        steps: steps as u64,
        atoms: atoms as u64,
        thermo: names
            .iter()
            .zip(&row)
            .map(|(n, v)| (n.to_string(), v.parse().unwrap_or(f64::NAN)))
            .collect(),
        timers: parse_timers(after),
        neighbor_builds: after.iter().find_map(|l| {
            l.trim()
                .strip_prefix("Neighbor list builds =")
                .and_then(|n| n.trim().parse().ok())
        }),
    })
}

/// The timer breakdown of the log lines after a loop line, in either form:
/// - LAMMPS 2022, a table: `Pair    | 25.008     | 25.008     | 25.008     |   0.0 | 65.36`
///   (section, min, avg, max, %varavg, %total; `Other` has its avg alone);
/// - LIGGGHTS 3.8 (the older LAMMPS form): `Pair  time (%) = 32.4664 (75.0509)`.
///
/// The avg, or the one time, of each section, in the log's order, up to the first blank line
/// after the table; a row whose time is not a finite number ≥ 0 is left out.
pub fn parse_timers(lines: &[&str]) -> Vec<Timer> {
    let seconds = |v: &str| {
        v.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite() && *x >= 0.0)
    };
    let mut out = Vec::new();
    if let Some(head) = lines
        .iter()
        .position(|l| l.trim_start().starts_with("Section |"))
    {
        for l in lines[head + 1..]
            .iter()
            .take_while(|l| !l.trim().is_empty())
        {
            let f: Vec<&str> = l.split('|').collect();
            if f.len() < 3 || f[0].trim().starts_with('-') {
                continue;
            }
            if let Some(t) = seconds(f[2]) {
                out.push(Timer {
                    section: f[0].trim().to_string(),
                    seconds: t,
                });
            }
        }
        return out;
    }
    for l in lines {
        let Some((name, rest)) = l.split_once(" time (%) =") else {
            continue;
        };
        let t = rest.split_whitespace().next().and_then(seconds);
        if let (false, Some(t)) = (name.trim().is_empty(), t) {
            out.push(Timer {
                section: name.trim().to_string(),
                seconds: t,
            });
        }
    }
    out
}

/// Write `problem`'s initial positions as the peers' data file `data_<name>.lmp` into `dir`
/// (what [`run`] reads).
pub fn write_data(problem: &Problem, dir: &Path) -> Result<(), super::BenchError> {
    let mat = problem.scenario()?.config().material.clone();
    let centres = super::initial_positions(problem)?;
    let text = data_file(&centres, 2.0 * mat.radius, mat.density);
    let path = dir.join(format!("data_{}.lmp", problem.name));
    std::fs::write(&path, text).map_err(|source| PeerError::Io { path, source })?;
    Ok(())
}

/// Run `peer` on `problem` for `steps` steps on `processes` MPI ranks, in `dir` (which holds
/// the data file `data_<name>.lmp`, see [`data_file`]).
pub fn run(
    peer: Peer,
    problem: &Problem,
    dir: &Path,
    steps: u64,
    processes: usize,
) -> Result<PeerRun, PeerError> {
    let (deck_name, deck) = peer.deck();
    let deck_path = dir.join(deck_name);
    std::fs::write(&deck_path, deck).map_err(|source| PeerError::Io {
        path: deck_path.clone(),
        source,
    })?;
    let log = format!("{}_{}_np{}.log", peer.program(), problem.name, processes);
    let data = format!("data_{}.lmp", problem.name);
    let mut args: Vec<String> = Vec::new();
    let program = if processes > 1 {
        args.extend(
            [
                "-np",
                &processes.to_string(),
                "--allow-run-as-root",
                "--oversubscribe",
                "--bind-to",
                "none",
                "-x",
                "OMP_NUM_THREADS",
                peer.program(),
            ]
            .map(String::from),
        );
        "mpirun"
    } else {
        peer.program()
    };
    args.extend(
        [
            "-in",
            deck_name,
            "-var",
            "data",
            &data,
            "-var",
            "nsteps",
            &steps.to_string(),
            "-log",
            &log,
            "-screen",
            "none",
        ]
        .map(String::from),
    );
    let command = format!("{program} {}", args.join(" "));
    let probe = || (processes > 1).then(super::core_round_trip_ns).flatten();
    let before = probe();
    let out = Command::new(program)
        .args(&args)
        .current_dir(dir)
        .env("OMP_NUM_THREADS", "1")
        .output()
        .map_err(|source| PeerError::Spawn {
            program: program.to_string(),
            source,
        })?;
    let round_trip = before.zip(probe()).map(|(a, b)| [a, b]);
    let log_path = dir.join(&log);
    let text = std::fs::read_to_string(&log_path).unwrap_or_default();
    if !out.status.success() {
        let mut tail: Vec<&str> = text.lines().rev().take(8).collect();
        tail.reverse();
        return Err(PeerError::Failed {
            command,
            status: out.status.to_string(),
            tail: format!(
                "{}{}",
                tail.join("\n"),
                String::from_utf8_lossy(&out.stderr)
            ),
        });
    }
    let s = parse_log(&text).ok_or(PeerError::Log {
        path: log_path.clone(),
        what: "\"Loop time\" line with a thermo row before it",
    })?;
    let col = |name: &'static str| {
        s.column(name).ok_or(PeerError::Log {
            path: log_path.clone(),
            what: name,
        })
    };
    Ok(PeerRun {
        peer,
        name: problem.name.to_string(),
        processes: s.processes,
        steps: s.steps,
        atoms: s.atoms,
        loop_s: s.loop_s,
        particle_steps_per_s: s.atoms as f64 * s.steps as f64 / s.loop_s,
        kinetic_translational_j: col("KinEng")?,
        kinetic_rotational_j: col("c_erot")?,
        max_x_m: col("c_xmax")?,
        core_round_trip_ns: round_trip,
        timers: s.timers,
        neighbor_builds: s.neighbor_builds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The two lines a run's log needs, as LAMMPS 2022 prints them.
    #[test]
    fn a_lammps_log_is_read() {
        let log = "Step Atoms KinEng c_erot c_zmax c_xmax \n\
                   0     4800            0            0  0.060849891  0.049973727 \n\
                   20000     4800  0.0094 0.0021  0.02  0.204 \n\
                   Loop time of 10.5955 on 1 procs for 20000 steps with 4800 atoms\n";
        let s = parse_log(log).unwrap();
        assert_eq!(
            (s.loop_s, s.processes, s.steps, s.atoms),
            (10.5955, 1, 20000, 4800)
        );
        assert_eq!(s.column("KinEng"), Some(0.0094));
        assert_eq!(s.column("c_xmax"), Some(0.204));
        assert!(parse_log("Step Atoms\n0 1\n").is_none());
        // LIGGGHTS 3.8: indented header, computes without `c_`, a finish time after the line.
        let log = "    Step    Atoms         KinEng           erot           zmax           xmax \n\
                   5000     4800    0.042142349   0.0039565924    0.049908978    0.066154199 \n\
                   Loop time of 4.14421 on 1 procs for 5000 steps with 4800 atoms, finish time Thu\n";
        let s = parse_log(log).unwrap();
        assert_eq!((s.loop_s, s.steps), (4.14421, 5000));
        assert_eq!(s.column("c_erot"), Some(0.0039565924));
    }

    /// Both forms of the peers' own timers, as LAMMPS 2022 and LIGGGHTS 3.8 print them (from
    /// the logs of `bench --peers` on B), and what is left out.
    #[test]
    fn the_peers_timers_are_read() {
        let lammps = "Step Atoms KinEng c_erot c_zmax c_xmax \n\
            5000 50784 0.8 0.1 0.1 0.14 \n\
            Loop time of 38.2619 on 1 procs for 5000 steps with 50784 atoms\n\
            \n\
            MPI task timing breakdown:\n\
            Section |  min time  |  avg time  |  max time  |%varavg| %total\n\
            ---------------------------------------------------------------\n\
            Pair    | 25.008     | 25.008     | 25.008     |   0.0 | 65.36\n\
            Neigh   | 3.7608     | 3.7608     | 3.7608     |   0.0 |  9.83\n\
            Modify  | 8.0919     | 8.0919     | 8.0919     |   0.0 | 21.15\n\
            Other   |            | 1.284      |            |       |  3.36\n\
            \n\
            Nlocal:        50784.0 ave       50784 max       50784 min\n\
            Neighbor list builds = 116\n\
            Dangerous builds = 0\n";
        let s = parse_log(lammps).unwrap();
        let got: Vec<(&str, f64)> = s.timers.iter().map(|t| (&*t.section, t.seconds)).collect();
        assert_eq!(
            got,
            [
                ("Pair", 25.008),
                ("Neigh", 3.7608),
                ("Modify", 8.0919),
                ("Other", 1.284)
            ]
        );
        assert_eq!(s.neighbor_builds, Some(116));
        let liggghts = "Step Atoms KinEng erot zmax xmax \n\
            5000 50784 0.8 0.1 0.1 0.14 \n\
            Loop time of 43.2592 on 1 procs for 5000 steps with 50784 atoms, finish time Wed\n\
            \n\
            Pair  time (%) = 32.4664 (75.0509)\n\
            Neigh time (%) = 3.76583 (8.70528)\n\
            Other time (%) = 6.93746 (16.037)\n\
            Neighbor list builds = 115\n";
        let s = parse_log(liggghts).unwrap();
        let got: Vec<(&str, f64)> = s.timers.iter().map(|t| (&*t.section, t.seconds)).collect();
        assert_eq!(
            got,
            [("Pair", 32.4664), ("Neigh", 3.76583), ("Other", 6.93746)]
        );
        assert_eq!(s.neighbor_builds, Some(115));
        // Times that are not finite numbers >= 0 are left out; a log without timers has none.
        let bad = [
            "Section | min | avg |",
            "Pair | 1 | x | 1 |",
            "Neigh | 1 | -2 | 1 |",
            "Comm | 1 | NaN | 1 |",
            "Modify | 1 | 0.5 | 1 |",
        ];
        let got = parse_timers(&bad);
        assert_eq!(got.len(), 1, "{got:?}");
        assert_eq!(got[0].section, "Modify");
        assert!(parse_timers(&["Pair  time (%) = inf (1)", " time (%) = 1 (2)"]).is_empty());
        let s = parse_log("Step Atoms\n0 1\nLoop time of 1 on 1 procs for 2 steps with 1 atoms\n")
            .unwrap();
        assert!(s.timers.is_empty() && s.neighbor_builds.is_none());
        // The line in ns per particle-step.
        let run = PeerRun {
            peer: Peer::Lammps,
            name: "B".into(),
            processes: 1,
            steps: 5000,
            atoms: 50784,
            loop_s: 38.2619,
            particle_steps_per_s: 0.0,
            kinetic_translational_j: 0.0,
            kinetic_rotational_j: 0.0,
            max_x_m: 0.0,
            core_round_trip_ns: None,
            timers: parse_log(lammps).unwrap().timers,
            neighbor_builds: Some(116),
        };
        assert_eq!(
            run.timers_line().as_deref(),
            Some("Pair 98.5, Neigh 14.8, Modify 31.9, Other 5.1; 116 neighbour-list builds")
        );
    }

    /// The data file holds every centre to the last bit.
    #[test]
    fn data_file_round_trips_positions() {
        let c = [Vector::new(-0.1_f64.next_down() / 3.0, 0.1, 0.003)];
        let text = data_file(&c, 0.005, 3670.0);
        let line = text.lines().last().unwrap();
        let x: f64 = line.split_whitespace().nth(4).unwrap().parse().unwrap();
        assert_eq!(x.to_bits(), c[0].x.to_bits());
        assert!(text.contains("1 atoms"));
        // gen_data.py's box, as A and B have it.
        assert!(text.contains("\n-0.3 0.3 xlo xhi\n-0.3 0.3 ylo yhi\n0.0 0.2 zlo zhi\n"));
    }

    /// A block wider or taller than gen_data.py's box gets a box that holds it 0.1 m across
    /// and above (C's 0.5 m × 0.26 m; the peers refused its centres in the fixed box).
    #[test]
    fn a_block_beyond_the_fixed_box_gets_a_box_around_it() {
        let c = [
            Vector::new(0.25, -0.125, 0.0025),
            Vector::new(-0.2, 0.24, 0.2575),
        ];
        let text = data_file(&c, 0.005, 3670.0);
        let bounds = |axis: &str| -> [f64; 2] {
            let line = text.lines().find(|l| l.ends_with(axis)).unwrap();
            let w: Vec<f64> = line
                .split_whitespace()
                .take(2)
                .map(|x| x.parse().unwrap())
                .collect();
            [w[0], w[1]]
        };
        for (axis, want) in [
            ("xlo xhi", [-0.35, 0.35]),
            ("ylo yhi", [-0.35, 0.35]),
            ("zlo zhi", [0.0, 0.3575]),
        ] {
            let got = bounds(axis);
            assert!(
                (got[0] - want[0]).abs() < 1e-12 && (got[1] - want[1]).abs() < 1e-12,
                "{axis}: {got:?}"
            );
        }
    }
}
