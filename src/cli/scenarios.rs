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
    print!("{}", scmflow::scenario::builtin_text(name)?);
    Ok(ExitCode::SUCCESS)
}
