//! `scmflow bench`: throughput on the peer problem of `shared/peers/README.md` (the library's
//! `scmflow::bench`), side by side with LAMMPS and LIGGGHTS with `--peers`; the cost of a
//! co-simulation rollback (`--rollback`) and of the live service (`--live`).

use clap::Args;
use scmflow::bench::{self, peers, Law, Problem, Throughput};
use scmflow::model::isa::{self, Isa};
use scmflow::scenario::Scenario;
use serde::Serialize;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Thread counts to measure, comma separated (with --peers: also the peers' MPI ranks).
    /// Around every run of more than one thread the core-to-core round trip is measured and
    /// printed: on a virtual machine the host may place the two cores near (sharing a cache)
    /// or far apart, and a two-thread figure is only comparable with one of the same placement.
    #[arg(long, default_value = "1,2", value_delimiter = ',')]
    pub threads: Vec<usize>,
    /// Cases: A (4,800 elements) and/or B (50,784); A-tall (A's footprint at B's height,
    /// 9,600) and B-short (B's footprint at A's height, 25,392) separate B's size from its
    /// taller column; C (520,000 over B's 0.1 s) is formwork-scale, ten times B.
    #[arg(long, default_value = "A,B", value_delimiter = ',')]
    pub cases: Vec<String>,
    /// Contact law: `coulomb` (LAMMPS' gran/hooke/history, the peers' physics) or `paper`
    /// (scmflow's law at the same springs). Comma separated for both.
    #[arg(long, default_value = "coulomb", value_delimiter = ',')]
    pub law: Vec<String>,
    /// Instruction sets of the hot passes to measure, comma separated: `generic` (the x86-64
    /// baseline) and/or `avx2` (the default where the processor has it; the results are the
    /// same bits either way). Default: the one in use.
    #[arg(long, value_delimiter = ',', value_name = "ISAS")]
    pub isa: Vec<String>,
    /// Divide the step counts by this factor (a quick look).
    #[arg(long, default_value_t = 1)]
    pub divide: u64,
    /// Repetitions per configuration; the median is reported.
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
    /// Also run LAMMPS (`lmp`) and LIGGGHTS (`liggghts`) where they are on PATH, on the same
    /// initial positions, interleaved with scmflow's runs, and print the ratios (scmflow runs
    /// the first --law; the peers' physics is `coulomb`).
    #[arg(long)]
    pub peers: bool,
    /// Work folder of the peer runs (decks, data files, logs) or of the --study runs; default:
    /// a new temporary one.
    #[arg(long, value_name = "DIR")]
    pub peer_dir: Option<std::path::PathBuf>,
    /// Instead of throughput: the wall time of reference studies, each run as a user runs it
    /// (this binary, a fresh run cache, default --jobs): `table2` (`scmflow reproduce
    /// --no-validation`: f_s calibrated on the cone, Table 2's four pipes with it and with the
    /// paper's values; without the viscous Fig. 11 validation), `gap` (`scmflow gap` on the gap benchmark's
    /// five-test lab file `studies/gap-bench-v4/cases/case-01.toml`, with the paper's model that
    /// made it: `--set effects.plastic_viscosity=0`), `gap-5x2` (the same with the grid design of before
    /// 2026-12-18, `--f-s-levels 5 --strengths 2`).
    /// Comma separated.
    #[arg(long, value_delimiter = ',', value_name = "STUDIES")]
    pub study: Vec<String>,
    /// Instead of throughput: the cost of a co-simulation rollback (get/set state, serialise,
    /// deserialise) for these scenarios, taken 0.1 s after release. Comma separated.
    #[arg(long, value_delimiter = ',', value_name = "SCENARIOS")]
    pub rollback: Vec<String>,
    /// Instead of throughput: the cost of the live service and of recording for frames of
    /// 50,000 elements (frame publishing, control round trip, MCAP recording).
    #[arg(long)]
    pub live: bool,
    /// Instead of throughput: the contact law alone (`--law`, one thread), evaluated again
    /// and again on the holding contacts of each case after its first 0.1 s (divided by
    /// --divide), held in cache, against the pair stage of the same world per holding contact:
    /// how much of the pair pass is the law's own arithmetic.
    #[arg(long)]
    pub kernel: bool,
    /// Instead of throughput at each thread count: the cost against problem size. Every
    /// --cases entry (e.g. `A,A-tall,B-short,B`) runs the same span of its collapse (the
    /// shortest full run's steps, B's 0.1 s, divided by --divide) on the first --threads
    /// count, the cases interleaved --repeat times (at least 3), each one's cost per
    /// particle-step and per holding contact compared with the first case's within each
    /// repetition (issue 16's "A to B within ±10 %"). With --peers, LAMMPS and LIGGGHTS run
    /// each case too, right after ours, on as many ranks. For a steady figure pin the process
    /// to one core (`taskset -c 0`).
    #[arg(long)]
    pub sizes: bool,
}

pub(super) use scmflow::bench::median;

/// The instruction sets of `--isa` (default: the one in use); one the processor lacks is an
/// error, not a silent fallback.
fn isas(names: &[String]) -> anyhow::Result<Vec<Isa>> {
    if names.is_empty() {
        return Ok(vec![isa::current()]);
    }
    names
        .iter()
        .map(|n| match n.as_str() {
            "generic" => Ok(Isa::Generic),
            "avx2" if isa::detected() == Isa::Avx2 => Ok(Isa::Avx2),
            "avx2" => anyhow::bail!("--isa avx2: this processor has no AVX2"),
            other => anyhow::bail!("--isa {other:?}: expected generic or avx2"),
        })
        .collect()
}

#[derive(Serialize, Debug)]
struct Rollback {
    scenario: String,
    elements: usize,
    step_ms: f64,
    get_state_ms: f64,
    set_state_ms: f64,
    serialize_ms: f64,
    deserialize_ms: f64,
    state_bytes: usize,
    get_set_per_step: f64,
}

fn rollback(a: &BenchArgs) -> anyhow::Result<ExitCode> {
    use scmflow::cosim::Component;
    let mut rows = Vec::new();
    for name in &a.rollback {
        let sc = Scenario::load(name)?;
        let mut c = Component::new(&sc);
        c.enter_initialization_mode(0.0, None)?;
        c.exit_initialization_mode()?;
        let p = &sc.config().procedure;
        let t_release = p.settle_time + p.rest_time + 0.1;
        c.do_step(0.0, t_release)?;
        let n = a.repeat.max(5);
        let time = |f: &mut dyn FnMut()| {
            median(
                (0..n)
                    .map(|_| {
                        let t = Instant::now();
                        f();
                        t.elapsed().as_secs_f64() * 1e3
                    })
                    .collect(),
            )
        };
        let snap = c.get_state()?;
        let get = time(&mut || drop(c.get_state().unwrap()));
        let set = time(&mut || c.set_state(&snap).unwrap());
        let mut bytes = Vec::new();
        let ser = time(&mut || bytes = Component::serialize_state(&snap).unwrap());
        let de = time(&mut || drop(Component::deserialize_state(&bytes).unwrap()));
        let steps = 200;
        let sim = c.simulation().unwrap();
        let dt = sim.world().dt();
        let elements = sim.world().len();
        let t0 = c.time();
        let start = Instant::now();
        c.do_step(t0, steps as f64 * dt)?;
        let step_ms = start.elapsed().as_secs_f64() * 1e3 / steps as f64;
        rows.push(Rollback {
            scenario: name.clone(),
            elements,
            step_ms,
            get_state_ms: get,
            set_state_ms: set,
            serialize_ms: ser,
            deserialize_ms: de,
            state_bytes: bytes.len(),
            get_set_per_step: (get + set) / step_ms,
        });
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        println!("scenario        elements  DEM step [ms]  get [ms]  set [ms]  serialise [ms]  deserialise [ms]  state [MB]  (get+set)/step");
        for r in &rows {
            println!(
                "{:<15} {:>8} {:>14.3} {:>9.3} {:>9.3} {:>15.3} {:>17.3} {:>11.2} {:>15.1}",
                r.scenario,
                r.elements,
                r.step_ms,
                r.get_state_ms,
                r.set_state_ms,
                r.serialize_ms,
                r.deserialize_ms,
                r.state_bytes as f64 / 1e6,
                r.get_set_per_step
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `--sizes`, on the arguments `bench` has parsed and checked.
fn sizes(a: &BenchArgs, problems: &[Problem], laws: &[Law]) -> anyhow::Result<ExitCode> {
    let law = *laws.first().unwrap_or(&Law::Coulomb);
    let threads = a.threads.first().copied().unwrap_or(1);
    // At least three repetitions: one ratio says nothing of the machine's drift.
    let repeat = a.repeat.max(3);
    let json = a.json;
    let at_hand = if a.peers {
        let (available, dir) = peers_at_hand(a)?;
        if threads > 1 && peers::find("mpirun").is_none() {
            eprintln!("no mpirun on PATH: the peers' {threads} ranks are skipped");
            None
        } else {
            Some((available, dir))
        }
    } else {
        None
    };
    let c = bench::size::compare_sizes_with_peers(
        problems,
        law,
        threads,
        a.divide,
        repeat,
        at_hand.as_ref().map(|(p, d)| (p.as_slice(), d.as_path())),
        |r| {
            if !json {
                progress(r);
            }
        },
        |r| {
            if !json {
                eprintln!(
                    "  {} {} ranks={}: {:.2} M particle-steps/s ({:.1} ns each)",
                    r.name,
                    r.peer.name(),
                    r.processes,
                    r.particle_steps_per_s / 1e6,
                    1e9 / r.particle_steps_per_s
                );
            }
        },
    )?;
    if json {
        println!("{}", serde_json::to_string_pretty(&c)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "cost against size: {} law, {} thread(s), {} steps of each case, median of {} interleaved repetitions",
        c.law.name(),
        c.threads,
        c.steps,
        c.repeat
    );
    println!("case     elements  ns/p-step  contacts/el  ns/holding contact  per p-step vs {0:<7}  per holding contact vs {0:<7}  digest", c.rows[0].case);
    let range = |v: &[f64]| {
        if v.iter().any(|x| !x.is_finite()) {
            return String::new();
        }
        let (lo, hi) = low_high(v);
        format!("({lo:.2}-{hi:.2})")
    };
    // A figure, or "-" where no contact held.
    let fig = |x: f64, w: usize, d: usize, unit: &str| {
        if x.is_finite() {
            format!("{:>w$}", format!("{x:.d$}{unit}"))
        } else {
            format!("{:>w$}", "-")
        }
    };
    for r in &c.rows {
        println!(
            "{:<8} {:>8} {:>10.2} {:>12.3} {}  {} {:<16}  {} {:<24}  {}",
            r.case,
            r.elements,
            r.ns_per_particle_step,
            r.contacts_per_element,
            fig(r.ns_per_holding_contact, 19, 1, ""),
            fig(r.per_step_ratio, 7, 2, "x"),
            range(&r.per_step_ratios),
            fig(r.per_contact_ratio, 7, 2, "x"),
            range(&r.per_contact_ratios),
            r.state_digest
        );
    }
    let first = &c.rows[0].case;
    let within = |x: f64| {
        if !x.is_finite() {
            "-, no contact held: run longer".to_string()
        } else if (x - 1.0).abs() <= 0.1 {
            format!("{x:.2}x, within ±10 %")
        } else {
            format!("{x:.2}x, outside ±10 %")
        }
    };
    for r in &c.rows[1..] {
        println!(
            "{} against {first}: per particle-step {}; per holding contact {}",
            r.case,
            within(r.per_step_ratio),
            within(r.per_contact_ratio)
        );
    }
    for p in &c.peers {
        for r in &p.rows[1..] {
            println!(
                "{} ({} rank(s)): {} against {first} per particle-step {} {} ({:.1} against {:.1} ns)",
                p.peer.name(),
                p.processes,
                r.case,
                within(r.per_step_ratio),
                range(&r.per_step_ratios),
                r.ns_per_particle_step,
                p.rows[0].ns_per_particle_step
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn kernel(a: &BenchArgs) -> anyhow::Result<ExitCode> {
    let mut rows = Vec::new();
    for c in &a.cases {
        let problem = Problem::named(c)?;
        for l in &a.law {
            // 0.1 s of collapse at the bench's dt of 2e-5 s.
            let k = bench::kernel::law_kernel(
                &problem,
                Law::named(l)?,
                5000 / a.divide,
                a.repeat.max(3),
            )?;
            if !a.json {
                eprintln!("  {} {} done", k.name, k.law.name());
            }
            rows.push(k);
        }
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        println!("case    law      isa    elements  candidates/el  contacts/el  law alone [ns/contact]  pair stage [ns/contact]  share  pair stage [ns/candidate]  step [ns/p-step]");
        let opt = |v: Option<f64>, w: usize| match v {
            Some(v) => format!("{v:>w$.2}"),
            None => format!("{:>w$}", "-"),
        };
        for k in &rows {
            let share = match (k.kernel_ns_per_contact, k.pair_stage_ns_per_contact) {
                (Some(a), Some(b)) => format!("{:>5.0}%", 100.0 * a / b),
                _ => format!("{:>6}", "-"),
            };
            println!(
                "{:<7} {:<8} {:<6} {:>8} {:>14.2} {:>12.2} {} {} {} {:>26.2} {:>16.1}",
                k.name,
                k.law.name(),
                k.isa.name(),
                k.elements,
                k.candidates_per_element,
                k.contacts_per_element,
                opt(k.kernel_ns_per_contact, 23),
                opt(k.pair_stage_ns_per_contact, 24),
                share,
                k.pair_stage_ns_per_candidate,
                k.step_ns_per_particle
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

pub fn bench(a: BenchArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(a.divide >= 1, "--divide must be >= 1");
    anyhow::ensure!(a.repeat >= 1, "--repeat must be >= 1");
    // Every figure below belongs to this machine: name it first (stderr, and the JSON of the
    // throughput runs), so that logs of two hosts are not read as two hours of one.
    let machine = bench::machine::Machine::this();
    eprintln!("machine: {}", machine.describe());
    if !a.rollback.is_empty() {
        return rollback(&a);
    }
    if !a.study.is_empty() {
        return studies(&a);
    }
    if a.kernel {
        return kernel(&a);
    }
    if a.live {
        let r = super::bench_live::live(60.max(a.repeat))?;
        if a.json {
            println!("{}", serde_json::to_string_pretty(&r)?);
        } else {
            println!("{r:#?}");
        }
        return Ok(ExitCode::SUCCESS);
    }
    let problems = a
        .cases
        .iter()
        .map(|c| Problem::named(c))
        .collect::<Result<Vec<_>, _>>()?;
    let laws = a
        .law
        .iter()
        .map(|l| Law::named(l))
        .collect::<Result<Vec<_>, _>>()?;
    for &t in &a.threads {
        anyhow::ensure!(t >= 1, "--threads entries must be >= 1");
    }
    if a.sizes {
        return sizes(&a, &problems, &laws);
    }
    if a.peers {
        return with_peers(&a, &problems, &laws);
    }
    let isas = isas(&a.isa)?;
    let in_use = isa::current();
    let mut cases = Vec::new();
    let mut scaling = Vec::new();
    for p in &problems {
        for &law in &laws {
            // Thread counts and instruction sets interleaved within each repetition, so that
            // the machine's drift falls on all alike and every repetition gives a paired
            // speed-up.
            let mut runs: Vec<Vec<Vec<Throughput>>> =
                vec![vec![Vec::new(); isas.len()]; a.threads.len()];
            for _ in 0..a.repeat {
                for (ti, &t) in a.threads.iter().enumerate() {
                    for (k, &set) in isas.iter().enumerate() {
                        isa::force(set);
                        let r = bench::run(p, (p.steps / a.divide).max(2), t, law)?;
                        if !a.json {
                            progress(&r);
                        }
                        runs[ti][k].push(r);
                    }
                }
            }
            for other in &runs[1..] {
                for (from, to) in runs[0].iter().zip(other) {
                    scaling.extend(bench::Scaling::paired(from, to));
                }
            }
            for by_isa in runs {
                for mut runs in by_isa {
                    runs.sort_by(|x, y| x.particle_steps_per_s.total_cmp(&y.particle_steps_per_s));
                    cases.push(runs.swap_remove(a.repeat / 2));
                }
            }
        }
    }
    // Back to the set in use before (SCMFLOW_ISA included), not to what the processor has.
    isa::force(in_use);
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({ "machine": machine, "cases": cases, "scaling": scaling })
            )?
        );
    } else {
        print_table(&cases);
        print_scaling(&scaling);
    }
    Ok(ExitCode::SUCCESS)
}

fn progress(r: &Throughput) {
    let ns = r.stage_ns;
    eprintln!(
        "  {} {} {} threads={} elements={} steps={}: {:.2} M particle-steps/s ({:.0} ns each), {:.0} B/element, {:.2} contacts/element; \
         ns per particle-step integrate/rebuild/pairs/elements/checks {:.1}/{:.1}/{:.1}/{:.1}/{:.1}, {} neighbour-list builds (set-up included), {} watches; digest {}",
        r.name,
        r.law.name(),
        r.isa.name(),
        r.threads,
        r.elements,
        r.steps,
        r.particle_steps_per_s / 1e6,
        r.ns_per_particle_step,
        r.bytes_per_element,
        r.contacts_per_element,
        ns[0],
        ns[1],
        ns[2],
        ns[3],
        ns[4],
        r.rebuilds,
        r.watches,
        r.state_digest
    );
    if let Some(line) = placement_line(r.core_round_trip_ns, r.thread_busy) {
        eprintln!("    {line}");
    }
    if let Some(t) = r.thread_time {
        eprintln!(
            "    threads' time in pairs and elements: {:.1} % in blocks, {:.1} % waiting for an earlier run, {:.1} % handed the pass late, {:.1} % idle at its end, {:.1} % handing it back; the cut moved after {:.1} % of the passes",
            100.0 * t.busy,
            100.0 * t.waiting,
            100.0 * t.late,
            100.0 * t.idle,
            100.0 * t.tail,
            100.0 * t.moves_per_pass
        );
    }
}

/// What a run of several threads ran under: the core-to-core round trip before and after it,
/// and how busy the threads were per pass.
fn placement_line(round_trip: Option<[f64; 2]>, busy: Option<[f64; 2]>) -> Option<String> {
    let mut parts = Vec::new();
    if let Some([a, b]) = round_trip {
        let far = |x: f64| x >= bench::placement::FAR_ROUND_TRIP_NS;
        let kind = match (far(a), far(b)) {
            (false, false) => "cores near (sharing a cache)",
            (true, true) => "cores far apart",
            _ => "the host moved the cores during the run",
        };
        parts.push(format!(
            "core round trip {a:.0} / {b:.0} ns before / after: {kind}"
        ));
    }
    if let Some(b) = busy {
        parts.push(format!(
            "threads busy in kick-drift / pairs and elements {:.0} / {:.0} %",
            100.0 * b[0],
            100.0 * b[1],
        ));
    }
    (!parts.is_empty()).then(|| parts.join("; "))
}

fn print_table(cases: &[Throughput]) {
    println!("case    law      isa     threads elements   steps  M p-steps/s  ns/p-step  B/element  pairs/el  contacts/el  rebuilds  KE trans [J]  max x [m]  digest");
    for c in cases {
        println!(
            "{:7} {:8} {:7} {:7} {:8} {:7} {:12.2} {:10.0} {:10.0} {:9.2} {:12.2} {:9}  {:12.4e}  {:9.4}  {}",
            c.name,
            c.law.name(),
            c.isa.name(),
            c.threads,
            c.elements,
            c.steps,
            c.particle_steps_per_s / 1e6,
            c.ns_per_particle_step,
            c.bytes_per_element,
            c.pairs_per_element,
            c.contacts_per_element,
            c.rebuilds,
            c.kinetic_translational_j,
            c.max_x_m,
            c.state_digest
        );
    }
}

/// The lowest and the highest of some ratios.
fn low_high(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &r| {
            (l.min(r), h.max(r))
        })
}

fn print_scaling(scaling: &[bench::Scaling]) {
    for s in scaling {
        let (lo, hi) = low_high(&s.ratios);
        println!(
            "{} {} {}: {} -> {} threads {:.2}x (median of {} paired repetition(s), {:.2}-{:.2})",
            s.case,
            s.law.name(),
            s.isa.name(),
            s.from_threads,
            s.to_threads,
            s.median,
            s.ratios.len(),
            lo,
            hi
        );
    }
}

/// One row of the side-by-side comparison: a problem at one thread / rank count.
#[derive(Serialize, Debug)]
struct Comparison {
    case: String,
    threads: usize,
    scmflow: Vec<Throughput>,
    peers: Vec<peers::PeerRun>,
    /// scmflow's median over the faster peer's median (particle-steps per second).
    ratio_to_faster: Option<f64>,
    /// On several threads / ranks, the same ratio over the repetitions of each core placement
    /// (a repetition's placement: that of all its runs, ours and the peers').
    by_placement: Vec<PlacementRatio>,
}

/// The ratio to the faster peer over the repetitions that ran under one core placement.
#[derive(Serialize, Debug)]
struct PlacementRatio {
    placement: bench::placement::Placement,
    repetitions: usize,
    ratio_to_faster: Option<f64>,
}

/// scmflow's median over the faster peer's median, over the runs kept by `keep` (given a
/// run's repetition).
fn ratio_over(
    ours: &[Throughput],
    theirs: &[(usize, peers::PeerRun)],
    available: &[peers::Peer],
    keep: impl Fn(usize) -> bool,
) -> Option<f64> {
    let v: Vec<f64> = ours
        .iter()
        .enumerate()
        .filter(|(rep, _)| keep(*rep))
        .map(|(_, r)| r.particle_steps_per_s)
        .collect();
    if v.is_empty() {
        return None;
    }
    let ours_median = bench::median(v);
    available
        .iter()
        .filter_map(|&peer| {
            let v: Vec<f64> = theirs
                .iter()
                .filter(|(rep, r)| r.peer == peer && keep(*rep))
                .map(|(_, r)| r.particle_steps_per_s)
                .collect();
            (!v.is_empty()).then(|| bench::median(v))
        })
        .reduce(f64::max)
        .map(|f| ours_median / f)
}

/// The peers on PATH (saying which are missing) and their work folder, made.
fn peers_at_hand(a: &BenchArgs) -> anyhow::Result<(Vec<peers::Peer>, std::path::PathBuf)> {
    let mut available = Vec::new();
    for p in peers::ALL {
        match peers::find(p.program()) {
            Some(path) => {
                eprintln!("{}: {}", p.name(), path.display());
                available.push(p);
            }
            None => eprintln!(
                "{}: `{}` is not on PATH; running scmflow alone for it (Debian: apt-get install -y lammps liggghts)",
                p.name(),
                p.program()
            ),
        }
    }
    let dir = match &a.peer_dir {
        Some(d) => d.clone(),
        None => std::env::temp_dir().join(format!("scmflow-peers-{}", std::process::id())),
    };
    std::fs::create_dir_all(&dir)?;
    eprintln!("peer work folder: {}", dir.display());
    Ok((available, dir))
}

fn with_peers(a: &BenchArgs, problems: &[Problem], laws: &[Law]) -> anyhow::Result<ExitCode> {
    let (available, dir) = peers_at_hand(a)?;
    let mpirun = peers::find("mpirun").is_some();
    let law = *laws.first().unwrap_or(&Law::Coulomb);
    let mut rows = Vec::new();
    for p in problems {
        let steps = (p.steps / a.divide).max(2);
        if !available.is_empty() {
            peers::write_data(p, &dir)?;
        }
        for &t in &a.threads {
            let mut ours = Vec::new();
            // Each peer run with its repetition.
            let mut theirs: Vec<(usize, peers::PeerRun)> = Vec::new();
            for rep in 0..a.repeat {
                let r = bench::run(p, steps, t, law)?;
                progress(&r);
                ours.push(r);
                for &peer in &available {
                    if t > 1 && !mpirun {
                        eprintln!("  {}: no mpirun on PATH, {t} ranks skipped", peer.name());
                        continue;
                    }
                    let run = peers::run(peer, p, &dir, steps, t)?;
                    eprintln!(
                        "  {} {} ranks={} (repeat {}): {:.2} M particle-steps/s, KE {:.4e} J, max x {:.4} m",
                        run.name,
                        peer.name(),
                        run.processes,
                        rep + 1,
                        run.particle_steps_per_s / 1e6,
                        run.kinetic_translational_j,
                        run.max_x_m
                    );
                    if let Some(line) = run.timers_line() {
                        eprintln!("    its own timers, ns per particle-step: {line}");
                    }
                    if let Some(line) = placement_line(run.core_round_trip_ns, None) {
                        eprintln!("    {line}");
                    }
                    theirs.push((rep, run));
                }
            }
            // Each repetition's placement: that of every run in it.
            let placement: Vec<Option<bench::placement::Placement>> = (0..ours.len())
                .map(|rep| {
                    bench::placement::placement_of(
                        ours[rep].core_round_trip_ns.into_iter().chain(
                            theirs
                                .iter()
                                .filter(|(k, _)| *k == rep)
                                .filter_map(|(_, r)| r.core_round_trip_ns),
                        ),
                    )
                })
                .collect();
            let by_placement = [
                bench::placement::Placement::Near,
                bench::placement::Placement::Far,
                bench::placement::Placement::Moved,
            ]
            .into_iter()
            .filter_map(|kind| {
                let repetitions = placement.iter().filter(|p| **p == Some(kind)).count();
                (repetitions > 0).then(|| PlacementRatio {
                    placement: kind,
                    repetitions,
                    ratio_to_faster: ratio_over(&ours, &theirs, &available, |rep| {
                        placement[rep] == Some(kind)
                    }),
                })
            })
            .collect();
            rows.push(Comparison {
                case: p.name.to_string(),
                threads: t,
                ratio_to_faster: ratio_over(&ours, &theirs, &available, |_| true),
                scmflow: ours,
                peers: theirs.into_iter().map(|(_, r)| r).collect(),
                by_placement,
            });
        }
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "medians of {} interleaved repetition(s), M particle-steps/s (law: {})",
        a.repeat,
        law.name()
    );
    println!("case threads/ranks   scmflow    LAMMPS  LIGGGHTS  ratio to faster   KE trans [J] scmflow / LAMMPS / LIGGGHTS   max x [m] scmflow / LAMMPS / LIGGGHTS");
    for r in &rows {
        let of = |peer: peers::Peer| -> Vec<&peers::PeerRun> {
            r.peers.iter().filter(|x| x.peer == peer).collect()
        };
        let med = |v: &[&peers::PeerRun], f: fn(&peers::PeerRun) -> f64| {
            (!v.is_empty()).then(|| bench::median(v.iter().map(|x| f(x)).collect()))
        };
        let show = |v: Option<f64>, scale: f64, prec: usize| {
            v.map_or("-".to_string(), |v| format!("{:.*}", prec, v * scale))
        };
        let (lmp, lig) = (of(peers::Peer::Lammps), of(peers::Peer::Liggghts));
        let ours = |f: fn(&Throughput) -> f64| bench::median(r.scmflow.iter().map(f).collect());
        println!(
            "{:4} {:13} {:9.2} {:>9} {:>9} {:>16}   {:.4e} / {} / {}   {:.4} / {} / {}",
            r.case,
            r.threads,
            ours(|x| x.particle_steps_per_s) / 1e6,
            show(med(&lmp, |x| x.particle_steps_per_s), 1e-6, 2),
            show(med(&lig, |x| x.particle_steps_per_s), 1e-6, 2),
            r.ratio_to_faster
                .map_or("-".to_string(), |x| format!("{x:.2}x")),
            ours(|x| x.kinetic_translational_j),
            show(med(&lmp, |x| x.kinetic_translational_j), 1.0, 4),
            show(med(&lig, |x| x.kinetic_translational_j), 1.0, 4),
            ours(|x| x.max_x_m),
            show(med(&lmp, |x| x.max_x_m), 1.0, 4),
            show(med(&lig, |x| x.max_x_m), 1.0, 4),
        );
    }
    let trips: Vec<f64> = rows
        .iter()
        .flat_map(|r| {
            r.scmflow
                .iter()
                .filter_map(|x| x.core_round_trip_ns)
                .chain(r.peers.iter().filter_map(|x| x.core_round_trip_ns))
        })
        .flatten()
        .collect();
    if let (Some(lo), Some(hi)) = (
        trips.iter().copied().reduce(f64::min),
        trips.iter().copied().reduce(f64::max),
    ) {
        let far = bench::placement::FAR_ROUND_TRIP_NS;
        for r in rows.iter().filter(|r| !r.by_placement.is_empty()) {
            let parts: Vec<String> = r
                .by_placement
                .iter()
                .map(|p| {
                    format!(
                        "cores {} in {} of {}: {}",
                        p.placement.name(),
                        p.repetitions,
                        r.scmflow.len(),
                        p.ratio_to_faster
                            .map_or("-".to_string(), |x| format!("{x:.2}x"))
                    )
                })
                .collect();
            println!(
                "{} at {} threads / ranks, ratio to the faster by placement: {}",
                r.case,
                r.threads,
                parts.join("; ")
            );
        }
        println!(
            "core-to-core round trips around the runs of several threads / ranks: {lo:.0}–{hi:.0} ns{}",
            if lo < far && hi >= far {
                " — the host moved the cores between near and far during them: the figures of \
                 several threads mix two machines (each run's round trips are in the log and \
                 the JSON)"
            } else {
                ""
            }
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[derive(Serialize, Debug)]
struct StudyTime {
    study: String,
    command: String,
    wall_s: f64,
    runs: usize,
    exit_code: Option<i32>,
    log: String,
}

/// Time reference studies end to end, each in a fresh cache (a child process of this binary,
/// so the figure is what a user waits).
fn studies(a: &BenchArgs) -> anyhow::Result<ExitCode> {
    let exe = std::env::current_exe()?;
    let root = a.peer_dir.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("scmflow-study-bench-{}", std::process::id()))
    });
    let mut rows = Vec::new();
    for name in &a.study {
        let dir = root.join(name);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir)?;
        let runs = dir.join("runs");
        let out = dir.join("out");
        let args: Vec<std::ffi::OsString> = match name.as_str() {
            "table2" => vec![
                "reproduce".into(),
                "--no-validation".into(),
                "--runs".into(),
                runs.clone().into(),
                "--out".into(),
                out.clone().into(),
            ],
            "gap" | "gap-5x2" => {
                let mut v: Vec<std::ffi::OsString> = vec![
                    "gap".into(),
                    concat!(
                        env!("CARGO_MANIFEST_DIR"),
                        "/studies/gap-bench-v4/cases/case-01.toml"
                    )
                    .into(),
                    // The benchmark's lab files were made by the paper's model, before the
                    // built-ins carried the calibrated plastic viscosity: with it, no f_s in
                    // 10..640 Pa reaches their spreads and the diagnosis stops at calibration.
                    "--set".into(),
                    "effects.plastic_viscosity=0".into(),
                ];
                if name == "gap-5x2" {
                    // The grid design that was the default until 2026-12-18.
                    v.extend(["--f-s-levels", "5", "--strengths", "2"].map(Into::into));
                }
                v.extend([
                    "--runs".into(),
                    runs.clone().into(),
                    "--out".into(),
                    out.clone().into(),
                ]);
                v
            }
            other => anyhow::bail!("unknown --study `{other}` (use table2, gap or gap-5x2)"),
        };
        let log = dir.join("study.log");
        let command = format!(
            "scmflow {}",
            args.iter()
                .map(|s| s.to_string_lossy())
                .collect::<Vec<_>>()
                .join(" ")
        );
        eprintln!("{name}: {command} (log {})", log.display());
        let t0 = Instant::now();
        let status = std::process::Command::new(&exe)
            .args(&args)
            .stdout(std::fs::File::create(dir.join("study.out"))?)
            .stderr(std::fs::File::create(&log)?)
            .status()?;
        let wall = t0.elapsed().as_secs_f64();
        let count = std::fs::read_dir(&runs)
            .map(|d| {
                d.filter_map(Result::ok)
                    .filter(|e| e.path().extension().is_some_and(|x| x == "json"))
                    .count()
            })
            .unwrap_or(0);
        if status.success() {
            eprintln!(
                "  {name}: {:.1} min, {count} runs, exit {status}",
                wall / 60.0
            );
        } else {
            // A study that stopped early has no wall time to report: say why it stopped.
            let why = std::fs::read_to_string(&log)
                .ok()
                .and_then(|t| {
                    t.lines()
                        .rev()
                        .find(|l| !l.trim().is_empty())
                        .map(String::from)
                })
                .unwrap_or_default();
            eprintln!(
                "  {name}: FAILED after {:.1} min and {count} runs ({status}); its time is not the study's\n  last line of {}: {why}",
                wall / 60.0,
                log.display()
            );
        }
        rows.push(StudyTime {
            study: name.clone(),
            command,
            wall_s: wall,
            runs: count,
            exit_code: status.code(),
            log: log.display().to_string(),
        });
    }
    let failed = rows.iter().any(|r| r.exit_code != Some(0));
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        println!("study    wall [min]  runs  exit  log");
        for r in &rows {
            println!(
                "{:8} {:10.1} {:5} {:5}  {}",
                r.study,
                r.wall_s / 60.0,
                r.runs,
                r.exit_code.map_or("-".into(), |c| c.to_string()),
                r.log
            );
        }
    }
    Ok(if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
