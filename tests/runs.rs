//! Whole runs on small configurations: determinism, a column released by a lifted cylinder.

use scmflow::scenario::Scenario;
use scmflow::sim::Simulation;

/// A small pipe cone (Ø50 × 50 mm): about 170 elements as a quarter, 700 full; seconds to run.
fn small_pipe() -> Scenario {
    let mut s = Scenario::builtin("pipe-3").unwrap();
    for kv in [
        "apparatus.bottom_diameter=0.05",
        "apparatus.top_diameter=0.05",
        "apparatus.height=0.05",
        "apparatus.plate_size=0.5",
        "procedure.settle_time=0.05",
        "procedure.lift_speed=0.5",
    ] {
        s.apply_set(kv).unwrap();
    }
    s
}

fn state_bits(sim: &Simulation) -> Vec<u64> {
    let w = sim.world();
    let mut v: Vec<u64> = Vec::new();
    for (b, id) in w.bodies().iter().zip(w.ids()) {
        v.push(*id as u64);
        for x in [b.pos, b.vel, b.omega, b.force, b.torque] {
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
/// and the element order) with 1 and 2 threads — through filling, levelling, lifting and flow,
/// across many neighbour-list rebuilds and reorders. The block size is fixed and every sum runs
/// in a fixed order, so this must hold exactly.
#[test]
fn one_and_two_threads_are_bit_identical() {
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
