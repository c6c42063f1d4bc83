//! `scmflow bench --live`: the cost of the live service and of recording, for a frame of
//! 50,000 elements (the peer problem's case B), against the DEM step of the same problem.
//!
//! - frame publishing: loan + copy + send of one frame over iceoryx2 with a subscriber
//!   attached, median over the frames; its share of a wall second at 30 frames per second,
//!   and per DEM step;
//! - control round trip: a STATUS command from a client to a real `scmflow serve` process and
//!   its answer, median and 99th percentile;
//! - recording: protobuf encoding + zstd MCAP writing of each frame, and the file's bytes per
//!   element per frame.

use super::bench::median;
use scmflow::record::Recorder;
use scmflow::scenario::Scenario;
use scmflow::service::{elements_of, Client, Observer, Replayer};
use scmflow_interface::ipc::{command, Command, FrameHeader};
use serde::Serialize;
use std::time::{Duration, Instant};

#[derive(Serialize, Debug)]
pub struct Live {
    elements: usize,
    threads: usize,
    dem_step_ms: f64,
    frame_publish_ms_median: f64,
    frame_publish_share_at_30hz: f64,
    frame_publish_per_step: f64,
    control_round_trip_us_median: f64,
    control_round_trip_us_p99: f64,
    control_round_trip_running_us_median: f64,
    control_round_trip_running_us_p99: f64,
    record_frame_ms_median: f64,
    record_share_at_30hz: f64,
    record_bytes_per_element_per_frame: f64,
    raw_bytes_per_element_per_frame: f64,
}

fn pct(mut v: Vec<f64>, p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

pub fn live(frames: usize) -> anyhow::Result<Live> {
    // The DEM step of case B and a realistic frame (its elements after 200 steps).
    let mut sc = Scenario::builtin("block-collapse")?;
    sc.apply_set("apparatus.counts=[46, 46, 24]")?;
    let mut app = scmflow::apparatus::build(sc.config())?;
    let w = &mut app.world;
    w.step()?;
    let start = Instant::now();
    let steps = 200;
    w.steps(steps)?;
    let dem_step = start.elapsed().as_secs_f64() / steps as f64;
    let snapshot = |w: &scmflow::model::World| {
        let mut v = Vec::new();
        elements_of(w, &mut v);
        v
    };
    // Distinct frames, 10 DEM steps apart (a recording of the same frame repeated would
    // compress unrealistically well).
    let mut all = Vec::with_capacity(frames);
    for _ in 0..frames {
        w.steps(10)?;
        all.push(snapshot(w));
    }
    let els = &all[0];
    let n = els.len();
    // Publishing with a subscriber draining in this process.
    let inst = format!("bench-{}", std::process::id());
    let p = Replayer::open(&inst, n)?;
    let c = Client::connect(&inst)?;
    let mut pub_ms = Vec::new();
    for (k, f) in all.iter().enumerate() {
        let t = Instant::now();
        p.frame(k as f64 * 0.01, f)?;
        pub_ms.push(t.elapsed().as_secs_f64() * 1e3);
        let _ = c.latest_frame();
    }
    drop(c);
    drop(p);
    // Control round trip against a real engine process.
    let exe = std::env::current_exe()?;
    let cinst = format!("benchctl-{}", std::process::id());
    let mut child = std::process::Command::new(exe)
        .args([
            "serve",
            "pipe-3",
            "--instance",
            &cinst,
            "--paused",
            "--linger",
            "--frame-interval",
            "0",
            "--set",
            "apparatus.height=0.05",
            "--set",
            "apparatus.bottom_diameter=0.05",
            "--set",
            "apparatus.top_diameter=0.05",
            "--set",
            "apparatus.plate_size=0.5",
            "--set",
            "procedure.max_time=100",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()?;
    let mut cl = Client::connect(&cinst)?;
    let ping = Command {
        kind: command::STATUS,
        ..Default::default()
    };
    let t0 = Instant::now();
    while cl.command(ping, Duration::from_millis(500)).is_err() {
        anyhow::ensure!(
            t0.elapsed() < Duration::from_secs(60),
            "the engine did not start"
        );
    }
    let mut rtt = Vec::new();
    for _ in 0..500 {
        let t = Instant::now();
        cl.command(ping, Duration::from_secs(5))?;
        rtt.push(t.elapsed().as_secs_f64() * 1e6);
    }
    // The same while the engine steps.
    let resume = Command {
        kind: command::RESUME,
        ..Default::default()
    };
    cl.command(resume, Duration::from_secs(5))?;
    let mut rtt_run = Vec::new();
    for _ in 0..500 {
        let t = Instant::now();
        cl.command(ping, Duration::from_secs(5))?;
        rtt_run.push(t.elapsed().as_secs_f64() * 1e6);
    }
    let _ = cl.command(
        Command {
            kind: command::SHUTDOWN,
            ..Default::default()
        },
        Duration::from_secs(5),
    );
    let _ = child.wait();
    // Recording.
    let path = std::env::temp_dir().join(format!("scmflow-bench-{}.mcap", std::process::id()));
    let mut rec = Recorder::create(&path, &sc, 1e-9)?;
    let mut rec_ms = Vec::new();
    for (k, f) in all.iter().enumerate() {
        let h = FrameHeader {
            time: k as f64 * 0.01,
            count: n as u64,
            ..Default::default()
        };
        let t = Instant::now();
        rec.frame(&h, f);
        rec_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    rec.finish()?;
    let bytes = std::fs::metadata(&path)?.len() as f64;
    let _ = std::fs::remove_file(&path);
    let publish = median(pub_ms);
    let record = median(rec_ms);
    Ok(Live {
        elements: n,
        threads: rayon::current_num_threads(),
        dem_step_ms: dem_step * 1e3,
        frame_publish_ms_median: publish,
        frame_publish_share_at_30hz: 30.0 * publish / 1e3,
        frame_publish_per_step: publish / (dem_step * 1e3),
        control_round_trip_us_median: median(rtt.clone()),
        control_round_trip_us_p99: pct(rtt, 0.99),
        control_round_trip_running_us_median: median(rtt_run.clone()),
        control_round_trip_running_us_p99: pct(rtt_run, 0.99),
        record_frame_ms_median: record,
        record_share_at_30hz: 30.0 * record / 1e3,
        record_bytes_per_element_per_frame: bytes / (frames * n) as f64,
        raw_bytes_per_element_per_frame: 24.0,
    })
}
