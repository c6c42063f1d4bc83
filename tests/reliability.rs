//! Hostile input (issue 17): every probe of docs/reliability.md as a test, a property test over
//! scenario values ("a clear error or a bounded run, never a hang, never an abort") and an MCAP
//! mutation test ("no corrupted message is ever returned as valid").

use proptest::prelude::*;
use scmflow::cosim::Component;
use scmflow::record::Recording;
use scmflow::scenario::Scenario;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_scmflow");

/// Run the binary with a wall-clock limit; a run past the limit is killed and fails the test
/// (a hang). Returns the exit code and stderr.
fn run_limited(args: &[&str], limit: Duration) -> (i32, String) {
    let mut child = Command::new(BIN)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            use std::io::Read;
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (status.code().unwrap_or(-1), err);
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!(
                "`scmflow {}` still running after {limit:?}: a hang",
                args.join(" ")
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("scmflow-rel-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// The probes 1, 2 and 6 (each once a hang, an abort or an empty success) are now
/// one-line errors (exit 2) that name the field, within seconds.
#[test]
fn the_probed_hangs_and_aborts_are_clear_errors() {
    let f = tmp("probe.mcap");
    let fs = f.to_str().unwrap();
    let probes: &[(&[&str], &str)] = &[
        (
            &[
                "run",
                "mortar-cone",
                "--set",
                "numerics.dt=0.02",
                "--until",
                "0.01",
                "-q",
            ],
            "numerics.dt",
        ),
        (
            &[
                "run",
                "mortar-cone",
                "--set",
                "procedure.output_interval=1e-12",
                "-q",
            ],
            "procedure.output_interval",
        ),
        (
            &[
                "run",
                "mortar-cone",
                "--set",
                "material.density=1e300",
                "-q",
            ],
            "material.density",
        ),
        (
            &[
                "run",
                "mortar-cone",
                "--frame-interval",
                "1e-300",
                "--record",
                fs,
                "-q",
            ],
            "frame interval",
        ),
        (
            &[
                "run",
                "pipe-2",
                "--set",
                "apparatus.height=2",
                "--set",
                "material.radius=0.0001",
                "--set",
                "symmetry=full",
                "-q",
            ],
            "max_elements",
        ),
        (
            &[
                "run",
                "mortar-cone",
                "--set",
                "metrics.bins=1000000000",
                "-q",
            ],
            "metrics.bins",
        ),
        (&["run", "/dev/zero", "-q"], "larger than"),
        (
            &[
                "run",
                "mortar-cone",
                "--set",
                "apparatus.height=1e300",
                "-q",
            ],
            "apparatus.height",
        ),
        (
            &[
                "run",
                "mortar-cone",
                "--set",
                "numerics.gravity=1e300",
                "-q",
            ],
            "numerics.gravity",
        ),
        (
            &[
                "run",
                "mortar-cone",
                "--set",
                "procedure.gate_opening=0.5",
                "-q",
            ],
            "gate_opening",
        ),
        (
            &["watch", "--instance", "nobody-here", "--timeout", "nan"],
            "--timeout",
        ),
    ];
    for (args, names) in probes {
        let (code, err) = run_limited(args, Duration::from_secs(30));
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(names), "{args:?}: {err}");
        assert_eq!(
            err.trim().lines().count(),
            1,
            "{args:?}: not one line: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// Probe 9: a closed pipe ends `scmflow scenarios` quietly (SIGPIPE, as `cat`), not with a
/// panic and a backtrace.
#[test]
fn a_broken_pipe_ends_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let mut fds = [0; 2];
    // SAFETY: a two-element array for pipe(2); the read end is closed at once, so the child's
    // first write meets a pipe without a reader.
    assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
    unsafe { libc::close(fds[0]) };
    let w = fds[1];
    let out = Command::new(BIN)
        .arg("scenarios")
        // SAFETY: `w` is an open descriptor owned by nothing else.
        .stdout(unsafe { <Stdio as std::os::fd::FromRawFd>::from_raw_fd(w) })
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    assert_eq!(out.status.signal(), Some(13), "{:?}", out.status);
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The driver loops progress whatever the communication step: steps far below dt, a step that
/// does not advance time (refused), and steps that are not multiples of dt all end.
#[test]
fn odd_communication_steps_never_spin() {
    let mut sc = Scenario::builtin("mortar-cone").unwrap();
    sc.apply_set("procedure.max_time=0.01").unwrap();
    let mut c = Component::new(&sc);
    c.enter_initialization_mode(0.0, None).unwrap();
    c.exit_initialization_mode().unwrap();
    let dt = c.simulation().unwrap().world().dt();
    // A third of a step, 300 times: the time advances by each communication step and the
    // world keeps within half a step of it.
    for _ in 0..300 {
        let t = c.time();
        c.do_step(t, dt / 3.0).unwrap();
        assert!(c.time() > t);
        let sim = c.simulation().unwrap().time();
        assert!(
            (sim - c.time()).abs() <= 0.5 * dt * (1.0 + 1e-9),
            "{sim} vs {} (dt {dt})",
            c.time()
        );
    }
    // Does not advance the time at all: refused, the component stays usable.
    assert!(c.do_step(c.time(), 1e-300).is_err());
    // 1.7 steps at a time to the end of the test.
    let mut guard = 0;
    while !c.do_step(c.time(), 1.7 * dt).unwrap().terminate_simulation {
        guard += 1;
        assert!(guard < 10_000, "no end");
    }
}

/// Probe 9: `gate_opening` on a cone is refused (it was accepted and did nothing); setting it to
/// the value it has (FMI hosts set every input's start value) is fine.
#[test]
fn gate_opening_on_a_cone_is_refused() {
    let sc = Scenario::builtin("mortar-cone").unwrap();
    let mut c = Component::new(&sc);
    c.enter_initialization_mode(0.0, None).unwrap();
    c.exit_initialization_mode().unwrap();
    let vr = scmflow_interface::catalogue::by_name("gate_opening")
        .unwrap()
        .value_reference;
    c.set_float64(&[vr], &[1.0]).unwrap();
    let e = c.set_float64(&[vr], &[0.5]).unwrap_err().to_string();
    assert!(e.contains("gate_opening") && e.contains("cone"), "{e}");
}

/// Numeric scenario paths of a cone scenario, each probed with hostile values.
const CONE_PATHS: &[&str] = &[
    "material.radius",
    "material.density",
    "material.elastic_modulus",
    "material.poisson_ratio",
    "material.f_s",
    "material.h",
    "material.void_ratio",
    "numerics.dt",
    "numerics.dt_safety",
    "numerics.skin_ratio",
    "numerics.max_overlap_ratio",
    "numerics.max_speed",
    "numerics.gravity",
    "numerics.max_steps",
    "apparatus.bottom_diameter",
    "apparatus.top_diameter",
    "apparatus.height",
    "apparatus.plate_size",
    "apparatus.plate_f_s",
    "apparatus.mould_h",
    "procedure.seed",
    "procedure.settle_time",
    "procedure.rest_time",
    "procedure.lift_speed",
    "procedure.gate_opening",
    "procedure.max_time",
    "procedure.output_interval",
    "metrics.bins",
    "metrics.stray_elements",
    "metrics.d0",
    "metrics.arrest_speed",
    "metrics.arrest_time",
    "metrics.empty_fraction",
    "metrics.jam_time",
    "effects.rolling_resistance",
    "effects.plate_slip",
    "effects.mould_adhesion",
    "effects.thixotropy_buildup",
    "effects.thixotropy_breakdown_length",
    "effects.surface_tension",
    "effects.plastic_viscosity",
];

const HOSTILE: &[&str] = &[
    "0",
    "-1",
    "1",
    "2",
    "0.5",
    "1e-12",
    "1e-300",
    "1e300",
    "-1e300",
    "nan",
    "inf",
    "-inf",
    "1e9",
    "123456789012",
    "0.001",
    "0.2",
    "100",
    "\"text\"",
    "true",
    "[1, 2]",
    "4",
    "9223372036854775807",
    "-9223372036854775808",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, failure_persistence: None, ..ProptestConfig::default() })]

    /// One to three hostile `--set`s on a small cone: each is either refused with an error that
    /// names its key, or the model stays within its estimate and 30 steps run (or fail) cleanly
    /// through the stepping component.
    #[test]
    fn hostile_values_are_a_clear_error_or_a_bounded_run(
        sets in proptest::collection::vec((0..CONE_PATHS.len(), 0..HOSTILE.len()), 1..4)
    ) {
        let mut sc = Scenario::builtin("mortar-cone").unwrap();
        // A small model, so that an accepted value is run here in milliseconds.
        sc.apply_set("numerics.max_elements=20000").unwrap();
        sc.apply_set("procedure.max_time=1").unwrap();
        for (p, v) in sets {
            let (path, value) = (CONE_PATHS[p], HOSTILE[v]);
            if let Err(e) = sc.apply_set(&format!("{path}={value}")) {
                let e = e.to_string();
                prop_assert!(e.contains(path), "{path}={value}: {e}");
                prop_assert_eq!(e.lines().count(), 1, "{}", e);
            }
        }
        let est = sc.config().check_resources().unwrap();
        prop_assert!(est.elements <= 20000);
        let mut c = Component::new(&sc);
        if c.enter_initialization_mode(0.0, None).is_ok() && c.exit_initialization_mode().is_ok() {
            let n = c.simulation().unwrap().world().len() as u64;
            prop_assert!(n <= est.elements, "{} elements built, {} estimated", n, est.elements);
            let dt = c.simulation().unwrap().world().dt();
            let _ = c.do_step(c.time(), 30.0 * dt);
        }
    }
}

/// Probe 3: a recording with damaged bytes never yields a message that differs from the
/// original; a damaged chunk is reported with its time range and skipped; the chunks after a
/// damaged length field are read on through the summary's index; `--recover` re-emits only
/// intact messages. Figures (mutants tried, corrupted messages passed) are printed for
/// docs/reliability.md.
#[test]
fn corrupted_messages_are_never_returned_as_valid() {
    let good = record_cone("orig.mcap", "0.6", &[]);
    let orig = Recording::parse("orig", &good).unwrap();
    assert!(orig.is_intact());
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut rnd = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    let subset = |r: &Recording| -> usize {
        let mut bad = 0;
        bad += r
            .metrics
            .iter()
            .filter(|m| !orig.metrics.contains(m))
            .count();
        bad += r.frames.iter().filter(|m| !orig.frames.contains(m)).count();
        bad += r
            .controls
            .iter()
            .filter(|m| !orig.controls.contains(m))
            .count();
        bad += r.events.iter().filter(|m| !orig.events.contains(m)).count();
        bad
    };
    let (mut tried, mut passed, mut flagged, mut errors, mut lost) = (0, 0, 0, 0, 0usize);
    for k in 0..200 {
        let mut b = good.clone();
        let at = 8 + rnd() as usize % (b.len() - 24);
        for i in 0..8 {
            b[at + i] ^= (rnd() as u8) | 1;
        }
        tried += 1;
        match Recording::parse("mutant", &b) {
            Ok(r) => {
                passed += subset(&r);
                if !r.is_intact() {
                    flagged += 1;
                } else {
                    // Unflagged means untouched: everything equal to the original.
                    assert_eq!(r.metrics, orig.metrics, "mutant {k} at {at}");
                    assert_eq!(r.frames, orig.frames, "mutant {k} at {at}");
                    assert_eq!(r.metadata, orig.metadata, "mutant {k} at {at}");
                }
                lost += orig.metrics.len() - r.metrics.len().min(orig.metrics.len());
                if k % 10 == 0 {
                    let out = tmp("recovered.mcap");
                    if let Ok(rec) = scmflow::record::recover_bytes("mutant", &b, &out) {
                        passed += subset(&rec);
                        assert!(rec.is_intact(), "recovered file not intact");
                    }
                }
            }
            Err(e) => {
                assert!(e.to_string().starts_with("mutant: "), "{e}");
                errors += 1;
            }
        }
    }
    eprintln!(
        "mcap mutants: {tried} tried, {passed} corrupted messages passed, {flagged} flagged damaged, \
         {errors} refused, {lost} metric samples lost in all"
    );
    assert_eq!(passed, 0);
    assert!(flagged > 150, "only {flagged} of {tried} mutants flagged");

    // A damaged length field in the second chunk (the first holds the declarations): the
    // linear scan stops there, and the summary's chunk index reads on, so the later chunks
    // survive.
    let first_chunk = find_chunk(&good, 1);
    let mut b = good.clone();
    b[first_chunk + 1..first_chunk + 9].copy_from_slice(&u64::MAX.to_le_bytes());
    let r = Recording::parse("length", &b).unwrap();
    assert!(
        r.truncated.as_deref().unwrap_or("").contains("summary"),
        "{:?}",
        r.truncated
    );
    assert!(!r.metrics.is_empty() && r.metrics.len() < orig.metrics.len());
    assert_eq!(subset(&r), 0);
}

/// The bytes of a `run mortar-cone --until UNTIL --record` recording (with `extra` options).
fn record_cone(name: &str, until: &str, extra: &[&str]) -> Vec<u8> {
    let f = tmp(name);
    let mut args = vec!["run", "mortar-cone", "--until", until, "-q", "--record"];
    args.push(f.to_str().unwrap());
    args.extend(extra);
    let (code, err) = run_limited(&args, Duration::from_secs(120));
    assert_eq!(code, 0, "{err}");
    std::fs::read(&f).unwrap()
}

/// Offset of the `nth` chunk record (opcode 0x06), counting from 0.
fn find_chunk(buf: &[u8], nth: usize) -> usize {
    let (mut off, mut seen) = (8, 0);
    loop {
        let op = buf[off];
        let len = u64::from_le_bytes(buf[off + 1..off + 9].try_into().unwrap()) as usize;
        if op == 0x06 {
            if seen == nth {
                return off;
            }
            seen += 1;
        }
        off += 9 + len;
    }
}

/// Probe 4: `resim` of a file with no readable metrics fails (exit 2) instead of "reproduced:
/// 0 samples"; a recording cut short (as a SIGTERM'd `serve` leaves it) is compared on the
/// samples it holds, re-simulated to its last one only.
#[test]
fn resim_compares_the_samples_present_and_fails_without_any() {
    let good = record_cone("resim.mcap", "0.3", &["--frame-interval", "0"]);
    let r = Recording::parse("f", &good).unwrap();
    let sc = r.scenario().unwrap();
    let v = scmflow::record::resim(&r, &sc).unwrap();
    assert!(
        v.reproduced && v.samples_compared == r.metrics.len(),
        "{v:?}"
    );
    // The run did not end its test (stopped by --until is an end; drop the last samples to
    // make it a cut-short recording).
    let mut cut = Recording::parse("f", &good).unwrap();
    cut.metrics.truncate(cut.metrics.len() / 2);
    for m in &mut cut.metrics {
        m.test_ended = false;
    }
    let v = scmflow::record::resim(&cut, &sc).unwrap();
    assert!(v.reproduced && v.interrupted, "{v:?}");
    let mut none = Recording::parse("f", &good).unwrap();
    none.metrics.clear();
    assert!(scmflow::record::resim(&none, &sc).is_err());
}

/// Start `scmflow <args>` (an engine serving `inst`) and wait until it answers `ctl status`;
/// an engine that exits or does not answer within 30 s fails the test.
fn engine_answering(args: &[&str], inst: &str) -> std::process::Child {
    let mut e = Command::new(BIN)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    loop {
        let (code, _) = run_limited(
            &["ctl", "--instance", inst, "--timeout", "1", "status"],
            Duration::from_secs(20),
        );
        if code == 0 {
            return e;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30) && e.try_wait().unwrap().is_none(),
            "`scmflow {}` did not answer",
            args.join(" ")
        );
    }
}

/// Probe 5: a second engine under a name that a running engine holds is refused, naming the
/// running one; once that one is shut down (or killed) the name is free again. Probe 9: `ctl`
/// with no engine exits 1, as docs/live.md says.
#[test]
fn one_engine_per_instance_name() {
    let inst = format!("rel{}-dup", std::process::id());
    let args = [
        "serve",
        "mortar-cone",
        "--instance",
        &inst,
        "--paused",
        "--linger",
        "--frame-interval",
        "0",
    ];
    let mut first = engine_answering(&args, &inst);
    let (code, err) = run_limited(&args, Duration::from_secs(20));
    assert_eq!(code, 2, "{err}");
    assert!(
        !err.contains("scmflow serve: instance"),
        "banner before the refusal: {err}"
    );
    // With --record, the refusal comes before the file is created.
    let f = tmp("dup.mcap");
    let mut with_record: Vec<&str> = args.to_vec();
    with_record.extend(["--record", f.to_str().unwrap()]);
    let (code, err) = run_limited(&with_record, Duration::from_secs(20));
    assert_eq!(code, 2, "{err}");
    assert!(!f.exists(), "the refused engine created its recording");
    assert!(
        err.contains("already served") && err.contains(&first.id().to_string()),
        "{err}"
    );
    // Killed without cleaning up: the next engine takes the name over.
    first.kill().unwrap();
    first.wait().unwrap();
    let mut second = engine_answering(&args, &inst);
    let (code, _) = run_limited(
        &["ctl", "--instance", &inst, "shutdown"],
        Duration::from_secs(20),
    );
    assert_eq!(code, 0);
    assert!(second.wait().unwrap().success());
    let (code, err) = run_limited(
        &[
            "ctl",
            "--instance",
            &format!("{inst}-none"),
            "--timeout",
            "0.5",
            "status",
        ],
        Duration::from_secs(20),
    );
    assert_eq!(code, 1, "{err}");
}

/// Probe 8: `run --record` interrupted by SIGINT or SIGTERM finalises its recording (indexed,
/// every CRC checks, the signal recorded as an event) and exits 128 + signal. The cone
/// reaches its first flush in ≈ 5 s and runs ≈ 1 min here, so the signal lands mid-run (pipe 2,
/// used before, took ≈ 60 s to its first flush on a loaded 2-core machine).
#[test]
fn an_interrupted_run_finalises_its_recording() {
    for (sig, name) in [(libc::SIGINT, "int"), (libc::SIGTERM, "term")] {
        let f = tmp(&format!("sig-{name}.mcap"));
        let mut child = Command::new(BIN)
            .args(["run", "mortar-cone", "--record", f.to_str().unwrap(), "-q"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Until the recording has its first flush (0.25 s simulated).
        let t0 = Instant::now();
        while std::fs::metadata(&f).map_or(0, |m| m.len()) < 10_000 {
            assert!(t0.elapsed() < Duration::from_secs(60), "no recording");
            std::thread::sleep(Duration::from_millis(50));
        }
        // SAFETY: signalling our own child.
        unsafe { libc::kill(child.id() as i32, sig) };
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(128 + sig), "{status:?}");
        let r = Recording::read(&f).unwrap();
        assert!(r.is_intact(), "{:?} {:?}", r.truncated, r.damaged);
        assert!(r.events.iter().any(|v| v["event"] == "termination signal"));
        assert!(!r.metrics.is_empty());
    }
}

/// Every path × every hostile value once (41 × 23 single `--set`s on the cone): each is refused
/// by name or runs 30 steps cleanly. Prints the tally cited in docs/reliability.md.
#[test]
fn every_hostile_value_once() {
    let (mut refused, mut accepted, mut failed_cleanly) = (0, 0, 0);
    for path in CONE_PATHS {
        for value in HOSTILE {
            let mut sc = Scenario::builtin("mortar-cone").unwrap();
            sc.apply_set("numerics.max_elements=20000").unwrap();
            sc.apply_set("procedure.max_time=1").unwrap();
            match sc.apply_set(&format!("{path}={value}")) {
                Err(e) => {
                    let e = e.to_string();
                    assert!(
                        e.contains(path) && e.lines().count() == 1,
                        "{path}={value}: {e}"
                    );
                    refused += 1;
                }
                Ok(()) => {
                    accepted += 1;
                    let mut c = Component::new(&sc);
                    let ok = c.enter_initialization_mode(0.0, None).is_ok()
                        && c.exit_initialization_mode().is_ok()
                        && {
                            let dt = c.simulation().unwrap().world().dt();
                            c.do_step(c.time(), 30.0 * dt).is_ok()
                        };
                    failed_cleanly += (!ok) as usize;
                }
            }
        }
    }
    eprintln!(
        "hostile values: {} tried, {refused} refused by name, {accepted} accepted ({failed_cleanly} of them \
         ended in a clean model error), 0 hangs, 0 aborts",
        CONE_PATHS.len() * HOSTILE.len()
    );
}

/// Probe 9: answers and recorded events speak words, not Rust debug text (`phase
/// Some(Flowing)`), and recorded controls are numbered in the recording's order even when each
/// comes from a new `ctl` process (each starts its own count at 1).
#[test]
fn answers_are_words_and_recorded_controls_are_numbered() {
    let inst = format!("rel{}-seq", std::process::id());
    let f = tmp("seq.mcap");
    let mut e = Command::new(BIN)
        .args([
            "serve",
            "mortar-cone",
            "--instance",
            &inst,
            "--paused",
            "--linger",
            "--frame-interval",
            "0",
        ])
        .args(["--record", f.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let ctl = |args: &[&str]| {
        let out = Command::new(BIN)
            .args(["ctl", "--instance", &inst, "--timeout", "5"])
            .args(args)
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).to_string(),
        )
    };
    let t0 = Instant::now();
    let status = loop {
        let (code, out) = ctl(&["status"]);
        if code == Some(0) {
            break out;
        }
        assert!(t0.elapsed() < Duration::from_secs(30), "no engine");
    };
    assert!(status.contains("phase filling, paused"), "{status}");
    assert!(!status.contains("Some("), "{status}");
    assert_eq!(ctl(&["set", "f_s", "3"]).0, Some(0));
    assert_eq!(ctl(&["set", "f_s", "4"]).0, Some(0));
    assert_eq!(ctl(&["shutdown"]).0, Some(0));
    assert!(e.wait().unwrap().success());
    let r = Recording::read(&f).unwrap();
    let seqs: Vec<u64> = r.controls.iter().map(|c| c.seq).collect();
    assert_eq!(
        seqs,
        (1..=seqs.len() as u64).collect::<Vec<_>>(),
        "{seqs:?}"
    );
    assert!(seqs.len() >= 3);
    assert!(
        r.controls.iter().all(|c| c.client_seq == 1),
        "each ctl process starts at 1"
    );
    for v in &r.events {
        let t = v["event"].as_str().unwrap_or("");
        assert!(!t.contains("Some(") && !t.contains("Free"), "{t}");
    }
}
