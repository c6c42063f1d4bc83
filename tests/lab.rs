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
            &ONE.replace("[[test]]", "[[test]]\ncalibration = false"),
            &["calibration"],
        ),
        (
            &ONE.replace("[[test]]", "[[test]]\nset = [\"h=3\"]"),
            &["`a`", "h=3"],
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
