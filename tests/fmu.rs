//! The FMUs, checked by an independent importer (FMPy): validation, a simulation with an input
//! file matching `scmflow run` bit for bit, and rollback through the state API.

use crate::python::run_script;
use std::process::Command;

/// The small pipe of `runs.rs` (Ø50 × 50 mm, quarter, ≈ 200 elements), 1 s simulated.
fn small_pipe() -> Vec<&'static str> {
    let mut v = crate::live::SMALL.to_vec();
    v.extend_from_slice(&["--set", "procedure.max_time=1.0"]);
    v
}

fn scmflow(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_scmflow"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "scmflow {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn check(version: &str) {
    let dir = std::env::temp_dir().join(format!("scmflow-fmu-{version}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fmu = dir.join("pipe.fmu");
    let fmu_s = fmu.to_str().unwrap();
    let mut a = vec!["fmu", "pipe-3", "-o", fmu_s, "--fmi-version", version];
    a.extend_from_slice(&small_pipe());
    scmflow(&a);
    let mut r = vec!["run", "pipe-3", "--json", "-q"];
    r.extend_from_slice(&small_pipe());
    let json = dir.join("run.json");
    std::fs::write(&json, scmflow(&r)).unwrap();
    if let Some(out) = run_script("check_fmu.py", &[fmu_s, json.to_str().unwrap(), "0.5"]) {
        let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        assert_eq!(v["fmi_version"], format!("{version}.0"));
    }
}

#[test]
fn fmi3_fmu_passes_fmpy() {
    check("3");
}

#[test]
fn fmi2_fmu_passes_fmpy() {
    check("2");
}
