//! `scmflow job MANIFEST --index K [--threads N]`: one array task of a study's plan (`--plan`
//! on gap, calibrate, reproduce): runs line K of the manifest into the cache it names.

use super::progress::Log;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct JobArgs {
    /// The plan's manifest.tsv.
    pub manifest: PathBuf,
    /// Line to run (Slurm: $SLURM_ARRAY_TASK_ID).
    #[arg(long)]
    pub index: usize,
    /// Threads for the run (0 = all cores).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
}

pub fn run(a: JobArgs) -> anyhow::Result<ExitCode> {
    let threads = if a.threads == 0 {
        scmflow::study::machine_cores()
    } else {
        a.threads
    };
    let (e, c) = scmflow::study::plan::run_entry(&a.manifest, a.index, threads, &Log)?;
    match &c.error {
        // A failed run is a result too: cached, and the study decides what it means.
        Some(err) => println!("job {} ({}) failed, cached: {err}", e.index, e.key),
        None => println!(
            "job {} ({}) done, cached in {}",
            e.index,
            e.key,
            e.cache.display()
        ),
    }
    Ok(ExitCode::SUCCESS)
}
