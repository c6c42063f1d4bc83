//! `scmflow bench [--json]`: throughput on the peer problem of `shared/peers/README.md`.
//!
//! A block of spheres on a simple cubic lattice (spacing 5.25 mm, jitter ±0.1 mm) collapsing on
//! a plate, at the peers' k_n = 5196 N/m, k_s = k_n/3, h = 0.5 and dt = 2e-5 s, with scmflow's own
//! contact law. A: 20×20×12 = 4,800 elements, 20,000 steps; B: 46×46×24 = 50,784, 5,000 steps.
//! The figure is particle-steps per second of the stepping loop (N × steps / wall seconds).

use clap::Args;
use scmflow::apparatus;
use scmflow::scenario::Scenario;
use serde::Serialize;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Thread counts to measure, comma separated.
    #[arg(long, default_value = "1,2", value_delimiter = ',')]
    pub threads: Vec<usize>,
    /// Cases: A (4,800 elements) and/or B (50,784).
    #[arg(long, default_value = "A,B", value_delimiter = ',')]
    pub cases: Vec<String>,
    /// Divide the step counts by this factor (a quick look).
    #[arg(long, default_value_t = 1)]
    pub divide: u64,
    /// Repetitions per configuration; the median is reported.
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
    /// Instead of throughput: the cost of a co-simulation rollback (get/set state, serialise,
    /// deserialise) for these scenarios, taken 0.1 s after release. Comma separated.
    #[arg(long, value_delimiter = ',', value_name = "SCENARIOS")]
    pub rollback: Vec<String>,
    /// Instead of throughput: the cost of the live service and of recording for frames of
    /// 50,000 elements (frame publishing, control round trip, MCAP recording).
    #[arg(long)]
    pub live: bool,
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

pub(super) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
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

#[derive(Serialize, Debug)]
struct Case {
    name: String,
    elements: usize,
    threads: usize,
    steps: u64,
    wall_s: f64,
    particle_steps_per_s: f64,
    ns_per_particle_step: f64,
    bytes_per_element: f64,
    pairs_per_element: f64,
    rebuilds: u64,
    /// Share of the loop's time per stage: integrate, rebuild, pairs, elements, checks.
    stage_fraction: [f64; 5],
    /// Nanoseconds per particle-step per stage, in the same order.
    stage_ns: [f64; 5],
    peak_rss_bytes: u64,
    /// Fingerprint of the final state (`World::state_digest`): equal for every thread count.
    state_digest: String,
    kinetic_energy_j: f64,
    runout_m: f64,
}

fn peak_rss() -> u64 {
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

fn one(name: &str, counts: [u32; 3], steps: u64, threads: usize) -> anyhow::Result<Case> {
    let mut sc = Scenario::builtin("block-collapse")?;
    sc.apply_set(&format!(
        "apparatus.counts=[{}, {}, {}]",
        counts[0], counts[1], counts[2]
    ))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    pool.install(|| {
        let mut app = apparatus::build(sc.config())?;
        let w = &mut app.world;
        w.step()?; // set-up: first neighbour list and forces
        let start = Instant::now();
        for _ in 1..steps {
            w.step()?;
        }
        let wall = start.elapsed().as_secs_f64();
        let n = w.len();
        let runout = w
            .bodies()
            .iter()
            .map(|b| (b.pos.x * b.pos.x + b.pos.y * b.pos.y).sqrt())
            .fold(0.0, f64::max);
        let ps = n as f64 * (steps - 1) as f64 / wall;
        Ok(Case {
            name: name.to_string(),
            elements: n,
            threads,
            steps,
            wall_s: wall,
            particle_steps_per_s: ps,
            ns_per_particle_step: 1e9 / ps,
            bytes_per_element: w.memory_bytes() as f64 / n as f64,
            pairs_per_element: w.pair_count() as f64 / n as f64,
            rebuilds: w.rebuilds,
            stage_fraction: {
                let t = w.stage_times;
                t.named().map(|(_, s)| s / t.total())
            },
            stage_ns: {
                let t = w.stage_times;
                let per = 1e9 / (n as f64 * (steps - 1) as f64);
                t.named().map(|(_, s)| s * per)
            },
            peak_rss_bytes: peak_rss(),
            state_digest: format!("{:016x}", w.state_digest()),
            kinetic_energy_j: w.kinetic_energy,
            runout_m: runout,
        })
    })
}

pub fn bench(a: BenchArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(a.divide >= 1, "--divide must be >= 1");
    anyhow::ensure!(a.repeat >= 1, "--repeat must be >= 1");
    if !a.rollback.is_empty() {
        return rollback(&a);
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
    let mut cases = Vec::new();
    for c in &a.cases {
        let (counts, steps) = match c.as_str() {
            "A" | "a" => ([20, 20, 12], 20_000),
            "B" | "b" => ([46, 46, 24], 5_000),
            other => anyhow::bail!("unknown bench case `{other}` (use A or B)"),
        };
        for &t in &a.threads {
            anyhow::ensure!(t >= 1, "--threads entries must be >= 1");
            let mut runs = Vec::new();
            for _ in 0..a.repeat {
                let r = one(&c.to_uppercase(), counts, (steps / a.divide).max(2), t)?;
                if !a.json {
                    eprintln!(
                        "  {} threads={} elements={} steps={}: {:.2} M particle-steps/s ({:.0} ns each), {:.0} B/element; \
                         ns per particle-step integrate/rebuild/pairs/elements/checks {:.1}/{:.1}/{:.1}/{:.1}/{:.1}; digest {}",
                        r.name,
                        r.threads,
                        r.elements,
                        r.steps,
                        r.particle_steps_per_s / 1e6,
                        r.ns_per_particle_step,
                        r.bytes_per_element,
                        r.stage_ns[0],
                        r.stage_ns[1],
                        r.stage_ns[2],
                        r.stage_ns[3],
                        r.stage_ns[4],
                        r.state_digest
                    );
                }
                runs.push(r);
            }
            runs.sort_by(|x, y| x.particle_steps_per_s.total_cmp(&y.particle_steps_per_s));
            cases.push(runs.swap_remove(a.repeat / 2));
        }
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({ "cases": cases }))?
        );
    } else {
        println!("case threads elements   steps  M p-steps/s  ns/p-step  B/element  pairs/el  rebuilds  KE [J]     runout [m]");
        for c in &cases {
            println!(
                "{:4} {:7} {:8} {:7} {:12.2} {:10.0} {:10.0} {:9.2} {:9}  {:.3e}  {:.3}",
                c.name,
                c.threads,
                c.elements,
                c.steps,
                c.particle_steps_per_s / 1e6,
                c.ns_per_particle_step,
                c.bytes_per_element,
                c.pairs_per_element,
                c.rebuilds,
                c.kinetic_energy_j,
                c.runout_m
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
