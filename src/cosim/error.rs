//! Where a component is in the FMI state machine, and what a call made in the wrong state or
//! with a wrong value returns.

use scmflow_interface::catalogue::VariableType;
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
#[derive(Debug, thiserror::Error)]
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
    /// The scenario with the parameters set cannot be built, a step went unstable, or the
    /// running engine refuses a value.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// A parameter set before initialisation does not fit the scenario.
    #[error("{variable}: {source}")]
    Scenario {
        /// The variable set.
        variable: &'static str,
        /// Why the scenario refuses it.
        #[source]
        source: crate::scenario::ScenarioError,
    },
    /// No variable of the catalogue has this name.
    #[error("unknown variable `{0}`")]
    UnknownName(String),
    /// A state blob cannot be read, or is not this component's.
    #[error("FMU state: {0}")]
    State(String),
    /// A state cannot be encoded, or a blob's body not decoded (bincode's error kept).
    #[error("FMU state: {0}")]
    StateCodec(#[from] bincode::Error),
}
