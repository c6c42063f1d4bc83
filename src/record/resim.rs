//! [`resim`]: a recording's run simulated again from its metadata and compared message by
//! message.

use super::*;

/// Why a re-simulation could not be carried out (a negative verdict is not an error: it is
/// [`Resim::reproduced`] false).
#[derive(Debug, thiserror::Error)]
pub enum ResimError {
    /// Nothing to compare.
    #[error("the recording holds no readable metric sample: nothing to compare")]
    NoSamples,
    /// The component refused a call.
    #[error(transparent)]
    Component(#[from] crate::cosim::FmiError),
    /// A recorded set of a variable the catalogue does not know.
    #[error("recorded set of an unknown variable (value reference {0})")]
    UnknownVariable(u32),
    /// A recorded set of a variable that is not a Float64 input.
    #[error("recorded set of {0}, which is not a Float64 input")]
    NotSettable(&'static str),
    /// A chunk of stepping took no step.
    #[error("re-simulation made no progress at step {0}")]
    NoProgress(u64),
    /// Stepping went past the step of a control or of the last sample.
    #[error("stepping passed step {target} of a control or the last sample (at {at})")]
    Passed {
        /// The step to stop at.
        target: u64,
        /// The step reached.
        at: u64,
    },
}

/// The verdict of a re-simulation ([`resim`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Resim {
    /// Every recorded sample was re-simulated bit for bit (and at least one was compared).
    pub reproduced: bool,
    /// Recorded samples compared.
    pub samples_compared: usize,
    /// Recorded controls applied (SET and STOP that were accepted).
    pub controls_applied: usize,
    /// The recorded run did not end its test (a SIGTERM'd or killed engine): re-simulated only
    /// to its last recorded sample, and the sample counts are not compared.
    pub interrupted: bool,
    /// Where the first difference is.
    pub first_divergence: Option<String>,
}

/// Re-run a recording's scenario with its recorded controls, and compare every recorded metric
/// sample with the re-simulated one of the same step, bit for bit. Samples lost to damage are
/// not compared (the others still are); a recording without samples is an error. A run that
/// did not end its test is re-simulated to its last recorded sample only.
pub fn resim(r: &Recording, sc: &Scenario) -> Result<Resim, ResimError> {
    use crate::cosim::Component;
    use scmflow_interface::catalogue::VariableType;
    let last = r.metrics.last().ok_or(ResimError::NoSamples)?;
    let interrupted = !r.metrics.iter().any(|m| m.test_ended);
    let stop_step = interrupted.then_some(last.step);
    let mut c = Component::new(sc);
    c.enter_initialization_mode(0.0, r.until())?;
    c.exit_initialization_mode()?;
    let dt = c.simulation().map(|s| s.world().dt()).unwrap_or(1e-5);
    let mut controls: Vec<&ControlRecord> = r
        .controls
        .iter()
        .filter(|x| x.accepted && matches!(x.kind, command::SET | command::STOP))
        .collect();
    controls.sort_by_key(|x| x.step);
    let steps = |c: &Component| c.simulation().map_or(0, |s| s.world().steps);
    // Through the one driver, as `run` and `serve` step: the metrics arrive at a collector.
    let mut driver = crate::output::Driver::new(0, 0.0);
    let mut got = crate::output::Collector::default();
    driver.start(&c, &mut [&mut got]);
    let mut next = 0;
    loop {
        while next < controls.len() && controls[next].step <= steps(&c) {
            let x = controls[next];
            if x.kind == command::SET {
                let v =
                    catalogue::by_value_reference(x.vr).ok_or(ResimError::UnknownVariable(x.vr))?;
                if v.kind != VariableType::Float64 {
                    return Err(ResimError::NotSettable(v.name));
                }
                c.set_float64(&[x.vr], &[x.value])?;
            } else if let Some(s) = c.simulation_mut() {
                s.stop();
            }
            next += 1;
        }
        if c.phase().is_none_or(|p| p.is_final()) || stop_step.is_some_and(|u| steps(&c) >= u) {
            break;
        }
        let mut until = controls.get(next).map(|x| x.step);
        if let Some(u) = stop_step {
            until = Some(until.map_or(u, |x| x.min(u)));
        }
        let n = until.map_or(1000, |u| u.saturating_sub(steps(&c)).clamp(1, 1000));
        let before = steps(&c);
        let now = c.time();
        driver.advance(&mut c, now, n as f64 * dt, &mut [&mut got])?;
        if steps(&c) == before && !c.phase().is_none_or(|p| p.is_final()) {
            return Err(ResimError::NoProgress(before));
        }
        if let Some(u) = until {
            if steps(&c) > u {
                return Err(ResimError::Passed {
                    target: u,
                    at: steps(&c),
                });
            }
        }
    }
    driver.publisher.publish(&c, false, &mut [&mut got]);
    let got: Vec<MetricsRecord> = got
        .metrics
        .iter()
        .map(MetricsRecord::from_metrics)
        .collect();
    let by_step: BTreeMap<u64, &MetricsRecord> = got.iter().map(|m| (m.step, m)).collect();
    let mut divergence = None;
    for (k, rec) in r.metrics.iter().enumerate() {
        let d = match by_step.get(&rec.step) {
            None => Some(format!("no re-simulated sample at step {}", rec.step)),
            Some(sim) => first_divergence(rec, sim),
        };
        if let Some(d) = d {
            divergence = Some(format!("sample {k} (t = {} s): {d}", rec.time));
            break;
        }
    }
    let complete = r.truncated.is_none() && r.damaged.is_empty();
    if divergence.is_none() && !interrupted && complete && r.metrics.len() != got.len() {
        divergence = Some(format!(
            "{} samples recorded, {} re-simulated",
            r.metrics.len(),
            got.len()
        ));
    }
    Ok(Resim {
        reproduced: divergence.is_none(),
        samples_compared: r.metrics.len(),
        controls_applied: controls.len(),
        interrupted,
        first_divergence: divergence,
    })
}

fn first_divergence(a: &MetricsRecord, b: &MetricsRecord) -> Option<String> {
    for ((n, x), (_, y)) in a.fields().iter().zip(b.fields()) {
        if *x != y {
            return Some(format!(
                "{n}: recorded {} vs re-simulated {}",
                f64::from_bits(*x),
                f64::from_bits(y)
            ));
        }
    }
    None
}
