//! The reproduction's report: `reproduction.md`, `reproduction.json` and the figures, from
//! whatever has been run.

use super::{gamma, ReproduceError};
use crate::calibrate::validation::{Predicted, Validation, TABLE2};
use crate::report::svg::{Chart, Series};
use crate::study::Cached;
use serde_json::json;
use std::fmt::Write as _;

/// Write one file of the report in `out`.
fn put(
    out: &std::path::Path,
    path: std::path::PathBuf,
    contents: impl AsRef<[u8]>,
) -> Result<(), ReproduceError> {
    std::fs::write(&path, contents).map_err(|source| ReproduceError::Write {
        dir: out.to_path_buf(),
        source,
    })
}

fn test_row(c: &Cached, test: &str) -> serde_json::Value {
    let table = TABLE2.iter().find(|(t, _, _)| *t == test);
    let o = c.outcome.as_ref();
    let mut v = json!({
        "test": test,
        "elements": o.map(|o| o.elements),
        "steps": o.map(|o| o.steps),
        "wall_time_s": o.map(|o| o.wall_time_s),
        "f_s_pa": o.map(|o| o.f_s),
        "h": o.map(|o| o.h),
        "end_reason": o.map(|o| o.end_reason),
        "max_overlap_ratio": o.map(|o| o.max_overlap_ratio),
        "error": c.error,
    });
    if let Some([d1, d2]) = o.and_then(|o| o.spread_mm) {
        v["spread_mm"] = json!([d1, d2]);
        v["gamma_m"] = json!(o.and_then(|o| o.gamma_m));
        if let Some((_, meas, paper)) = table {
            let d = (d1 * d2).sqrt();
            v["measured_mm"] = json!(meas);
            v["paper_simulated_mm"] = json!(paper);
            v["ratio_to_measured"] = json!(d / meas);
        }
    }
    if test == "mortar-funnel" {
        v["funnel_time_s"] = json!(o.and_then(|o| o.funnel_time_s));
        v["r_m"] = json!(o.and_then(|o| o.r_m));
        v["jammed"] = json!(o.and_then(|o| o.jammed));
    }
    v
}

#[allow(clippy::too_many_arguments)]
/// Write the report to `out` (the runs were cached in `runs`); returns reproduction.json's
/// content.
pub fn write(
    out: &std::path::Path,
    runs: &std::path::Path,
    paper: &[Cached],
    calibrated: Option<super::ConeCalibration>,
    trials: &[(f64, f64)],
    predicted: &[Cached],
    studies: &serde_json::Map<String, serde_json::Value>,
    validation: Option<&(Validation, f64)>,
) -> Result<serde_json::Value, ReproduceError> {
    let names: Vec<&str> = TABLE2
        .iter()
        .map(|t| t.0)
        .chain(["mortar-funnel"])
        .collect();
    let tests: Vec<serde_json::Value> = paper
        .iter()
        .zip(&names)
        .map(|(c, t)| test_row(c, t))
        .collect();
    let pred: Vec<serde_json::Value> = predicted
        .iter()
        .zip(&names)
        .map(|(c, t)| test_row(c, t))
        .collect();
    let fig11 = |p: &Predicted| {
        let c = &p.calibration;
        json!({
            "rm_assumed": p.rm,
            "target_spread_mm": 246.0,
            "target_funnel_time_s": 10.0 / p.rm,
            "f_s_pa": c.f_s,
            "h": p.h,
            "plastic_viscosity_pa_s": p.plastic_viscosity_pa_s,
            "calibrated_parameter": c.second_name,
            "gamma_m": c.gamma_m,
            "funnel_time_s": c.funnel_time,
            "trials": c.trials,
            "rounds": c.rounds,
            "wall_time_s": p.wall_time_s,
        })
    };
    let solved = match &calibrated {
        Some(super::ConeCalibration::Solved {
            f_s,
            gamma_m,
            scatter,
        }) => Some((*f_s, *gamma_m, *scatter)),
        _ => None,
    };
    let report = json!({
        "parameters": {"f_s_pa": 10.0, "h": 0.5},
        "calibration": validation.and_then(|(v, _)| v.headline.as_ref().map(fig11)),
        "validation": validation.and_then(|(v, _)| v.headline.as_ref().map(|h| &h.rows)),
        "validation_sensitivity": validation.map(|(v, _)| v.sensitivity.iter().map(|p| json!({
            "calibration": fig11(p),
            "rows": p.rows,
        })).collect::<Vec<_>>()),
        "validation_failed": validation.map(|(v, _)| &v.failed),
        "validation_wall_time_s": validation.map(|(_, w)| w),
        "tests": tests,
        "cone_only_calibration": {
            "target_spread_mm": 246.0,
            "f_s_pa": solved.map(|c| c.0),
            "gamma_m": solved.map(|c| c.1),
            "gamma_m_scatter": solved.and_then(|c| c.2),
            "error": match &calibrated {
                Some(super::ConeCalibration::Failed(e)) => Some(e.as_str()),
                _ => None,
            },
            "trials": trials.iter().map(|(f, g)| json!({"f_s_pa": f, "gamma_m": g})).collect::<Vec<_>>(),
            "predicted": pred,
        },
        "studies": studies,
    });
    std::fs::create_dir_all(out).map_err(|source| ReproduceError::Write {
        dir: out.to_path_buf(),
        source,
    })?;
    put(
        out,
        out.join("reproduction.json"),
        serde_json::to_string_pretty(&report).expect("a JSON value serialises"),
    )?;

    // Fig. 14 equivalent: simulated against measured spread.
    let mut series = vec![Series {
        label: "paper's DEM".into(),
        points: TABLE2.iter().map(|(_, m, p)| (*m, *p)).collect(),
        markers: true,
    }];
    let ours = |rows: &[serde_json::Value]| -> Vec<(f64, f64)> {
        rows.iter()
            .filter_map(|r| {
                let m = r.get("measured_mm")?.as_f64()?;
                let s = r.get("spread_mm")?.as_array()?;
                Some((m, (s[0].as_f64()? * s[1].as_f64()?).sqrt()))
            })
            .collect()
    };
    series.push(Series {
        label: "scmflow, f_s = 10 Pa".into(),
        points: ours(report["tests"].as_array().expect("array")),
        markers: true,
    });
    if let Some((fs, _, _)) = solved {
        series.push(Series {
            label: format!("scmflow, f_s = {fs:.1} Pa"),
            points: ours(
                report["cone_only_calibration"]["predicted"]
                    .as_array()
                    .expect("array"),
            ),
            markers: true,
        });
    }
    if let Some(h) = validation.and_then(|(v, _)| v.headline.as_ref()) {
        let c = &h.calibration;
        series.push(Series {
            label: format!(
                "scmflow Fig. 11, f_s = {:.1} Pa, {} = {:.1}",
                c.f_s, c.second_name, c.second
            ),
            points: h
                .rows
                .iter()
                .filter_map(|r| Some((r.measured_mm, r.mean_diameter_mm?)))
                .collect(),
            markers: true,
        });
        series.push(Series {
            label: "Roussel-Coussot continuum".into(),
            points: h
                .rows
                .iter()
                .filter_map(|r| Some((r.measured_mm, r.continuum_mm?)))
                .collect(),
            markers: true,
        });
    }
    series.push(Series {
        label: "measured (1:1)".into(),
        points: vec![(200.0, 200.0), (850.0, 850.0)],
        markers: false,
    });
    series.push(Series {
        label: "+5 %".into(),
        points: vec![(200.0, 210.0), (850.0, 892.5)],
        markers: false,
    });
    series.push(Series {
        label: "-5 %".into(),
        points: vec![(200.0, 190.0), (850.0, 807.5)],
        markers: false,
    });
    let fig = Chart {
        title: "Table 2 / Fig. 14: simulated against measured spread".into(),
        x_label: "measured spread [mm]".into(),
        y_label: "simulated spread √(d1·d2) [mm]".into(),
        series,
        boxes: vec![],
        y_from_zero: false,
    };
    put(out, out.join("reproduction-fig14.svg"), fig.to_svg())?;
    write_trend_figures(out, studies)?;
    put(
        out,
        out.join("reproduction.md"),
        markdown(&report, runs, studies),
    )?;
    Ok(report)
}

/// Cone runs (f_s, Γm) and funnel runs (f_s, Rm) of one h.
type TrendPair = (Vec<(f64, f64)>, Vec<(f64, f64)>);

fn write_trend_figures(
    out: &std::path::Path,
    studies: &serde_json::Map<String, serde_json::Value>,
) -> Result<(), ReproduceError> {
    let mut by_h: std::collections::BTreeMap<String, TrendPair> = Default::default();
    for (k, v) in studies {
        let Some(rest) = k.strip_prefix("trend-") else {
            continue;
        };
        let parts: Vec<&str> = rest.split('-').collect();
        if parts.len() != 5 {
            continue;
        }
        let (kind, f, h) = (
            parts[0],
            parts[2].parse::<f64>().unwrap_or(f64::NAN),
            parts[4].to_string(),
        );
        let e = by_h.entry(h).or_default();
        if kind == "cone" {
            if let Some(g) = v.get("gamma_m").and_then(|x| x.as_f64()) {
                e.0.push((f, g));
            }
        } else if let Some(r) = v.get("r_m").and_then(|x| x.as_f64()) {
            e.1.push((f, r));
        }
    }
    if by_h.is_empty() {
        return Ok(());
    }
    let mk = |title: &str, y: &str, pick: &dyn Fn(&TrendPair) -> Vec<(f64, f64)>| Chart {
        title: title.into(),
        x_label: "f_s [Pa]".into(),
        y_label: y.into(),
        series: by_h
            .iter()
            .map(|(h, v)| {
                let mut p = pick(v);
                p.sort_by(|a, b| a.0.total_cmp(&b.0));
                Series {
                    label: format!("h = {h}"),
                    points: p,
                    markers: false,
                }
            })
            .collect(),
        boxes: vec![],
        y_from_zero: true,
    };
    put(
        out,
        out.join("reproduction-fig9.svg"),
        mk("Fig. 9: Γm against f_s", "Γm", &|v| v.0.clone()).to_svg(),
    )?;
    put(
        out,
        out.join("reproduction-fig10.svg"),
        mk("Fig. 10: Rm against f_s", "Rm", &|v| v.1.clone()).to_svg(),
    )?;
    Ok(())
}

/// "d1 × d2" of a `spread_mm` array, rounded to mm.
fn spread_text(v: &serde_json::Value) -> Option<String> {
    let a = v.as_array()?;
    Some(format!(
        "{:.0} × {:.0}",
        a.first()?.as_f64().unwrap_or(0.0),
        a.get(1)?.as_f64().unwrap_or(0.0)
    ))
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map(|x| format!("{x:.digits$}"))
        .unwrap_or_else(|| "—".into())
}

/// The headline: the Fig. 11 calibration and the pipes predicted from it, with the
/// continuum and the paper's DEM beside them, and the sensitivity to the assumed Rm.
/// The sensitivity table: every calibration that held, by Rm (the headline's among them).
fn sensitivity(s: &mut String, report: &serde_json::Value) {
    let sens = report["validation_sensitivity"].as_array();
    if sens.is_some_and(|v| !v.is_empty()) {
        let _ = writeln!(
            s,
            "\nSensitivity to the assumed Rm (each a full Fig. 11 calibration and Table 2):\n\n\
             | Rm | f_s [Pa] | η_p [Pa·s] | h | cone [mm] | pipe-1 [mm] | pipe-2 [mm] | pipe-3 [mm] | pipe-4 [mm] |\n|---|---|---|---|---|---|---|---|---|"
        );
        let cal = &report["calibration"];
        let mut all: Vec<(&serde_json::Value, &serde_json::Value)> = Vec::new();
        if !cal.is_null() {
            all.push((cal, &report["validation"]));
        }
        for p in sens.into_iter().flatten() {
            all.push((&p["calibration"], &p["rows"]));
        }
        all.sort_by(|a, b| {
            let (x, y) = (a.0["rm_assumed"].as_f64(), b.0["rm_assumed"].as_f64());
            x.partial_cmp(&y).unwrap_or(std::cmp::Ordering::Equal)
        });
        for (c, rows) in all {
            let d = |k: usize| {
                let r = &rows[k];
                match (r["mean_diameter_mm"].as_f64(), r["measured_mm"].as_f64()) {
                    (Some(v), Some(m)) => format!("{v:.0} ({:+.1} %)", 100.0 * (v / m - 1.0)),
                    _ => "—".into(),
                }
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                fmt_opt(c["rm_assumed"].as_f64(), 2),
                fmt_opt(c["f_s_pa"].as_f64(), 2),
                fmt_opt(c["plastic_viscosity_pa_s"].as_f64(), 2),
                fmt_opt(c["h"].as_f64(), 2),
                d(0),
                d(1),
                d(2),
                d(3),
                d(4)
            );
        }
        // The reference: Roussel & Coussot's spreading limit calibrated on the same cone.
        let c = |t: &str| {
            let m = crate::calibrate::validation::TABLE2
                .iter()
                .find(|(n, _, _)| *n == t)
                .map(|x| x.1);
            match (crate::calibrate::validation::continuum_mm(t), m) {
                (Some(v), Some(m)) => format!("{v:.0} ({:+.1} %)", 100.0 * (v / m - 1.0)),
                _ => "—".into(),
            }
        };
        let _ = writeln!(
            s,
            "| continuum (Roussel–Coussot) | — | — | — | {} | {} | {} | {} | {} |\n",
            c("mortar-cone"),
            c("pipe-1"),
            c("pipe-2"),
            c("pipe-3"),
            c("pipe-4")
        );
    }
}

fn headline(s: &mut String, report: &serde_json::Value) {
    let cal = &report["calibration"];
    if cal.is_null() {
        if report["validation_failed"].is_array() {
            let _ = writeln!(
                s,
                "## 0. The paper's Fig. 11 procedure, end to end (headline)\n"
            );
            for f in report["validation_failed"].as_array().into_iter().flatten() {
                let _ = writeln!(
                    s,
                    "Rm = {}: the calibration failed: {}\n",
                    f[0],
                    f[1].as_str().unwrap_or("")
                );
            }
            sensitivity(s, report);
        }
        return;
    }
    let _ = writeln!(
        s,
        "## 0. The paper's Fig. 11 procedure, end to end (headline)\n\n\
         f_s calibrated on the measured cone (246 mm), {} on the funnel. Table 2 has no funnel time: \
         **assumed Rm = 1** (t = 10 s, the middle of Okamura's self-compacting box 0.75–1.25); the \
         sensitivity to Rm = 0.75 and 1.25 follows the table. Continuum: Roussel & Coussot's \
         spreading limit calibrated on the same cone (d ∝ V^(2/5)).\n",
        cal["calibrated_parameter"].as_str().unwrap_or("?")
    );
    let _ = writeln!(
        s,
        "Calibrated: f_s = {} Pa, h = {}, η_p = {} Pa·s; cone Γm = {} (target {:.2}), funnel t = {} s, after {} trials; \
         calibration and Table 2 took {} s of wall time.\n",
        fmt_opt(cal["f_s_pa"].as_f64(), 3),
        fmt_opt(cal["h"].as_f64(), 3),
        fmt_opt(cal["plastic_viscosity_pa_s"].as_f64(), 3),
        fmt_opt(cal["gamma_m"].as_f64(), 3),
        gamma(246.0),
        fmt_opt(cal["funnel_time_s"].as_f64(), 2),
        cal["trials"].as_array().map_or(0, |t| t.len()),
        fmt_opt(report["validation_wall_time_s"].as_f64(), 0),
    );
    let _ = writeln!(
        s,
        "| test | measured [mm] | scmflow d1 × d2 [mm] | scmflow √(d1 d2) [mm] | error | continuum [mm] | continuum error | paper's DEM [mm] | paper's error | wall time [s] |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for r in report["validation"].as_array().into_iter().flatten() {
        let m = r["measured_mm"].as_f64().unwrap_or(f64::NAN);
        let pct =
            |v: Option<f64>| v.map_or("—".into(), |v| format!("{:+.1} %", 100.0 * (v / m - 1.0)));
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r["test"].as_str().unwrap_or(""),
            fmt_opt(Some(m), 1),
            spread_text(&r["spread_mm"]).unwrap_or_else(|| r["run_error"]
                .as_str()
                .map(|e| format!("failed: {e}"))
                .unwrap_or("—".into())),
            fmt_opt(r["mean_diameter_mm"].as_f64(), 0),
            pct(r["mean_diameter_mm"].as_f64()),
            fmt_opt(r["continuum_mm"].as_f64(), 0),
            if r["test"] == "mortar-cone" {
                "(calibrated)".to_string()
            } else {
                pct(r["continuum_mm"].as_f64())
            },
            fmt_opt(r["paper_dem_mm"].as_f64(), 0),
            pct(r["paper_dem_mm"].as_f64()),
            fmt_opt(r["wall_time_s"].as_f64(), 0),
        );
    }
    sensitivity(s, report);
    for f in report["validation_failed"].as_array().into_iter().flatten() {
        let _ = writeln!(
            s,
            "\nRm = {}: calibration failed: {}",
            f[0],
            f[1].as_str().unwrap_or("")
        );
    }
    let _ = writeln!(s);
}

fn markdown(
    report: &serde_json::Value,
    runs: &std::path::Path,
    studies: &serde_json::Map<String, serde_json::Value>,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Reproduction of the paper's Table 2\n");
    let _ = writeln!(
        s,
        "Generated by `scmflow reproduce{}` from the runs cached in `{}/`. Quarter-symmetry models (the paper's choice); \
         default readings (see `docs/ARCHITECTURE.md`). Measurement repeatability of a spread is about 5 % (1σ).\n",
        if studies.is_empty() { "" } else { " --studies" },
        runs.display()
    );
    let table = |s: &mut String, rows: &serde_json::Value| {
        let _ = writeln!(s, "| test | measured [mm] | paper's DEM [mm] | scmflow d1 × d2 [mm] | √(d1 d2) / measured | Γm | elements | steps | wall time [s] | end |");
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
        for r in rows.as_array().into_iter().flatten() {
            if r["test"] == "mortar-funnel" {
                continue;
            }
            let sp = spread_text(&r["spread_mm"]);
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                r["test"].as_str().unwrap_or(""),
                fmt_opt(r["measured_mm"].as_f64(), 1),
                fmt_opt(r["paper_simulated_mm"].as_f64(), 0),
                sp.unwrap_or_else(|| r["error"]
                    .as_str()
                    .map(|e| format!("failed: {e}"))
                    .unwrap_or("—".into())),
                fmt_opt(r["ratio_to_measured"].as_f64(), 3),
                fmt_opt(r["gamma_m"].as_f64(), 2),
                r["elements"],
                r["steps"],
                fmt_opt(r["wall_time_s"].as_f64(), 0),
                r["end_reason"].as_str().unwrap_or(""),
            );
        }
        for r in rows.as_array().into_iter().flatten() {
            if r["test"] == "mortar-funnel" {
                let _ = writeln!(
                    s,
                    "\nMortar funnel: t = {} s, Rm = {}, jammed: {}, {} elements, {} steps, {} s wall time.",
                    fmt_opt(r["funnel_time_s"].as_f64(), 2),
                    fmt_opt(r["r_m"].as_f64(), 3),
                    r["jammed"],
                    r["elements"],
                    r["steps"],
                    fmt_opt(r["wall_time_s"].as_f64(), 0)
                );
            }
        }
    };
    headline(&mut s, report);
    let _ = writeln!(s, "## 1. The paper's parameters: f_s = 10 Pa, h = 0.5\n");
    table(&mut s, &report["tests"]);
    let cal = &report["cone_only_calibration"];
    let _ = writeln!(
        s,
        "\n## 2. The paper's validation: f_s calibrated on the mortar cone alone (h = 0.5)\n"
    );
    match cal["f_s_pa"].as_f64() {
        Some(fs) => {
            let _ = writeln!(
                s,
                "Target: the measured mortar-cone spread 246 mm (Γm = {:.2}). Result: f_s = {fs:.2} Pa (Γm = {:.2}) after {} trial runs:\n",
                gamma(246.0),
                cal["gamma_m"].as_f64().unwrap_or(f64::NAN),
                cal["trials"].as_array().map(|a| a.len()).unwrap_or(0)
            );
            if let Some(sd) = cal["gamma_m_scatter"].as_f64() {
                let _ = writeln!(
                    s,
                    "The cone's Γm scatters by {sd:.2} (RMS) from run to run near the target, more than the tolerance \
                     (the Γm of a 1 % spread error): the search stopped when its bracket was narrower than {:.1} % of f_s, \
                     and f_s is where the trend through the trials within ×1.25 of it meets the target (the last trial is the run there).\n",
                    100.0 * crate::calibrate::X_RESOLUTION
                );
            }
            let _ = writeln!(s, "| f_s [Pa] | Γm |\n|---|---|");
            for t in cal["trials"].as_array().into_iter().flatten() {
                let _ = writeln!(
                    s,
                    "| {:.3} | {:.3} |",
                    t["f_s_pa"].as_f64().unwrap_or(0.0),
                    t["gamma_m"].as_f64().unwrap_or(0.0)
                );
            }
            let _ = writeln!(
                s,
                "\nThe four pipe cones (and the funnel) predicted with this f_s:\n"
            );
            table(&mut s, &cal["predicted"]);
        }
        None => {
            let _ = writeln!(
                s,
                "{} (see the trials in `reproduction.json`).",
                match cal["error"].as_str() {
                    Some(e) => format!("No f_s: {e}"),
                    None => "Not run".to_string(),
                }
            );
        }
    }
    let _ = writeln!(s, "\n![Fig. 14 equivalent](reproduction-fig14.svg)\n");
    if !studies.is_empty() {
        let _ = writeln!(s, "## 3. Studies\n");
        let _ = writeln!(s, "| run | f_s [Pa] | h | d1 × d2 [mm] | Γm | funnel t [s] | Rm | max overlap / r | end |\n|---|---|---|---|---|---|---|---|---|");
        for (k, v) in studies {
            if k.ends_with("-error") {
                let _ = writeln!(
                    s,
                    "| {k} | | | failed: {} | | | | | |",
                    v.as_str().unwrap_or("")
                );
                continue;
            }
            if v.is_null() {
                continue;
            }
            let sp = spread_text(&v["spread_mm"]);
            let _ = writeln!(
                s,
                "| {k} | {} | {} | {} | {} | {} | {} | {} | {} |",
                fmt_opt(v["f_s"].as_f64(), 2),
                fmt_opt(v["h"].as_f64(), 2),
                sp.unwrap_or_else(|| "—".into()),
                fmt_opt(v["gamma_m"].as_f64(), 2),
                fmt_opt(v["funnel_time_s"].as_f64(), 2),
                fmt_opt(v["r_m"].as_f64(), 3),
                fmt_opt(v["max_overlap_ratio"].as_f64(), 4),
                v["end_reason"].as_str().unwrap_or("")
            );
        }
        let _ = writeln!(
            s,
            "\n![Fig. 9](reproduction-fig9.svg)\n\n![Fig. 10](reproduction-fig10.svg)\n"
        );
    }
    s.push_str(INTERPRETATION_MARKER);
    s
}

/// Hand-written interpretation is kept in `docs/reproduction-notes.md`; the generated file
/// links to it so a regeneration never overwrites the analysis.
const INTERPRETATION_MARKER: &str =
    "\nThe interpretation of these numbers — which reading of each ambiguity reproduces the paper, and why — is in \
     [reproduction-notes.md](reproduction-notes.md).\n";
