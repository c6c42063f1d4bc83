//! `scmflow sweep --fs LIST --h LIST [--tests LIST] [--out DIR] [--jobs N]`: the parameter maps of
//! the paper's Figs. 8–10.
//!
//! Scaling out: `--manifest` writes one `scmflow run` command per grid point (addressed by its
//! index) and a Slurm job-array script; each array task runs `scmflow sweep ... --index K`, which
//! runs grid point K only and caches it in `OUT/runs/`. Any later `scmflow sweep ... --merge`
//! builds the table and figures from whatever results are in `OUT/runs/`, from however many
//! machines wrote them.

use super::progress::Log;
use clap::Args;
use scmflow::report::svg::{Chart, Series};
use scmflow::study::{Cached, Job, Override, Runner};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct SweepArgs {
    /// f_s values [Pa], comma separated.
    #[arg(long, value_delimiter = ',', required = true)]
    pub fs: Vec<f64>,
    /// h values, comma separated.
    #[arg(long, value_delimiter = ',', required = true)]
    pub h: Vec<f64>,
    /// Tests (scenarios), comma separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "mortar-cone,mortar-funnel"
    )]
    pub tests: Vec<String>,
    /// Output folder (table and figures).
    #[arg(long, default_value = "sweep")]
    pub out: PathBuf,
    /// Run cache (default: OUT/runs/).
    #[arg(long, value_name = "DIR")]
    pub runs: Option<PathBuf>,
    /// Runs at once (default: the machine's cores); each run has one thread, and the last
    /// run of a batch also takes the cores the others left idle.
    #[arg(long, default_value_t = scmflow::study::machine_cores())]
    pub jobs: usize,
    /// Extra `--set` for every run.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Write OUT/manifest.txt and OUT/sweep.slurm instead of running.
    #[arg(long)]
    pub manifest: bool,
    /// Run only grid point K of the manifest (a Slurm array task).
    #[arg(long, value_name = "K")]
    pub index: Option<usize>,
    /// Do not run anything: merge the cached results into the table and figures.
    #[arg(long)]
    pub merge: bool,
}

/// The grid's jobs, with each one's (f_s, h).
fn grid(a: &SweepArgs) -> anyhow::Result<Vec<(Job, f64, f64)>> {
    let extra = Override::parse_all(&a.set)?;
    let mut jobs = Vec::new();
    for t in &a.tests {
        for &f in &a.fs {
            for &h in &a.h {
                let name = std::path::Path::new(t)
                    .file_stem()
                    .and_then(|s| s.to_str())
                    .unwrap_or(t);
                let job = Job::new(format!("{name}-fs-{f}-h-{h}"), t.clone())
                    .with_all(extra.iter().cloned())
                    .with(Override::Fs(f))
                    .with(Override::H(h));
                jobs.push((job, f, h));
            }
        }
    }
    Ok(jobs)
}

pub fn run(a: SweepArgs) -> anyhow::Result<ExitCode> {
    for &f in &a.fs {
        scmflow::model::params::check_f_s("--fs", f)?;
    }
    for &h in &a.h {
        scmflow::model::params::check_h("--h", h)?;
    }
    let points = grid(&a)?;
    let jobs: Vec<Job> = points.iter().map(|p| p.0.clone()).collect();
    let dir = a.runs.clone().unwrap_or_else(|| a.out.join("runs"));
    std::fs::create_dir_all(&dir)?;
    // With --runs elsewhere, OUT itself may not exist yet (it holds the table and figures).
    std::fs::create_dir_all(&a.out)?;
    let runner = Runner::new(&dir, a.jobs, &Log);
    if a.manifest {
        let mut m = String::new();
        for (k, j) in jobs.iter().enumerate() {
            let sets: Vec<String> = j.overrides.iter().map(|s| format!("--set {s}")).collect();
            let _ = writeln!(
                m,
                "{k}\t{}\tscmflow run {} {} --json",
                j.key,
                j.scenario,
                sets.join(" ")
            );
        }
        std::fs::write(a.out.join("manifest.txt"), m)?;
        let fs: Vec<String> = a.fs.iter().map(|v| v.to_string()).collect();
        let hs: Vec<String> = a.h.iter().map(|v| v.to_string()).collect();
        let slurm = format!(
            "#!/bin/bash\n# One grid point per array task; results land in {runs}/ (a shared folder).\n\
             #SBATCH --job-name=scmflow-sweep\n#SBATCH --array=0-{last}\n#SBATCH --cpus-per-task=2\n#SBATCH --time=02:00:00\n\
             scmflow sweep --fs {fs} --h {h} --tests {tests} --out {out} --runs {runs} --index $SLURM_ARRAY_TASK_ID\n\
             # afterwards, on any machine: scmflow sweep --fs {fs} --h {h} --tests {tests} --out {out} --runs {runs} --merge\n",
            out = a.out.display(),
            runs = dir.display(),
            last = jobs.len().saturating_sub(1),
            fs = fs.join(","),
            h = hs.join(","),
            tests = a.tests.join(","),
        );
        std::fs::write(a.out.join("sweep.slurm"), slurm)?;
        println!(
            "wrote {} ({} runs) and {}",
            a.out.join("manifest.txt").display(),
            jobs.len(),
            a.out.join("sweep.slurm").display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    let results: Vec<Option<Cached>> = if a.merge {
        jobs.iter().map(|j| runner.cache().read(&j.key)).collect()
    } else if let Some(k) = a.index {
        anyhow::ensure!(
            k < jobs.len(),
            "--index {k} is beyond the grid's {} runs",
            jobs.len()
        );
        Runner::new(&dir, 1, &Log).run(&jobs[k..=k])?;
        println!("ran grid point {k} ({})", jobs[k].key);
        return Ok(ExitCode::SUCCESS);
    } else {
        runner.run(&jobs)?.into_iter().map(Some).collect()
    };
    write_table(&a, &points, &results)?;
    Ok(ExitCode::SUCCESS)
}

fn write_table(
    a: &SweepArgs,
    points: &[(Job, f64, f64)],
    results: &[Option<Cached>],
) -> anyhow::Result<()> {
    let mut csv = String::from("test,f_s_pa,h,d1_mm,d2_mm,gamma_m,funnel_time_s,r_m,jammed,end_reason,elements,wall_time_s,error\n");
    let mut rows = Vec::new();
    let mut missing = 0;
    for ((j, f, h), r) in points.iter().zip(results) {
        let Some(c) = r else {
            missing += 1;
            continue;
        };
        let out = c.outcome.as_ref();
        let sp = out.and_then(|o| o.spread_mm);
        let num = |pick: fn(&scmflow::sim::RunOutcome) -> Option<f64>| out.and_then(pick);
        let (gamma, t_f, r_m) = (num(|o| o.gamma_m), num(|o| o.funnel_time_s), num(|o| o.r_m));
        let wall = num(|o| Some(o.wall_time_s));
        let end = out.map(|o| serde_json::to_value(o.end_reason).expect("serialises"));
        let row = serde_json::json!({
            "test": j.scenario, "f_s_pa": f, "h": h,
            "spread_mm": sp, "gamma_m": gamma, "funnel_time_s": t_f,
            "r_m": r_m, "jammed": out.map(|o| o.jammed), "end_reason": end,
            "elements": out.map(|o| o.elements), "wall_time_s": wall, "error": c.error,
        });
        let o = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
        let _ = writeln!(
            csv,
            "{},{f},{h},{},{},{},{},{},{},{},{},{},{}",
            j.scenario,
            o(sp.map(|s| s[0])),
            o(sp.map(|s| s[1])),
            o(gamma),
            o(t_f),
            o(r_m),
            out.map_or(String::new(), |o| o
                .jammed
                .map_or("null".into(), |j| j.to_string())),
            end.as_ref().and_then(|v| v.as_str()).unwrap_or(""),
            out.map(|o| o.elements.to_string()).unwrap_or_default(),
            o(wall),
            c.error.clone().unwrap_or_default().replace(',', ";"),
        );
        rows.push(row);
    }
    std::fs::write(a.out.join("sweep.csv"), csv)?;
    std::fs::write(
        a.out.join("sweep.json"),
        serde_json::to_string_pretty(&serde_json::json!({ "runs": rows, "missing": missing }))?,
    )?;
    // Figures: Γm against f_s per h (Fig. 9), Rm against f_s per h (Fig. 10), Γm–Rm map (Fig. 8).
    let pick = |test_has: &str, field: &str, h: f64| -> Vec<(f64, f64)> {
        let mut v: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| {
                r["test"].as_str().is_some_and(|t| t.contains(test_has))
                    && r["h"].as_f64() == Some(h)
            })
            .filter_map(|r| Some((r["f_s_pa"].as_f64()?, r[field].as_f64()?)))
            .collect();
        v.sort_by(|x, y| x.0.total_cmp(&y.0));
        v
    };
    let per_h = |test_has: &str, field: &str| -> Vec<Series> {
        a.h.iter()
            .map(|&h| Series {
                label: format!("h = {h}"),
                points: pick(test_has, field, h),
                markers: false,
            })
            .collect()
    };
    let fig9 = Chart {
        title: "Γm against f_s (Fig. 9)".into(),
        x_label: "f_s [Pa]".into(),
        y_label: "Γm".into(),
        series: per_h("cone", "gamma_m"),
        boxes: vec![],
        y_from_zero: true,
    };
    let fig10 = Chart {
        title: "Rm against f_s (Fig. 10)".into(),
        x_label: "f_s [Pa]".into(),
        y_label: "Rm".into(),
        series: per_h("funnel", "r_m"),
        boxes: vec![],
        y_from_zero: true,
    };
    let mut map = Vec::new();
    for &h in &a.h {
        let g = pick("cone", "gamma_m", h);
        let r = pick("funnel", "r_m", h);
        let pts: Vec<(f64, f64)> = g
            .iter()
            .filter_map(|(f, gv)| r.iter().find(|(f2, _)| f2 == f).map(|(_, rv)| (*gv, *rv)))
            .collect();
        map.push(Series {
            label: format!("h = {h}"),
            points: pts,
            markers: true,
        });
    }
    let fig8 = Chart {
        title: "Γm–Rm map (Fig. 8)".into(),
        x_label: "Γm".into(),
        y_label: "Rm".into(),
        series: map,
        boxes: vec![(2.5, 6.0, 0.75, 1.25, "self-compactability".into())],
        y_from_zero: true,
    };
    std::fs::write(a.out.join("fig8-gamma-rm.svg"), fig8.to_svg())?;
    std::fs::write(a.out.join("fig9-gamma-fs.svg"), fig9.to_svg())?;
    std::fs::write(a.out.join("fig10-rm-fs.svg"), fig10.to_svg())?;
    println!(
        "wrote {}/sweep.csv, sweep.json and figures ({} runs, {missing} missing)",
        a.out.display(),
        rows.len()
    );
    Ok(())
}
