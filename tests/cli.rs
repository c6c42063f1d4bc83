//! The binary: bad input gives a clear one-line error and a non-zero exit.

use std::process::Command;

fn scmflow(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_scmflow"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn scenario_file(name: &str, text: &str) -> String {
    let dir = std::env::temp_dir().join(format!("scmflow-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

fn assert_error(args: &[&str], needles: &[&str]) {
    let (ok, _, err) = scmflow(args);
    assert!(!ok, "{args:?} succeeded");
    let line = err.trim();
    assert_eq!(line.lines().count(), 1, "not one line: {line}");
    for n in needles {
        assert!(line.contains(n), "{args:?}: `{line}` lacks `{n}`");
    }
}

#[test]
fn malformed_scenario_is_rejected() {
    let p = scenario_file("bad.toml", "name = \"x\"\n[apparatus\ntype = 3\n");
    assert_error(&["run", &p], &["bad.toml"]);
}

#[test]
fn unknown_key_is_rejected_with_its_name() {
    let text = scmflow::scenario::BUILTINS[0]
        .1
        .replace("[procedure]", "[procedure]\nlift_sped = 0.1");
    let p = scenario_file("typo.toml", &text);
    assert_error(&["run", &p], &["lift_sped"]);
}

#[test]
fn out_of_range_h_is_rejected() {
    assert_error(
        &["run", "mortar-cone", "--set", "h=1.3"],
        &["material.h", "1.3"],
    );
    assert_error(
        &["run", "mortar-cone", "--set", "h=-0.1"],
        &["material.h", "-0.1"],
    );
}

#[test]
fn negative_f_s_is_rejected() {
    assert_error(
        &["run", "mortar-cone", "--set", "f_s=-5"],
        &["material.f_s", "-5"],
    );
}

#[test]
fn unknown_scenario_lists_builtins() {
    assert_error(&["run", "no-such-test"], &["mortar-cone", "pipe-1"]);
}

#[test]
fn json_output_has_the_promised_fields() {
    let (ok, out, err) = scmflow(&[
        "run",
        "mortar-cone",
        "--set",
        "apparatus.height=0.02",
        "--set",
        "settle_time=0.02",
        "--until",
        "0.05",
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for k in [
        "scenario",
        "elements",
        "steps",
        "dt_s",
        "sim_time_s",
        "wall_time_s",
        "max_overlap_ratio",
        "spread_mm",
        "gamma_m",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    assert_eq!(v["scenario"], "mortar-cone");
}

#[test]
fn scenarios_are_listed_and_printed() {
    let (ok, out, _) = scmflow(&["scenarios"]);
    assert!(ok && out.contains("mortar-funnel") && out.contains("pipe-4"));
    let (ok, out, _) = scmflow(&["scenario", "pipe-2"]);
    assert!(ok && out.contains("height = 0.6"));
}

/// A time step within the single-contact bound that validation checks (0.5 √(m/k_n)) but
/// unstable with h = 0.95 stops the run with an error that says what happened and what to
/// change, instead of writing NaNs. (A step beyond the bound is refused before the run.)
#[test]
fn unstable_run_stops_with_advice() {
    let (ok, _, err) = scmflow(&[
        "run",
        "mortar-cone",
        "--set",
        "h=0.95",
        "--set",
        "dt=1.05e-4",
        "--until",
        "0.2",
        "-q",
    ]);
    assert!(!ok);
    assert!(err.contains("unstable"), "{err}");
    assert!(err.contains("dt"), "{err}");
}

/// `scmflow rheometer --json` gives the Bingham constants, the Herschel–Bulkley fit and the
/// points with their scatter; bad rates, a bad cell and a bad viscosity are refused by name.
#[test]
fn rheometer_json_and_refusals() {
    let (ok, out, err) = scmflow(&[
        "rheometer",
        "--set",
        "material.f_s=93",
        "--cubes",
        "3,3,3",
        "--rates",
        "10,5,2",
        "--strain",
        "0.5",
        "--threads",
        "1",
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["tau0_pa"].is_f64() && v["eta_p_pa_s"].is_f64(), "{v}");
    assert!(v["herschel_bulkley"]["n"].is_f64(), "{v}");
    let p = &v["points"][0];
    for k in [
        "rate_nominal",
        "rate_bulk",
        "tau_pa",
        "tau_std_pa",
        "tau_se_pa",
    ] {
        assert!(p[k].is_f64(), "{k}: {p}");
    }
    assert_error(&["rheometer", "--rates", "5,0"], &["--rates", "0"]);
    assert_error(&["rheometer", "--rates", "nan"], &["--rates"]);
    assert_error(&["rheometer", "--cubes", "2,8,8"], &["cubes", "2"]);
    assert_error(
        &["rheometer", "--set", "effects.plastic_viscosity=-1"],
        &["effects.plastic_viscosity", "-1"],
    );
}

/// `--plan` writes the study's first batch as a manifest and a Slurm array and exits with 3
/// (not 2: nothing failed); `scmflow job` refuses a line the manifest does not have.
#[test]
fn a_study_plans_for_a_cluster() {
    let root = std::env::temp_dir().join(format!("scmflow-cli-plan-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let (plan, runs) = (root.join("plan"), root.join("runs"));
    let lab = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/lab/paper-table2.toml"
    );
    let out = Command::new(env!("CARGO_BIN_EXE_scmflow"))
        .args(["gap", lab, "--plan"])
        .arg(&plan)
        .arg("--runs")
        .arg(&runs)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3), "{out:?}");
    let manifest = std::fs::read_to_string(plan.join("manifest.tsv")).unwrap();
    let n = manifest.lines().count();
    assert!(n > 0);
    for (k, line) in manifest.lines().enumerate() {
        let f: Vec<&str> = line.split('\t').collect();
        assert_eq!(f[0], k.to_string());
        assert!(std::path::Path::new(f[2]).is_file(), "{line}");
    }
    let slurm = std::fs::read_to_string(plan.join("study.slurm")).unwrap();
    assert!(slurm.contains(&format!("--array=0-{}", n - 1)), "{slurm}");
    let m = plan.join("manifest.tsv").to_string_lossy().into_owned();
    assert_error(
        &["job", &m, "--index", &n.to_string()],
        &["manifest.tsv", &format!("--index {n}")],
    );
    let _ = std::fs::remove_dir_all(&root);
}
