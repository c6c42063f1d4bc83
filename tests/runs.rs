//! Whole runs on small configurations: determinism, a column released by a lifted cylinder.

use scmflow::scenario::Scenario;
use scmflow::sim::Simulation;

/// A small pipe cone (Ø50 × 50 mm): about 170 elements as a quarter, 700 full; seconds to run.
pub fn small_pipe() -> Scenario {
    let mut s = Scenario::builtin("pipe-3").unwrap();
    for kv in [
        "apparatus.bottom_diameter=0.05",
        "apparatus.top_diameter=0.05",
        "apparatus.height=0.05",
        "apparatus.plate_size=0.5",
        "procedure.settle_time=0.05",
        "procedure.lift_speed=0.5",
        "f_s=80",
        // The paper's model: the physics tests check it, not the calibrated default.
        "effects.plastic_viscosity=0",
    ] {
        s.apply_set(kv).unwrap();
    }
    s
}

fn state_bits(sim: &Simulation) -> Vec<u64> {
    let w = sim.world();
    let mut v: Vec<u64> = Vec::new();
    for ((b, l), id) in w.bodies().iter().zip(w.loads()).zip(w.ids()) {
        v.push(*id as u64);
        for x in [b.pos, b.vel, b.omega, l.force, l.torque] {
            v.extend(x.iter().map(|c| c.to_bits()));
        }
    }
    v
}

fn run_with_threads(s: &Scenario, threads: usize, until: f64) -> Vec<u64> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sim = Simulation::new(s).unwrap();
        sim.advance_to(until).unwrap();
        state_bits(&sim)
    })
}

/// The same scenario gives bit-identical state (positions, velocities, spins, forces, torques
/// and the element order) with 1, 2 and 3 threads — through filling, levelling, lifting and
/// flow, across many neighbour-list rebuilds and reorders, whichever thread runs which blocks
/// (on 3 threads the runs of blocks are handed out by nested joins). The block size is fixed
/// and every sum runs in a fixed order, so this must hold exactly.
#[test]
fn one_two_and_three_threads_are_bit_identical() {
    let mut s = small_pipe();
    // A full model with more than one block of elements exercises the parallel split.
    s.apply_set("symmetry=full").unwrap();
    let a = run_with_threads(&s, 1, 0.2);
    let b = run_with_threads(&s, 2, 0.2);
    assert!(
        a.len() > 2 * 256 * 16,
        "too few elements to split into blocks: {}",
        a.len() / 16
    );
    assert!(a == b, "1-thread and 2-thread states differ");
    let c = run_with_threads(&s, 3, 0.2);
    assert!(a == c, "1-thread and 3-thread states differ");
}

/// Lifting the cylinder releases the column, which slumps and spreads beyond the pipe's
/// diameter; the mould is taken away once clear, and the run ends by arrest or time.
#[test]
fn lifted_cylinder_releases_a_spreading_column() {
    let s = small_pipe();
    let out = Simulation::new(&s).unwrap();
    let mut out = out;
    out.set_until(2.0);
    let o = out.run_to_end(|_| {}).unwrap();
    let [d1, d2] = o.spread_mm.unwrap();
    assert!(
        d1 > 70.0 && d2 > 70.0,
        "no spread: {d1} x {d2} mm from a 50 mm column"
    );
    assert!(o.max_overlap_ratio < 0.2, "{}", o.max_overlap_ratio);
    assert_eq!(o.lost_bonds, 0);
}

/// A mould that carries a little mortar away on its wall frees the test once its rim is 2 r
/// above the rest. Here (a small cone at a stiff f_s, its mould at twice the mortar's strength,
/// lifted at 0.06 m/s) elements hang on the mould as it rises; before the rule, the mould could
/// not be taken away while it held them, the flow phase never began, and the run went to its
/// time limit with its spread long at rest (the gap study's slow-lift runs: 26 of 470 ended so).
/// The rim clears the slumped mortar after ≈ 0.6 s (the 36 mm cone's full height + 2 r would
/// take 0.68 s); the old rule freed this test at 2.92 s, the end of its 3 s.
#[test]
fn a_mould_that_carries_mortar_away_frees_the_test() {
    let mut s = small_cone("quarter");
    for kv in [
        "f_s=400",
        "procedure.lift_speed=0.06",
        "effects.mould_adhesion=1",
        "effects.plastic_viscosity=0",
    ] {
        s.apply_set(kv).unwrap();
    }
    let mut sim = Simulation::new(&s).unwrap();
    while !sim.phase().is_final() {
        sim.advance_to(sim.time() + 0.05).unwrap();
    }
    let o = sim.outcome();
    let h = o.history.as_ref().unwrap();
    let free = h.free_at_s.unwrap();
    assert!(
        (0.3..1.0).contains(&free),
        "free at {free} s after release (clear of the slumped mortar at ≈ 0.6 s)"
    );
    assert_eq!(o.end_reason, scmflow::sim::EndReason::Arrested, "{o:?}");
    // The mould still rises with what it carries, above the mortar on the plate.
    let w = sim.world();
    let mould = w.walls().iter().position(|w| w.name == "mould").unwrap();
    assert!(
        w.walls()[mould].active,
        "the mould was taken away: it carried nothing"
    );
    let rim = w.walls()[mould].offset.z;
    let riding = w.bodies().iter().filter(|b| b.pos.z > rim - 0.01).count();
    assert!(riding > 0, "nothing rides with the mould");
    assert!(
        riding < w.len() / 4,
        "{riding} of {} elements ride",
        w.len()
    );
}

/// A small flow cone (0.6 × the JIS cone: Ø60/Ø42 × 36 mm).
fn small_cone(symmetry: &str) -> Scenario {
    let mut s = Scenario::builtin("mortar-cone").unwrap();
    for kv in [
        "apparatus.bottom_diameter=0.06",
        "apparatus.top_diameter=0.042",
        "apparatus.height=0.036",
        "apparatus.plate_size=0.6",
        "procedure.settle_time=0.08",
        "procedure.max_time=3.0",
        "f_s=80",
    ] {
        s.apply_set(kv).unwrap();
    }
    s.apply_set(&format!("symmetry={symmetry}")).unwrap();
    s
}

/// Quarter and full models of the same cone agree. The symmetry planes are mirrors (an element
/// meets its mirror image with the element–element law), the full fill is four mirrored quarter
/// fills, and every force is computed the same way on both sides of a plane: the quarter model
/// reproduces the full model's quadrant. Compared like for like — the quarter model's axis
/// diameters against the full model's diameters along the same axes — they agree within 2 %
/// (one element diameter in ≈ 130 mm is 4 %). The full model's d1 (largest over all directions)
/// is also reported and may exceed the axis diameters: the face-centred fill spreads further
/// along its diagonals.
#[test]
fn quarter_and_full_models_agree() {
    let run = |sym: &str| {
        let mut sim = Simulation::new(&small_cone(sym)).unwrap();
        sim.set_until(3.0);
        let last = loop {
            sim.advance_to(sim.time() + 0.05).unwrap();
            if sim.phase().is_final() {
                break sim.samples().last().cloned().unwrap();
            }
        };
        (sim.outcome(), last)
    };
    let (q, _) = run("quarter");
    let (f, fs) = run("full");
    assert_eq!(f.elements, 4 * q.elements, "fills differ");
    let [q1, q2] = q.spread_mm.unwrap();
    let n = fs.front_radii.len();
    let fx = (fs.front_radii[0] + fs.front_radii[n / 2]) * 1000.0;
    let fy = (fs.front_radii[n / 4] + fs.front_radii[3 * n / 4]) * 1000.0;
    let (f1, f2) = (fx.max(fy), fx.min(fy));
    assert!(
        (q1 / f1 - 1.0).abs() < 0.02,
        "quarter d1 {q1:.1} mm vs full {f1:.1} mm"
    );
    assert!(
        (q2 / f2 - 1.0).abs() < 0.02,
        "quarter d2 {q2:.1} mm vs full {f2:.1} mm"
    );
    assert!(q1 > 80.0, "no spread: {q1}");
}

/// The hot passes compiled for AVX2 (chosen at run time where the processor has it) give the
/// same bits as the portable baseline: the same run with each, forces and torques included,
/// with the viscous term, rolling resistance and surface tension on (every branch of the
/// pair pass). On a processor without AVX2 both runs take the baseline, and the test says so.
#[test]
fn avx2_and_the_baseline_are_bit_identical() {
    use scmflow::model::isa::{self, Isa};
    let mut s = small_pipe();
    s.apply_set("symmetry=full").unwrap();
    s.apply_set("effects.plastic_viscosity=2").unwrap();
    s.apply_set("effects.rolling_resistance=0.1").unwrap();
    s.apply_set("effects.surface_tension=0.05").unwrap();
    let before = isa::current();
    isa::force(Isa::Generic);
    let a = run_with_threads(&s, 2, 0.15);
    let wide = isa::force(Isa::Avx2);
    let b = run_with_threads(&s, 2, 0.15);
    isa::force(before);
    if wide != Isa::Avx2 {
        eprintln!("this processor has no AVX2: both runs took the baseline");
    }
    assert!(a == b, "the baseline and {wide:?} states differ");
}

/// Everything a run shows: its state, its samples and its outcome, to the bit (`{:?}` of a
/// float is its shortest exact form), and how many steps had their kick and drift made ahead.
fn run_showing(s: &Scenario, until: f64, ahead: bool, threads: usize) -> (Vec<u64>, String, u64) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sim = Simulation::new(s).unwrap();
        sim.set_drift_ahead(ahead);
        sim.set_until(until);
        // In chunks, as the co-simulation steps it; the last one reaches the time limit.
        while !sim.phase().is_final() {
            sim.advance_to(sim.time() + 0.037).unwrap();
        }
        let mut outcome = sim.outcome();
        // (The two wall-clock figures are not results.)
        outcome.wall_time_s = 0.0;
        outcome.steps_per_s = 0.0;
        let shown = format!("{:?}\n{:?}", sim.samples(), outcome);
        (state_bits(&sim), shown, sim.world().drifts_ahead)
    })
}

/// A step's element pass that makes the next step's first half kick and drift
/// (`Simulation::advance_to` wherever the procedure leaves the elements alone in between)
/// changes no bit of a run: each apparatus kind, run both ways, gives the same state, samples
/// and outcome. Through filling, levelling, the release, the mould's rise and its taking away
/// (the cone), the gate's opening and the discharge (the funnel), with a pair term that adds
/// torques (rolling resistance) and a strength that changes at the samples (thixotropy), on
/// one thread and on two. And most steps did have it made ahead, or this would test nothing.
#[test]
fn the_kick_and_drift_made_ahead_change_no_bit() {
    let mut cone = small_cone("quarter");
    for kv in [
        "effects.rolling_resistance=0.1",
        "effects.thixotropy_buildup=10",
        "procedure.lift_speed=0.5",
    ] {
        cone.apply_set(kv).unwrap();
    }
    let mut funnel = Scenario::builtin("mortar-funnel").unwrap();
    for kv in [
        "apparatus.top_width=0.09",
        "apparatus.taper_height=0.06",
        "apparatus.outlet_length=0.01",
        "procedure.settle_time=0.05",
        "procedure.gate_opening=1.0",
    ] {
        funnel.apply_set(kv).unwrap();
    }
    for (name, s, until, threads) in [
        ("cone", &cone, 0.3, 1),
        ("funnel", &funnel, 0.25, 2),
        ("pipe", &small_pipe(), 0.15, 2),
    ] {
        let (bits, shown, ahead) = run_showing(s, until, true, threads);
        let (bits_off, shown_off, ahead_off) = run_showing(s, until, false, threads);
        assert_eq!(ahead_off, 0, "{name}: made ahead while off");
        assert!(
            shown == shown_off,
            "{name}: the samples or the outcome differ"
        );
        assert!(bits == bits_off, "{name}: the final states differ");
        let steps = Simulation::new(s).unwrap().world().dt();
        let steps = (until / steps) as u64;
        assert!(
            ahead > steps * 9 / 10,
            "{name}: {ahead} of ≈ {steps} steps made ahead"
        );
    }
}
