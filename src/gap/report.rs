//! The diagnosis's report: `report.json` (every stage's numbers), `report.md` (the tables a
//! reader wants) and the charts (`residuals.svg`, `residuals-series.svg` when the data has
//! series, `before-after.svg` when the which stage ran).

use super::pipeline::Diagnosis;
use super::residuals::Residual;
use super::which::Which;
use super::GapError;
use crate::report::svg::{Chart, Series};
use std::path::Path;

/// The JSON report.
pub fn json(d: &Diagnosis) -> serde_json::Value {
    let which = &d.which;
    serde_json::json!({
        "data": d.data, "f_s_pa": d.f_s, "h": d.h, "calibration_trials": d.calibration_trials,
        "where": {"residuals": d.residuals, "phases": d.phases, "correlations": d.correlations, "rms_z_withheld": d.rms_z_withheld},
        "fidelity": d.fidelity.name(), "sets": d.sets,
        "candidates": which.as_ref().map(|w| {
            let mut c = serde_json::json!({
                "base": w.base, "candidates": w.candidates, "model_noise": w.model_noise,
                "sigma_effective": w.sigma_effective, "f_s_grid": w.f_s_grid, "dem_runs": w.dem_runs,
                "quantities": w.quantities, "method": w.method,
            });
            if !w.notes.is_empty() {
                c["notes"] = serde_json::json!(w.notes);
            }
            c
        }),
        "verdict": which.as_ref().map_or(d.skipped.clone().unwrap_or_default(), |w| w.verdict_text.clone()),
        "verdict_effect": which.as_ref().and_then(|w| w.verdict.clone()),
        "verdict_explains_gap": which.as_ref().map(|w| w.explains),
        "before": which.as_ref().map(|w| w.tests.iter().zip(&w.before).map(|(t, z)| serde_json::json!({"test": t, "z": z})).collect::<Vec<_>>()),
        "after": which.as_ref().map(|w| w.tests.iter().zip(&w.after).map(|(t, z)| serde_json::json!({"test": t, "z": z})).collect::<Vec<_>>()),
    })
}

/// Write `report.json`, `report.md` and the charts into `dir`.
pub fn write(d: &Diagnosis, dir: &Path) -> Result<(), GapError> {
    let io = GapError::io(dir);
    std::fs::create_dir_all(dir).map_err(io)?;
    let put = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(GapError::io(&p))
    };
    put(
        "report.json",
        serde_json::to_string_pretty(&json(d)).expect("a report serialises"),
    )?;
    let (res, f_s) = (&d.residuals, d.f_s);
    let finals: Vec<&Residual> = res.iter().filter(|r| r.phase == "final").collect();
    let chart = Chart {
        title: format!("Residuals of the base model (f_s = {f_s:.1} Pa)"),
        x_label: "test (in file order)".into(),
        y_label: "(simulated - measured) / sigma".into(),
        series: vec![
            Series {
                label: "calibration".into(),
                points: finals
                    .iter()
                    .enumerate()
                    .filter(|(_, r)| r.calibration)
                    .map(|(k, r)| (k as f64 + 1.0, r.z))
                    .collect(),
                markers: true,
            },
            Series {
                label: "withheld".into(),
                points: finals
                    .iter()
                    .enumerate()
                    .filter(|(_, r)| !r.calibration)
                    .map(|(k, r)| (k as f64 + 1.0, r.z))
                    .collect(),
                markers: true,
            },
        ],
        ..Default::default()
    };
    put("residuals.svg", chart.to_svg())?;
    let series_chart = series_chart(res, f_s);
    if let Some(c) = &series_chart {
        put("residuals-series.svg", c.to_svg())?;
    }
    let mut md = format!(
        "# Gap report: {}\n\n{}\n\n![residuals](residuals.svg)\n\n| test | quantity | t after release [s] | phase | measured | sigma | simulated | z | relative |\n|---|---|---|---|---|---|---|---|---|\n",
        d.lab_name,
        base_line(
            f_s,
            d.h,
            !d.calibration_trials.is_empty(),
            &d.calibration_tests
        )
    );
    for r in res {
        md.push_str(&format!(
            "| {}{} | {} | {} | {} | {:.1} | {:.1} | {:.1} | {:+.1} | {:+.1} % |\n",
            r.test,
            if r.calibration { " (cal.)" } else { "" },
            r.quantity,
            r.t_s.map_or("end".to_string(), |t| format!("{t:.2}")),
            r.phase,
            r.measured,
            r.sigma,
            r.simulated,
            r.z,
            100.0 * r.relative
        ));
    }
    if series_chart.is_some() {
        md.push_str("\nBy flow phase (series points: `release` while the mould is lifted or the gate opens in the simulation, `flow` until the simulated test ends, `at_rest` after; `final` = end values):\n\n![series residuals](residuals-series.svg)\n\n| test | quantity | phase | n | mean z | RMS z |\n|---|---|---|---|---|---|\n");
        for p in &d.phases {
            md.push_str(&format!(
                "| {} | {} | {} | {} | {:+.1} | {:.1} |\n",
                p.test, p.quantity, p.phase, p.n, p.mean_z, p.rms_z
            ));
        }
    }
    md.push_str("\nCorrelation of the spread residuals (z) with the tests' descriptors:\n\n| descriptor | Pearson r |\n|---|---|\n");
    for c in &d.correlations {
        md.push_str(&format!("| {} | {:+.2} |\n", c.descriptor, c.r));
    }
    md.push_str(&format!(
        "\nRMS residual of the withheld tests: {:.1} sigma.\n",
        d.rms_z_withheld
    ));
    match &d.which {
        None => md.push_str(&format!(
            "\nWhich effect, how far: {}.\n",
            d.skipped.as_deref().unwrap_or("not evaluated")
        )),
        Some(w) => {
            md.push_str(&which_markdown(w));
            put("before-after.svg", before_after_chart(w).to_svg())?;
        }
    }
    put("report.md", md)?;
    Ok(())
}

/// Residuals of the series points against time, one line per test and quantity; None when the
/// data has no series (or the runs no history).
pub fn series_chart(res: &[Residual], f_s: f64) -> Option<Chart> {
    let mut series: Vec<Series> = Vec::new();
    for r in res.iter().filter(|r| r.t_s.is_some()) {
        // The test alone for a spread (the common case; the legend stays short).
        let label = if r.quantity == "spread_mm" {
            r.test.clone()
        } else {
            format!("{} {}", r.test, r.quantity)
        };
        let k = match series.iter().position(|s| s.label == label) {
            Some(k) => k,
            None => {
                series.push(Series {
                    label,
                    points: vec![],
                    markers: true,
                });
                series.len() - 1
            }
        };
        series[k].points.push((r.t_s.unwrap_or(0.0), r.z));
    }
    (!series.is_empty()).then(|| Chart {
        title: format!("Series residuals of the base model (f_s = {f_s:.1} Pa)"),
        x_label: "time after release [s]".into(),
        y_label: "(simulated - measured) / sigma".into(),
        series,
        ..Default::default()
    })
}

fn which_markdown(w: &Which) -> String {
    let method = if w.method == "grid" {
        format!(
            "Every candidate fitted with f_s by leave-one-test-out (a test's observations left out together) on a grid of {} DEM runs (f_s {} Pa; the base row with two fills, whose scatter is the model's own noise: {} mm per observation), each observation's runs smoothed by a least-squares surface (the basis of least leave-one-run-out error). Score = Σ of the left-out z² + noise term + ln(n) per extra parameter (n observations); σ_eff = √(σ² + 1.5 σ_noise²), where a candidate's noise is the larger of the model's and its runs' scatter about its surface, and the noise term Σ ln(σ_c²/σ_eff²) is what that vagueness costs.",
            w.dem_runs,
            w.f_s_grid.iter().map(|f| format!("{f:.1}")).collect::<Vec<_>>().join(", "),
            w.model_noise.iter().map(|m| format!("{m:.1}")).collect::<Vec<_>>().join(", ")
        )
    } else {
        format!(
            "Recalibrating method ({} DEM runs): the base model and every candidate at the far end of its grid calibrated on the calibration tests (f_s = {} Pa, in that order), the other tests predicted; each candidate's parameter fitted by leave-one-test-out over the predicted tests (linear between off and its far value). Score = Σ of the left-out z² + ln(n) for the parameter; σ = the measurement's (the model's own noise is not measured by this method).",
            w.dem_runs,
            w.f_s_grid.iter().map(|f| format!("{f:.1}")).collect::<Vec<_>>().join(", ")
        )
    };
    let method = if w.notes.is_empty() {
        method
    } else {
        format!("{method}\n\nOn the way: {}.", w.notes.join("; "))
    };
    let mut md = format!(
        "\n## Which effect\n\n{method}\n\n| model | left-out Σz² | noise term | penalty | score | fit |\n|---|---|---|---|---|---|\n| base (f_s only) | {:.1} | 0 | 0 | {:.1} | f_s = {:.1} Pa |\n",
        w.base.loo_chi2, w.base.score, w.base.fit.fs
    );
    for c in &w.candidates {
        md.push_str(&format!(
            "| {} | {:.1} | {:.1} | {:.1} | {:.1} | {} = {:.4} {}, f_s = {:.1} Pa |\n",
            c.name,
            c.score.loo_chi2,
            c.score.noise_term,
            c.score.penalty,
            c.score.score,
            c.path,
            c.score.fit.theta,
            c.unit,
            c.score.fit.fs
        ));
    }
    md.push_str(&format!("\n**Verdict:** {}\n\n## How far the gap shrinks (left-out tests)\n\n![before and after](before-after.svg)\n\n| test | measured | σ_eff | left-out z before | after |\n|---|---|---|---|---|\n", w.verdict_text));
    for k in 0..w.tests.len() {
        md.push_str(&format!(
            "| {} | {:.1} | {:.1} | {:+.1} | {:+.1} |\n",
            w.tests[k], w.measured[k], w.sigma_effective[k], w.before[k], w.after[k]
        ));
    }
    md
}

fn before_after_chart(w: &Which) -> Chart {
    let pts = |z: &[f64]| -> Vec<(f64, f64)> {
        z.iter()
            .enumerate()
            .map(|(k, z)| (k as f64 + 1.0, *z))
            .collect()
    };
    Chart {
        title: format!(
            "Left-out residuals before / after ({})",
            w.verdict.as_deref().unwrap_or("no effect named")
        ),
        x_label: format!("test: {}", w.tests.join(", ")),
        y_label: "(predicted - measured) / sigma_eff".into(),
        series: vec![
            Series {
                label: "before (base)".into(),
                points: pts(&w.before),
                markers: true,
            },
            Series {
                label: "after".into(),
                points: pts(&w.after),
                markers: true,
            },
        ],
        y_from_zero: true,
        ..Default::default()
    }
}

/// The report's line on the base model: its f_s, its h, and whether f_s was calibrated on the
/// calibration tests or given (`--f-s`, where the calibration tests are only compared).
fn base_line(f_s: f64, h: f64, calibrated: bool, tests: &[String]) -> String {
    if calibrated {
        format!(
            "Base model f_s = {f_s:.4} Pa, h = {h} (calibrated on {}).",
            tests.join(", ")
        )
    } else {
        format!(
            "Base model f_s = {f_s:.4} Pa, h = {h} (given, not calibrated; the calibration tests, {}, are compared like the others).",
            tests.join(", ")
        )
    }
}

#[cfg(test)]
mod tests {
    use super::base_line;

    #[test]
    fn the_base_line_says_whether_f_s_was_calibrated_or_given() {
        let tests = ["mortar_cone".to_string(), "funnel".to_string()];
        assert_eq!(
            base_line(171.36, 0.5, true, &tests),
            "Base model f_s = 171.3600 Pa, h = 0.5 (calibrated on mortar_cone, funnel)."
        );
        let given = base_line(100.0, 0.5, false, &tests[..1]);
        assert!(given.starts_with("Base model f_s = 100.0000 Pa, h = 0.5 (given, not calibrated;"));
        assert!(given.contains("mortar_cone"), "{given}");
    }
}
