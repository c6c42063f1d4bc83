//! Library use without the CLI: run a small flow cone step by step through the stepping facade
//! and print the spread radius against time, then check the outcome.
//!
//! ```text
//! cargo run --release -p scmflow-examples --bin spread_curve
//! ```

use scmflow::scenario::Scenario;
use scmflow::sim::Simulation;

fn main() -> anyhow::Result<()> {
    let mut sc = Scenario::builtin("mortar-cone")?;
    // A smaller cone (0.6 × JIS) so the example runs in seconds.
    for kv in [
        "apparatus.bottom_diameter=0.06",
        "apparatus.top_diameter=0.042",
        "apparatus.height=0.036",
        "apparatus.plate_size=0.6",
        "settle_time=0.08",
        "f_s=80",
    ] {
        sc.apply_set(kv)?;
    }
    let mut sim = Simulation::new(&sc)?;
    sim.set_until(3.0);
    println!("t [s]   phase       mean front radius [mm]");
    while !sim.phase().is_final() {
        sim.advance_to(sim.time() + 0.1)?;
        if let Some(s) = sim.samples().last() {
            println!(
                "{:5.2}   {:<10}  {:6.1}",
                s.t,
                format!("{:?}", s.phase),
                s.front_radius * 1000.0
            );
        }
    }
    let out = sim.outcome();
    let [d1, d2] = out.spread_mm.expect("a cone test has a spread");
    println!(
        "final spread {d1:.0} x {d2:.0} mm after {:.2} s ({:?})",
        out.sim_time_s, out.end_reason
    );
    // The released cone must have spread beyond its 60 mm base.
    assert!(d1 > 60.0 && d2 > 60.0, "the cone did not spread");
    Ok(())
}
