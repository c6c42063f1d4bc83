//! `scmflow inspect`, `replay`, `resim`, `export`: working with MCAP recordings.

use anyhow::Context;
use clap::Args;
use scmflow::record::{decode_frame, recover, Recording};
use scmflow::service::Replayer;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Args, Debug)]
pub struct InspectArgs {
    /// The recording.
    pub file: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Rewrite a truncated recording into a valid, indexed file.
    #[arg(long, value_name = "OUT")]
    pub recover: Option<PathBuf>,
}

pub fn inspect(a: InspectArgs) -> anyhow::Result<ExitCode> {
    let r = match &a.recover {
        Some(out) => {
            let r = recover(&a.file, out)?;
            eprintln!("recovered into {} (indexed: {})", out.display(), r.indexed);
            r
        }
        None => Recording::read(&a.file)?,
    };
    let (t0, t1) = r.time_range.unwrap_or((0, 0));
    let last = r.metrics.last();
    if a.json {
        let v = serde_json::json!({
            "file": a.file, "indexed": r.indexed, "truncated": r.truncated, "intact": r.is_intact(),
            "damaged": r.damaged.iter().map(|d| serde_json::json!({"offset": d.offset, "why": d.why,
                "time_range_s": d.time_range_ns.map(|(a, b)| [a as f64 / 1e9, b as f64 / 1e9])})).collect::<Vec<_>>(),
            "channels": r.channels.iter().map(|(t, e, s)| serde_json::json!({"topic": t, "encoding": e, "schema": s, "messages": r.counts.get(t).copied().unwrap_or(0)})).collect::<Vec<_>>(),
            "time_range_s": [t0 as f64 / 1e9, t1 as f64 / 1e9],
            "scenario": r.metadata.get("scenario_name"), "scmflow_version": r.metadata.get("scmflow_version"),
            "seed": r.metadata.get("seed"), "model": r.metadata.get("model"),
            "final_metrics": last,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("file       {}", a.file.display());
        println!(
            "state      {}{}",
            if r.is_intact() {
                "complete, indexed, every CRC checks"
            } else if r.indexed {
                "indexed, DAMAGED (see below)"
            } else {
                "NOT indexed (no summary: the writer did not finish)"
            },
            r.truncated
                .as_ref()
                .map(|t| format!("; read up to the damage: {t}"))
                .unwrap_or_default()
        );
        for d in &r.damaged {
            println!(
                "DAMAGED    at byte {}{}: {} (skipped: its messages are not used)",
                d.offset,
                d.time_range_ns
                    .map(|(a, b)| format!(
                        ", messages {:.4} .. {:.4} s",
                        a as f64 / 1e9,
                        b as f64 / 1e9
                    ))
                    .unwrap_or_default(),
                d.why
            );
        }
        println!(
            "scenario   {} (scmflow {}, seed {})",
            r.metadata.get("scenario_name").map_or("?", |s| s),
            r.metadata.get("scmflow_version").map_or("?", |s| s),
            r.metadata.get("seed").map_or("?", |s| s)
        );
        println!(
            "time       {:.4} .. {:.4} s",
            t0 as f64 / 1e9,
            t1 as f64 / 1e9
        );
        for (t, e, s) in &r.channels {
            println!(
                "channel    {t:<10} {e:<9} {s:<22} {} messages",
                r.counts.get(t).copied().unwrap_or(0)
            );
        }
        if let Some(m) = last {
            println!(
                "final      t = {:.4} s, phase {}, d1 = {:.1} mm, d2 = {:.1} mm, Gamma_m = {:.3}, funnel time {:.3} s",
                m.time, m.phase, m.d1 * 1e3, m.d2 * 1e3, m.gamma_m, m.funnel_time
            );
        }
        let accepted = r.controls.iter().filter(|c| c.accepted).count();
        println!("controls   {} ({} accepted)", r.controls.len(), accepted);
    }
    Ok(ExitCode::SUCCESS)
}

#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// The recording.
    pub file: PathBuf,
    /// Instance name to publish as.
    #[arg(long, value_name = "NAME")]
    pub instance: String,
    /// Playback speed relative to simulated time.
    #[arg(long, default_value_t = 1.0, conflicts_with = "max_speed")]
    pub speed: f64,
    /// As fast as possible.
    #[arg(long)]
    pub max_speed: bool,
    /// Start at this simulated time [s].
    #[arg(long)]
    pub from: Option<f64>,
    /// End at this simulated time [s].
    #[arg(long)]
    pub to: Option<f64>,
    /// Wait this long [s] for subscribers before publishing.
    #[arg(long, default_value_t = 0.0)]
    pub wait: f64,
}

pub fn replay(a: ReplayArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(
        a.speed.is_finite() && a.speed > 0.0,
        "--speed must be positive, got {}",
        a.speed
    );
    let r = Recording::read(&a.file)?;
    warn_damage(&r, &a.file, "replaying what is intact");
    let from = a.from.unwrap_or(f64::NEG_INFINITY);
    let to = a.to.unwrap_or(f64::INFINITY);
    anyhow::ensure!(from <= to, "--from {from} is after --to {to}");
    // One time-ordered stream of metrics and frames.
    let mut items: Vec<(f64, Option<usize>, Option<usize>)> = Vec::new();
    for (k, m) in r.metrics.iter().enumerate() {
        items.push((m.time, Some(k), None));
    }
    for (k, (t, _)) in r.frames.iter().enumerate() {
        items.push((*t as f64 / 1e9, None, Some(k)));
    }
    items.sort_by(|x, y| x.0.total_cmp(&y.0));
    items.retain(|x| x.0 >= from - 1e-12 && x.0 <= to + 1e-12);
    let p = Replayer::open(&a.instance, 4096)?;
    if a.wait > 0.0 {
        std::thread::sleep(Duration::from_secs_f64(a.wait));
    }
    let start = Instant::now();
    let t_first = items.first().map_or(0.0, |x| x.0);
    let (mut nm, mut nf) = (0, 0);
    for (t, m, f) in items {
        if !a.max_speed {
            let due = (t - t_first) / a.speed;
            let now = start.elapsed().as_secs_f64();
            if due > now {
                std::thread::sleep(Duration::from_secs_f64(due - now));
            }
        }
        if let Some(k) = m {
            p.metrics(&r.metrics[k].to_metrics());
            nm += 1;
        }
        if let Some(k) = f {
            let (ft, els) = decode_frame(&r.frames[k].1)
                .with_context(|| format!("frame {k} of {}", a.file.display()))?;
            p.frame(ft, &els)?;
            nf += 1;
        }
    }
    p.ended();
    eprintln!(
        "replayed {nm} metrics and {nf} frames on instance {}",
        a.instance
    );
    Ok(ExitCode::SUCCESS)
}

#[derive(Args, Debug)]
pub struct ResimArgs {
    /// The recording.
    pub file: PathBuf,
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn resim(a: ResimArgs) -> anyhow::Result<ExitCode> {
    let r = Recording::read(&a.file)?;
    warn_damage(&r, &a.file, "comparing the samples that are intact");
    let sc = r.scenario()?;
    // The library refuses a recording without samples (ResimError::NoSamples).
    let v = scmflow::record::resim(&r, &sc).with_context(|| format!("{}", a.file.display()))?;
    if a.json {
        println!("{}", serde_json::to_string(&v)?);
    } else if v.reproduced {
        println!(
            "reproduced: {} metric samples bit-identical{}, {} controls applied",
            v.samples_compared,
            if v.interrupted {
                " (the recorded run was interrupted: re-simulated to its last sample)"
            } else {
                ""
            },
            v.controls_applied
        );
    } else {
        println!(
            "NOT reproduced: first divergence at {}",
            v.first_divergence.clone().unwrap_or_default()
        );
    }
    Ok(if v.reproduced {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

#[derive(Args, Debug)]
pub struct ExportArgs {
    /// The recording.
    pub file: PathBuf,
    /// Write the particle frames as VTK PolyData (.vtp) and a ParaView .pvd index here.
    #[arg(long, value_name = "DIR")]
    pub vtk: PathBuf,
}

/// A note on stderr when a recording is truncated or damaged (what is used is intact).
fn warn_damage(r: &Recording, file: &std::path::Path, what: &str) {
    if let Some(t) = &r.truncated {
        eprintln!("note: {} is truncated ({t}); {what}", file.display());
    }
    for d in &r.damaged {
        eprintln!(
            "note: {}: damaged at byte {}{}: {}; {what}",
            file.display(),
            d.offset,
            d.time_range_ns
                .map(|(a, b)| format!(
                    " (messages {:.4} .. {:.4} s skipped)",
                    a as f64 / 1e9,
                    b as f64 / 1e9
                ))
                .unwrap_or_default(),
            d.why
        );
    }
}

pub fn export(a: ExportArgs) -> anyhow::Result<ExitCode> {
    let r = Recording::read(&a.file)?;
    warn_damage(&r, &a.file, "exporting the intact frames");
    anyhow::ensure!(
        !r.frames.is_empty(),
        "{} holds no particle frames",
        a.file.display()
    );
    std::fs::create_dir_all(&a.vtk)
        .with_context(|| format!("cannot create {}", a.vtk.display()))?;
    let mut pvd = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n");
    for (k, (t, data)) in r.frames.iter().enumerate() {
        let (_, els) =
            decode_frame(data).with_context(|| format!("frame {k} of {}", a.file.display()))?;
        let name = format!("frame_{k:05}.vtp");
        std::fs::write(a.vtk.join(&name), scmflow::report::vtk::polydata(&els))
            .with_context(|| format!("cannot write {name}"))?;
        pvd.push_str(&format!(
            "    <DataSet timestep=\"{:?}\" group=\"\" part=\"0\" file=\"{name}\"/>\n",
            *t as f64 / 1e9
        ));
    }
    pvd.push_str("  </Collection>\n</VTKFile>\n");
    let idx = a.vtk.join("frames.pvd");
    std::fs::write(&idx, pvd)?;
    println!("wrote {} frames and {}", r.frames.len(), idx.display());
    Ok(ExitCode::SUCCESS)
}
