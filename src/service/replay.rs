//! [`Replayer`]: a recording republished on an instance's services, with the payloads of
//! `serve`.

use super::*;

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
