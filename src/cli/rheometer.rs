//! `scmflow rheometer [SCENARIO] [--set K=V]... [--rates LIST] [--json] [--out DIR]`: the
//! steady flow curve of the DEM material in a periodic plane shear cell (`scmflow::rheometer`).

use clap::Args;
use scmflow::rheometer::{self, Cell, FlowCurve};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct RheometerArgs {
    /// Scenario whose material, readings and effects are measured (built-in name or TOML).
    #[arg(default_value = "mortar-cone")]
    pub scenario: String,
    /// Scenario overrides (`material.f_s=93`, `effects.plastic_viscosity=10`, …).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Nominal shear rates [1/s], run in this order (default 20,10,5,2,1).
    #[arg(long, value_delimiter = ',')]
    pub rates: Vec<f64>,
    /// Strain per rate (the second half is averaged).
    #[arg(long, default_value_t = 2.0)]
    pub strain: f64,
    /// FCC cubes of the cell along x, y, z.
    #[arg(long, value_delimiter = ',', default_value = "8,8,7")]
    pub cubes: Vec<u32>,
    /// Normal stress the servo holds on the top plate [Pa] (default 100).
    #[arg(long)]
    pub pressure: Option<f64>,
    /// Worker threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Print the flow curve as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Write flow-curve.json, flow-curve.svg and flow-curve.md here.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// No progress lines.
    #[arg(short, long)]
    pub quiet: bool,
}

pub fn run(a: RheometerArgs) -> anyhow::Result<ExitCode> {
    super::set_threads(a.threads)?;
    let sc = super::run::load(&a.scenario, &a.set)?;
    let rates = if a.rates.is_empty() {
        rheometer::DEFAULT_RATES.to_vec()
    } else {
        a.rates.clone()
    };
    let [x, y, z] = a.cubes[..] else {
        anyhow::bail!(
            "--cubes needs three counts (x,y,z), got {} values",
            a.cubes.len()
        );
    };
    let cell = Cell {
        cubes: [x, y, z],
        strain: a.strain,
        pressure: a.pressure,
        ..Cell::default()
    };
    rheometer::check(&rates, &cell)?;
    let quiet = a.quiet || a.json;
    if !quiet {
        eprintln!(
            "rheometer    {}: {} rates, strain {} each, cell {}x{}x{} FCC cubes",
            a.scenario,
            rates.len(),
            a.strain,
            x,
            y,
            z
        );
    }
    let curve = rheometer::measure(sc.config(), &rates, &cell, &mut |p| {
        if !quiet {
            eprintln!(
                "rheometer    rate {:>7.2} 1/s (bulk {:>7.2}, slip {:>4.0} %): tau = {:>8.2} ± {:.2} Pa  [{} steps, {:.1} s]",
                p.rate_nominal,
                p.rate_bulk,
                100.0 * p.slip,
                p.tau_pa,
                p.tau_se_pa,
                p.steps,
                p.wall_s
            );
        }
    })?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&curve)?);
    } else {
        print!("{}", summary(&curve));
    }
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir)?;
        std::fs::write(
            dir.join("flow-curve.json"),
            serde_json::to_string_pretty(&curve)? + "\n",
        )?;
        let title = format!(
            "{}: f_s = {} Pa, h = {}, eta_p target = {} Pa s",
            sc.config().name,
            curve.material.f_s_pa,
            curve.material.h,
            curve.material.plastic_viscosity_pa_s
        );
        std::fs::write(
            dir.join("flow-curve.svg"),
            rheometer::chart(&curve, &title).to_svg(),
        )?;
        let mut md = summary(&curve);
        let _ = writeln!(
            md,
            "\nMade by `scmflow rheometer {} {}{}--strain {} --cubes {},{},{} --out {}`.",
            a.scenario,
            a.set
                .iter()
                .map(|s| format!("--set {s} "))
                .collect::<String>(),
            if a.rates.is_empty() {
                String::new()
            } else {
                format!(
                    "--rates {} ",
                    a.rates
                        .iter()
                        .map(|r| r.to_string())
                        .collect::<Vec<_>>()
                        .join(",")
                )
            },
            a.strain,
            x,
            y,
            z,
            dir.display()
        );
        std::fs::write(dir.join("flow-curve.md"), md)?;
        if !quiet {
            eprintln!("rheometer    wrote {}", dir.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The flow curve as a Markdown table and the fits.
pub fn summary(c: &FlowCurve) -> String {
    let mut s = String::new();
    let m = &c.material;
    let _ = writeln!(
        s,
        "Material: f_s = {} Pa, h = {}, plastic viscosity target = {} Pa s, shear dashpot {:?}, stiffness {:?}.",
        m.f_s_pa, m.h, m.plastic_viscosity_pa_s, m.shear_dashpot, m.stiffness
    );
    let k = &c.cell;
    let _ = writeln!(
        s,
        "Cell: {} elements, {:.1} x {:.1} mm periodic, gap {:.1} mm, solid fraction {:.3}, set pressure {:.0} Pa, dt {:.2e} s; {} steps in {:.0} s.\n",
        k.elements,
        k.lx_m * 1e3,
        k.ly_m * 1e3,
        k.gap_m * 1e3,
        k.solid_fraction,
        k.set_pressure_pa,
        k.dt_s,
        c.steps,
        c.wall_s
    );
    let _ = writeln!(
        s,
        "| nominal rate [1/s] | bulk rate [1/s] | slip | τ [Pa] | scatter σ [Pa] | s.e. [Pa] | normal stress [Pa] |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for p in &c.points {
        let _ = writeln!(
            s,
            "| {} | {:.2} | {:.0} % | {:.2} | {:.2} | {:.2} | {:.0} |",
            p.rate_nominal,
            p.rate_bulk,
            100.0 * p.slip,
            p.tau_pa,
            p.tau_std_pa,
            p.tau_se_pa,
            p.normal_stress_pa
        );
    }
    match &c.bingham {
        Some(b) => {
            let _ = writeln!(
                s,
                "\nBingham: τ0 = {:.2} ± {:.2} Pa, η_p = {:.3} ± {:.3} Pa·s (rms residual {:.2} Pa).",
                b.tau0_pa, b.tau0_se_pa, b.eta_p_pa_s, b.eta_p_se_pa_s, b.rms_residual_pa
            );
        }
        None => {
            let _ = writeln!(s, "\nBingham: not fitted (fewer than two flowing points).");
        }
    }
    if let Some(h) = &c.herschel_bulkley {
        let _ = writeln!(
            s,
            "Herschel–Bulkley: τ0 = {:.2} ± {:.2} Pa, K = {:.3} ± {:.3} Pa·s^n, n = {:.3} (1σ {:.3}–{:.3}), rms residual {:.2} Pa.",
            h.tau0_pa,
            h.tau0_se_pa,
            h.k_pa_sn,
            h.k_se_pa_sn,
            h.n,
            h.n_interval[0],
            h.n_interval[1],
            h.rms_residual_pa
        );
    }
    s
}
