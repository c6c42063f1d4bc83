//! The MCAP recording's schema, next to the IPC payloads it carries ([`crate::ipc`]): the
//! topics, the metadata record's name, and the JSON messages of the `/metrics` and `/controls`
//! channels (the `/frames` channel holds `foxglove.PointCloud`s of [`crate::ipc::Element`]s, the
//! `/events` channel `{"time", "step", "event"}` objects). A reader in another program needs
//! this module and the MCAP crate, not the engine.

use crate::catalogue;
use crate::ipc::{command, Metrics, FRONT_BINS};
use serde::{Deserialize, Serialize};

/// Metadata record name.
pub const METADATA: &str = "scmflow";

/// Topics.
pub mod topic {
    /// Metrics.
    pub const METRICS: &str = "/metrics";
    /// Particle frames.
    pub const FRAMES: &str = "/frames";
    /// Controls.
    pub const CONTROLS: &str = "/controls";
    /// Events.
    pub const EVENTS: &str = "/events";
}

/// Metrics as recorded (JSON), field names as in the catalogue.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsRecord {
    /// Run id (hex).
    pub run_id: String,
    /// DEM step.
    pub step: u64,
    /// Simulated time \[s\].
    pub time: f64,
    /// Phase number.
    pub phase: i32,
    /// Test ended.
    pub test_ended: bool,
    /// Elements.
    pub elements: u64,
    /// d1 \[m\].
    pub d1: f64,
    /// d2 \[m\].
    pub d2: f64,
    /// Γm.
    pub gamma_m: f64,
    /// Mean front radius \[m\].
    pub front_radius: f64,
    /// Front speed \[m/s\].
    pub front_speed: f64,
    /// Discharged mass \[kg\].
    pub discharged_mass: f64,
    /// Funnel time \[s\].
    pub funnel_time: f64,
    /// Rm.
    pub r_m: f64,
    /// Kinetic energy \[J\].
    pub kinetic_energy: f64,
    /// Mould load \[N\].
    pub mould_load: f64,
    /// Plate load \[N\].
    pub plate_load: f64,
    /// Largest overlap / r.
    pub max_overlap_ratio: f64,
    /// Lift speed \[m/s\].
    pub lift_speed: f64,
    /// Gate opening.
    pub gate_opening: f64,
    /// f_s \[Pa\].
    pub f_s: f64,
    /// h.
    pub h: f64,
    /// Front radius per bin \[m\].
    pub front_radii: Vec<f64>,
}

impl MetricsRecord {
    /// From the wire payload.
    pub fn from_metrics(m: &Metrics) -> Self {
        Self {
            run_id: format!("{:016x}", m.run_id),
            step: m.step,
            time: m.time,
            phase: m.phase,
            test_ended: m.test_ended != 0,
            elements: m.elements,
            d1: m.d1,
            d2: m.d2,
            gamma_m: m.gamma_m,
            front_radius: m.front_radius,
            front_speed: m.front_speed,
            discharged_mass: m.discharged_mass,
            funnel_time: m.funnel_time,
            r_m: m.r_m,
            kinetic_energy: m.kinetic_energy,
            mould_load: m.mould_load,
            plate_load: m.plate_load,
            max_overlap_ratio: m.max_overlap_ratio,
            lift_speed: m.lift_speed,
            gate_opening: m.gate_opening,
            f_s: m.f_s,
            h: m.h,
            front_radii: m.front_radii.to_vec(),
        }
    }

    /// To the wire payload (for replay).
    pub fn to_metrics(&self) -> Metrics {
        let mut radii = [0.0; FRONT_BINS];
        for (o, r) in radii.iter_mut().zip(&self.front_radii) {
            *o = *r;
        }
        Metrics {
            run_id: u64::from_str_radix(&self.run_id, 16).unwrap_or(0),
            step: self.step,
            time: self.time,
            phase: self.phase,
            test_ended: self.test_ended as u32,
            elements: self.elements,
            d1: self.d1,
            d2: self.d2,
            gamma_m: self.gamma_m,
            front_radius: self.front_radius,
            front_speed: self.front_speed,
            discharged_mass: self.discharged_mass,
            funnel_time: self.funnel_time,
            r_m: self.r_m,
            kinetic_energy: self.kinetic_energy,
            mould_load: self.mould_load,
            plate_load: self.plate_load,
            max_overlap_ratio: self.max_overlap_ratio,
            lift_speed: self.lift_speed,
            gate_opening: self.gate_opening,
            f_s: self.f_s,
            h: self.h,
            front_radii: radii,
        }
    }

    /// The physical fields (everything but the run id) as (name, bits), for bit comparison.
    pub fn fields(&self) -> Vec<(&'static str, u64)> {
        let mut v = vec![
            ("step", self.step),
            ("time", self.time.to_bits()),
            ("phase", self.phase as u64),
            ("test_ended", self.test_ended as u64),
            ("elements", self.elements),
            ("d1", self.d1.to_bits()),
            ("d2", self.d2.to_bits()),
            ("gamma_m", self.gamma_m.to_bits()),
            ("front_radius", self.front_radius.to_bits()),
            ("front_speed", self.front_speed.to_bits()),
            ("discharged_mass", self.discharged_mass.to_bits()),
            ("funnel_time", self.funnel_time.to_bits()),
            ("kinetic_energy", self.kinetic_energy.to_bits()),
            ("mould_load", self.mould_load.to_bits()),
            ("plate_load", self.plate_load.to_bits()),
            ("max_overlap_ratio", self.max_overlap_ratio.to_bits()),
            ("lift_speed", self.lift_speed.to_bits()),
            ("gate_opening", self.gate_opening.to_bits()),
            ("f_s", self.f_s.to_bits()),
            ("h", self.h.to_bits()),
        ];
        v.extend(
            self.front_radii
                .iter()
                .map(|r| ("front_radii", r.to_bits())),
        );
        v
    }
}

/// A control as recorded.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControlRecord {
    /// Order of the control in the recording: 1, 2, 3, … (recordings before 2026-12-16 hold
    /// the client's number here).
    pub seq: u64,
    /// The sequence number the client gave it (each `ctl` process starts at 1).
    #[serde(default)]
    pub client_seq: u64,
    /// Command kind name.
    pub command: String,
    /// Command kind number.
    pub kind: u32,
    /// Value reference (SET).
    pub vr: u32,
    /// Variable name (SET), if known.
    pub name: String,
    /// Value.
    pub value: f64,
    /// Count (STEP).
    pub count: u64,
    /// Accepted.
    pub accepted: bool,
    /// Answer code.
    pub code: u32,
    /// The step it took effect (accepted) or the step it was refused at.
    pub step: u64,
    /// Simulated time of the answer \[s\].
    pub time: f64,
    /// The answer's reason.
    pub reason: String,
}

/// A command kind's name as recorded (`set`, `pause`, …).
pub fn command_name(k: u32) -> &'static str {
    match k {
        command::SET => "set",
        command::PAUSE => "pause",
        command::RESUME => "resume",
        command::STEP => "step",
        command::STEP_TO => "step_to",
        command::STOP => "stop",
        command::STATUS => "status",
        command::SHUTDOWN => "shutdown",
        _ => "unknown",
    }
}

/// The JSON schema of the `/metrics` channel (`scmflow.Metrics`), from the catalogue.
pub fn metrics_schema() -> String {
    let mut props = serde_json::Map::new();
    props.insert("run_id".into(), serde_json::json!({"type": "string"}));
    for k in ["step", "phase", "elements"] {
        props.insert(k.into(), serde_json::json!({"type": "integer"}));
    }
    props.insert("test_ended".into(), serde_json::json!({"type": "boolean"}));
    props.insert(
        "time".into(),
        serde_json::json!({"type": "number", "description": "Simulated time [s]"}),
    );
    for v in catalogue::CATALOGUE.iter() {
        if v.kind == catalogue::VariableType::Float64 && !props.contains_key(v.name) {
            let d = format!("{} [{}]", v.description, v.unit);
            if v.len > 1 {
                props.insert(
                    v.name.into(),
                    serde_json::json!({"type": "array", "items": {"type": "number"}, "description": d}),
                );
            } else {
                props.insert(
                    v.name.into(),
                    serde_json::json!({"type": "number", "description": d}),
                );
            }
        }
    }
    serde_json::json!({"title": "scmflow.Metrics", "type": "object", "properties": props})
        .to_string()
}
