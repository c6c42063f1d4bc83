//! `scmflow serve`, `scmflow watch`, `scmflow ctl`: the live engine and its terminal clients.

use clap::{Args, Subcommand};
use scmflow::service::{serve, Client, Pace, ServeOptions};
use scmflow_interface::ipc::{command, Command, Metrics};
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Args, Debug)]
pub struct ServeArgs {
    /// Built-in scenario name or a TOML file.
    pub scenario: String,
    /// Instance name: services are scmflow/<NAME>/...
    #[arg(long, value_name = "NAME")]
    pub instance: String,
    /// free: as fast as possible; realtime: no faster than the wall clock; lockstep: only when
    /// an external master sends step requests.
    #[arg(long, value_enum, default_value = "free")]
    pub pace: Pace,
    /// Simulated seconds between particle frames (0: no frames).
    #[arg(long, default_value_t = 0.02, value_name = "SECONDS")]
    pub frame_interval: f64,
    /// Override a scenario value (as for `run`). Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Stop the test at this simulated time [s].
    #[arg(long, value_name = "SECONDS")]
    pub until: Option<f64>,
    /// Start paused (send `ctl resume` or `ctl step N`).
    #[arg(long)]
    pub paused: bool,
    /// Keep serving after the test has ended, until SIGINT/SIGTERM or `ctl shutdown`.
    #[arg(long)]
    pub linger: bool,
    /// Record the run to this MCAP file.
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<std::path::PathBuf>,
    /// Worker threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run_serve(a: ServeArgs) -> anyhow::Result<ExitCode> {
    super::set_threads(a.threads)?;
    let sc = super::run::load(&a.scenario, &a.set)?;
    // The recorder checks the frame budget (interval and disk) itself; without one, the
    // interval alone.
    if a.record.is_none() {
        scmflow::record::check_frame_interval(sc.config(), a.frame_interval)
            .map_err(|e| anyhow::anyhow!("--frame-interval: {e}"))?;
    }
    let o = ServeOptions {
        instance: a.instance.clone(),
        pace: a.pace,
        frame_interval: a.frame_interval,
        paused: a.paused,
        until: a.until,
        linger: a.linger,
    };
    // Refused before a recording is created: a second engine under a running one's name must
    // not truncate that engine's file.
    scmflow::service::ensure_free(&a.instance)?;
    let mut recorder = match &a.record {
        Some(p) => Some(scmflow::record::Recorder::create_with(
            p,
            &sc,
            a.frame_interval,
            a.until,
        )?),
        None => None,
    };
    eprintln!(
        "scmflow serve: instance {} ({}), pace {}; services scmflow/{}/{{frames,metrics,control,lockstep,events}}",
        a.instance,
        sc.config().name,
        a.pace,
        a.instance
    );
    let mut last = Instant::now();
    let quiet = a.json;
    let result = serve(
        &sc,
        &o,
        recorder
            .as_mut()
            .map(|r| r as &mut dyn scmflow::service::Observer),
        |c, paused| {
            if !quiet && last.elapsed() > Duration::from_secs(2) {
                last = Instant::now();
                eprintln!(
                    "  t = {:.3} s, phase {}{}",
                    c.time(),
                    scmflow::sim::Phase::name_of(c.phase()),
                    if paused { " (paused)" } else { "" }
                );
            }
        },
    );
    if let Some(r) = recorder {
        let path = r.finish()?;
        eprintln!("recorded {}", path.display());
    }
    let s = result?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&s)?);
    } else {
        eprintln!(
            "served {} steps ({:.3} s simulated): {} metrics, {} frames, {} commands ({} rejected)",
            s.steps,
            s.time,
            s.metrics_published,
            s.frames_published,
            s.commands_answered,
            s.commands_rejected
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[derive(Args, Debug)]
pub struct WatchArgs {
    /// Instance name.
    #[arg(long, value_name = "NAME")]
    pub instance: String,
    /// Exit after this many metrics samples.
    #[arg(long)]
    pub count: Option<u64>,
    /// One JSON object per sample instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Exit when nothing arrives for this long [s] (default: wait for ever).
    #[arg(long, value_name = "SECONDS")]
    pub timeout: Option<f64>,
}

fn json_of(m: &Metrics) -> serde_json::Value {
    serde_json::json!({
        "run_id": format!("{:016x}", m.run_id), "step": m.step, "time": m.time, "phase": m.phase,
        "test_ended": m.test_ended != 0, "elements": m.elements, "d1": m.d1, "d2": m.d2,
        "gamma_m": m.gamma_m, "front_radius": m.front_radius, "front_speed": m.front_speed,
        "discharged_mass": m.discharged_mass, "funnel_time": m.funnel_time, "r_m": m.r_m,
        "kinetic_energy": m.kinetic_energy, "mould_load": m.mould_load, "plate_load": m.plate_load,
        "max_overlap_ratio": m.max_overlap_ratio, "lift_speed": m.lift_speed,
        "gate_opening": m.gate_opening, "f_s": m.f_s, "h": m.h, "front_radii": m.front_radii.to_vec(),
    })
}

pub fn run_watch(a: WatchArgs) -> anyhow::Result<ExitCode> {
    if let Some(t) = a.timeout {
        anyhow::ensure!(
            t.is_finite() && t > 0.0,
            "--timeout must be a positive number of seconds, got {t}"
        );
    }
    let c = Client::connect(&a.instance)?;
    let mut n = 0u64;
    let mut last_seen = Instant::now();
    if !a.json {
        println!("  run id            step        t [s]  phase       d1 [mm]  d2 [mm]  Gamma_m  KE [J]      mass out [kg]");
    }
    loop {
        for m in c.drain_metrics() {
            last_seen = Instant::now();
            n += 1;
            if a.json {
                println!("{}", json_of(&m));
            } else {
                println!(
                    "{:016x} {:>9} {:>10.4}  {:<10} {:>8.1} {:>8.1} {:>8.3}  {:<11.4e} {:.4}",
                    m.run_id,
                    m.step,
                    m.time,
                    scmflow::sim::Phase::ALL
                        .get(m.phase as usize)
                        .map_or("?", |p| p.name()),
                    m.d1 * 1e3,
                    m.d2 * 1e3,
                    m.gamma_m,
                    m.kinetic_energy,
                    m.discharged_mass
                );
            }
            if a.count.is_some_and(|k| n >= k) {
                return Ok(ExitCode::SUCCESS);
            }
        }
        if a.timeout
            .is_some_and(|t| last_seen.elapsed().as_secs_f64() > t)
        {
            anyhow::bail!(
                "no metrics from instance {} for {} s (received {n})",
                a.instance,
                a.timeout.unwrap_or(0.0)
            );
        }
        if !c.wait(Duration::from_millis(200)) {
            return Ok(ExitCode::SUCCESS);
        }
    }
}

#[derive(Args, Debug)]
pub struct CtlArgs {
    /// Instance name.
    #[arg(long, value_name = "NAME")]
    pub instance: String,
    /// Seconds to wait for the answer.
    #[arg(long, default_value_t = 5.0)]
    pub timeout: f64,
    /// Print the answer as JSON.
    #[arg(long)]
    pub json: bool,
    #[command(subcommand)]
    pub what: CtlCommand,
}

#[derive(Subcommand, Debug)]
pub enum CtlCommand {
    /// Set an input or tunable parameter (lift_speed, gate_opening, f_s, h) at the next step.
    Set {
        /// Catalogue name.
        name: String,
        /// Value (SI units, see `scmflow scenario`).
        value: f64,
    },
    /// Pause stepping.
    Pause,
    /// Resume stepping.
    Resume,
    /// Step N DEM steps, then pause.
    Step {
        /// Steps.
        n: u64,
    },
    /// Step to simulated time T, then pause.
    StepTo {
        /// Time [s].
        t: f64,
    },
    /// Stop the test (the engine keeps serving with --linger).
    Stop,
    /// Ask for the engine's state.
    Status,
    /// Shut the engine process down.
    Shutdown,
}

pub fn run_ctl(a: CtlArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(
        a.timeout.is_finite() && a.timeout > 0.0,
        "--timeout must be positive, got {}",
        a.timeout
    );
    let mut c = Client::connect(&a.instance)?;
    let t = Duration::from_secs_f64(a.timeout);
    // Exit 1 when no engine answers (docs/live.md), 2 for a rejected command or an error.
    let no_engine = |e: scmflow::service::ServiceError| -> anyhow::Error {
        if matches!(e, scmflow::service::ServiceError::NoEngine(_)) {
            anyhow::Error::new(super::NoAnswer(e.to_string()))
        } else {
            e.into()
        }
    };
    let simple = |kind: u32| Command {
        kind,
        ..Default::default()
    };
    let ans = match a.what {
        CtlCommand::Set { name, value } => c.set(&name, value, t).map_err(no_engine)?,
        CtlCommand::Pause => c.command(simple(command::PAUSE), t).map_err(no_engine)?,
        CtlCommand::Resume => c.command(simple(command::RESUME), t).map_err(no_engine)?,
        CtlCommand::Step { n } => c.command(
            Command {
                kind: command::STEP,
                count: n,
                ..Default::default()
            },
            t,
        )?,
        CtlCommand::StepTo { t: to } => c.command(
            Command {
                kind: command::STEP_TO,
                value: to,
                ..Default::default()
            },
            t,
        )?,
        CtlCommand::Stop => c.command(simple(command::STOP), t).map_err(no_engine)?,
        CtlCommand::Status => c.command(simple(command::STATUS), t).map_err(no_engine)?,
        CtlCommand::Shutdown => c.command(simple(command::SHUTDOWN), t).map_err(no_engine)?,
    };
    if a.json {
        println!(
            "{}",
            serde_json::json!({"accepted": ans.accepted(), "code": ans.code, "step": ans.step,
                "time": ans.time, "paused": ans.paused != 0, "reason": ans.reason(),
                "run_id": format!("{:016x}", ans.run_id)})
        );
    } else if ans.accepted() {
        println!(
            "accepted at step {} (t = {:.6} s): {}",
            ans.step,
            ans.time,
            ans.reason()
        );
    } else {
        println!("rejected (code {}): {}", ans.code, ans.reason());
    }
    Ok(if ans.accepted() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}
