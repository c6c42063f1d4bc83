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

/// Options of [`serve`].
#[derive(Clone, Debug)]
pub struct ServeOptions {
    /// Instance name.
    pub instance: String,
    /// Pace.
    pub pace: Pace,
    /// Simulated seconds between particle frames (0: no frames).
    pub frame_interval: f64,
    /// Start paused (free and realtime pace).
    pub paused: bool,
    /// Stop time (as `--until`).
    pub until: Option<f64>,
    /// Keep serving after the test has ended, until shut down (a viewer can still look).
    pub linger: bool,
}

type FramePub = iceoryx2::port::publisher::Publisher<Ipc, [Element], FrameHeader>;
type MetricsPub = iceoryx2::port::publisher::Publisher<Ipc, Metrics, ()>;

/// The live service as an observer of a run: metrics and frames published over iceoryx2,
/// each followed by its event notification.
struct LiveSink<'a> {
    frames: &'a FramePub,
    metrics: &'a MetricsPub,
    notifier: &'a iceoryx2::port::notifier::Notifier<Ipc>,
    metrics_published: u64,
    frames_published: u64,
    frame_publish_s: f64,
}

impl Observer for LiveSink<'_> {
    fn metrics(&mut self, m: &Metrics) {
        if let Ok(s) = self.metrics.loan_uninit() {
            if s.write_payload(*m).send().is_ok() {
                self.metrics_published += 1;
            }
        }
        let _ = self
            .notifier
            .notify_with_custom_event_id(EventId::new(event::METRICS));
    }

    fn frame(&mut self, h: &FrameHeader, elements: &[Element]) {
        let start = Instant::now();
        if let Ok(mut s) = self.frames.loan_slice_uninit(elements.len()) {
            *s.user_header_mut() = *h;
            let s = s.write_from_slice(elements);
            if s.send().is_ok() {
                self.frames_published += 1;
            }
        }
        self.frame_publish_s += start.elapsed().as_secs_f64();
        let _ = self
            .notifier
            .notify_with_custom_event_id(EventId::new(event::FRAME));
    }

    fn control(&mut self, _: &Command, _: &Answer) {}

    fn event(&mut self, _: f64, _: u64, _: &str) {}
}

/// The observers of a served run: the live service, then the recorder if there is one.
fn observers<'a>(
    live: &'a mut LiveSink<'_>,
    extra: &'a mut Option<&mut dyn Observer>,
) -> Vec<&'a mut dyn Observer> {
    let mut v: Vec<&'a mut dyn Observer> = vec![live];
    if let Some(o) = extra.as_deref_mut() {
        v.push(o);
    }
    v
}

/// Summary of a served run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ServeSummary {
    /// Run id.
    pub run_id: u64,
    /// DEM steps taken.
    pub steps: u64,
    /// Simulated time \[s\].
    pub time: f64,
    /// Metrics samples published.
    pub metrics_published: u64,
    /// Frames published.
    pub frames_published: u64,
    /// Commands answered.
    pub commands_answered: u64,
    /// Commands rejected.
    pub commands_rejected: u64,
    /// Wall seconds spent publishing frames.
    pub frame_publish_s: f64,
    /// Wall seconds spent stepping.
    pub step_s: f64,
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

/// The engine's control state.
struct Control {
    paused: bool,
    /// Stop stepping at this step (a STEP or STEP_TO command), then pause.
    until_step: Option<u64>,
    until_time: Option<f64>,
    shutdown: bool,
}

fn answer(
    c: &Component,
    run_id: u64,
    cmd: &Command,
    code_: u32,
    reason: &str,
    paused: bool,
) -> Answer {
    let mut a = Answer {
        seq: cmd.seq,
        run_id,
        step: c.simulation().map_or(0, |s| s.world().steps),
        time: c.simulation().map_or(0.0, |s| s.time()),
        code: code_,
        paused: paused as u32,
        ..Default::default()
    };
    a.set_reason(reason);
    a
}

fn fmi_code(e: &FmiError) -> u32 {
    match e {
        FmiError::UnknownValueReference(_) => code::UNKNOWN_REFERENCE,
        FmiError::NotFinite { .. } => code::NOT_FINITE,
        FmiError::OutOfRange { .. } => code::OUT_OF_RANGE,
        FmiError::NotSettable { .. } | FmiError::WrongType { .. } => code::NOT_SETTABLE,
        FmiError::WrongState { .. } => code::WRONG_STATE,
        _ => code::OUT_OF_RANGE,
    }
}

/// Handle one command: answer it, and change the run when accepted.
fn handle(c: &mut Component, ctl: &mut Control, cmd: &Command, run_id: u64, pace: Pace) -> Answer {
    let ended = c.phase().is_none_or(|p| p.is_final());
    let rej = |c: &Component, code_: u32, why: &str, ctl: &Control| {
        answer(c, run_id, cmd, code_, why, ctl.paused)
    };
    match cmd.kind {
        command::SET => {
            let v = match by_value_reference(cmd.vr) {
                Some(v) if v.kind != catalogue::VariableType::Float64 => {
                    return rej(
                        c,
                        code::NOT_SETTABLE,
                        &format!("{} is not a Float64 variable", v.name),
                        ctl,
                    )
                }
                _ => c.validate_set(cmd.vr, cmd.value),
            };
            match v {
                Err(e) => rej(c, fmi_code(&e), &e.to_string(), ctl),
                Ok(_) if ended => rej(c, code::WRONG_STATE, "the test has ended", ctl),
                Ok(v) => match c.set_float64(&[cmd.vr], &[cmd.value]) {
                    Ok(()) => answer(
                        c,
                        run_id,
                        cmd,
                        code::ACCEPTED,
                        &format!("{} = {} from the next step", v.name, cmd.value),
                        ctl.paused,
                    ),
                    Err(e) => rej(c, fmi_code(&e), &e.to_string(), ctl),
                },
            }
        }
        command::PAUSE => {
            ctl.paused = true;
            answer(c, run_id, cmd, code::ACCEPTED, "paused", true)
        }
        command::RESUME | command::STEP | command::STEP_TO if pace == Pace::Lockstep => rej(
            c,
            code::WRONG_STATE,
            "lockstep pace: the external master steps the engine",
            ctl,
        ),
        command::RESUME | command::STEP | command::STEP_TO if ended => {
            rej(c, code::WRONG_STATE, "the test has ended", ctl)
        }
        command::RESUME => {
            ctl.paused = false;
            ctl.until_step = None;
            ctl.until_time = None;
            answer(c, run_id, cmd, code::ACCEPTED, "running", false)
        }
        command::STEP => {
            if cmd.count == 0 || cmd.count > 100_000_000 {
                return rej(
                    c,
                    code::OUT_OF_RANGE,
                    &format!("step count must be in [1, 1e8], got {}", cmd.count),
                    ctl,
                );
            }
            let now = c.simulation().map_or(0, |s| s.world().steps);
            ctl.paused = false;
            ctl.until_step = Some(now + cmd.count);
            ctl.until_time = None;
            answer(
                c,
                run_id,
                cmd,
                code::ACCEPTED,
                &format!("stepping {} steps", cmd.count),
                false,
            )
        }
        command::STEP_TO => {
            let now = c.time();
            if !cmd.value.is_finite() {
                return rej(
                    c,
                    code::NOT_FINITE,
                    &format!("step-to time must be finite, got {}", cmd.value),
                    ctl,
                );
            }
            if cmd.value <= now || cmd.value > 1e5 {
                return rej(
                    c,
                    code::OUT_OF_RANGE,
                    &format!("step-to time must be in ({now}, 1e5] s, got {}", cmd.value),
                    ctl,
                );
            }
            ctl.paused = false;
            ctl.until_step = None;
            ctl.until_time = Some(cmd.value);
            answer(
                c,
                run_id,
                cmd,
                code::ACCEPTED,
                &format!("stepping to t = {} s", cmd.value),
                false,
            )
        }
        command::STOP => {
            if ended {
                return rej(c, code::WRONG_STATE, "the test has already ended", ctl);
            }
            if let Some(s) = c.simulation_mut() {
                s.stop();
            }
            answer(c, run_id, cmd, code::ACCEPTED, "stopped", ctl.paused)
        }
        command::STATUS => answer(
            c,
            run_id,
            cmd,
            code::ACCEPTED,
            &format!(
                "phase {}{}",
                Phase::name_of(c.phase()),
                if ctl.paused { ", paused" } else { "" }
            ),
            ctl.paused,
        ),
        command::SHUTDOWN => {
            ctl.shutdown = true;
            answer(c, run_id, cmd, code::ACCEPTED, "shutting down", ctl.paused)
        }
        k => rej(
            c,
            code::UNKNOWN_COMMAND,
            &format!("unknown command kind {k}"),
            ctl,
        ),
    }
}

/// Run one engine instance until the test ends (or, with `linger`, until shut down), a
/// termination signal, or a SHUTDOWN command.
pub fn serve(
    sc: &Scenario,
    o: &ServeOptions,
    mut observer: Option<&mut dyn Observer>,
    mut progress: impl FnMut(&Component, bool),
) -> Result<ServeSummary, ServiceError> {
    let run_id = new_run_id();
    let mut c = Component::new(sc);
    c.enter_initialization_mode(0.0, o.until)?;
    c.exit_initialization_mode()?;
    let n = c.simulation().map_or(0, |s| s.world().len());
    if o.frame_interval > 0.0 {
        check_shared_memory(n)?;
    }
    let node = engine_node(&o.instance)?;
    let sv = open(&node, &o.instance)?;
    let frame_pub = tri!(
        sv.frames
            .publisher_builder()
            .initial_max_slice_len(n.max(1))
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .max_loaned_samples(2)
            .create(),
        "cannot create the frame publisher"
    );
    let metrics_pub = tri!(
        sv.metrics.publisher_builder().create(),
        "cannot create the metrics publisher"
    );
    // One server per instance (the service allows one): the claim is atomic, so of two
    // engines started at once only one gets it.
    let control = match sv.control.server_builder().create() {
        Ok(s) => s,
        Err(
            iceoryx2::service::port_factory::server::ServerCreateError::ExceedsMaxSupportedServers,
        ) => {
            return Err(ServiceError::InstanceTaken {
                instance: o.instance.clone(),
                pid: other_engine(&node, &engine_node_name(&o.instance)).unwrap_or(0),
            })
        }
        Err(e) => {
            return Err(ServiceError::Ipc {
                what: "cannot create the control server".into(),
                detail: format!("{e:?}"),
            })
        }
    };
    let lockstep = tri!(
        sv.lockstep.server_builder().create(),
        "cannot create the lockstep server"
    );
    let notifier = tri!(
        sv.events.notifier_builder().create(),
        "cannot create the event notifier"
    );
    let notify = |id: usize| {
        let _ = notifier.notify_with_custom_event_id(EventId::new(id));
    };
    let mut sum = ServeSummary {
        run_id,
        steps: 0,
        time: 0.0,
        metrics_published: 0,
        frames_published: 0,
        commands_answered: 0,
        commands_rejected: 0,
        frame_publish_s: 0.0,
        step_s: 0.0,
    };
    let mut ctl = Control {
        paused: o.paused,
        until_step: None,
        until_time: None,
        shutdown: false,
    };
    let mut last_phase = c.phase();
    let wall0 = Instant::now();
    let mut paused_wall = Duration::ZERO;
    let dt = c.simulation().map_or(1e-5, |s| s.world().dt());
    let mut step_wall = 0.0f64;

    // The live service is one observer of the run, the recorder (if any) the other; the
    // driver steps the component and hands both what is new (`crate::output`).
    let mut live = LiveSink {
        frames: &frame_pub,
        metrics: &metrics_pub,
        notifier: &notifier,
        metrics_published: 0,
        frames_published: 0,
        frame_publish_s: 0.0,
    };
    let mut driver = crate::output::Driver::new(run_id, o.frame_interval);
    driver.start(&c, &mut observers(&mut live, &mut observer));
    if let Some(ob) = observer.as_deref_mut() {
        ob.event(
            0.0,
            0,
            &format!(
                "serving instance {} (run id {run_id:016x}, pace {})",
                o.instance, o.pace
            ),
        );
    }

    loop {
        if node.wait(Duration::ZERO).is_err() {
            if let Some(ob) = observer.as_deref_mut() {
                ob.event(c.time(), sum.steps, "termination signal");
            }
            break;
        }
        // Control: answer everything that is waiting.
        while let Ok(Some(req)) = control.receive() {
            let cmd = *req.payload();
            let a = handle(&mut c, &mut ctl, &cmd, run_id, o.pace);
            sum.commands_answered += 1;
            if !a.accepted() {
                sum.commands_rejected += 1;
            }
            let _ = req.send_copy(a);
            if let Some(ob) = observer.as_deref_mut() {
                ob.control(&cmd, &a);
            }
            notify(event::ANSWER);
        }
        if ctl.shutdown {
            break;
        }
        let ended = c.phase().is_none_or(|p| p.is_final());
        let mut stepped = false;
        if o.pace == Pace::Lockstep {
            while let Ok(Some(req)) = lockstep.receive() {
                let r = *req.payload();
                let mut reply = StepReply::default();
                let n_sets = (r.n_sets as usize).min(wire::MAX_SETS);
                let set_step = c.simulation().map_or(0, |s| s.world().steps);
                let set = if r.n_sets as usize > wire::MAX_SETS {
                    Err(FmiError::BadStep(format!(
                        "n_sets {} exceeds {}",
                        r.n_sets,
                        wire::MAX_SETS
                    )))
                } else {
                    c.set_float64(&r.vrs[..n_sets], &r.values[..n_sets])
                };
                let step = set.and_then(|_| {
                    if r.size > 0.0 || r.size.is_nan() {
                        driver
                            .advance(
                                &mut c,
                                r.current,
                                r.size,
                                &mut observers(&mut live, &mut observer),
                            )
                            .map(Some)
                    } else {
                        Ok(None)
                    }
                });
                let t0 = Instant::now();
                match step {
                    Ok(s) => {
                        if let Some(s) = s {
                            reply.terminate = s.terminate_simulation as u32;
                            reply.early_return = s.early_return as u32;
                            reply.last_successful_time = s.last_successful_time;
                            stepped = true;
                        } else {
                            reply.last_successful_time = c.time();
                        }
                    }
                    Err(e) => {
                        reply.status = 3;
                        reply.reason = wire::pack(&e.to_string());
                        reply.last_successful_time = c.time();
                    }
                }
                sum.step_s += t0.elapsed().as_secs_f64();
                reply.metrics = latest_metrics(&c, run_id);
                if reply.status == 0 {
                    // Record the sets as controls that took effect at this step.
                    if let Some(ob) = observer.as_deref_mut() {
                        for k in 0..n_sets {
                            let cmd = Command {
                                kind: command::SET,
                                vr: r.vrs[k],
                                value: r.values[k],
                                ..Default::default()
                            };
                            let mut a =
                                answer(&c, run_id, &cmd, code::ACCEPTED, "lockstep set", false);
                            a.step = set_step;
                            ob.control(&cmd, &a);
                        }
                    }
                }
                let _ = req.send_copy(reply);
            }
        } else if !ctl.paused && !ended {
            let t0 = Instant::now();
            let steps_now = c.simulation().map_or(0, |s| s.world().steps);
            // Keep a chunk near 2 ms of wall time so commands are seen quickly on big models
            // (chunking does not change the run: commands apply at step boundaries).
            let mut k = ((0.002 / step_wall.max(1e-9)) as u64).clamp(1, CHUNK_STEPS);
            if let Some(u) = ctl.until_step {
                k = k.min(u.saturating_sub(steps_now));
            }
            let mut size = k as f64 * dt;
            if let Some(u) = ctl.until_time {
                size = size.min(u - c.time());
            }
            if size > 0.25 * dt {
                let before = c.simulation().map_or(0, |s| s.world().steps);
                let now = c.time();
                driver.advance(&mut c, now, size, &mut observers(&mut live, &mut observer))?;
                stepped = true;
                let done = c.simulation().map_or(0, |s| s.world().steps) - before;
                if done > 0 {
                    step_wall = t0.elapsed().as_secs_f64() / done as f64;
                }
            }
            sum.step_s += t0.elapsed().as_secs_f64();
            let steps_now = c.simulation().map_or(0, |s| s.world().steps);
            if ctl.until_step.is_some_and(|u| steps_now >= u)
                || ctl.until_time.is_some_and(|u| c.time() >= u - 0.5 * dt)
            {
                ctl.paused = true;
                ctl.until_step = None;
                ctl.until_time = None;
            }
            if o.pace == Pace::Realtime {
                let wall = wall0.elapsed().saturating_sub(paused_wall).as_secs_f64();
                let ahead = c.time() - wall;
                if ahead > 0.0 {
                    std::thread::sleep(Duration::from_secs_f64(ahead.min(0.05)));
                }
            }
        }
        if c.phase() != last_phase {
            last_phase = c.phase();
            notify(event::PHASE);
            if let Some(ob) = observer.as_deref_mut() {
                ob.event(
                    c.time(),
                    c.simulation().map_or(0, |s| s.world().steps),
                    &format!("phase {}", Phase::name_of(c.phase())),
                );
            }
            if c.phase().is_some_and(|p| p.is_final()) {
                driver
                    .publisher
                    .publish(&c, true, &mut observers(&mut live, &mut observer));
                notify(event::ENDED);
            }
        }
        progress(&c, ctl.paused);
        let ended = c.phase().is_none_or(|p| p.is_final());
        if ended && !o.linger {
            break;
        }
        if !stepped {
            // Nothing to do: block briefly instead of spinning.
            let w = Instant::now();
            std::thread::sleep(Duration::from_micros(200));
            paused_wall += w.elapsed();
        }
    }
    notify(event::SHUTDOWN);
    if let Some(ob) = observer {
        ob.event(
            c.time(),
            c.simulation().map_or(0, |s| s.world().steps),
            "shutdown",
        );
    }
    sum.steps = c.simulation().map_or(0, |s| s.world().steps);
    sum.time = c.time();
    sum.metrics_published = live.metrics_published;
    sum.frames_published = live.frames_published;
    sum.frame_publish_s = live.frame_publish_s;
    Ok(sum)
}

/// A client of one instance: metrics and frames, control, lockstep.
pub struct Client {
    node: Node<Ipc>,
    instance: String,
    metrics: iceoryx2::port::subscriber::Subscriber<Ipc, Metrics, ()>,
    frames: iceoryx2::port::subscriber::Subscriber<Ipc, [Element], FrameHeader>,
    control: iceoryx2::port::client::Client<Ipc, Command, (), Answer, ()>,
    lockstep: iceoryx2::port::client::Client<Ipc, StepRequest, (), StepReply, ()>,
    listener: iceoryx2::port::listener::Listener<Ipc>,
    seq: u64,
}

impl Client {
    /// Open the instance's services (creating them if no engine runs yet: a waiting client).
    pub fn connect(instance: &str) -> Result<Self, ServiceError> {
        let node = node()?;
        let sv = open(&node, instance)?;
        Ok(Self {
            metrics: tri!(
                sv.metrics.subscriber_builder().create(),
                "cannot subscribe to metrics"
            ),
            frames: tri!(
                sv.frames.subscriber_builder().create(),
                "cannot subscribe to frames"
            ),
            control: tri!(
                sv.control.client_builder().create(),
                "cannot create a control client"
            ),
            lockstep: tri!(
                sv.lockstep.client_builder().create(),
                "cannot create a lockstep client"
            ),
            listener: tri!(
                sv.events.listener_builder().create(),
                "cannot listen to events"
            ),
            node,
            instance: instance.to_string(),
            seq: 0,
        })
    }

    /// The next metrics sample, if one is waiting.
    pub fn try_metrics(&self) -> Option<Metrics> {
        self.metrics.receive().ok().flatten().map(|s| *s.payload())
    }

    /// Every metrics sample waiting.
    pub fn drain_metrics(&self) -> Vec<Metrics> {
        std::iter::from_fn(|| self.try_metrics()).collect()
    }

    /// The newest frame waiting (older ones are dropped), copied out.
    pub fn latest_frame(&self) -> Option<(FrameHeader, Vec<Element>)> {
        let mut last = None;
        while let Ok(Some(s)) = self.frames.receive() {
            let h = *s.user_header();
            let n = (h.count as usize).min(s.payload().len());
            last = Some((h, s.payload()[..n].to_vec()));
        }
        last
    }

    /// Block until an event arrives or `timeout` passes; false on a termination signal.
    pub fn wait(&self, timeout: Duration) -> bool {
        if self.node.wait(Duration::ZERO).is_err() {
            return false;
        }
        let _ = self.listener.timed_wait(|_| {}, timeout);
        true
    }

    /// Send a command and wait for its answer.
    pub fn command(&mut self, mut cmd: Command, timeout: Duration) -> Result<Answer, ServiceError> {
        self.seq += 1;
        cmd.seq = self.seq;
        let pending = tri!(self.control.send_copy(cmd), "cannot send the command");
        let start = Instant::now();
        loop {
            if let Ok(Some(r)) = pending.receive() {
                return Ok(*r.payload());
            }
            if start.elapsed() > timeout {
                return Err(ServiceError::NoEngine(wire::service_name(
                    &self.instance,
                    kind::CONTROL,
                )));
            }
            std::thread::sleep(Duration::from_micros(50));
        }
    }

    /// Set a variable by name.
    pub fn set(
        &mut self,
        name: &str,
        value: f64,
        timeout: Duration,
    ) -> Result<Answer, ServiceError> {
        let v = catalogue::by_name(name).ok_or_else(|| {
            ServiceError::Invalid(format!(
                "unknown variable `{name}`; settable: {}",
                catalogue::CATALOGUE
                    .iter()
                    .filter(|v| v.variability != catalogue::Variability::Fixed
                        && matches!(
                            v.causality,
                            catalogue::Causality::Input | catalogue::Causality::Parameter
                        ))
                    .map(|v| v.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?;
        self.command(
            Command {
                kind: command::SET,
                vr: v.value_reference,
                value,
                ..Default::default()
            },
            timeout,
        )
    }

    /// Lockstep: set `sets`, then do_step(current, size); waits for the reply.
    pub fn step(
        &mut self,
        current: f64,
        size: f64,
        sets: &[(u32, f64)],
        timeout: Duration,
    ) -> Result<StepReply, ServiceError> {
        if sets.len() > wire::MAX_SETS {
            return Err(ServiceError::Invalid(format!(
                "at most {} sets per step",
                wire::MAX_SETS
            )));
        }
        let mut r = StepRequest {
            current,
            size,
            n_sets: sets.len() as u32,
            ..Default::default()
        };
        for (k, (vr, v)) in sets.iter().enumerate() {
            r.vrs[k] = *vr;
            r.values[k] = *v;
        }
        let pending = tri!(self.lockstep.send_copy(r), "cannot send the step request");
        let start = Instant::now();
        loop {
            if let Ok(Some(rep)) = pending.receive() {
                return Ok(*rep.payload());
            }
            if start.elapsed() > timeout {
                return Err(ServiceError::NoEngine(wire::service_name(
                    &self.instance,
                    kind::LOCKSTEP,
                )));
            }
            std::thread::sleep(Duration::from_micros(20));
        }
    }
}

/// Republishes a recording on an instance's services, with the same payloads as `serve`.
pub struct Replayer {
    _node: Node<Ipc>,
    frames: iceoryx2::port::publisher::Publisher<Ipc, [Element], FrameHeader>,
    metrics: iceoryx2::port::publisher::Publisher<Ipc, Metrics, ()>,
    notifier: iceoryx2::port::notifier::Notifier<Ipc>,
    last: std::cell::Cell<Metrics>,
}

impl Replayer {
    /// Open `instance` for publishing; frames start at `initial_len` elements and grow.
    pub fn open(instance: &str, initial_len: usize) -> Result<Self, ServiceError> {
        check_shared_memory(initial_len)?;
        let node = engine_node(instance)?;
        let sv = open(&node, instance)?;
        Ok(Self {
            frames: tri!(
                sv.frames
                    .publisher_builder()
                    .initial_max_slice_len(initial_len.max(1))
                    .allocation_strategy(AllocationStrategy::PowerOfTwo)
                    .max_loaned_samples(2)
                    .create(),
                "cannot create the frame publisher"
            ),
            metrics: tri!(
                sv.metrics.publisher_builder().create(),
                "cannot create the metrics publisher"
            ),
            notifier: tri!(
                sv.events.notifier_builder().create(),
                "cannot create the event notifier"
            ),
            _node: node,
            last: std::cell::Cell::new(Metrics::default()),
        })
    }

    /// Publish one metrics sample.
    pub fn metrics(&self, m: &Metrics) {
        if let Ok(s) = self.metrics.loan_uninit() {
            let _ = s.write_payload(*m).send();
        }
        self.last.set(*m);
        let _ = self
            .notifier
            .notify_with_custom_event_id(EventId::new(event::METRICS));
    }

    /// Publish one frame at time `t`.
    pub fn frame(&self, t: f64, els: &[Element]) -> Result<(), ServiceError> {
        let m = self.last.get();
        let h = FrameHeader {
            run_id: m.run_id,
            step: m.step,
            time: t,
            count: els.len() as u64,
            radius: 0.0,
            quarter: 0,
            phase: m.phase,
        };
        let mut s = tri!(
            self.frames.loan_slice_uninit(els.len()),
            "cannot loan a frame"
        );
        *s.user_header_mut() = h;
        let _ = s.write_from_slice(els).send();
        let _ = self
            .notifier
            .notify_with_custom_event_id(EventId::new(event::FRAME));
        Ok(())
    }

    /// Signal the end of the replay.
    pub fn ended(&self) {
        let _ = self
            .notifier
            .notify_with_custom_event_id(EventId::new(event::ENDED));
    }
}
