//! The co-simulation component: the engine behind an FMU-like stepping interface, in FMI 3.0
//! vocabulary.
//!
//! [`Component`] wraps one [`Simulation`] with the FMI state machine
//!
//! ```text
//!  new ──► Instantiated ──enter_initialization_mode──► InitializationMode
//!                                                        │ exit_initialization_mode (fills)
//!                                                        ▼
//!  Terminated ◄──terminate── StepMode ◄──do_step── StepMode
//!      └──────reset──────► Instantiated (any state but Failed's successors)
//! ```
//!
//! and variables addressed by value reference from the catalogue in `scmflow-interface`. Every
//! call checks the state it is made in; an unknown value reference, a value out of range, a
//! non-finite value, a fixed parameter set after initialisation or an output being set is an
//! [`FmiError`] with a message, never undefined behaviour. `do_step` substeps the DEM (its dt is
//! far below any sensible communication step) and returns early when the test ends (arrest,
//! funnel empty or jammed) or when the master asks for it from the intermediate-update
//! callback. State can be taken and restored ([`Component::get_state`],
//! [`Component::set_state`]) and serialised to bytes for rollback across processes.
//!
//! Every front end steps the engine through this one type: `scmflow run`, the FMU's C ABI
//! (`crate::fmi`), the live service.

use crate::math::Real;
use crate::scenario::{Scenario, ScenarioConfig};
use crate::sim::{Phase, RunOutcome, Sample, Simulation};
use scmflow_interface::catalogue::{self, Causality, Variability, Variable, VariableType};
use scmflow_interface::FRONT_BINS;
use serde::{Deserialize, Serialize};

mod error;
mod state;
mod variables;

pub use error::{ComponentState, FmiError};

/// What `do_step` reports (FMI 3.0 `fmi3DoStep` out-arguments).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepResult {
    /// An event happened in the step (the phase changed).
    pub event_encountered: bool,
    /// The test has ended: the master should stop.
    pub terminate_simulation: bool,
    /// The step ended before `current + step_size`.
    pub early_return: bool,
    /// The time the component reached.
    pub last_successful_time: f64,
}

/// Mutable state of a component that a snapshot carries.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Core {
    state: ComponentState,
    /// The scenario with every parameter set so far (filled in at `exit_initialization_mode`).
    #[serde(with = "toml_config")]
    cfg: ScenarioConfig,
    sim: Option<Simulation>,
    /// Communication time: the last `current + step_size` reached.
    time: f64,
    /// Outputs at `time` (sampled at the end of each step).
    sample: Option<Sample>,
    start_time: f64,
    stop_time: Option<f64>,
}

/// A snapshot of a component (FMI `FMUState`).
#[derive(Clone, Debug)]
pub struct ComponentSnapshot(Box<Core>);

/// The co-simulation component.
#[derive(Clone, Debug)]
pub struct Component {
    base: ScenarioConfig,
    core: Core,
}

/// The state blob's format; bumped whenever the serialised layout changes, so that a blob of
/// another build is refused instead of misread (2: effect values by name in the material,
/// pair terms out of the contact parameters; 3: the world's `drifted`, whether its elements
/// have made the next step's kick and drift; 4: no pair loads, which the first pass makes;
/// 5: the watched pairs and the watch's gap and motion, which decide the next rebuild).
const STATE_MAGIC: &[u8; 8] = b"SCMFSTA5";

/// The intermediate-update callback's answer: go on, or return early.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Intermediate {
    /// Go on stepping.
    Continue,
    /// Return now with `early_return = true`.
    ReturnEarly,
}

impl Component {
    /// A component for `scenario`, in `Instantiated`.
    pub fn new(scenario: &Scenario) -> Self {
        let cfg = scenario.config().clone();
        Self {
            core: Core {
                state: ComponentState::Instantiated,
                cfg: cfg.clone(),
                sim: None,
                time: 0.0,
                sample: None,
                start_time: 0.0,
                stop_time: None,
            },
            base: cfg,
        }
    }

    /// Current state.
    pub fn state(&self) -> ComponentState {
        self.core.state
    }

    /// The scenario with the parameters set so far.
    pub fn config(&self) -> &ScenarioConfig {
        &self.core.cfg
    }

    /// The simulation (after `exit_initialization_mode`).
    pub fn simulation(&self) -> Option<&Simulation> {
        self.core.sim.as_ref()
    }

    /// Mutable access to the simulation for front ends that need more than the variables
    /// (e.g. `--until`). Changes must happen at step boundaries, which is the only time a
    /// caller can hold this.
    pub fn simulation_mut(&mut self) -> Option<&mut Simulation> {
        self.core.sim.as_mut()
    }

    /// The run's outcome so far (after `exit_initialization_mode`).
    pub fn outcome(&self) -> Option<RunOutcome> {
        self.core.sim.as_ref().map(|s| s.outcome())
    }

    /// Communication time \[s\].
    pub fn time(&self) -> f64 {
        self.core.time
    }

    fn require(
        &self,
        call: &'static str,
        ok: &[ComponentState],
        allowed: &'static str,
    ) -> Result<(), FmiError> {
        if ok.contains(&self.core.state) {
            Ok(())
        } else {
            Err(FmiError::WrongState {
                call,
                state: self.core.state,
                allowed,
            })
        }
    }

    /// `fmi3EnterInitializationMode`. `stop_time` ends the run there (as `--until`).
    pub fn enter_initialization_mode(
        &mut self,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<(), FmiError> {
        use ComponentState::*;
        self.require("enter_initialization_mode", &[Instantiated], "instantiated")?;
        if !start_time.is_finite() || start_time != 0.0 {
            return Err(FmiError::BadStep(format!(
                "start time must be 0 (the test starts with filling), got {start_time}"
            )));
        }
        if let Some(t) = stop_time {
            if !(t.is_finite() && t > 0.0) {
                return Err(FmiError::BadStep(format!(
                    "stop time must be a positive number of seconds, got {t}"
                )));
            }
        }
        self.core.start_time = start_time;
        self.core.stop_time = stop_time;
        self.core.state = InitializationMode;
        Ok(())
    }

    /// `fmi3ExitInitializationMode`: builds and fills the apparatus with the parameters set.
    pub fn exit_initialization_mode(&mut self) -> Result<(), FmiError> {
        use ComponentState::*;
        self.require(
            "exit_initialization_mode",
            &[InitializationMode],
            "initialization mode",
        )?;
        let mut sim = Simulation::from_config(self.core.cfg.clone())?;
        if let Some(t) = self.core.stop_time {
            sim.set_until(t);
        }
        self.core.sample = Some(sim.measure());
        self.core.sim = Some(sim);
        self.core.time = self.core.start_time;
        self.core.state = StepMode;
        Ok(())
    }

    /// `fmi3DoStep` without an intermediate-update callback.
    pub fn do_step(&mut self, current: f64, step_size: f64) -> Result<StepResult, FmiError> {
        self.do_step_with(current, step_size, |_| Intermediate::Continue)
    }

    /// `fmi3DoStep`: advance from `current` by `step_size`, calling `intermediate` with the
    /// simulated time about every output interval (the master may ask to return early).
    pub fn do_step_with(
        &mut self,
        current: f64,
        step_size: f64,
        mut intermediate: impl FnMut(f64) -> Intermediate,
    ) -> Result<StepResult, FmiError> {
        self.require("do_step", &[ComponentState::StepMode], "step mode")?;
        if !(step_size.is_finite() && step_size > 0.0) {
            return Err(FmiError::BadStep(format!(
                "communication step size must be positive and finite, got {step_size}"
            )));
        }
        let sim = self.core.sim.as_mut().expect("step mode has a simulation");
        let dt = sim.world().dt();
        let tol = (0.5 * dt).max(1e-9 * current.abs());
        if !current.is_finite() || (current - self.core.time).abs() > tol {
            return Err(FmiError::BadStep(format!(
                "current communication point {current} s does not match the component's time {} s \
                 (roll back with set_state to step from an earlier time)",
                self.core.time
            )));
        }
        let target = current + step_size;
        if target <= current {
            return Err(FmiError::BadStep(format!(
                "communication step size {step_size:e} s does not advance the time {current} s \
                 (below its floating-point resolution)"
            )));
        }
        let before = sim.phase();
        let chunk = sim.config().procedure.output_interval;
        let mut early = false;
        let run = (|| -> Result<(), crate::model::ModelError> {
            while !sim.phase().is_final() && sim.time() < target - 0.5 * dt {
                let next = (sim.time() + chunk).min(target);
                let steps = sim.world().steps;
                sim.advance_to(next)?;
                if sim.world().steps == steps && !sim.phase().is_final() {
                    // `next` was within half a step (a chunk shorter than dt): take the step,
                    // so that every pass of this loop progresses.
                    sim.step()?;
                }
                if sim.time() < target - 0.5 * dt
                    && !sim.phase().is_final()
                    && intermediate(sim.time()) == Intermediate::ReturnEarly
                {
                    early = true;
                    break;
                }
            }
            Ok(())
        })();
        if let Err(e) = run {
            self.core.time = sim.time();
            self.core.sample = Some(sim.measure());
            self.core.state = ComponentState::Failed;
            return Err(FmiError::Model(e));
        }
        let ended = sim.phase().is_final();
        let short = ended && sim.time() < target - 0.5 * dt;
        let reached = !(early || short);
        self.core.time = if reached { target } else { sim.time() };
        self.core.sample = Some(
            sim.samples()
                .last()
                .cloned()
                .unwrap_or_else(|| sim.measure()),
        );
        if let Some(s) = &mut self.core.sample {
            // The sampled phase lags by up to one output interval; report the current one.
            s.phase = sim.phase();
        }
        Ok(StepResult {
            event_encountered: sim.phase() != before,
            terminate_simulation: ended,
            early_return: !reached,
            last_successful_time: self.core.time,
        })
    }

    /// `fmi3Terminate`.
    pub fn terminate(&mut self) -> Result<(), FmiError> {
        use ComponentState::*;
        self.require("terminate", &[StepMode, Failed], "step mode, failed")?;
        self.core.state = Terminated;
        Ok(())
    }

    /// `fmi3Reset`: back to `Instantiated` with the scenario's values.
    pub fn reset(&mut self) {
        *self = Component {
            core: Core {
                state: ComponentState::Instantiated,
                cfg: self.base.clone(),
                sim: None,
                time: 0.0,
                sample: None,
                start_time: 0.0,
                stop_time: None,
            },
            base: self.base.clone(),
        };
    }

    /// Current phase, if stepping has started.
    pub fn phase(&self) -> Option<Phase> {
        self.core.sim.as_ref().map(|s| s.phase())
    }

    /// The outputs at the communication time.
    pub fn sample(&self) -> Option<&Sample> {
        self.core.sample.as_ref()
    }
}

/// Run a scenario to the end of its test through the component, one output interval per
/// communication step (the batch runs of `reproduce`, `calibrate` and `sweep`).
pub fn run_scenario(sc: &Scenario) -> Result<RunOutcome, FmiError> {
    let mut c = Component::new(sc);
    c.enter_initialization_mode(0.0, None)?;
    c.exit_initialization_mode()?;
    let step = sc.config().procedure.output_interval;
    while !c.do_step(c.time(), step)?.terminate_simulation {}
    Ok(c.outcome().expect("stepping"))
}

impl ComponentSnapshot {
    /// Approximate size in memory \[bytes\] (the world dominates).
    pub fn memory_bytes(&self) -> usize {
        self.0.sim.as_ref().map_or(0, |s| s.world().memory_bytes())
    }
}

/// Bin `k` of [`FRONT_BINS`] from a front with any number of bins (nearest bin).
pub fn resample(radii: &[Real], k: usize) -> f64 {
    if radii.is_empty() {
        return 0.0;
    }
    if radii.len() == FRONT_BINS {
        return radii[k];
    }
    let j = ((k as f64 + 0.5) * radii.len() as f64 / FRONT_BINS as f64) as usize;
    radii[j.min(radii.len() - 1)]
}

/// The scenario travels inside a state blob as TOML text (its serde form has defaults and
/// optional fields that a positional binary format cannot carry).
pub(crate) mod toml_config {
    use crate::scenario::ScenarioConfig;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(c: &ScenarioConfig, s: S) -> Result<S::Ok, S::Error> {
        let text = toml::to_string(c).map_err(serde::ser::Error::custom)?;
        s.serialize_str(&text)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<ScenarioConfig, D::Error> {
        let text = String::deserialize(d)?;
        toml::from_str(&text).map_err(serde::de::Error::custom)
    }
}
