//! The live engine process over iceoryx2 shared memory, and its clients.
//!
//! All iceoryx2 code of scmflow lives here (its generic code is compiled into every binary that
//! uses it): [`serve`] runs one engine instance — the co-simulation component stepped in small
//! chunks, publishing particle frames and metrics, answering control commands and, in lockstep
//! pace, stepping only when an external master asks; [`Client`] is what `scmflow watch`, `ctl`,
//! the examples and the tests use. Service names and payloads are in
//! `scmflow_interface::ipc`; the quality-of-service settings are constants here, used by both
//! sides (iceoryx2 treats QoS given on open as minimums, so they must not drift).
//!
//! Commands take effect at DEM step boundaries: an accepted `set` is applied before the next
//! step and its answer names that step, so a run is reproducible from its recorded controls.

use crate::cosim::{Component, FmiError};
pub use crate::output::{
    elements_of, frame_of, latest_metrics, metrics_from, new_metrics, Observer,
};
use crate::scenario::Scenario;
use crate::sim::Phase;
use iceoryx2::prelude::*;
use scmflow_interface::catalogue::{self, by_value_reference};
use scmflow_interface::ipc as wire;
use scmflow_interface::ipc::{
    code, command, event, kind, Answer, Command, Element, FrameHeader, Metrics, StepReply,
    StepRequest, METRICS_HISTORY,
};
use std::time::{Duration, Instant};

/// Subscribers per service.
pub const MAX_SUBSCRIBERS: usize = 16;
/// Frames a subscriber buffers (safe overflow: a slow viewer loses old frames, never slows
/// the engine).
pub const FRAME_BUFFER: usize = 2;
/// Clients of the control service.
pub const MAX_CLIENTS: usize = 16;
/// Most DEM steps between two looks at the control service (fewer on big models: a chunk
/// is kept near 2 ms of wall time).
pub const CHUNK_STEPS: u64 = 25;

/// Errors of the service layer, with what to do.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    /// iceoryx2 refused.
    #[error("{what}: {detail}")]
    Ipc {
        /// What was attempted.
        what: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// Not enough shared memory.
    #[error("not enough shared memory in /dev/shm: frames of {elements} elements need about {need_mb:.1} MB, {free_mb:.1} MB are free; enlarge /dev/shm (e.g. `mount -o remount,size=1G /dev/shm`) or serve without frames (--frame-interval 0)")]
    SharedMemory {
        /// Elements per frame.
        elements: usize,
        /// Needed \[MB\].
        need_mb: f64,
        /// Free \[MB\].
        free_mb: f64,
    },
    /// No engine answers.
    #[error("no scmflow engine answers on {0} (is `scmflow serve --instance ...` running?)")]
    NoEngine(String),
    /// Another engine holds the instance name.
    #[error("instance `{instance}` is already served by a running engine (process {pid}); stop it (`scmflow ctl --instance {instance} shutdown`) or choose another --instance")]
    InstanceTaken {
        /// The instance name.
        instance: String,
        /// The running engine's process id.
        pid: u32,
    },
    /// The component refused.
    #[error(transparent)]
    Component(#[from] FmiError),
    /// Bad argument.
    #[error("{0}")]
    Invalid(String),
}

fn ipc_err(what: impl Into<String>) -> impl FnOnce(String) -> ServiceError {
    let what = what.into();
    move |detail| ServiceError::Ipc { what, detail }
}

macro_rules! tri {
    ($e:expr, $what:expr) => {
        $e.map_err(|e| format!("{e:?}")).map_err(ipc_err($what))?
    };
}

/// How the engine paces itself.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Pace {
    /// As fast as it can.
    Free,
    /// No faster than wall-clock time.
    Realtime,
    /// Only when an external master sends a step request.
    Lockstep,
}

impl std::fmt::Display for Pace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Pace::Free => "free",
            Pace::Realtime => "realtime",
            Pace::Lockstep => "lockstep",
        })
    }
}

/// A random run id (time and process id mixed).
pub fn new_run_id() -> u64 {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0);
    let mut x = t ^ ((std::process::id() as u64) << 32) ^ 0x9e37_79b9_7f4a_7c15;
    x ^= x >> 33;
    x = x.wrapping_mul(0xff51_afd7_ed55_8ccd);
    x ^ (x >> 33)
}

/// Free bytes in /dev/shm (or `SCMFLOW_SHM_FREE_BYTES`, for tests of the check).
fn shm_free() -> Option<u64> {
    if let Ok(v) = std::env::var("SCMFLOW_SHM_FREE_BYTES") {
        return v.parse().ok();
    }
    let path = std::ffi::CString::new("/dev/shm").ok()?;
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: a valid path and a zeroed out-struct.
    if unsafe { libc::statvfs(path.as_ptr(), &mut st) } != 0 {
        return None;
    }
    Some(st.f_bavail as u64 * st.f_frsize as u64)
}

/// Check that frames of `n` elements fit in /dev/shm (iceoryx2 would die of SIGBUS instead).
pub fn check_shared_memory(n: usize) -> Result<(), ServiceError> {
    let chunk = (n.next_power_of_two() * std::mem::size_of::<Element>()
        + std::mem::size_of::<FrameHeader>()
        + 256) as f64;
    // Every subscriber's buffer and borrowed samples, the publisher's loans, and a grown
    // (power-of-two) segment alongside the old one.
    let samples = (MAX_SUBSCRIBERS * (FRAME_BUFFER + 2) + 4) as f64;
    let need = chunk * samples * 2.0;
    if let Some(free) = shm_free() {
        if (free as f64) < need {
            return Err(ServiceError::SharedMemory {
                elements: n,
                need_mb: need / 1e6,
                free_mb: free as f64 / 1e6,
            });
        }
    }
    Ok(())
}

fn service_name(instance: &str, k: &str) -> Result<ServiceName, ServiceError> {
    let n = wire::service_name(instance, k);
    ServiceName::new(&n)
        .map_err(|e| format!("{e:?}"))
        .map_err(ipc_err(format!("service name {n}")))
}

/// The node of an engine (`serve` or `replay`) that claims `instance`: the resources of dead
/// engines are cleaned up first, and an engine alive under the name is an error naming its
/// process, so that one name is held by one engine (a second one would interleave its runs on
/// every `watch` and take the other's `ctl` commands).
fn engine_node(instance: &str) -> Result<Node<Ipc>, ServiceError> {
    wire::check_instance(instance).map_err(ServiceError::Invalid)?;
    set_log_level_from_env_or(LogLevel::Error);
    let name = engine_node_name(instance);
    let node_name = NodeName::new(&name)
        .map_err(|e| ServiceError::Invalid(format!("instance name `{instance}`: {e:?}")))?;
    let node = tri!(
        NodeBuilder::new().name(&node_name).create::<Ipc>(),
        "cannot create an iceoryx2 node"
    );
    let _ = node.try_cleanup_dead_nodes();
    if let Some(pid) = other_engine(&node, &name) {
        return Err(ServiceError::InstanceTaken {
            instance: instance.to_string(),
            pid,
        });
    }
    Ok(node)
}

/// Whether `instance` is free for an engine: an error naming the running engine if not. Call
/// it before anything is done in the engine's name (a recording created, a banner printed);
/// [`serve`] claims the name atomically all the same.
pub fn ensure_free(instance: &str) -> Result<(), ServiceError> {
    engine_node(instance).map(drop)
}

fn engine_node_name(instance: &str) -> String {
    format!("scmflow-engine/{instance}")
}

/// The process id of another alive node named `name`, if there is one.
fn other_engine(node: &Node<Ipc>, name: &str) -> Option<u32> {
    use iceoryx2::node::NodeView;
    let mut found = None;
    let _ = Node::<Ipc>::list(node.config(), |state| {
        if let NodeState::Alive(v) = &state {
            if v.id() != node.id() {
                if let Some(d) = v.details() {
                    if d.name().as_str() == name {
                        found = Some(d.process_id().value() as u32);
                        return CallbackProgression::Stop;
                    }
                }
            }
        }
        CallbackProgression::Continue
    });
    found
}

fn node() -> Result<Node<iceoryx2::service::ipc::Service>, ServiceError> {
    set_log_level_from_env_or(LogLevel::Error);
    Ok(tri!(
        NodeBuilder::new().create::<iceoryx2::service::ipc::Service>(),
        "cannot create an iceoryx2 node"
    ))
}

type Ipc = iceoryx2::service::ipc::Service;

/// The ports of one instance, opened the same way by the engine and by clients.
struct Services {
    frames: iceoryx2::service::port_factory::publish_subscribe::PortFactory<
        Ipc,
        [Element],
        FrameHeader,
    >,
    metrics: iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, Metrics, ()>,
    control: iceoryx2::service::port_factory::request_response::PortFactory<
        Ipc,
        Command,
        (),
        Answer,
        (),
    >,
    lockstep: iceoryx2::service::port_factory::request_response::PortFactory<
        Ipc,
        StepRequest,
        (),
        StepReply,
        (),
    >,
    events: iceoryx2::service::port_factory::event::PortFactory<Ipc>,
}

fn open(node: &Node<Ipc>, instance: &str) -> Result<Services, ServiceError> {
    wire::check_instance(instance).map_err(ServiceError::Invalid)?;
    let frames = tri!(
        node.service_builder(&service_name(instance, kind::FRAMES)?)
            .publish_subscribe::<[Element]>()
            .user_header::<FrameHeader>()
            .enable_safe_overflow(true)
            .subscriber_max_buffer_size(FRAME_BUFFER)
            .subscriber_max_borrowed_samples(2)
            .history_size(0)
            .max_subscribers(MAX_SUBSCRIBERS)
            .max_publishers(2)
            .open_or_create(),
        format!("cannot open the frames service of instance {instance}")
    );
    let metrics = tri!(
        node.service_builder(&service_name(instance, kind::METRICS)?)
            .publish_subscribe::<Metrics>()
            .enable_safe_overflow(true)
            .history_size(METRICS_HISTORY)
            .subscriber_max_buffer_size(METRICS_HISTORY)
            .subscriber_max_borrowed_samples(2)
            .max_subscribers(MAX_SUBSCRIBERS)
            .max_publishers(2)
            .open_or_create(),
        format!("cannot open the metrics service of instance {instance}")
    );
    let control = tri!(
        node.service_builder(&service_name(instance, kind::CONTROL)?)
            .request_response::<Command, Answer>()
            .max_clients(MAX_CLIENTS)
            .max_servers(1)
            .max_active_requests_per_client(4)
            .max_response_buffer_size(4)
            .open_or_create(),
        format!("cannot open the control service of instance {instance}")
    );
    let lockstep = tri!(
        node.service_builder(&service_name(instance, kind::LOCKSTEP)?)
            .request_response::<StepRequest, StepReply>()
            .max_clients(4)
            .max_servers(2)
            .max_active_requests_per_client(2)
            .max_response_buffer_size(2)
            .open_or_create(),
        format!("cannot open the lockstep service of instance {instance}")
    );
    let events = tri!(
        node.service_builder(&service_name(instance, kind::EVENTS)?)
            .event()
            .max_listeners(MAX_SUBSCRIBERS)
            .max_notifiers(MAX_CLIENTS)
            .open_or_create(),
        format!("cannot open the events service of instance {instance}")
    );
    Ok(Services {
        frames,
        metrics,
        control,
        lockstep,
        events,
    })
}

mod client;
mod control;
mod replay;
mod serve;

use control::{answer, handle, Control};

pub use client::Client;
pub use replay::Replayer;
pub use serve::{serve, ServeOptions, ServeSummary};
