//! `scmflow run <SCENARIO|FILE> [--set KEY=VALUE]... [--until S] [--threads N] [--json] [--out DIR]`

use super::progress::Progress;
use anyhow::Context;
use clap::Args;
use scmflow::cosim::Component;
use scmflow::output::{Driver, Observer};
use scmflow::record::Recorder;
use scmflow::report::timeseries;
use scmflow::scenario::Scenario;
use scmflow::sim::{RunOutcome, Simulation};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct RunArgs {
    /// Built-in scenario name (see `scmflow scenarios`) or a TOML file.
    pub scenario: String,
    /// Override a scenario value: a catalogue name (f_s, h, lift_speed, symmetry, ...) or a
    /// dotted path (material.f_s). Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Stop at this simulated time [s] (default: the scenario's max_time or the end of the test).
    #[arg(long, value_name = "SECONDS")]
    pub until: Option<f64>,
    /// Worker threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Print one JSON object with the outcome.
    #[arg(long)]
    pub json: bool,
    /// Write the metric time series (CSV), plots (SVG) and the outcome (JSON) here.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Record the run to this MCAP file (metrics, particle frames, events).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Simulated seconds between recorded particle frames (0: none).
    #[arg(long, default_value_t = 0.02, value_name = "SECONDS")]
    pub frame_interval: f64,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Load a scenario and apply `--set`s.
pub fn load(name: &str, sets: &[String]) -> anyhow::Result<Scenario> {
    let mut sc = Scenario::load(name)?;
    for s in sets {
        sc.apply_set(s)?;
    }
    Ok(sc)
}

pub fn run(a: RunArgs) -> anyhow::Result<ExitCode> {
    super::set_threads(a.threads)?;
    let sc = load(&a.scenario, &a.set)?;
    if let Some(u) = a.until {
        anyhow::ensure!(
            u.is_finite() && u > 0.0,
            "--until must be a positive time in seconds, got {u}"
        );
    }
    // Every front end steps the engine through the co-simulation component.
    let mut comp = Component::new(&sc);
    comp.enter_initialization_mode(0.0, a.until)?;
    comp.exit_initialization_mode()?;
    let mut bar = Progress::new(a.quiet || a.json);
    let step = sc.config().procedure.output_interval;
    let mut rec = match &a.record {
        Some(p) => Some(Recorder::create_with(p, &sc, a.frame_interval, a.until)?),
        None => None,
    };
    // The one driver (`scmflow::output`): it steps the component and hands every new sample
    // and each due frame to the observers (here the recorder, if any).
    let frames = if a.record.is_some() {
        a.frame_interval
    } else {
        0.0
    };
    let mut driver = Driver::new(0, frames);
    let mut observers: Vec<&mut dyn Observer> =
        rec.iter_mut().map(|r| r as &mut dyn Observer).collect();
    driver.start(&comp, &mut observers);
    let step = if frames > 0.0 { step.min(frames) } else { step };
    // SIGINT/SIGTERM end the run at the next step boundary with its outputs finished (the
    // recording finalised and indexed), then exit 128 + signal.
    scmflow::signals::catch_termination();
    let mut interrupted = None;
    let result = (|| -> anyhow::Result<RunOutcome> {
        loop {
            if let Some(sig) = scmflow::signals::received() {
                interrupted = Some(sig);
                break;
            }
            let now = comp.time();
            let r = driver.advance(&mut comp, now, step, &mut observers)?;
            let sim = comp.simulation().expect("stepping");
            let phase = sim.phase().name();
            bar.update(sim.time(), sim.end_time(), sim.world().steps, phase);
            if r.terminate_simulation {
                break;
            }
        }
        Ok(comp.outcome().expect("stepping"))
    })();
    bar.finish();
    // The last state as a frame, whatever the clock says.
    driver.publisher.publish(&comp, true, &mut observers);
    if let Some(sig) = interrupted {
        let steps = comp.simulation().map_or(0, |s| s.world().steps);
        for o in observers.iter_mut() {
            o.event(comp.time(), steps, "termination signal");
        }
        if let Some(p) = &a.record {
            eprintln!(
                "interrupted by {} at t = {:.4} s: {} finalised",
                scmflow::signals::name(sig),
                comp.time(),
                p.display()
            );
        }
    }
    Driver::finish(&mut observers).map_err(|e| anyhow::anyhow!(e))?;
    drop(observers);
    let sim = comp.simulation().expect("stepping");
    if let Some(dir) = &a.out {
        write_outputs(dir, sim, result.as_ref().ok())?;
    }
    let out = result?;
    if let Some(sig) = interrupted {
        if a.record.is_none() {
            eprintln!(
                "interrupted by {} at t = {:.4} s",
                scmflow::signals::name(sig),
                comp.time()
            );
        }
        return Ok(ExitCode::from(128 + sig as u8));
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        print_human(&out);
    }
    Ok(ExitCode::SUCCESS)
}

fn write_outputs(dir: &PathBuf, sim: &Simulation, out: Option<&RunOutcome>) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create --out {}", dir.display()))?;
    let name = &sim.config().name;
    let w = |file: &str, text: String| {
        let p = dir.join(file);
        std::fs::write(&p, text).with_context(|| format!("cannot write {}", p.display()))
    };
    w(
        "metrics.csv",
        timeseries::samples_csv(sim.samples(), &sim.wall_names()),
    )?;
    w(
        "spread.svg",
        timeseries::spread_chart(name, sim.samples()).to_svg(),
    )?;
    w(
        "discharge.svg",
        timeseries::discharge_chart(name, sim.samples()).to_svg(),
    )?;
    w("scenario.toml", toml_of(sim))?;
    w("elements.csv", elements_csv(sim))?;
    if let Some(o) = out {
        w("outcome.json", serde_json::to_string_pretty(o)?)?;
    }
    Ok(())
}

fn elements_csv(sim: &Simulation) -> String {
    let mut s = String::from("id,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s\n");
    for (b, id) in sim.world().bodies().iter().zip(sim.world().ids()) {
        s.push_str(&format!(
            "{id},{},{},{},{},{},{}\n",
            b.pos.x, b.pos.y, b.pos.z, b.vel.x, b.vel.y, b.vel.z
        ));
    }
    s
}

fn toml_of(sim: &Simulation) -> String {
    toml::to_string(sim.config()).unwrap_or_default()
}

fn print_human(o: &RunOutcome) {
    println!(
        "scenario     {} ({}), {} elements",
        o.scenario, o.symmetry, o.elements
    );
    println!(
        "model        f_s = {} Pa, h = {}, plastic viscosity {} Pa s, stiffness {} (k_n = {:.4e} N/m), shear dashpot {}",
        o.f_s, o.h, o.plastic_viscosity, o.stiffness, o.k_n, o.shear_dashpot
    );
    if let (Some([d1, d2]), Some(g)) = (o.spread_mm, o.gamma_m) {
        println!("spread       d1 = {d1:.1} mm, d2 = {d2:.1} mm, Gamma_m = {g:.3}");
        // A Table 2 test: the measured spread beside the simulated one.
        if let Some((_, measured, paper)) = scmflow::calibrate::validation::TABLE2
            .iter()
            .find(|(t, _, _)| *t == o.scenario)
        {
            let d = (d1 * d2).sqrt();
            println!(
                "measured     {measured} mm (paper's Table 2; the paper's DEM {paper} mm): simulated sqrt(d1 d2) = {d:.0} mm, {:+.1} %",
                100.0 * (d / measured - 1.0)
            );
        }
        if o.disintegrated == Some(true) {
            println!(
                "             the spread broke up into loose elements (largest cluster {:.0} % of them): \
                 measured over all elements, ignoring the outermost 5 % per direction",
                100.0 * o.main_body_fraction.unwrap_or(0.0)
            );
        }
    }
    if let Some(j) = o.jammed {
        match (o.funnel_time_s, o.r_m) {
            (Some(t), Some(r)) => println!("funnel       t = {t:.3} s, R_m = {r:.3}"),
            _ if j => {
                println!("funnel       JAMMED: the flow stopped with mass left in the funnel")
            }
            _ => println!("funnel       not empty by the end of the run"),
        }
    }
    println!(
        "run          ended: {}; {} steps of {:.3e} s = {:.3} s simulated in {:.1} s ({:.0} steps/s, {} threads)",
        o.end_reason, o.steps, o.dt_s, o.sim_time_s, o.wall_time_s, o.steps_per_s, o.threads
    );
    println!(
        "overlap      largest {:.4} r (before release {:.4} r); fill {:.3} kg = {:.3} of nominal; {} removed",
        o.max_overlap_ratio, o.max_overlap_ratio_before_release, o.fill_mass_kg, o.fill_ratio, o.removed
    );
}
