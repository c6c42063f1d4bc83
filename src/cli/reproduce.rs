//! `scmflow reproduce [--json] [--out DIR] [--studies] [--jobs N]`: the paper's Table 2.
//!
//! 1. The five Table 2 tests and the funnel with the paper's f_s = 10 Pa, h = 0.5.
//! 2. The paper's own validation: f_s calibrated (h = 0.5) on the mortar cone's measured spread
//!    alone, then the four pipe cones predicted with it.
//! 3. With `--studies`: the runs that decide the readings of the paper's ambiguities, a quarter
//!    against full comparison, a halved time step, and the f_s × h trends of Figs. 9–10.
//!
//! Every run is cached in `OUT/runs/` (resumable); `docs/reproduction.md`, `.json` and the
//! figures are written at the end from whatever has been run.

use super::progress::Log;
use clap::Args;
use scmflow::calibrate::validation::{Predicted, Validation, ValidationSpec};
use scmflow::report::svg::{Chart, Series};
use scmflow::study::{Cached, Job, Override, Runner};
use serde_json::json;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Where the report (reproduction.md, .json, figures) is written.
    #[arg(long, value_name = "DIR", default_value = "docs")]
    pub out: PathBuf,
    /// Where the runs are cached (resumable; a study's runs stay out of docs/).
    #[arg(long, value_name = "DIR", default_value = "studies/reproduction/runs")]
    pub runs: PathBuf,
    /// Also run the studies (readings, quarter vs full, dt, trends).
    #[arg(long)]
    pub studies: bool,
    /// Runs at once (default: the machine's cores); each run has one thread, and the last
    /// run of a batch also takes the cores the others left idle.
    #[arg(long, default_value_t = scmflow::study::machine_cores())]
    pub jobs: usize,
    /// Skip the calibrations (the Fig. 11 validation and the cone-only one).
    #[arg(long)]
    pub no_calibration: bool,
    /// Skip the Fig. 11 validation (f_s on the cone, η_p on the funnel at Rm = 1, 0.75, 1.25).
    #[arg(long)]
    pub no_validation: bool,
    /// Rm values of the validation's sensitivity study (each a calibration and four pipes).
    #[arg(long, value_delimiter = ',', default_value = "0.75,1.25")]
    pub sensitivity: Vec<f64>,
    /// Skip the sensitivity study (the headline at Rm = 1 only).
    #[arg(long)]
    pub no_sensitivity: bool,
    /// Accepted funnel-time error of the validation's calibration, relative (a single funnel
    /// run scatters by ≈ 3–5 % between fills).
    #[arg(long, default_value_t = 0.04)]
    pub time_tolerance: f64,
    /// Never run: every run must come from the cache (regenerate the report only).
    #[arg(long)]
    pub offline: bool,
    /// Plan instead of run, for a cluster: each batch of runs not in the cache is written to
    /// DIR (manifest.tsv, study.slurm, jobs/) and the command stops with exit code 3; run it
    /// again once the array has run (docs/performance.md, "Studies on a cluster").
    #[arg(long, value_name = "DIR")]
    pub plan: Option<PathBuf>,
    /// Extra `--set` applied to every run (e.g. lift_speed=0.3).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

use scmflow::calibrate::validation::TABLE2;

/// Γm of a round spread of diameter `d` from the 100 mm cone \[mm\].
fn gamma(d: f64) -> f64 {
    scmflow::metrics::gamma_m(d, d, 100.0)
}

struct Ctx<'a> {
    runner: Runner<'a>,
    extra: Vec<Override>,
}

impl Ctx<'_> {
    fn job(&self, key: &str, scenario: &str, overrides: &[Override]) -> Job {
        Job::new(key, scenario)
            .with_all(self.extra.iter().cloned())
            .with_all(overrides.iter().cloned())
    }
    fn run(&self, jobs: &[Job]) -> anyhow::Result<Vec<Cached>> {
        Ok(self.runner.run(jobs)?)
    }
}

/// A scenario value given by its text in this study's tables (`stiffness=area`).
fn text(assignment: &str) -> Override {
    Override::parse(assignment).expect("a valid assignment")
}

/// Sections 1 and 2 run the paper's model as printed, without the plastic viscosity
/// (`effects.plastic_viscosity = 0`), whatever the built-in default.
fn no_viscosity() -> Override {
    Override::number("effects.plastic_viscosity", 0.0)
}

/// With f_s = 10 Pa the spread breaks up into elements that roll on without end; these runs stop
/// at a fixed simulated time: 5 s for the cone, 8 s for the pipes (lifting a 600 mm pipe takes 4 s).
fn paper_time(test: &str) -> Override {
    Override::number("max_time", if test == "mortar-cone" { 5.0 } else { 8.0 })
}

/// Calibrate f_s (h = 0.5) on the mortar cone: Γm falls with f_s; each round evaluates two
/// interior points of the bracket in log f_s in parallel and keeps the third that holds the
/// target. Returns (f_s, Γm, trials).
fn calibrate(
    ctx: &Ctx,
    target_d: f64,
    trials: &mut Vec<(f64, f64)>,
) -> anyhow::Result<Option<(f64, f64)>> {
    let target = gamma(target_d);
    let tol = 2.0 * target_d * 0.01 * target_d / 1.0e4; // Γm of a 1 % spread error
    let eval = |fs: &[f64], trials: &mut Vec<(f64, f64)>| -> anyhow::Result<Vec<Option<f64>>> {
        let jobs: Vec<Job> = fs
            .iter()
            .map(|&f| {
                ctx.job(
                    &format!("calibrate-fs-{f:.4}"),
                    "mortar-cone",
                    &[Override::Fs(f), no_viscosity()],
                )
            })
            .collect();
        let r = ctx.run(&jobs)?;
        Ok(fs
            .iter()
            .zip(&r)
            .map(|(&f, c)| {
                let g = c.outcome.as_ref().and_then(|o| o.gamma_m);
                if let Some(g) = g {
                    trials.push((f, g));
                }
                g
            })
            .collect())
    };
    let (mut lo, mut hi) = (5.0f64, 320.0f64);
    let ends = eval(&[lo, hi], trials)?;
    let (Some(g_lo), Some(g_hi)) = (ends[0], ends[1]) else {
        return Ok(None);
    };
    if !(g_lo >= target && g_hi <= target) {
        eprintln!("  calibration: target Γm = {target:.2} outside [{g_hi:.2}, {g_lo:.2}] for f_s in [{lo}, {hi}] Pa");
        return Ok(None);
    }
    for _ in 0..4 {
        let (a, b) = (lo.ln(), hi.ln());
        let p1 = (a + (b - a) / 3.0).exp();
        let p2 = (a + 2.0 * (b - a) / 3.0).exp();
        let g = eval(&[p1, p2], trials)?;
        let (Some(g1), Some(g2)) = (g[0], g[1]) else {
            return Ok(None);
        };
        for (f, gv) in [(p1, g1), (p2, g2)] {
            if (gv - target).abs() < tol {
                return Ok(Some((f, gv)));
            }
        }
        if g1 < target {
            hi = p1;
        } else if g2 < target {
            lo = p1;
            hi = p2;
        } else {
            lo = p2;
        }
    }
    // Closest trial inside the final bracket.
    let best = trials
        .iter()
        .filter(|(f, _)| *f >= lo * 0.999 && *f <= hi * 1.001)
        .min_by(|x, y| (x.1 - target).abs().total_cmp(&(y.1 - target).abs()))
        .copied();
    Ok(best)
}

pub fn reproduce(a: ReproduceArgs) -> anyhow::Result<ExitCode> {
    let mut runner = Runner::new(&a.runs, a.jobs, &Log);
    runner.offline = a.offline;
    runner.plan = a.plan.clone();
    let ctx = Ctx {
        runner,
        extra: Override::parse_all(&a.set)?,
    };
    let mut trials = Vec::new();
    let mut calibrated = None;
    let mut predicted = Vec::new();
    let mut validation = None;
    if !a.no_calibration && !a.no_validation {
        let threads = scmflow::study::machine_cores();
        let mut trial_runner = Runner::new(&a.runs, 1, &Log).with_threads(threads);
        trial_runner.offline = a.offline;
        trial_runner.plan = a.plan.clone();
        anyhow::ensure!(
            a.time_tolerance > 0.0 && a.time_tolerance < 0.5,
            "--time-tolerance must be in (0, 0.5), got {}",
            a.time_tolerance
        );
        for &rm in &a.sensitivity {
            anyhow::ensure!(
                rm.is_finite() && rm > 0.0 && rm <= 10.0,
                "--sensitivity: every Rm must be in (0, 10], got {rm}"
            );
        }
        let spec = ValidationSpec {
            extra: ctx.extra.clone(),
            time_tolerance: a.time_tolerance,
            sensitivity: if a.no_sensitivity {
                Vec::new()
            } else {
                a.sensitivity.clone()
            },
            ..ValidationSpec::default()
        };
        let t0 = std::time::Instant::now();
        match scmflow::calibrate::validation::run(&trial_runner, &ctx.runner, &spec, &|l| {
            eprintln!("{l}")
        }) {
            Ok(v) => validation = Some((v, t0.elapsed().as_secs_f64())),
            Err(e) => eprintln!("Fig. 11 validation failed: {e}"),
        }
    }
    // The calibrated and the paper-parameter tables run as one batch, so the runner packs
    // both tables' pipes on the cores (longest first) instead of waiting twice for a pipe 2.
    let mut calibrated_jobs: Vec<Job> = Vec::new();
    if !a.no_calibration {
        eprintln!("Calibrating f_s on the mortar cone (measured 246 mm, h = 0.5):");
        calibrated = calibrate(&ctx, 246.0, &mut trials)?;
        if let Some((fs, _)) = calibrated {
            eprintln!("Pipe cones and funnel predicted with f_s = {fs:.2} Pa, and");
            calibrated_jobs = TABLE2
                .iter()
                .map(|(t, _, _)| {
                    ctx.job(
                        &format!("calibrated-{t}"),
                        t,
                        &[Override::Fs(fs), Override::H(0.5), no_viscosity()],
                    )
                })
                .collect();
            calibrated_jobs.push(ctx.job(
                "calibrated-mortar-funnel",
                "mortar-funnel",
                &[Override::Fs(fs), Override::H(0.5), no_viscosity()],
            ));
        }
    }

    eprintln!("Table 2 with the paper's parameters (f_s = 10 Pa, h = 0.5):");
    let mut paper_jobs: Vec<Job> = TABLE2
        .iter()
        .map(|(t, _, _)| {
            ctx.job(
                &format!("paper-{t}"),
                t,
                &[
                    Override::Fs(10.0),
                    Override::H(0.5),
                    no_viscosity(),
                    paper_time(t),
                ],
            )
        })
        .collect();
    paper_jobs.push(ctx.job(
        "paper-mortar-funnel",
        "mortar-funnel",
        &[Override::Fs(10.0), Override::H(0.5), no_viscosity()],
    ));
    let n_calibrated = calibrated_jobs.len();
    let mut both = ctx.run(&[calibrated_jobs, paper_jobs].concat())?;
    let paper = both.split_off(n_calibrated);
    if n_calibrated > 0 {
        predicted = both;
    }

    let mut studies = serde_json::Map::new();
    if a.studies {
        let fs_c = calibrated.map(|c| c.0).unwrap_or(10.0);
        let mut jobs = Vec::new();
        for reading in ["parallel", "inside_cap"] {
            for f in [10.0, 40.0, 80.0, 160.0] {
                jobs.push(ctx.job(
                    &format!("reading-{reading}-fs-{f}"),
                    "mortar-cone",
                    &[
                        text(&format!("shear_dashpot={reading}")),
                        Override::Fs(f),
                        no_viscosity(),
                    ],
                ));
            }
        }
        // One-option variations of the mortar cone at the calibrated f_s.
        for (key, option) in [
            ("reading-tensile-dashpot", "tensile_dashpot=true"),
            ("reading-stiffness-area", "stiffness=area"),
            ("reading-stiffness-bar", "stiffness=bar"),
            ("symmetry-full", "symmetry=full"),
            ("symmetry-quarter", "symmetry=quarter"),
            ("dt-half", "dt_safety=0.05"),
        ] {
            jobs.push(ctx.job(
                key,
                "mortar-cone",
                &[text(option), Override::Fs(fs_c), no_viscosity()],
            ));
        }
        let trend_fs = [fs_c / 2.0, fs_c, fs_c * 2.0];
        let trend_h = [0.2, 0.5, 0.8];
        for f in trend_fs {
            for h in trend_h {
                jobs.push(ctx.job(
                    &format!("trend-cone-fs-{f:.3}-h-{h}"),
                    "mortar-cone",
                    &[Override::Fs(f), Override::H(h), no_viscosity()],
                ));
                jobs.push(ctx.job(
                    &format!("trend-funnel-fs-{f:.3}-h-{h}"),
                    "mortar-funnel",
                    &[Override::Fs(f), Override::H(h), no_viscosity()],
                ));
            }
        }
        let res = ctx.run(&jobs)?;
        for c in res {
            studies.insert(
                c.key.clone(),
                serde_json::to_value(&c.outcome).unwrap_or_default(),
            );
            if let Some(e) = &c.error {
                studies.insert(format!("{}-error", c.key), json!(e));
            }
        }
    }

    let report = write_report(
        &a.out,
        &a.runs,
        &paper,
        calibrated,
        &trials,
        &predicted,
        &studies,
        validation.as_ref(),
    )?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!("wrote {}", a.out.join("reproduction.md").display());
    }
    Ok(ExitCode::SUCCESS)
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
fn write_report(
    out: &std::path::Path,
    runs: &std::path::Path,
    paper: &[Cached],
    calibrated: Option<(f64, f64)>,
    trials: &[(f64, f64)],
    predicted: &[Cached],
    studies: &serde_json::Map<String, serde_json::Value>,
    validation: Option<&(Validation, f64)>,
) -> anyhow::Result<serde_json::Value> {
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
            "f_s_pa": calibrated.map(|c| c.0),
            "gamma_m": calibrated.map(|c| c.1),
            "trials": trials.iter().map(|(f, g)| json!({"f_s_pa": f, "gamma_m": g})).collect::<Vec<_>>(),
            "predicted": pred,
        },
        "studies": studies,
    });
    std::fs::create_dir_all(out)?;
    std::fs::write(
        out.join("reproduction.json"),
        serde_json::to_string_pretty(&report)?,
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
    if let Some((fs, _)) = calibrated {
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
    std::fs::write(out.join("reproduction-fig14.svg"), fig.to_svg())?;
    write_trend_figures(out, studies)?;
    std::fs::write(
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
) -> anyhow::Result<()> {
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
    std::fs::write(
        out.join("reproduction-fig9.svg"),
        mk("Fig. 9: Γm against f_s", "Γm", &|v| v.0.clone()).to_svg(),
    )?;
    std::fs::write(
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
            let m = scmflow::calibrate::validation::TABLE2
                .iter()
                .find(|(n, _, _)| *n == t)
                .map(|x| x.1);
            match (scmflow::calibrate::validation::continuum_mm(t), m) {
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
                "Not run or not bracketed (see the trials in `reproduction.json`)."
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
