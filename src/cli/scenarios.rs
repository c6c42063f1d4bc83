//! `scmflow scenarios` and `scmflow scenario NAME`.

use scmflow::scenario::{Scenario, BUILTINS};
use std::process::ExitCode;

pub fn list() -> anyhow::Result<ExitCode> {
    for (name, _) in BUILTINS {
        let s = Scenario::builtin(name)?;
        println!("{name:16} {}", s.config().description);
    }
    Ok(ExitCode::SUCCESS)
}

pub fn print(name: &str) -> anyhow::Result<ExitCode> {
    match BUILTINS.iter().find(|(n, _)| *n == name) {
        Some((_, text)) => {
            print!("{text}");
            Ok(ExitCode::SUCCESS)
        }
        None => anyhow::bail!(
            "no built-in scenario `{name}`; built-ins: {}",
            BUILTINS
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}
