//! The live service's contract: service names and payload types, shared by the engine
//! (`scmflow serve`, `scmflow replay`), `scmflow watch`/`ctl` and any client.
//!
//! Every payload is `#[repr(C)]` with fixed-size fields and an explicit, versioned
//! `#[type_name]` (a client in another language must use the same name and layout: see
//! `examples/monitor/monitor.py`). Services are named `scmflow/<instance>/<kind>`.
//!
//! | service | pattern | payload |
//! |---|---|---|
//! | `frames` | publish–subscribe, slice, user header | [`Element`]`[]` + [`FrameHeader`] |
//! | `metrics` | publish–subscribe (history for late joiners) | [`Metrics`] |
//! | `control` | request–response | [`Command`] → [`Answer`] |
//! | `lockstep` | request–response | [`StepRequest`] → [`StepReply`] |
//! | `events` | event | [`event`] ids |

#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::ZeroCopySend;

/// Version of the payload layouts; part of every type name.
pub const PROTOCOL: u32 = 1;

/// The service name of `kind` for `instance`.
pub fn service_name(instance: &str, kind: &str) -> String {
    format!("scmflow/{instance}/{kind}")
}

/// Check an instance name: 1–64 characters of `[A-Za-z0-9_-]`.
pub fn check_instance(name: &str) -> Result<(), String> {
    if name.is_empty()
        || name.len() > 64
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        return Err(format!(
            "instance name `{name}` must be 1-64 characters of letters, digits, '_' and '-'"
        ));
    }
    Ok(())
}

/// Service kinds.
pub mod kind {
    /// Particle frames.
    pub const FRAMES: &str = "frames";
    /// Flow-front metrics.
    pub const METRICS: &str = "metrics";
    /// Control commands.
    pub const CONTROL: &str = "control";
    /// Lockstep stepping.
    pub const LOCKSTEP: &str = "lockstep";
    /// Events.
    pub const EVENTS: &str = "events";
}

/// Event ids on the `events` service.
pub mod event {
    /// New metrics were published.
    pub const METRICS: usize = 1;
    /// A new frame was published.
    pub const FRAME: usize = 2;
    /// The phase changed.
    pub const PHASE: usize = 3;
    /// The test ended.
    pub const ENDED: usize = 4;
    /// A control command was answered.
    pub const ANSWER: usize = 5;
    /// The engine is shutting down.
    pub const SHUTDOWN: usize = 6;
}

/// Metrics history kept for late joiners (samples).
pub const METRICS_HISTORY: usize = 256;

/// Header of a particle frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("scmflow.FrameHeader.v1")
)]
#[repr(C)]
pub struct FrameHeader {
    /// Random id of the engine run (a restarted engine counts steps from 0 again).
    pub run_id: u64,
    /// DEM step.
    pub step: u64,
    /// Simulated time \[s\].
    pub time: f64,
    /// Elements in this frame (read this, not the slice length: some bindings report bytes).
    pub count: u64,
    /// Element radius \[m\].
    pub radius: f64,
    /// 1 for a quarter model (the frame holds one quadrant), 0 for a full model.
    pub quarter: u32,
    /// Phase (catalogue numbering).
    pub phase: i32,
}

/// One element in a frame (single precision: a viewer's needs, 32 bytes).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("scmflow.Element.v1")
)]
#[repr(C)]
pub struct Element {
    /// Position \[m\].
    pub pos: [f32; 3],
    /// Velocity \[m/s\].
    pub vel: [f32; 3],
    /// Stable id.
    pub id: u32,
    /// Speed \[m/s\] (for colouring).
    pub speed: f32,
}

/// Number of front bins in [`Metrics::front_radii`].
pub const FRONT_BINS: usize = crate::catalogue::FRONT_BINS;

/// The catalogue's outputs at one instant, with the inputs in force.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("scmflow.Metrics.v1")
)]
#[repr(C)]
pub struct Metrics {
    /// Run id (see [`FrameHeader::run_id`]).
    pub run_id: u64,
    /// DEM step.
    pub step: u64,
    /// Simulated time \[s\].
    pub time: f64,
    /// Phase (catalogue numbering).
    pub phase: i32,
    /// 1 once the test has ended.
    pub test_ended: u32,
    /// Elements in the domain.
    pub elements: u64,
    /// d1 \[m\].
    pub d1: f64,
    /// d2 \[m\].
    pub d2: f64,
    /// Γm \[-\].
    pub gamma_m: f64,
    /// Mean front radius \[m\].
    pub front_radius: f64,
    /// Front speed \[m/s\].
    pub front_speed: f64,
    /// Discharged mass \[kg\].
    pub discharged_mass: f64,
    /// Funnel time \[s\] (0 until known).
    pub funnel_time: f64,
    /// Rm \[-\] (0 until known).
    pub r_m: f64,
    /// Kinetic energy \[J\].
    pub kinetic_energy: f64,
    /// Load on the mould \[N\].
    pub mould_load: f64,
    /// Load on the plate / gate \[N\].
    pub plate_load: f64,
    /// Largest overlap / r \[-\].
    pub max_overlap_ratio: f64,
    /// Lift speed in force \[m/s\].
    pub lift_speed: f64,
    /// Gate opening in force \[-\].
    pub gate_opening: f64,
    /// f_s in force \[Pa\].
    pub f_s: f64,
    /// h in force \[-\].
    pub h: f64,
    /// Front radius per angular bin \[m\].
    pub front_radii: [f64; FRONT_BINS],
}

impl Default for Metrics {
    fn default() -> Self {
        // SAFETY: every field is an integer or a float, for which all-zero bytes are valid.
        unsafe { core::mem::zeroed() }
    }
}

/// Control command kinds ([`Command::kind`]).
pub mod command {
    /// Set the variable `vr` to `value` at the next step boundary.
    pub const SET: u32 = 1;
    /// Pause stepping.
    pub const PAUSE: u32 = 2;
    /// Resume stepping.
    pub const RESUME: u32 = 3;
    /// Step `count` DEM steps, then pause.
    pub const STEP: u32 = 4;
    /// Step to simulated time `value`, then pause.
    pub const STEP_TO: u32 = 5;
    /// Stop the run (the engine keeps serving its last state until shut down).
    pub const STOP: u32 = 6;
    /// No change: answer with the current step (a ping).
    pub const STATUS: u32 = 7;
    /// Shut the engine process down.
    pub const SHUTDOWN: u32 = 8;
}

/// A control command.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("scmflow.Command.v1")
)]
#[repr(C)]
pub struct Command {
    /// Client's sequence number, echoed in the answer.
    pub seq: u64,
    /// One of [`command`].
    pub kind: u32,
    /// Value reference for SET.
    pub vr: u32,
    /// Value for SET, time for STEP_TO.
    pub value: f64,
    /// Steps for STEP.
    pub count: u64,
}

/// Length of a reason text.
pub const REASON_LEN: usize = 160;

/// Answer codes ([`Answer::code`]).
pub mod code {
    /// Accepted.
    pub const ACCEPTED: u32 = 0;
    /// Unknown command kind.
    pub const UNKNOWN_COMMAND: u32 = 1;
    /// Unknown value reference.
    pub const UNKNOWN_REFERENCE: u32 = 2;
    /// NaN or infinite value.
    pub const NOT_FINITE: u32 = 3;
    /// Out of range.
    pub const OUT_OF_RANGE: u32 = 4;
    /// A fixed parameter or an output.
    pub const NOT_SETTABLE: u32 = 5;
    /// Not allowed in the current state.
    pub const WRONG_STATE: u32 = 6;
}

/// The answer to one command.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("scmflow.Answer.v1")
)]
#[repr(C)]
pub struct Answer {
    /// The command's sequence number.
    pub seq: u64,
    /// Run id.
    pub run_id: u64,
    /// The step at which it takes effect (accepted) or the current step (rejected).
    pub step: u64,
    /// Simulated time now \[s\].
    pub time: f64,
    /// One of [`code`].
    pub code: u32,
    /// 1 while paused.
    pub paused: u32,
    /// Why, as UTF-8, NUL-padded.
    pub reason: [u8; REASON_LEN],
}

impl Default for Answer {
    fn default() -> Self {
        Self {
            seq: 0,
            run_id: 0,
            step: 0,
            time: 0.0,
            code: 0,
            paused: 0,
            reason: [0; REASON_LEN],
        }
    }
}

impl Answer {
    /// Whether the command was accepted.
    pub fn accepted(&self) -> bool {
        self.code == code::ACCEPTED
    }
    /// The reason as text.
    pub fn reason(&self) -> String {
        text(&self.reason)
    }
    /// Set the reason (cut at a character boundary to fit).
    pub fn set_reason(&mut self, s: &str) {
        self.reason = pack(s);
    }
}

/// NUL-padded UTF-8 of at most [`REASON_LEN`] bytes.
pub fn pack(s: &str) -> [u8; REASON_LEN] {
    let mut out = [0u8; REASON_LEN];
    let mut n = s.len().min(REASON_LEN);
    while !s.is_char_boundary(n) {
        n -= 1;
    }
    out[..n].copy_from_slice(&s.as_bytes()[..n]);
    out
}

/// The text of a NUL-padded buffer.
pub fn text(b: &[u8]) -> String {
    let n = b.iter().position(|c| *c == 0).unwrap_or(b.len());
    String::from_utf8_lossy(&b[..n]).into_owned()
}

/// Most variables a lockstep request may set before its step.
pub const MAX_SETS: usize = 8;

/// A lockstep request: set inputs, then `do_step(current, size)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("scmflow.StepRequest.v1")
)]
#[repr(C)]
pub struct StepRequest {
    /// Current communication point \[s\].
    pub current: f64,
    /// Communication step size \[s\] (0: only set, do not step).
    pub size: f64,
    /// Number of entries used in `vrs`/`values`.
    pub n_sets: u32,
    /// Padding.
    pub reserved: u32,
    /// Value references to set first.
    pub vrs: [u32; MAX_SETS],
    /// Their values.
    pub values: [f64; MAX_SETS],
}

/// The reply to a lockstep request.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("scmflow.StepReply.v1")
)]
#[repr(C)]
pub struct StepReply {
    /// 0 OK, 3 error (FMI status numbering).
    pub status: i32,
    /// The test has ended.
    pub terminate: u32,
    /// The step ended early.
    pub early_return: u32,
    /// Padding.
    pub reserved: u32,
    /// Time reached \[s\].
    pub last_successful_time: f64,
    /// Outputs after the step.
    pub metrics: Metrics,
    /// Why, on error.
    pub reason: [u8; REASON_LEN],
}

impl Default for StepReply {
    fn default() -> Self {
        Self {
            status: 0,
            terminate: 0,
            early_return: 0,
            reserved: 0,
            last_successful_time: 0.0,
            metrics: Metrics::default(),
            reason: [0; REASON_LEN],
        }
    }
}
