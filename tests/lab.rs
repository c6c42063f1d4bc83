//! The lab-data format: the paper's Table 2 example loads; bad files are refused with the test
//! and the field named.

use scmflow::gap::lab::LabData;
use std::path::Path;

fn parse(text: &str) -> Result<LabData, String> {
    LabData::parse(Path::new("lab.toml"), text).map_err(|e| e.to_string())
}

const ONE: &str = r#"
[[test]]
id = "a"
scenario = "pipe-3"
[test.measured]
spread_mm = { value = 317.5, sigma = 15.9 }
"#;

#[test]
fn the_table2_example_loads_with_descriptors() {
    let p = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/lab/paper-table2.toml"
    );
    let lab = LabData::load(Path::new(p)).unwrap();
    assert_eq!(lab.tests.len(), 5);
    assert_eq!(lab.tests.iter().filter(|t| t.calibration).count(), 1);
    let p2 = lab.tests.iter().find(|t| t.id == "pipe_2").unwrap();
    assert!((p2.descriptors.height_m - 0.6).abs() < 1e-12);
    assert!((p2.descriptors.aspect - 0.6 / 0.107).abs() < 1e-9);
    assert_eq!(p2.measured["spread_mm"].value, 806.0);
    assert!(parse(ONE).is_ok());
}

#[test]
fn bad_lab_files_are_refused_with_the_test_and_field() {
    let cases: &[(&str, &[&str])] = &[
        ("name = 'x'\n", &["no [[test]]"]),
        (
            &ONE.replace("sigma = 15.9", "sigma = 0.0"),
            &["`a`", "sigma", "> 0"],
        ),
        (
            &ONE.replace("sigma = 15.9", "sigma = -2.0"),
            &["sigma", "-2"],
        ),
        (
            &ONE.replace(
                "spread_mm = { value = 317.5, sigma = 15.9 }",
                "spread_mm = { value = 317.5 }",
            ),
            &["sigma"],
        ),
        (
            &ONE.replace("scenario = \"pipe-3\"", "scenario = \"no-such-test\""),
            &["`a`", "no-such-test"],
        ),
        (&ONE.replace("spread_mm =", "slump_mm ="), &["slump_mm"]),
        (
            &ONE.replace("spread_mm =", "funnel_time_s ="),
            &["funnel_time_s", "spread test"],
        ),
        (&ONE.replace("id = \"a\"\n", ""), &["id"]),
        (
            &ONE.replace(
                "[test.measured]\nspread_mm = { value = 317.5, sigma = 15.9 }\n",
                "",
            ),
            &["`a`", "no [test.measured]"],
        ),
        (&format!("{ONE}{ONE}"), &["twice"]),
        (
            &format!("{ONE}[[test.series]]\nquantity = \"spread_mm\"\nt_s = [0.1, 0.2]\nvalue = [100.0, 200.0]\nsigma = [5.0]\n"),
            &["`a`", "series 0", "1 sigmas for 2 values"],
        ),
        (
            &format!("{ONE}[[test.series]]\nquantity = \"spread_mm\"\nt_s = [0.1, 0.2]\nvalue = [100.0, 200.0]\nsigma = [5.0, -1.0]\n"),
            &["`a`", "series 0", "sigma must be > 0", "-1"],
        ),
        (
            &ONE.replace("[[test]]", "[[test]]\ncalibration = false"),
            &["calibration"],
        ),
        (
            &ONE.replace("[[test]]", "[[test]]\nset = [\"h=3\"]"),
            &["`a`", "h=3"],
        ),
        // Issue 17: a negative spread, and 1e300 ± 1e-300 (once z = -inf in the report).
        (
            &ONE.replace("value = 317.5", "value = -317.5"),
            &["`a`", "measured.spread_mm.value", "-317.5"],
        ),
        (
            &ONE.replace("value = 317.5, sigma = 15.9", "value = 1e300, sigma = 1e-300"),
            &["`a`", "measured.spread_mm.value", "1e300"],
        ),
        (
            &ONE.replace("sigma = 15.9", "sigma = 1e-300"),
            &["`a`", "sigma", "1e-300"],
        ),
    ];
    for (text, needles) in cases {
        let e = parse(text).expect_err(text);
        for n in *needles {
            assert!(e.contains(n), "`{e}` lacks `{n}`");
        }
    }
}

#[test]
fn a_test_the_engine_cannot_build_is_reported_before_running() {
    // A 4 mm pipe holds no 5 mm element.
    let text = ONE.replace(
        "scenario = \"pipe-3\"",
        "scenario = \"pipe-3\"\nset = [\"apparatus.bottom_diameter=0.004\", \"apparatus.top_diameter=0.004\", \"apparatus.height=0.004\"]",
    );
    match parse(&text) {
        Err(e) => assert!(e.contains("`a`"), "{e}"),
        Ok(lab) => {
            let e = lab.check_buildable().unwrap_err().to_string();
            assert!(e.contains("`a`") && e.contains("cannot be built"), "{e}");
        }
    }
}

/// `scmflow gap` on two small tests with f_s given: the report names where the gap lies and
/// says plainly that the candidate stage is not evaluated; bad data is a one-line error.
#[test]
fn gap_reports_residuals_and_refuses_bad_data() {
    let dir = std::env::temp_dir().join(format!("scmflow-gap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let small = "\"effects.plastic_viscosity=0\", \"apparatus.bottom_diameter=0.05\", \"apparatus.top_diameter=0.05\", \"apparatus.plate_size=0.5\", \"procedure.settle_time=0.05\", \"procedure.lift_speed=0.5\", \"procedure.max_time=0.6\"";
    let text = format!(
        "name = \"small\"\n[[test]]\nid = \"short\"\nscenario = \"pipe-3\"\nset = [{small}, \"apparatus.height=0.05\"]\n[test.measured]\nspread_mm = {{ value = 150.0, sigma = 7.5 }}\n\
         [[test.series]]\nquantity = \"spread_mm\"\nt_s = [0.02, 0.3, 5.0]\nvalue = [60.0, 120.0, 150.0]\nsigma = [5.0, 6.0, 7.5]\n\
         [[test]]\nid = \"tall\"\nscenario = \"pipe-3\"\ncalibration = false\nset = [{small}, \"apparatus.height=0.08\"]\n[test.measured]\nspread_mm = {{ value = 170.0, sigma = 8.5 }}\n"
    );
    let data = dir.join("lab.toml");
    std::fs::write(&data, text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_scmflow"))
        .args([
            "gap",
            data.to_str().unwrap(),
            "--f-s",
            "80",
            "--json",
            "--runs",
        ])
        .arg(dir.join("runs"))
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let res = v["where"]["residuals"].as_array().unwrap();
    // Two end values and the short test's three series points, told apart by flow phase: at
    // 0.02 s the mould is still being lifted, 5 s is after the end of the 0.6 s run.
    assert_eq!(res.len(), 5);
    let phase = |t: f64| {
        res.iter()
            .find(|r| r["t_s"].as_f64() == Some(t))
            .map(|r| r["phase"].as_str().unwrap().to_string())
    };
    assert_eq!(phase(0.02).as_deref(), Some("release"));
    assert_eq!(phase(5.0).as_deref(), Some("at_rest"));
    assert!(matches!(phase(0.3).as_deref(), Some("flow" | "at_rest")));
    // After the end the series is the final spread.
    let end = |id: &str, t: Option<f64>| {
        res.iter()
            .find(|r| r["test"] == id && r["t_s"].as_f64() == t)
            .unwrap()["simulated"]
            .as_f64()
            .unwrap()
    };
    assert!((end("short", Some(5.0)) - end("short", None)).abs() < 0.06);
    let phases = v["where"]["phases"].as_array().unwrap();
    assert_eq!(
        phases.iter().map(|p| p["n"].as_u64().unwrap()).sum::<u64>(),
        5
    );
    for r in res {
        let z = r["z"].as_f64().unwrap();
        let want = (r["simulated"].as_f64().unwrap() - r["measured"].as_f64().unwrap())
            / r["sigma"].as_f64().unwrap();
        assert!((z - want).abs() < 1e-9);
    }
    assert!(v["verdict"].as_str().unwrap().contains("not evaluated"));
    let md = std::fs::read_to_string(dir.join("out/report.md")).unwrap();
    assert!(
        md.contains("| tall |") && md.contains("By flow phase"),
        "{md}"
    );
    assert!(dir.join("out/residuals-series.svg").exists());
    // The residual table's header has as many columns as its rows.
    let cols = |l: &str| l.matches('|').count();
    let header = md
        .lines()
        .find(|l| l.starts_with("| test | quantity |"))
        .unwrap();
    let row = md.lines().find(|l| l.starts_with("| tall |")).unwrap();
    assert_eq!(cols(header), cols(row), "{header}\n{row}");
    // Bad data.
    std::fs::write(&data, "[[test]]\nid = \"x\"\nscenario = \"pipe-3\"\n[test.measured]\nspread_mm = { value = 1.0, sigma = 0.0 }\n").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_scmflow"))
        .args(["gap", data.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("sigma") && err.contains("`x`"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}
