//! The co-simulation component: its state machine, every refused call, early return,
//! rollback and serialisation.

use scmflow::cosim::{Component, ComponentState, FmiError, Intermediate};
use scmflow::scenario::Scenario;
use scmflow_interface::catalogue::by_name;

fn vr(name: &str) -> u32 {
    by_name(name).unwrap().value_reference
}

/// The small pipe of `runs.rs`, 3 s at most.
fn small_pipe() -> Scenario {
    let mut s = crate::runs::small_pipe();
    s.apply_set("procedure.max_time=3.0").unwrap();
    s
}

fn stepping() -> Component {
    let mut c = Component::new(&small_pipe());
    c.enter_initialization_mode(0.0, None).unwrap();
    c.exit_initialization_mode().unwrap();
    c
}

#[test]
fn calls_in_the_wrong_state_are_refused() {
    let mut c = Component::new(&small_pipe());
    assert_eq!(c.state(), ComponentState::Instantiated);
    assert!(matches!(
        c.do_step(0.0, 0.1),
        Err(FmiError::WrongState {
            call: "do_step",
            ..
        })
    ));
    assert!(matches!(
        c.exit_initialization_mode(),
        Err(FmiError::WrongState { .. })
    ));
    assert!(matches!(c.terminate(), Err(FmiError::WrongState { .. })));
    c.enter_initialization_mode(0.0, None).unwrap();
    assert!(matches!(
        c.enter_initialization_mode(0.0, None),
        Err(FmiError::WrongState { .. })
    ));
    c.exit_initialization_mode().unwrap();
    assert_eq!(c.state(), ComponentState::StepMode);
    c.terminate().unwrap();
    let e = c.do_step(0.0, 0.1).unwrap_err();
    assert!(e.to_string().contains("terminated"), "{e}");
    let e = c.set("lift_speed", 0.1).unwrap_err();
    assert!(matches!(e, FmiError::NotSettable { .. }), "{e}");
    // Outputs stay readable after terminate.
    assert!(c.get("elements").unwrap() > 100.0);
    c.reset();
    assert_eq!(c.state(), ComponentState::Instantiated);
}

#[test]
fn bad_values_and_references_are_refused_with_a_message() {
    let mut c = Component::new(&small_pipe());
    let mut out = [0.0; 1];
    let e = c.get_float64(&[9999], &mut out).unwrap_err();
    assert!(matches!(e, FmiError::UnknownValueReference(9999)), "{e}");
    let e = c.set_float64(&[vr("h")], &[1.5]).unwrap_err();
    assert!(matches!(e, FmiError::OutOfRange { name: "h", .. }), "{e}");
    assert!(e.to_string().contains("1.5"), "{e}");
    let e = c.set_float64(&[vr("f_s")], &[f64::NAN]).unwrap_err();
    assert!(matches!(e, FmiError::NotFinite { name: "f_s", .. }), "{e}");
    let e = c
        .set_float64(&[vr("lift_speed")], &[f64::INFINITY])
        .unwrap_err();
    assert!(matches!(e, FmiError::NotFinite { .. }), "{e}");
    let e = c.set_float64(&[vr("d1")], &[0.1]).unwrap_err();
    assert!(e.to_string().contains("output"), "{e}");
    let e = c.get_float64(&[vr("phase")], &mut out).unwrap_err();
    assert!(matches!(e, FmiError::WrongType { .. }), "{e}");
    let e = c.get_float64(&[vr("d1"), vr("d2")], &mut out).unwrap_err();
    assert!(matches!(e, FmiError::BufferSize { .. }), "{e}");
    let e = c.set_int64(&[vr("seed")], &[-3]).unwrap_err();
    assert!(
        matches!(e, FmiError::OutOfRange { name: "seed", .. }),
        "{e}"
    );
    // All or nothing: a good f_s with a bad h leaves f_s as it was.
    let before = c.get("f_s").unwrap();
    assert!(c.set_float64(&[vr("f_s"), vr("h")], &[50.0, 2.0]).is_err());
    assert_eq!(c.get("f_s").unwrap(), before);
    // Arrays occupy their length in the buffer.
    let mut radii = vec![0.0; 36];
    c.get_float64(&[vr("front_radii")], &mut radii).unwrap();
    // Fixed parameters are settable before initialisation, not after.
    c.set_int64(&[vr("seed")], &[7]).unwrap();
    c.enter_initialization_mode(0.0, None).unwrap();
    c.set_float64(&[vr("rest_time")], &[0.01]).unwrap();
    c.exit_initialization_mode().unwrap();
    let e = c.set_int64(&[vr("seed")], &[8]).unwrap_err();
    assert!(e.to_string().contains("fixed parameter"), "{e}");
    let mut seed = [0i64];
    c.get_int64(&[vr("seed")], &mut seed).unwrap();
    assert_eq!(seed, [7]);
    // Tunable parameters and inputs are settable while stepping.
    c.set_float64(&[vr("f_s"), vr("lift_speed")], &[60.0, 0.3])
        .unwrap();
    assert_eq!(c.get("f_s"), Some(60.0));
    assert_eq!(c.get("lift_speed"), Some(0.3));
    // do_step arguments.
    let e = c.do_step(0.5, 0.1).unwrap_err();
    assert!(e.to_string().contains("does not match"), "{e}");
    assert!(c.do_step(0.0, -0.1).is_err());
    assert!(c.do_step(0.0, f64::NAN).is_err());
    assert!(c.enter_initialization_mode(0.0, None).is_err());
    let e = Component::new(&small_pipe())
        .enter_initialization_mode(1.0, None)
        .unwrap_err();
    assert!(e.to_string().contains("start time"), "{e}");
}

#[test]
fn do_step_returns_early_when_the_test_ends_or_the_master_asks() {
    let mut c = stepping();
    let r = c.do_step(0.0, 0.2).unwrap();
    assert!(!r.early_return && !r.terminate_simulation);
    assert_eq!(r.last_successful_time, 0.2);
    // The master asks to stop at the first intermediate update.
    let mut calls = 0;
    let r = c
        .do_step_with(0.2, 0.5, |_| {
            calls += 1;
            Intermediate::ReturnEarly
        })
        .unwrap();
    assert_eq!(calls, 1);
    assert!(r.early_return && !r.terminate_simulation);
    assert!(r.last_successful_time > 0.2 && r.last_successful_time < 0.7);
    // One long step: the test ends (arrest or max_time) inside it.
    let t = c.time();
    let r = c.do_step(t, 100.0).unwrap();
    assert!(r.terminate_simulation && r.early_return, "{r:?}");
    assert!(r.last_successful_time <= 3.0 + 1e-9);
    assert_eq!(c.get("test_ended"), Some(1.0));
    let mut b = [false];
    c.get_boolean(&[vr("test_ended")], &mut b).unwrap();
    assert!(b[0]);
    // Further steps make no progress and say so.
    let r2 = c.do_step(c.time(), 0.1).unwrap();
    assert!(r2.terminate_simulation && r2.early_return);
    assert_eq!(r2.last_successful_time, r.last_successful_time);
}

fn outputs(c: &Component) -> Vec<u64> {
    let mut v = vec![0.0; 4 + 36];
    c.get_float64(
        &[
            vr("d1"),
            vr("d2"),
            vr("kinetic_energy"),
            vr("plate_load"),
            vr("front_radii"),
        ],
        &mut v,
    )
    .unwrap();
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn rollback_continues_bit_identically_in_memory_and_through_bytes() {
    let mut c = stepping();
    c.do_step(0.0, 0.3).unwrap();
    let snap = c.get_state().unwrap();
    let bytes = Component::serialize_state(&snap).unwrap();
    let run = |c: &mut Component| {
        let mut seq = Vec::new();
        for k in 0..4 {
            c.do_step(0.3 + 0.1 * k as f64, 0.1).unwrap();
            seq.push(outputs(c));
        }
        seq
    };
    let first = run(&mut c);
    c.set_state(&snap).unwrap();
    assert_eq!(c.time(), 0.3);
    assert_eq!(run(&mut c), first);
    // Through bytes, into a fresh component of the same scenario.
    let mut other = Component::new(&small_pipe());
    other
        .set_state(&Component::deserialize_state(&bytes).unwrap())
        .unwrap();
    assert_eq!(run(&mut other), first);
    // A changed parameter after the rollback point changes the future (the mould is gone by
    // 0.3 s, so the lift speed no longer matters: f_s does).
    c.set_state(&snap).unwrap();
    c.set("f_s", 5.0).unwrap();
    assert_ne!(run(&mut c), first);
    // Damaged blobs are refused with a reason.
    let e = Component::deserialize_state(&bytes[..bytes.len() - 10]).unwrap_err();
    assert!(e.to_string().contains("truncated"), "{e}");
    let e = Component::deserialize_state(b"not a state at all").unwrap_err();
    assert!(e.to_string().contains("magic"), "{e}");
    let mut bad = bytes.clone();
    let n = bad.len();
    bad[n / 2..].iter_mut().for_each(|b| *b = 0xff);
    assert!(Component::deserialize_state(&bad).is_err());
    // A blob that decodes but whose lists the passes would index out of bounds: the first of
    // the element CSRs (`row_start`: n + 1 starts from 0) ending past the pairs, or running
    // backwards. Refused by field, before any step reads it.
    let mut at_snap = Component::new(&small_pipe());
    at_snap
        .set_state(&Component::deserialize_state(&bytes).unwrap())
        .unwrap();
    let n = at_snap.simulation().unwrap().world().len();
    let mut head = ((n + 1) as u64).to_le_bytes().to_vec();
    head.extend_from_slice(&0u32.to_le_bytes());
    let at = bytes
        .windows(head.len())
        .position(|w| w == head)
        .expect("row_start in the blob")
        + 8;
    let start = |bytes: &[u8], k: usize| {
        u32::from_le_bytes(bytes[at + 4 * k..at + 4 * k + 4].try_into().unwrap())
    };
    let mut past = bytes.clone();
    past[at + 4 * n..at + 4 * n + 4].copy_from_slice(&(start(&bytes, n) + 7).to_le_bytes());
    let mut back = bytes.clone();
    let raised = start(&bytes, n / 2 + 1) + 1;
    back[at + 4 * (n / 2)..at + 4 * (n / 2) + 4].copy_from_slice(&raised.to_le_bytes());
    for (what, blob) in [("past the pairs", past), ("backwards", back)] {
        let e = Component::deserialize_state(&blob).unwrap_err();
        assert!(e.to_string().contains("row_start"), "{what}: {e}");
    }
    // A snapshot of another scenario is refused.
    let mut cone = Component::new(&Scenario::builtin("mortar-cone").unwrap());
    let e = cone.set_state(&snap).unwrap_err();
    assert!(e.to_string().contains("pipe-3"), "{e}");
}

/// A state taken before the first step (elements placed, no neighbour lists yet, a rebuild
/// pending) passes the read-back check and continues as the original does.
#[test]
fn a_state_taken_before_the_first_step_reads_back() {
    let mut c = stepping();
    let bytes = Component::serialize_state(&c.get_state().unwrap()).unwrap();
    let mut other = Component::new(&small_pipe());
    other
        .set_state(&Component::deserialize_state(&bytes).unwrap())
        .unwrap();
    c.do_step(0.0, 0.05).unwrap();
    other.do_step(0.0, 0.05).unwrap();
    assert_eq!(outputs(&other), outputs(&c));
}

/// `scmflow run` steps through the component: its outcome equals a component driven by hand.
#[test]
fn parameters_set_before_initialisation_reach_the_run() {
    let mut c = Component::new(&small_pipe());
    c.set("f_s", 40.0).unwrap();
    c.set("h", 0.3).unwrap();
    c.enter_initialization_mode(0.0, Some(0.2)).unwrap();
    c.exit_initialization_mode().unwrap();
    let r = c.do_step(0.0, 1.0).unwrap();
    assert!(r.terminate_simulation);
    let o = c.outcome().unwrap();
    assert_eq!((o.f_s, o.h), (40.0, 0.3));
    assert!((o.sim_time_s - 0.2).abs() < 1e-3, "{}", o.sim_time_s);
}

/// The batch runs (`reproduce`, `calibrate`, `sweep`) step through the component; their
/// outcome is the plain simulation's, bit for bit (so cached results stay valid).
#[test]
fn batch_runs_through_the_component_equal_the_simulation() {
    let mut s = small_pipe();
    s.apply_set("procedure.max_time=0.4").unwrap();
    let a = scmflow::cosim::run_scenario(&s).unwrap();
    let b = scmflow::sim::Simulation::new(&s)
        .unwrap()
        .run_to_end(|_| {})
        .unwrap();
    assert_eq!(a.steps, b.steps);
    let bits = |o: &scmflow::sim::RunOutcome| o.spread_mm.map(|d| [d[0].to_bits(), d[1].to_bits()]);
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.max_overlap_ratio.to_bits(), b.max_overlap_ratio.to_bits());
}
