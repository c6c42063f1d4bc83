//! The live engine over iceoryx2, between real processes: telemetry, controls, lockstep,
//! faults, a control fuzz, and recordings read back by an independent reader.

use crate::python::run_script;
use scmflow::record::Recording;
use scmflow::service::Client;
use scmflow_interface::catalogue::by_name;
use scmflow_interface::ipc::{command, Command, Metrics};
use std::process::{Child, Command as Proc, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_scmflow");
const T: Duration = Duration::from_secs(10);

/// The small pipe (≈ 200 elements, quarter).
pub const SMALL: &[&str] = &[
    // The paper's model (no viscous term): these tests time their probes on its flow.
    "--set",
    "effects.plastic_viscosity=0",
    "--set",
    "apparatus.bottom_diameter=0.05",
    "--set",
    "apparatus.top_diameter=0.05",
    "--set",
    "apparatus.height=0.05",
    "--set",
    "apparatus.plate_size=0.5",
    "--set",
    "procedure.settle_time=0.05",
    "--set",
    "procedure.lift_speed=0.5",
    "--set",
    "f_s=80",
];

fn instance(tag: &str) -> String {
    format!("t{}-{tag}", std::process::id())
}

struct Engine(Child);
impl Drop for Engine {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn serve(inst: &str, extra: &[&str]) -> Engine {
    let mut args = vec!["serve", "pipe-3", "--instance", inst, "--json"];
    args.extend_from_slice(SMALL);
    args.extend_from_slice(extra);
    Engine(
        Proc::new(BIN)
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    )
}

fn run_json(extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["run", "pipe-3", "--json", "-q"];
    args.extend_from_slice(SMALL);
    args.extend_from_slice(extra);
    let out = Proc::new(BIN).args(&args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Wait until the engine answers a STATUS.
fn connect(inst: &str) -> Client {
    let mut c = Client::connect(inst).unwrap();
    let start = Instant::now();
    loop {
        let cmd = Command {
            kind: command::STATUS,
            ..Default::default()
        };
        if c.command(cmd, Duration::from_millis(500)).is_ok() {
            return c;
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "engine {inst} never answered"
        );
    }
}

fn simple(kind: u32) -> Command {
    Command {
        kind,
        ..Default::default()
    }
}

fn wait_metrics(c: &Client, pred: impl Fn(&Metrics) -> bool) -> Metrics {
    let start = Instant::now();
    loop {
        for m in c.drain_metrics() {
            if pred(&m) {
                return m;
            }
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no such metrics arrived"
        );
        c.wait(Duration::from_millis(50));
    }
}

fn bits(x: f64) -> u64 {
    x.to_bits()
}

#[test]
fn a_subscriber_receives_frames_and_metrics_and_controls_change_the_run() {
    let inst = instance("pubsub");
    let _e = serve(&inst, &["--paused", "--linger", "--until", "0.6"]);
    let mut c = connect(&inst);
    // Step a little while paused: metrics and a frame arrive.
    let a = c
        .command(
            Command {
                kind: command::STEP,
                count: 3000,
                ..Default::default()
            },
            T,
        )
        .unwrap();
    assert!(a.accepted(), "{}", a.reason());
    let m = wait_metrics(&c, |m| m.step >= 2000);
    assert!(m.elements > 100 && m.time > 0.0);
    let start = Instant::now();
    let (h, els) = loop {
        if let Some(f) = c.latest_frame() {
            break f;
        }
        assert!(start.elapsed() < T, "no frame");
        c.wait(Duration::from_millis(20));
    };
    assert_eq!(h.count as usize, els.len());
    assert!(els.len() > 100 && h.run_id == m.run_id);
    // A lift-speed change is acknowledged with the step it takes effect and shows in the metrics.
    let a = c.set("lift_speed", 0.25, T).unwrap();
    assert!(a.accepted(), "{}", a.reason());
    let effective = a.step;
    let a = c.set("lift_speed", f64::NAN, T).unwrap();
    assert!(
        !a.accepted() && a.reason().contains("finite"),
        "{}",
        a.reason()
    );
    let a = c.set("seed", 3.0, T);
    assert!(a.is_err() || !a.unwrap().accepted());
    assert!(c.command(simple(command::RESUME), T).unwrap().accepted());
    let m = wait_metrics(&c, |m| m.step > effective);
    assert_eq!(m.lift_speed, 0.25);
    let end = wait_metrics(&c, |m| m.test_ended != 0);
    assert!(end.time > 0.59);
    // After the end: stepping is refused, status still answers, shutdown ends the process.
    let a = c.command(simple(command::RESUME), T).unwrap();
    assert!(
        !a.accepted() && a.reason().contains("ended"),
        "{}",
        a.reason()
    );
    assert!(c.command(simple(command::SHUTDOWN), T).unwrap().accepted());
}

#[test]
fn lockstep_over_ipc_reproduces_run_bit_identically() {
    let inst = instance("lockstep");
    let _e = serve(
        &inst,
        &[
            "--pace",
            "lockstep",
            "--linger",
            "--until",
            "0.5",
            "--frame-interval",
            "0",
        ],
    );
    let mut c = connect(&inst);
    let (mut t, h) = (0.0, 0.02);
    let last = loop {
        let r = c.step(t, h, &[], T).unwrap();
        assert_eq!(r.status, 0, "{}", scmflow_interface::ipc::text(&r.reason));
        t = r.last_successful_time;
        if r.terminate != 0 {
            break r.metrics;
        }
    };
    let want = run_json(&["--until", "0.5"]);
    let mm = |k: usize| want["spread_mm"][k].as_f64().unwrap();
    assert_eq!(
        (bits(last.d1 * 1000.0), bits(last.d2 * 1000.0)),
        (bits(mm(0)), bits(mm(1)))
    );
    // Free stepping is refused in lockstep pace.
    let a = c.command(simple(command::RESUME), T).unwrap();
    assert!(!a.accepted() && a.reason().contains("lockstep"));
    let _ = c.command(simple(command::SHUTDOWN), T);
}

/// 10,000 random and malformed commands while paused: every one is answered, the engine
/// survives, and the run then ends exactly as a run that received none of them.
#[test]
fn control_fuzz_never_kills_the_engine_nor_changes_the_run() {
    let inst = instance("fuzz");
    let _e = serve(
        &inst,
        &[
            "--paused",
            "--linger",
            "--until",
            "0.4",
            "--frame-interval",
            "0",
        ],
    );
    let mut c = connect(&inst);
    let mut x: u64 = 0x2545_f491_4f6c_dd1d;
    let mut rnd = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    let settable: Vec<u32> = [
        "lift_speed",
        "gate_opening",
        "f_s",
        "h",
        "seed",
        "d1",
        "phase",
        "front_radii",
    ]
    .iter()
    .map(|n| by_name(n).unwrap().value_reference)
    .collect();
    let nasty = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e300,
        -1e300,
        -1.0,
        1e6,
        -f64::MIN_POSITIVE,
    ];
    let (mut answered, mut accepted) = (0, 0);
    for k in 0..10_000u64 {
        let r = rnd();
        let mut cmd = Command {
            seq: 0,
            kind: (r as u32) % 16,
            vr: rnd() as u32,
            value: f64::from_bits(rnd()),
            count: rnd(),
        };
        match k % 4 {
            // A real variable with a value it cannot take.
            0 => {
                cmd.kind = command::SET;
                cmd.vr = settable[(r >> 8) as usize % settable.len()];
                cmd.value = nasty[(r >> 16) as usize % nasty.len()];
            }
            1 => cmd.kind = command::SET,
            _ => {}
        }
        // Commands that would legitimately move the run are not part of the fuzz; PAUSE and
        // STATUS are harmless and stay in.
        if matches!(
            cmd.kind,
            command::RESUME | command::STEP | command::STEP_TO | command::STOP | command::SHUTDOWN
        ) {
            cmd.kind += 100;
        }
        let a = c.command(cmd, T).expect("every command is answered");
        answered += 1;
        if a.accepted() {
            accepted += 1;
            assert!(
                matches!(cmd.kind, command::PAUSE | command::STATUS),
                "accepted {cmd:?}: {}",
                a.reason()
            );
        } else {
            assert!(!a.reason().is_empty());
        }
    }
    assert_eq!(answered, 10_000);
    assert!(accepted < 10_000 / 4, "{accepted}");
    assert!(c.command(simple(command::RESUME), T).unwrap().accepted());
    let end = wait_metrics(&c, |m| m.test_ended != 0);
    let want = run_json(&["--until", "0.4"]);
    let mm = |k: usize| want["spread_mm"][k].as_f64().unwrap();
    assert_eq!(
        (bits(end.d1 * 1000.0), bits(end.d2 * 1000.0)),
        (bits(mm(0)), bits(mm(1)))
    );
    let _ = c.command(simple(command::SHUTDOWN), T);
}

#[test]
fn killed_clients_and_engines_do_not_stall_and_a_restarted_engine_is_seen() {
    let inst = instance("faults");
    // A second's rest keeps the first engine stepping (in real time) while the clients are
    // killed: the small pipe alone arrests at ≈ 1.2 s.
    let mut e = serve(
        &inst,
        &[
            "--pace",
            "realtime",
            "--linger",
            "--until",
            "3.0",
            "--frame-interval",
            "0.05",
            "--set",
            "procedure.rest_time=1.0",
        ],
    );
    let _c0 = connect(&inst);
    // A watcher killed with SIGKILL mid-run.
    let mut w = Proc::new(BIN)
        .args(["watch", "--instance", &inst])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    w.kill().unwrap();
    w.wait().unwrap();
    let c = Client::connect(&inst).unwrap();
    let a = wait_metrics(&c, |_| true);
    let b = wait_metrics(&c, |m| m.step > a.step + 2000);
    assert!(
        b.time > a.time,
        "the engine stalled after a client was killed"
    );
    // A waiting client, then the engine killed and restarted under the same name.
    let mut watch = Proc::new(BIN)
        .args(["watch", "--instance", &inst, "--json", "--timeout", "30"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    e.0.kill().unwrap();
    e.0.wait().unwrap();
    let old = b.run_id;
    let _e2 = serve(
        &inst,
        &[
            "--pace",
            "realtime",
            "--linger",
            "--until",
            "3.0",
            "--frame-interval",
            "0.05",
        ],
    );
    let c2 = connect(&inst);
    let n = wait_metrics(&c2, |m| m.run_id != old);
    assert_ne!(n.run_id, old);
    // The watcher that was waiting through the restart sees the new run.
    let start = Instant::now();
    let mut seen_new = false;
    {
        use std::io::BufRead;
        let out = watch.stdout.take().unwrap();
        let mut lines = std::io::BufReader::new(out).lines();
        while start.elapsed() < Duration::from_secs(30) {
            let Some(Ok(l)) = lines.next() else { break };
            let v: serde_json::Value = serde_json::from_str(&l).unwrap();
            if v["run_id"] != format!("{old:016x}") {
                seen_new = true;
                break;
            }
        }
    }
    let _ = watch.kill();
    let _ = watch.wait();
    assert!(
        seen_new,
        "the waiting watcher did not receive the restarted engine's metrics"
    );
    // A second instance side by side does not interfere.
    let other = instance("faults-b");
    let _e3 = serve(&other, &["--paused", "--linger", "--frame-interval", "0"]);
    let mut c3 = connect(&other);
    let a = c3.command(simple(command::STATUS), T).unwrap();
    assert_ne!(a.run_id, n.run_id);
    assert!(a.paused == 1);
    for c in [&mut Client::connect(&inst).unwrap(), &mut c3] {
        let _ = c.command(simple(command::SHUTDOWN), T);
    }
}

#[test]
fn too_little_shared_memory_is_a_clear_error() {
    let mut args = vec!["serve", "pipe-3", "--instance", "shm-check"];
    args.extend_from_slice(SMALL);
    let out = Proc::new(BIN)
        .args(&args)
        .env("SCMFLOW_SHM_FREE_BYTES", "10000")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("not enough shared memory") && err.contains("/dev/shm"),
        "{err}"
    );
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("scmflow-live-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn a_recording_is_read_by_an_independent_reader_and_matches_the_run() {
    let f = tmp("run.mcap");
    let fs = f.to_str().unwrap();
    let run = run_json(&["--until", "0.5", "--record", fs]);
    let r = Recording::read(&f).unwrap();
    assert!(r.indexed && r.truncated.is_none());
    let last = r.metrics.last().unwrap();
    let mm = |k: usize| run["spread_mm"][k].as_f64().unwrap();
    assert_eq!(last.d1 * 1000.0, mm(0));
    assert!(last.test_ended);
    if let Some(out) = run_script("read_mcap.py", &[fs]) {
        let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        assert_eq!(v["final_metrics"]["d1"].as_f64().unwrap() * 1000.0, mm(0));
        assert_eq!(v["final_metrics"]["d2"].as_f64().unwrap() * 1000.0, mm(1));
        assert_eq!(
            v["counts"]["/metrics"].as_u64().unwrap() as usize,
            r.metrics.len()
        );
        assert!(v["last_frame_points"].as_u64().unwrap() > 100);
    }
    // Export: a .pvd index and one .vtp per frame.
    let dir = tmp("vtk");
    let out = Proc::new(BIN)
        .args(["export", fs, "--vtk", dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success());
    let pvd = std::fs::read_to_string(dir.join("frames.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), r.frames.len());
}

#[test]
fn a_killed_writer_leaves_a_readable_file_that_recover_repairs() {
    let inst = instance("crash");
    let f = tmp("crash.mcap");
    let fs = f.to_str().unwrap();
    // A second's rest keeps the run going past 1.6 s (it ends by arrest at ≈ 2.2 s).
    let mut e = serve(
        &inst,
        &[
            "--pace",
            "realtime",
            "--record",
            fs,
            "--set",
            "procedure.rest_time=1.0",
        ],
    );
    let c = connect(&inst);
    wait_metrics(&c, |m| m.time > 1.6);
    e.0.kill().unwrap();
    e.0.wait().unwrap();
    let r = Recording::read(&f).unwrap();
    assert!(!r.indexed);
    let last = r.metrics.last().map_or(0.0, |m| m.time);
    // At most FLUSH_EVERY_S (0.25 s) of simulated time lost, well inside the promised second.
    assert!(last > 1.6 - 1.0, "only {last} s survived");
    if let Some(out) = run_script("read_mcap.py", &[fs, "--nonseeking"]) {
        let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        assert_eq!(
            v["counts"]["/metrics"].as_u64().unwrap() as usize,
            r.metrics.len()
        );
    }
    let fixed = tmp("fixed.mcap");
    let out = Proc::new(BIN)
        .args([
            "inspect",
            fs,
            "--recover",
            fixed.to_str().unwrap(),
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r2 = Recording::read(&fixed).unwrap();
    assert!(r2.indexed && r2.truncated.is_none());
    assert_eq!(r2.metrics, r.metrics);
    if let Some(out) = run_script("read_mcap.py", &[fixed.to_str().unwrap()]) {
        assert!(out.contains("/metrics"));
    }
}

#[test]
fn mutated_recordings_give_errors_never_panics() {
    let f = tmp("mut.mcap");
    run_json(&["--until", "0.2", "--record", f.to_str().unwrap()]);
    let good = std::fs::read(&f).unwrap();
    assert!(Recording::parse("good", &good).is_ok());
    let mut x: u64 = 7;
    let mut rnd = || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        x >> 33
    };
    let (mut errors, mut partial) = (0, 0);
    for k in 0..300 {
        let mut b = good.clone();
        if k % 3 == 0 {
            b.truncate(rnd() as usize % good.len());
        } else {
            for _ in 0..1 + k % 5 {
                let i = rnd() as usize % b.len();
                b[i] ^= 1 << (rnd() % 8);
            }
        }
        match std::panic::catch_unwind(|| Recording::parse("mutated", &b)) {
            Ok(Ok(r)) => partial += (r.truncated.is_some() || !r.indexed) as usize,
            Ok(Err(e)) => {
                assert!(e.to_string().starts_with("mutated: "), "{e}");
                errors += 1;
            }
            Err(_) => panic!("reader panicked on mutation {k}"),
        }
    }
    assert!(errors + partial > 100, "{errors} errors, {partial} partial");
    // Not MCAP at all; an MCAP with the wrong schema on /metrics.
    assert!(Recording::parse("x", b"hello world, not mcap")
        .unwrap_err()
        .to_string()
        .contains("not an MCAP"));
    let mut w = mcap::Writer::new(std::io::Cursor::new(Vec::new())).unwrap();
    let mut md = std::collections::BTreeMap::new();
    md.insert("scenario".to_string(), String::new());
    w.write_metadata(&mcap::records::Metadata {
        name: "scmflow".into(),
        metadata: md,
    })
    .unwrap();
    let s = w.add_schema("Other", "protobuf", b"").unwrap();
    w.add_channel(s, "/metrics", "protobuf", &Default::default())
        .unwrap();
    w.finish().unwrap();
    let bytes = w.into_inner().into_inner();
    let e = Recording::parse("wrong", &bytes).unwrap_err().to_string();
    assert!(e.contains("/metrics") && e.contains("protobuf"), "{e}");
}

#[test]
fn replay_delivers_the_live_metric_sequence_and_resim_reproduces_a_run_with_controls() {
    let inst = instance("live");
    let f = tmp("live.mcap");
    let fs = f.to_str().unwrap().to_string();
    // A subscriber present from the start of the live run (history covers the rest).
    let watcher = Client::connect(&inst).unwrap();
    let live: Vec<Metrics> = {
        let mut e = serve(
            &inst,
            &["--paused", "--linger", "--until", "0.5", "--record", &fs],
        );
        let mut c = connect(&inst);
        let a = Command {
            kind: command::STEP,
            count: 5000,
            ..Default::default()
        };
        assert!(c.command(a, T).unwrap().accepted());
        wait_metrics(&c, |m| m.step >= 4000);
        assert!(c.set("f_s", 40.0, T).unwrap().accepted());
        assert!(c.set("h", 0.7, T).unwrap().accepted());
        assert!(c.command(simple(command::RESUME), T).unwrap().accepted());
        let mut seen = Vec::new();
        loop {
            let batch = watcher.drain_metrics();
            let done = batch.iter().any(|m| m.test_ended != 0);
            seen.extend(batch);
            if done {
                break;
            }
            watcher.wait(Duration::from_millis(20));
        }
        let _ = c.command(simple(command::SHUTDOWN), T);
        let _ = e.0.wait();
        seen
    };
    let recorded: Vec<Metrics> = Recording::read(&f)
        .unwrap()
        .metrics
        .iter()
        .map(|m| m.to_metrics())
        .collect();
    assert!(
        recorded == live,
        "the recording differs from what the live subscriber received"
    );
    assert!(live.iter().any(|m| m.f_s == 40.0 && m.h == 0.7));
    // resim: the recorded metrics, bit for bit, with the controls applied at their steps.
    let out = Proc::new(BIN)
        .args(["resim", &fs, "--json"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(out.status.success() && v["reproduced"] == true, "{v}");
    assert_eq!(v["controls_applied"], 2);
    // replay: a subscriber receives the same sequence.
    let rinst = instance("replay");
    let c = Client::connect(&rinst).unwrap();
    let mut p = Proc::new(BIN)
        .args([
            "replay",
            &fs,
            "--instance",
            &rinst,
            "--max-speed",
            "--wait",
            "0.3",
        ])
        .spawn()
        .unwrap();
    let mut got = Vec::new();
    let start = Instant::now();
    while got.len() < live.len() && start.elapsed() < Duration::from_secs(30) {
        got.extend(c.drain_metrics());
        c.wait(Duration::from_millis(20));
    }
    p.wait().unwrap();
    got.extend(c.drain_metrics());
    assert_eq!(got.len(), live.len());
    assert!(got == live, "replayed metrics differ from the live run's");
}

/// The Python client (PyPI iceoryx2 with ctypes mirrors of the payloads) reads a live run: the
/// type names and layouts in `interface/src/ipc.rs` are what another language sees.
#[test]
fn the_python_monitor_reads_a_live_run() {
    let inst = instance("pymon");
    let _e = serve(&inst, &["--pace", "realtime", "--until", "1.0", "--linger"]);
    let mut c = connect(&inst);
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/monitor/monitor.py");
    if let Some(py) = crate::python::python() {
        let out = Proc::new(py).args([script, &inst, "20"]).output().unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success() && text.contains("check passed"),
            "{text}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let _ = c.command(simple(command::SHUTDOWN), T);
}

#[test]
fn sigterm_shuts_the_engine_down_cleanly_with_a_finalised_recording() {
    let inst = instance("sigterm");
    let f = tmp("sigterm.mcap");
    let mut e = serve(
        &inst,
        &["--pace", "realtime", "--record", f.to_str().unwrap()],
    );
    let c = connect(&inst);
    wait_metrics(&c, |m| m.time > 0.2);
    let ok = Proc::new("kill")
        .args(["-TERM", &e.0.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
    let status = e.0.wait().unwrap();
    assert!(status.success(), "{status:?}");
    let r = Recording::read(&f).unwrap();
    assert!(r.indexed && r.truncated.is_none());
    assert!(r.events.iter().any(|v| v["event"] == "termination signal"));
}
