//! An in-process co-simulation master: the V-funnel discharges into a formwork, and a casting
//! process model closes the funnel gate when the formwork holds its target mass.
//!
//! The engine is stepped through `scmflow::cosim::Component` (the same component the FMU and
//! the live service wrap). The master uses rollback for accuracy: before each communication
//! step it takes the component's state; if the step would overfill the formwork, it restores
//! the state and retries with half the step, down to `MIN_STEP`, and only then commands the
//! gate shut. The formwork model turns the poured mass into a fill height and the hydrostatic
//! pressure on its wall — what a formwork designer would read.
//!
//! `cargo run --release -p scmflow-examples --bin coupling [-- TARGET_FRACTION]`

use scmflow::cosim::Component;
use scmflow::scenario::Scenario;

/// Formwork: a rectangular column form 0.1 m × 0.1 m in plan.
struct Formwork {
    area_m2: f64,
    density: f64,
}

impl Formwork {
    fn height(&self, mass: f64) -> f64 {
        mass / (self.density * self.area_m2)
    }
    /// Hydrostatic pressure at the foot of the form (fresh SCC acts as a liquid) [Pa].
    fn foot_pressure(&self, mass: f64) -> f64 {
        self.density * 9.81 * self.height(mass)
    }
}

const STEP: f64 = 0.05;
const MIN_STEP: f64 = 0.003;

fn main() -> anyhow::Result<()> {
    let fraction: f64 = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(0.5);
    anyhow::ensure!(
        fraction > 0.0 && fraction < 0.95,
        "TARGET_FRACTION must be in (0, 0.95), got {fraction}"
    );
    let sc = Scenario::builtin("mortar-funnel")?;
    let density = sc.config().material.density * (1.0 - sc.config().material.void_ratio);
    let mut c = Component::new(&sc);
    c.enter_initialization_mode(0.0, Some(8.0))?;
    c.exit_initialization_mode()?;
    let filled = c.outcome().map(|o| o.fill_mass_kg).unwrap_or(0.0);
    let target = fraction * filled;
    let form = Formwork {
        area_m2: 0.01,
        density,
    };
    println!(
        "funnel holds {filled:.3} kg; the formwork wants {target:.3} kg ({:.0} %)",
        100.0 * fraction
    );
    println!("   t [s]   poured [kg]   height [m]   foot pressure [kPa]   gate");
    let mut step = STEP;
    let mut closed_at = None;
    let mut rollbacks = 0;
    loop {
        let t = c.time();
        let snap = c.get_state()?;
        let r = c.do_step(t, step)?;
        let m = c.get("discharged_mass").unwrap_or(0.0);
        if closed_at.is_none() && m > target {
            if step > MIN_STEP {
                // Overshoot: roll back and take a shorter step.
                c.set_state(&snap)?;
                step *= 0.5;
                rollbacks += 1;
                continue;
            }
            c.set("gate_opening", 0.0)?;
            closed_at = Some(c.time());
            step = STEP;
        }
        if ((c.time() / 0.25).round() - c.time() / 0.25).abs() < 1e-6 || closed_at == Some(c.time())
        {
            println!(
                "{:8.3} {:13.3} {:12.3} {:21.2}   {}",
                c.time(),
                m,
                form.height(m),
                form.foot_pressure(m) / 1e3,
                if closed_at.is_some() {
                    "closed"
                } else {
                    "open"
                }
            );
        }
        if r.terminate_simulation || closed_at.is_some_and(|tc| c.time() > tc + 1.5) {
            break;
        }
    }
    let m = c.get("discharged_mass").unwrap_or(0.0);
    let closed_at = closed_at.ok_or_else(|| anyhow::anyhow!("the target was never reached"))?;
    println!(
        "gate closed at t = {closed_at:.3} s after {rollbacks} rollbacks; poured {m:.3} kg = {:.1} % of the target; formwork filled to {:.3} m",
        100.0 * m / target,
        form.height(m)
    );
    // The gate needs time to slide shut and elements already in the outlet fall through, so a
    // little more than the target arrives; a controller that works keeps it within 15 %.
    anyhow::ensure!(
        m >= target && m < 1.15 * target,
        "poured {m:.3} kg for a target of {target:.3} kg: the controller did not hold the target"
    );
    println!("check passed: the poured mass is within 15 % above the target");
    Ok(())
}
