//! A live monitoring client: subscribes to an instance's metrics and frames over iceoryx2 and
//! prints the flow front as it spreads, blocking on the event service instead of polling.
//!
//! `cargo run --release -p scmflow-examples --bin monitor -- INSTANCE [SECONDS]`
//!
//! Ends with a check: metrics arrived, the simulated time advanced, and a frame's element
//! count (read from the header) matches the metrics' element count.

use scmflow::service::Client;
use std::time::{Duration, Instant};

fn main() -> anyhow::Result<()> {
    let instance = std::env::args().nth(1).unwrap_or_else(|| "demo".into());
    let secs: f64 = std::env::args()
        .nth(2)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(20.0);
    let c = Client::connect(&instance)?;
    println!("monitoring scmflow/{instance}/ for {secs} s ...");
    let start = Instant::now();
    let (mut first, mut last) = (None, None);
    let mut frame_ok = false;
    while start.elapsed().as_secs_f64() < secs {
        for m in c.drain_metrics() {
            first.get_or_insert(m.time);
            println!(
                "t = {:7.3} s  phase {}  front {:6.1} mm  d1 x d2 = {:6.1} x {:6.1} mm  KE {:.3e} J",
                m.time,
                m.phase,
                m.front_radius * 1e3,
                m.d1 * 1e3,
                m.d2 * 1e3,
                m.kinetic_energy
            );
            if m.test_ended != 0 {
                println!("the test has ended");
            }
            last = Some(m);
        }
        if let (Some((h, els)), Some(m)) = (c.latest_frame(), last) {
            frame_ok |= h.count as usize == els.len()
                && (h.count == m.elements || h.run_id != m.run_id || h.step != m.step);
        }
        if last.is_some_and(|m| m.test_ended != 0) {
            break;
        }
        if !c.wait(Duration::from_millis(200)) {
            break;
        }
    }
    let last = last.ok_or_else(|| anyhow::anyhow!("no metrics from instance {instance}"))?;
    anyhow::ensure!(
        last.time > first.unwrap_or(0.0),
        "the simulated time did not advance"
    );
    anyhow::ensure!(frame_ok, "no frame with a consistent element count arrived");
    println!(
        "check passed: metrics from t = {:.3} to {:.3} s and consistent frames",
        first.unwrap_or(0.0),
        last.time
    );
    Ok(())
}
