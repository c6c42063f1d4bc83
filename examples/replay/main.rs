//! Reads an scmflow MCAP recording with the `mcap` crate directly (no scmflow reader) and
//! computes the spread curve: mean flow-front radius against time, and the final d1 × d2.
//!
//! `cargo run --release -p scmflow-examples --bin replay_spread -- FILE.mcap`

fn main() -> anyhow::Result<()> {
    let path = std::env::args()
        .nth(1)
        .ok_or_else(|| anyhow::anyhow!("usage: replay_spread FILE.mcap"))?;
    let bytes = std::fs::read(&path)?;
    let mut curve = Vec::new();
    for m in mcap::MessageStream::new(&bytes)? {
        let m = m?;
        if m.channel.topic == "/metrics" {
            let v: serde_json::Value = serde_json::from_slice(&m.data)?;
            let f = |k: &str| v[k].as_f64().unwrap_or(0.0);
            curve.push((f("time"), f("front_radius"), f("d1"), f("d2")));
        }
    }
    anyhow::ensure!(!curve.is_empty(), "{path} has no /metrics messages");
    println!("  t [s]   front radius [mm]");
    let every = (curve.len() / 20).max(1);
    for (t, r, _, _) in curve.iter().step_by(every) {
        println!(
            "{t:7.3} {:12.1}  {}",
            r * 1e3,
            "#".repeat((r * 1e3 / 5.0) as usize)
        );
    }
    let (t, _, d1, d2) = curve[curve.len() - 1];
    println!(
        "final at t = {t:.3} s: d1 x d2 = {:.1} x {:.1} mm ({} samples)",
        d1 * 1e3,
        d2 * 1e3,
        curve.len()
    );
    anyhow::ensure!(
        curve.windows(2).all(|w| w[1].0 >= w[0].0),
        "metrics are not in time order"
    );
    Ok(())
}
