//! The gap diagnosis end to end on small DEM models: the candidate and how-far stages driven
//! from the library (`scmflow::gap::diagnose`) and checked against `scmflow gap DATA`, and the
//! small (`--quick`) version of `scmflow gap benchmark`.

use scmflow::gap::lab::LabData;
use scmflow::gap::pipeline::{Candidates, Options};
use scmflow::gap::{diagnose, report};
use scmflow::study::{Quiet, Runner};
use std::process::Command;

fn gap(args: &[&str]) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_scmflow"))
        .arg("gap")
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("scmflow-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Three small cylinders, one candidate: the candidate is fitted by leave-one-test-out (its
/// Σz² is that of its left-out residuals; one test's spread series adds two observations, left
/// out with their test, so the penalty is ln 5), the verdict names it or none, and the report
/// carries the left-out residuals before and after (equal when none is named), a "Which
/// effect" section and the before/after chart.
#[test]
fn the_candidate_stage_scores_every_candidate_and_reports_before_and_after() {
    let dir = tmp("gap-which");
    let small = "\"apparatus.bottom_diameter=0.05\", \"apparatus.top_diameter=0.05\", \"apparatus.plate_size=0.5\", \"procedure.settle_time=0.05\", \"procedure.lift_speed=0.5\", \"procedure.max_time=0.6\"";
    let mut text = String::from("name = \"small\"\n");
    for (id, h, spread) in [("a", 0.04, 140.0), ("b", 0.06, 160.0), ("c", 0.08, 175.0)] {
        text.push_str(&format!(
            "[[test]]\nid = \"{id}\"\nscenario = \"pipe-3\"\ncalibration = {}\nset = [{small}, \"apparatus.height={h}\"]\n[test.measured]\nspread_mm = {{ value = {spread}, sigma = {} }}\n",
            id == "a",
            0.05 * spread
        ));
        if id == "b" {
            text.push_str("[[test.series]]\nquantity = \"spread_mm\"\nt_s = [0.1, 0.2]\nvalue = [100.0, 140.0]\nsigma = [5.0, 7.0]\n");
        }
    }
    let data = dir.join("lab.toml");
    std::fs::write(&data, text).unwrap();
    let runs = dir.join("runs");
    let out = dir.join("out");
    // The diagnosis from the library, as another program would call it.
    let lab = LabData::load(&data).unwrap();
    let options = Options {
        f_s: Some(80.0),
        candidates: Candidates::from_names(&["plate_slip".to_string()]).unwrap(),
        ..Options::default()
    };
    let d = diagnose(&lab, &options, &Runner::new(&runs, 2, &Quiet)).unwrap();
    report::write(&d, &out).unwrap();
    let v = report::json(&d);
    // The binary prints the same report, from the same (now cached) runs.
    let cli = gap(&[
        data.to_str().unwrap(),
        "--f-s",
        "80",
        "--candidates",
        "plate_slip",
        "--json",
        "--offline",
        "--runs",
        runs.to_str().unwrap(),
    ]);
    assert_eq!(cli, v, "the binary's report differs from the library's");
    let c = &v["candidates"];
    assert_eq!(
        c["dem_runs"], 27,
        "3 tests x 3 f_s x (2 base fills + 1 strength), the default design"
    );
    assert_eq!(c["candidates"].as_array().unwrap().len(), 1);
    let slip = &c["candidates"][0];
    assert_eq!(slip["name"], "plate_slip");
    let loo: Vec<f64> = slip["loo_z"]
        .as_array()
        .unwrap()
        .iter()
        .map(|z| z.as_f64().unwrap())
        .collect();
    let chi2: f64 = loo.iter().map(|z| z * z).sum();
    assert!((chi2 - slip["loo_chi2"].as_f64().unwrap()).abs() < 1e-9);
    assert_eq!(loo.len(), 5);
    assert!((slip["penalty"].as_f64().unwrap() - 5f64.ln()).abs() < 1e-12);
    let verdict = v["verdict"].as_str().unwrap();
    assert!(
        verdict.starts_with("none")
            || verdict.starts_with("plate_slip")
            || verdict.starts_with("no candidate"),
        "{verdict}"
    );
    let before = v["before"].as_array().unwrap();
    let after = v["after"].as_array().unwrap();
    assert_eq!((before.len(), after.len()), (5, 5));
    assert_eq!(c["quantities"].as_array().unwrap().len(), 5);
    if v["verdict_effect"].is_null() {
        assert_eq!(before, after);
        assert!(v["verdict_explains_gap"] == false);
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains("## Which effect") && md.contains("**Verdict:**"),
        "{md}"
    );
    assert!(std::fs::read_to_string(out.join("before-after.svg"))
        .unwrap()
        .starts_with("<svg"));
    // An unknown candidate is refused by name.
    let out = Command::new(env!("CARGO_BIN_EXE_scmflow"))
        .args(["gap", data.to_str().unwrap(), "--candidates", "viscosity"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("`viscosity`"),
        "{err}"
    );
}

/// The small benchmark: blind diagnosis of synthetic cases on coarse models, each case's lab
/// file read back and diagnosed by the same pipeline as `scmflow gap DATA`. The JSON is
/// consistent (confusion matrix over the counted cases, the rate from it, every verdict a
/// label), and analysing the cached runs again gives the same bytes.
#[test]
fn the_quick_benchmark_runs_blind_and_is_reproducible() {
    let dir = tmp("gap-bench");
    let runs = dir.join("runs");
    let args = [
        "benchmark",
        "--quick",
        "--cases",
        "3",
        "--seed",
        "2",
        "--json",
        "--runs",
        runs.to_str().unwrap(),
    ];
    let v = gap(&args);
    let labels: Vec<&str> = v["labels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l.as_str().unwrap())
        .collect();
    assert_eq!(
        labels,
        ["none", "rolling_resistance", "plate_slip", "viscous_shear"]
    );
    let verdicts: Vec<&str> = v["verdict_labels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l.as_str().unwrap())
        .collect();
    assert_eq!(verdicts.last(), Some(&"unexplained"));
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 3);
    let counted = cases.iter().filter(|c| c["counted"] == true).count();
    assert_eq!(v["counted"], counted);
    let total: u64 = v["confusion"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| r.as_array().unwrap())
        .map(|x| x.as_u64().unwrap())
        .sum();
    assert_eq!(total as usize, counted);
    let correct = cases
        .iter()
        .filter(|c| c["counted"] == true && c["correct"] == true)
        .count();
    let rate = v["correct_rate"].as_f64().unwrap();
    assert!((rate - correct as f64 / counted.max(1) as f64).abs() < 1e-12);
    for c in cases {
        assert!(verdicts.contains(&c["verdict"].as_str().unwrap()));
        // A library candidate is right only when it is named.
        if c["correct"] == true && c["hidden"] != "viscous_shear" {
            assert_eq!(c["hidden"], c["verdict"]);
        }
        // Three tests, each with its final spread and the spread at three times.
        assert_eq!(c["measured_mm"].as_array().unwrap().len(), 12);
    }
    // The diagnosis read each case from a lab file that does not name the hidden class.
    for k in 0..3 {
        let p = runs.join("cases").join(format!("case-{k:02}.toml"));
        let text = std::fs::read_to_string(&p).unwrap();
        for secret in ["rolling", "slip", "f_s", "seed", "dashpot"] {
            assert!(!text.contains(secret), "{} names `{secret}`", p.display());
        }
        let lab = scmflow::gap::lab::LabData::load(&p).unwrap();
        assert_eq!(lab.tests.len(), 3);
        assert_eq!(lab.tests[0].series[0].t_s.len(), 3);
    }
    // Re-analysis from the cache alone (offline) gives the same bytes.
    let mut again = args.to_vec();
    again.push("--offline");
    assert_eq!(gap(&again), v, "re-analysis of the cached runs differs");
}
