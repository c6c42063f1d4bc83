//! [`Client`]: what `scmflow watch`, `ctl`, the examples and the tests use to read and steer an
//! instance.

use super::*;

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
