//! `scmflow fmu <SCENARIO> -o FILE.fmu [--fmi-version 3|2] [--set K=V]... [--library PATH]`

use anyhow::Context;
use clap::Args;
use scmflow::fmi::package::build_fmu;
use scmflow::fmi::xml::FmiVersion;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct FmuArgs {
    /// Built-in scenario name or a TOML file; packed into the FMU as its resource.
    pub scenario: String,
    /// The FMU file to write.
    #[arg(short, long, value_name = "FILE.fmu")]
    pub output: PathBuf,
    /// FMI version of the package: 3 (FMI 3.0) or 2 (FMI 2.0), both Co-Simulation.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u8).range(2..=3))]
    pub fmi_version: u8,
    /// Override a scenario value before packing (as for `run`). Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// The shared library to pack (default: the newest libscmflow.so of the lean build in
    /// target/fmu/<profile>/ and the one next to this executable).
    #[arg(long, value_name = "PATH")]
    pub library: Option<PathBuf>,
}

/// The FMU's library, the newest of: the one built without the live service and the
/// recorder (`cargo build --release --lib --no-default-features --target-dir target/fmu`,
/// which leaves it in `target/fmu/release/`), and the cdylib built with this binary, next to
/// it (`cargo build`) or in `deps/` (where `cargo test` leaves it).
fn default_library() -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe().context("cannot locate the scmflow executable")?;
    let dir = exe.parent().context("the executable has no directory")?;
    let mut places = vec![
        dir.join("libscmflow.so"),
        dir.join("deps").join("libscmflow.so"),
    ];
    if let Some(profile) = dir.file_name() {
        places.push(
            dir.join("..")
                .join("fmu")
                .join(profile)
                .join("libscmflow.so"),
        );
    }
    let newest = places
        .into_iter()
        .filter_map(|p| {
            let t = std::fs::metadata(&p).and_then(|m| m.modified()).ok()?;
            Some((t, p))
        })
        .max_by_key(|(t, _)| *t);
    match newest {
        Some((_, p)) => Ok(p),
        None => anyhow::bail!(
            "libscmflow.so not found next to {} — build it with `cargo build --release --lib --no-default-features --target-dir target/fmu` (the FMU's library, without the live service and the recorder) or `cargo build --release`, or pass --library",
            exe.display()
        ),
    }
}

pub fn run(a: FmuArgs) -> anyhow::Result<ExitCode> {
    let sc = super::run::load(&a.scenario, &a.set)?;
    let lib = match a.library {
        Some(p) => p,
        None => default_library()?,
    };
    let version = if a.fmi_version == 2 {
        FmiVersion::V2
    } else {
        FmiVersion::V3
    };
    let bytes = build_fmu(&sc, version, &lib)?;
    std::fs::write(&a.output, &bytes)
        .with_context(|| format!("cannot write {}", a.output.display()))?;
    println!(
        "wrote {} (FMI {}.0 Co-Simulation, scenario {}, {:.1} MB; library {})",
        a.output.display(),
        a.fmi_version,
        sc.config().name,
        bytes.len() as f64 / 1e6,
        lib.display()
    );
    Ok(ExitCode::SUCCESS)
}
