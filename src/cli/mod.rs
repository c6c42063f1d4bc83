//! Command-line front end: one file per subcommand.

mod bench;
mod bench_live;
mod calibrate;
mod fmu;
mod gap;
mod job;
mod progress;
mod recording;
mod reproduce;
mod rheometer;
mod run;
mod scenarios;
mod serve;
mod sweep;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// scmflow — DEM engine for fresh self-compacting mortar.
#[derive(Parser, Debug)]
#[command(name = "scmflow", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a scenario (built-in name or TOML file) to the end of its test.
    Run(run::RunArgs),
    /// List the built-in scenarios.
    Scenarios,
    /// Print a built-in scenario as TOML (every field with its unit).
    Scenario {
        /// Built-in name.
        name: String,
    },
    /// Throughput benchmark on the peer problem (shared/peers/README.md).
    Bench(bench::BenchArgs),
    /// Calibrate f_s (and h) from a measured mortar flow (and funnel time), the paper's Fig. 11.
    Calibrate(calibrate::CalibrateArgs),
    /// Run an f_s × h grid and draw the paper's Figs. 8–10 (or write a Slurm manifest).
    Sweep(sweep::SweepArgs),
    /// Build a Co-Simulation FMU (FMI 3.0 or 2.0) of a scenario.
    Fmu(fmu::FmuArgs),
    /// Run a long-lived engine instance over iceoryx2 shared memory.
    Serve(serve::ServeArgs),
    /// Watch an instance's metrics live.
    Watch(serve::WatchArgs),
    /// Send a control command to an instance and print the answer.
    Ctl(serve::CtlArgs),
    /// Describe an MCAP recording (channels, counts, time range, scenario); --recover repairs one.
    Inspect(recording::InspectArgs),
    /// Republish a recording over the live services, as `serve` would.
    Replay(recording::ReplayArgs),
    /// Re-run a recording's scenario with its controls and check the metrics bit for bit.
    Resim(recording::ResimArgs),
    /// Export a recording's particle frames (VTK PolyData series for ParaView).
    Export(recording::ExportArgs),
    /// Sim-to-real gap diagnosis on lab data (calibration and where the gap lies so far).
    Gap(gap::GapArgs),
    /// Reproduce the paper's Table 2 (and, with --studies, the readings and trends).
    Reproduce(reproduce::ReproduceArgs),
    /// Measure the DEM material's flow curve in a periodic shear cell; fit Bingham and
    /// Herschel–Bulkley.
    Rheometer(rheometer::RheometerArgs),
    /// Run one line of a study's plan (a Slurm array task of `--plan`) into its cache.
    Job(job::JobArgs),
}

/// An error that exits with 1 rather than 2: nothing answered (`ctl` with no engine).
#[derive(Debug)]
pub struct NoAnswer(pub String);

impl std::fmt::Display for NoAnswer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for NoAnswer {}

/// The exit code of an error (docs/reliability.md): 1 when nothing answered, 3 when a study
/// stopped after writing a plan for a cluster (`--plan`), 2 otherwise.
pub fn exit_code_of(e: &anyhow::Error) -> ExitCode {
    if e.downcast_ref::<NoAnswer>().is_some() {
        ExitCode::from(1)
    } else if scmflow::study::plan::planned_runs() > 0 {
        ExitCode::from(3)
    } else {
        ExitCode::from(2)
    }
}

/// Parse arguments and run; errors propagate to `main`.
pub fn main() -> anyhow::Result<ExitCode> {
    let cli = Cli::parse();
    if !matches!(cli.command, Command::Serve(_) | Command::Replay(_)) {
        // A closed pipe (`scmflow scenarios | head -1`) ends the process quietly, as it ends
        // `cat`, instead of a panic. The long-lived engines keep ignoring SIGPIPE: a closed
        // stdout must not take a running engine down.
        // SAFETY: restoring a signal's default disposition before any thread is started.
        unsafe {
            libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        }
    }
    match cli.command {
        Command::Run(a) => run::run(a),
        Command::Scenarios => scenarios::list(),
        Command::Scenario { name } => scenarios::print(&name),
        Command::Bench(a) => bench::bench(a),
        Command::Reproduce(a) => reproduce::reproduce(a),
        Command::Rheometer(a) => rheometer::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Fmu(a) => fmu::run(a),
        Command::Gap(a) => gap::run(a),
        Command::Serve(a) => serve::run_serve(a),
        Command::Watch(a) => serve::run_watch(a),
        Command::Ctl(a) => serve::run_ctl(a),
        Command::Inspect(a) => recording::inspect(a),
        Command::Replay(a) => recording::replay(a),
        Command::Resim(a) => recording::resim(a),
        Command::Export(a) => recording::export(a),
        Command::Job(a) => job::run(a),
    }
}

/// Configure the global rayon pool (`--threads`; 0 = all cores).
pub fn set_threads(n: usize) -> anyhow::Result<()> {
    if n > 0 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| anyhow::anyhow!("cannot set --threads {n}: {e}"))?;
    }
    Ok(())
}
