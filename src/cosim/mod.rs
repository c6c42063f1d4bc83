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

/// Where the component is in the FMI state machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ComponentState {
    /// Created; parameters may be set.
    Instantiated,
    /// Between `enter_initialization_mode` and `exit_initialization_mode`.
    InitializationMode,
    /// Stepping.
    StepMode,
    /// After `terminate`: outputs may be read, nothing stepped.
    Terminated,
    /// A step failed (an instability): outputs may be read; `reset` or `set_state` recover.
    Failed,
}

impl std::fmt::Display for ComponentState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = match self {
            ComponentState::Instantiated => "instantiated",
            ComponentState::InitializationMode => "initialization mode",
            ComponentState::StepMode => "step mode",
            ComponentState::Terminated => "terminated",
            ComponentState::Failed => "failed",
        };
        f.write_str(s)
    }
}

/// Why a call was refused or failed. The component is unchanged by a refused call.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FmiError {
    /// The call is not allowed in the current state.
    #[error("{call} is not allowed in {state} (allowed in: {allowed})")]
    WrongState {
        /// The call.
        call: &'static str,
        /// The state the component is in.
        state: ComponentState,
        /// Where it is allowed.
        allowed: &'static str,
    },
    /// No variable has this value reference.
    #[error("unknown value reference {0}")]
    UnknownValueReference(u32),
    /// The variable exists but not with this type.
    #[error("value reference {vr} ({name}) is a {kind:?} variable, not {asked}")]
    WrongType {
        /// Value reference.
        vr: u32,
        /// Its name.
        name: &'static str,
        /// Its type.
        kind: VariableType,
        /// The accessor used.
        asked: &'static str,
    },
    /// The variable cannot be set now.
    #[error("{name} (value reference {vr}) cannot be set {why}")]
    NotSettable {
        /// Value reference.
        vr: u32,
        /// Its name.
        name: &'static str,
        /// Why.
        why: &'static str,
    },
    /// NaN or infinite.
    #[error("{name} (value reference {vr}) must be finite, got {value}")]
    NotFinite {
        /// Value reference.
        vr: u32,
        /// Its name.
        name: &'static str,
        /// The value.
        value: f64,
    },
    /// Outside [min, max].
    #[error("{name} = {value} is out of range [{min}, {max}] {unit}")]
    OutOfRange {
        /// Its name.
        name: &'static str,
        /// The value.
        value: f64,
        /// Smallest allowed.
        min: f64,
        /// Largest allowed.
        max: f64,
        /// Unit.
        unit: &'static str,
    },
    /// The value buffer does not match the value references.
    #[error("{call}: {values} values given for value references needing {needed}")]
    BufferSize {
        /// The call.
        call: &'static str,
        /// Values given.
        values: usize,
        /// Values the references need.
        needed: usize,
    },
    /// A do_step argument is wrong.
    #[error("do_step: {0}")]
    BadStep(String),
    /// The scenario with the parameters set cannot be built, or a step went unstable.
    #[error("{0}")]
    Model(String),
    /// A state blob cannot be read.
    #[error("FMU state: {0}")]
    State(String),
}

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

const STATE_MAGIC: &[u8; 8] = b"SCMFSTA1";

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
        let mut sim = Simulation::from_config(self.core.cfg.clone())
            .map_err(|e| FmiError::Model(e.to_string()))?;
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
            return Err(FmiError::Model(e.to_string()));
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

    fn lookup(
        vr: u32,
        kind: VariableType,
        asked: &'static str,
    ) -> Result<&'static Variable, FmiError> {
        let v = catalogue::by_value_reference(vr).ok_or(FmiError::UnknownValueReference(vr))?;
        if v.kind != kind {
            return Err(FmiError::WrongType {
                vr,
                name: v.name,
                kind: v.kind,
                asked,
            });
        }
        Ok(v)
    }

    /// The current value of a scalar, or of an array's elements, as f64.
    fn values_of(&self, v: &Variable, out: &mut Vec<f64>) {
        let s = self.core.sample.as_ref();
        let sim = self.core.sim.as_ref();
        let c = &self.core.cfg;
        let f = |g: &dyn Fn(&Sample) -> f64| s.map(g).unwrap_or(0.0);
        let x = match v.name {
            "time" => self.core.time,
            "f_s" => sim.map_or(c.material.f_s, |s| s.base_f_s()),
            "h" => sim.map_or(c.material.h, |s| s.world().params().material.h),
            "lift_speed" => sim.map_or(c.procedure.lift_speed, |s| s.lift_speed()),
            "gate_opening" => sim.map_or(c.procedure.gate_opening, |s| s.gate_opening()),
            "rest_time" => c.procedure.rest_time,
            "seed" => c.procedure.seed as f64,
            "max_time" => c.procedure.max_time,
            "plastic_viscosity" => c.effects.plastic_viscosity,
            "d1" => f(&|s| s.d1),
            "d2" => f(&|s| s.d2),
            "gamma_m" => f(&|s| s.gamma_m),
            "front_radius" => f(&|s| s.front_radius),
            "front_speed" => f(&|s| s.front_speed),
            "discharged_mass" => f(&|s| s.discharged_mass),
            "funnel_time" => sim.and_then(|s| s.funnel_time()).unwrap_or(0.0),
            "r_m" => sim.and_then(|s| s.funnel_time()).map_or(0.0, |t| 10.0 / t),
            "kinetic_energy" => f(&|s| s.kinetic_energy),
            "mould_load" => sim.zip(s).map_or(0.0, |(sim, s)| sim.mould_load(s)),
            "plate_load" => sim.zip(s).map_or(0.0, |(sim, s)| sim.plate_load(s)),
            "phase" => sim.map_or(0.0, |s| s.phase() as i32 as f64),
            "elements" => sim.map_or(0.0, |s| s.world().len() as f64),
            "max_overlap_ratio" => f(&|s| s.max_overlap_ratio),
            "test_ended" => sim.map_or(0.0, |s| s.phase().is_final() as i32 as f64),
            "front_radii" => {
                let radii = s.map(|s| s.front_radii.as_slice()).unwrap_or(&[]);
                out.extend((0..FRONT_BINS).map(|k| resample(radii, k)));
                return;
            }
            other => unreachable!("catalogue variable {other} has no accessor"),
        };
        out.push(x);
    }

    fn get_values(
        &self,
        call: &'static str,
        vrs: &[u32],
        kind: VariableType,
        n: usize,
    ) -> Result<Vec<f64>, FmiError> {
        let mut out = Vec::with_capacity(n);
        for &vr in vrs {
            let v = Self::lookup(vr, kind, call)?;
            self.values_of(v, &mut out);
        }
        if out.len() != n {
            return Err(FmiError::BufferSize {
                call,
                values: n,
                needed: out.len(),
            });
        }
        Ok(out)
    }

    /// `fmi3GetFloat64`: arrays occupy their length in `values`, in order.
    pub fn get_float64(&self, vrs: &[u32], values: &mut [f64]) -> Result<(), FmiError> {
        let v = self.get_values("get_float64", vrs, VariableType::Float64, values.len())?;
        values.copy_from_slice(&v);
        Ok(())
    }

    /// `fmi3GetInt64`.
    pub fn get_int64(&self, vrs: &[u32], values: &mut [i64]) -> Result<(), FmiError> {
        let v = self.get_values("get_int64", vrs, VariableType::Int64, values.len())?;
        for (o, x) in values.iter_mut().zip(v) {
            *o = x as i64;
        }
        Ok(())
    }

    /// `fmi3GetBoolean`.
    pub fn get_boolean(&self, vrs: &[u32], values: &mut [bool]) -> Result<(), FmiError> {
        let v = self.get_values("get_boolean", vrs, VariableType::Boolean, values.len())?;
        for (o, x) in values.iter_mut().zip(v) {
            *o = x != 0.0;
        }
        Ok(())
    }

    /// One variable by name (any type, as f64; the first element of an array).
    pub fn get(&self, name: &str) -> Option<f64> {
        let v = catalogue::by_name(name)?;
        let mut out = Vec::new();
        self.values_of(v, &mut out);
        out.first().copied()
    }

    /// Check one value against its variable and the state, without changing anything.
    fn check_set(&self, v: &'static Variable, x: f64) -> Result<(), FmiError> {
        use ComponentState::*;
        let vr = v.value_reference;
        match v.causality {
            Causality::Output | Causality::Independent => {
                return Err(FmiError::NotSettable {
                    vr,
                    name: v.name,
                    why: "(it is an output)",
                })
            }
            Causality::Parameter | Causality::Input => {}
        }
        match self.core.state {
            Instantiated | InitializationMode => {}
            StepMode if v.variability != Variability::Fixed => {}
            StepMode => return Err(FmiError::NotSettable {
                vr,
                name: v.name,
                why:
                    "in step mode (it is a fixed parameter: set it before exit_initialization_mode)",
            }),
            Terminated | Failed => {
                return Err(FmiError::NotSettable {
                    vr,
                    name: v.name,
                    why: "after the run has terminated or failed (reset first)",
                })
            }
        }
        if !x.is_finite() {
            return Err(FmiError::NotFinite {
                vr,
                name: v.name,
                value: x,
            });
        }
        if x < v.min || x > v.max || (v.kind != VariableType::Float64 && x.fract() != 0.0) {
            return Err(FmiError::OutOfRange {
                name: v.name,
                value: x,
                min: v.min,
                max: v.max,
                unit: v.unit,
            });
        }
        Ok(())
    }

    /// Set one checked value.
    fn apply(&mut self, v: &'static Variable, x: f64) -> Result<(), FmiError> {
        if let Some(sim) = self.core.sim.as_mut() {
            let r = match v.name {
                "f_s" => sim.set_strength(x, sim.world().params().material.h),
                "h" => sim.set_strength(sim.base_f_s(), x),
                "lift_speed" => sim.set_lift_speed(x),
                "gate_opening" => sim.set_gate_opening(x),
                other => unreachable!("{other} is tunable but has no setter"),
            };
            return r.map_err(|e| FmiError::Model(e.to_string()));
        }
        let text = if v.kind == VariableType::Float64 {
            format!("{}={x:?}", v.scenario_path)
        } else {
            format!("{}={}", v.scenario_path, x as i64)
        };
        let mut sc = Scenario::from_config(self.core.cfg.clone());
        sc.apply_set(&text)
            .map_err(|e| FmiError::Model(format!("{}: {e}", v.name)))?;
        self.core.cfg = sc.config().clone();
        Ok(())
    }

    fn set_values(
        &mut self,
        call: &'static str,
        vrs: &[u32],
        kind: VariableType,
        values: &[f64],
    ) -> Result<(), FmiError> {
        let mut checked = Vec::with_capacity(vrs.len());
        let mut k = 0;
        for &vr in vrs {
            let v = Self::lookup(vr, kind, call)?;
            if v.len != 1 {
                return Err(FmiError::NotSettable {
                    vr,
                    name: v.name,
                    why: "(it is an output array)",
                });
            }
            let Some(&x) = values.get(k) else {
                return Err(FmiError::BufferSize {
                    call,
                    values: values.len(),
                    needed: catalogue::values_of(vrs).unwrap_or(vrs.len()),
                });
            };
            self.check_set(v, x)?;
            checked.push((v, x));
            k += 1;
        }
        if k != values.len() {
            return Err(FmiError::BufferSize {
                call,
                values: values.len(),
                needed: k,
            });
        }
        // All or nothing: every value was checked above; should a setter still refuse one,
        // what was applied before it is put back.
        let saved = (
            self.core.cfg.clone(),
            self.core.sim.as_ref().map(|s| {
                let m = &s.world().params().material;
                (s.base_f_s(), m.h, s.lift_speed(), s.gate_opening())
            }),
        );
        for (v, x) in checked {
            if let Err(e) = self.apply(v, x) {
                self.core.cfg = saved.0;
                if let (Some(sim), Some((f_s, h, lift, gate))) = (self.core.sim.as_mut(), saved.1) {
                    let _ = sim.set_strength(f_s, h);
                    let _ = sim.set_lift_speed(lift);
                    let _ = sim.set_gate_opening(gate);
                }
                return Err(e);
            }
        }
        Ok(())
    }

    /// `fmi3SetFloat64`. All values are checked before any is applied.
    pub fn set_float64(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), FmiError> {
        self.set_values("set_float64", vrs, VariableType::Float64, values)
    }

    /// `fmi3SetInt64`.
    pub fn set_int64(&mut self, vrs: &[u32], values: &[i64]) -> Result<(), FmiError> {
        let v: Vec<f64> = values.iter().map(|x| *x as f64).collect();
        self.set_values("set_int64", vrs, VariableType::Int64, &v)
    }

    /// Set one variable by name (the CLI's and the service's path).
    pub fn set(&mut self, name: &str, x: f64) -> Result<(), FmiError> {
        let v = catalogue::by_name(name)
            .ok_or_else(|| FmiError::Model(format!("unknown variable `{name}`")))?;
        self.set_values("set", &[v.value_reference], v.kind, &[x])
    }

    /// Check a set without doing it (the service answers with this before a step boundary).
    pub fn validate_set(&self, vr: u32, x: f64) -> Result<&'static Variable, FmiError> {
        let v = catalogue::by_value_reference(vr).ok_or(FmiError::UnknownValueReference(vr))?;
        if v.len != 1 {
            return Err(FmiError::NotSettable {
                vr,
                name: v.name,
                why: "(it is an output array)",
            });
        }
        self.check_set(v, x)?;
        Ok(v)
    }

    /// `fmi3GetFMUState`.
    pub fn get_state(&self) -> Result<ComponentSnapshot, FmiError> {
        use ComponentState::*;
        self.require(
            "get_state",
            &[
                Instantiated,
                InitializationMode,
                StepMode,
                Terminated,
                Failed,
            ],
            "any state",
        )?;
        Ok(ComponentSnapshot(Box::new(self.core.clone())))
    }

    /// `fmi3SetFMUState`: continue exactly from the snapshot.
    pub fn set_state(&mut self, s: &ComponentSnapshot) -> Result<(), FmiError> {
        if s.0.cfg.name != self.base.name {
            return Err(FmiError::State(format!(
                "the snapshot is of scenario `{}`, this component runs `{}`",
                s.0.cfg.name, self.base.name
            )));
        }
        self.core = (*s.0).clone();
        Ok(())
    }

    /// `fmi3SerializeFMUState`: a self-describing byte blob.
    pub fn serialize_state(s: &ComponentSnapshot) -> Result<Vec<u8>, FmiError> {
        let mut out = STATE_MAGIC.to_vec();
        let body = bincode::serialize(&*s.0).map_err(|e| FmiError::State(e.to_string()))?;
        out.extend_from_slice(&(body.len() as u64).to_le_bytes());
        out.extend_from_slice(&body);
        Ok(out)
    }

    /// `fmi3DeserializeFMUState`.
    pub fn deserialize_state(bytes: &[u8]) -> Result<ComponentSnapshot, FmiError> {
        if bytes.len() < 16 || &bytes[..8] != STATE_MAGIC {
            return Err(FmiError::State(
                "not an scmflow state (bad magic: made by another version or another FMU?)".into(),
            ));
        }
        let n = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes")) as usize;
        if bytes.len() - 16 != n {
            return Err(FmiError::State(format!(
                "truncated: the header says {n} bytes, {} follow",
                bytes.len() - 16
            )));
        }
        let core: Core =
            bincode::deserialize(&bytes[16..]).map_err(|e| FmiError::State(e.to_string()))?;
        Ok(ComponentSnapshot(Box::new(core)))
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
