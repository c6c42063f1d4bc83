//! An external casting-process / formwork model in its own process, coupled to a running engine
//! in lockstep over iceoryx2: the engine (`scmflow serve mortar-funnel --pace lockstep`) only
//! steps when this master asks. Each communication step the master reads the discharged mass,
//! turns it into the fill height and foot pressure of a column form, and sets the funnel's
//! gate opening: fully open until the form holds its target mass, then shut.
//!
//! `cargo run --release -p scmflow-examples --bin formwork -- INSTANCE [TARGET_KG]`

use scmflow::service::Client;
use scmflow_interface::catalogue::by_name;
use scmflow_interface::ipc::{command, Command};
use std::time::Duration;

fn main() -> anyhow::Result<()> {
    let instance = std::env::args().nth(1).unwrap_or_else(|| "casting".into());
    let target: f64 = std::env::args()
        .nth(2)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(1.0);
    let mut c = Client::connect(&instance)?;
    let t = Duration::from_secs(60);
    let gate = by_name("gate_opening").expect("catalogue").value_reference;
    let (area, density) = (0.01, 2000.0);
    let (mut time, step) = (0.0, 0.02);
    let mut closed_at = None;
    let mut opening = 1.0;
    loop {
        let r = c.step(time, step, &[(gate, opening)], t)?;
        anyhow::ensure!(
            r.status == 0,
            "engine: {}",
            scmflow_interface::ipc::text(&r.reason)
        );
        time = r.last_successful_time;
        let m = r.metrics.discharged_mass;
        let height = m / (density * area);
        if closed_at.is_none() && m >= target {
            opening = 0.0;
            closed_at = Some(time);
        }
        if ((time / 0.2).round() - time / 0.2).abs() < 1e-6 {
            println!(
                "t = {time:5.2} s  poured {m:6.3} kg  form filled to {height:5.3} m  foot pressure {:5.2} kPa  gate {opening}",
                density * 9.81 * height / 1e3
            );
        }
        if r.terminate != 0 || closed_at.is_some_and(|tc| time > tc + 1.0) {
            let _ = c.command(
                Command {
                    kind: command::SHUTDOWN,
                    ..Default::default()
                },
                t,
            );
            let tc =
                closed_at.ok_or_else(|| anyhow::anyhow!("the form never reached {target} kg"))?;
            println!("gate shut at t = {tc:.2} s; poured {m:.3} kg for a target of {target} kg");
            anyhow::ensure!(
                m >= target && m < 1.3 * target,
                "poured {m:.3} kg: the coupling did not hold the target"
            );
            println!("check passed: the form holds the target mass (within 30 %)");
            return Ok(());
        }
    }
}
