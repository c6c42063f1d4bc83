//! [`serve`]: one engine instance stepped in chunks (or in lockstep with a master), its live
//! service an observer of the run.

use super::*;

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
