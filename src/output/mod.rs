//! One output path for every front end: the [`Observer`] interface that the live service, the
//! MCAP recorder and `run` implement, the metrics payload of a sample, and the [`Driver`]
//! whose [`Driver::advance`] is the one place where a [`Component`] is stepped and what is new
//! is handed to the observers (run, serve and resim all step through it).
//!
//! ```text
//!   Driver::advance ── Component::do_step ── Simulation (samples every output interval)
//!        │
//!        └─ Publisher::publish ── new samples ──▶ Observer::metrics   (live service, recorder, run)
//!                              └─ frame due ────▶ Observer::frame     (FrameClock: every frame interval)
//! ```

use crate::cosim::{Component, FmiError, StepResult};
use crate::sim::{Sample, Simulation};
use scmflow_interface::ipc::{Answer, Command, Element, FrameHeader, Metrics, FRONT_BINS};

/// What a run hands to its outputs as it goes (the live service, a recording, a front end).
pub trait Observer {
    /// Before the first step: the component as initialised and the run id.
    fn setup(&mut self, _c: &Component, _run_id: u64) {}
    /// A new metrics sample.
    fn metrics(&mut self, m: &Metrics);
    /// A particle frame.
    fn frame(&mut self, h: &FrameHeader, elements: &[Element]);
    /// A command was answered (`applied`: it changed the run at `answer.step`).
    fn control(&mut self, c: &Command, a: &Answer);
    /// A status or event line.
    fn event(&mut self, time: f64, step: u64, what: &str);
    /// After the last step (a recorder finalises its file here).
    fn finish(&mut self) -> Result<(), OutputError> {
        Ok(())
    }
}

/// An observer's failure, with its source kept (a recorder's I/O or MCAP error).
pub type OutputError = Box<dyn std::error::Error + Send + Sync>;

/// A metrics payload from one sample of a run: a function of the sample alone, so a live
/// run, its recording, a replay and a re-simulation agree whatever their stepping chunks.
pub fn metrics_from(sim: &Simulation, s: &Sample, run_id: u64) -> Metrics {
    let mut radii = [0.0; FRONT_BINS];
    for (k, r) in radii.iter_mut().enumerate() {
        *r = crate::cosim::resample(&s.front_radii, k);
    }
    Metrics {
        run_id,
        step: s.step,
        time: s.t,
        phase: s.phase as i32,
        test_ended: s.phase.is_final() as u32,
        elements: s.elements as u64,
        d1: s.d1,
        d2: s.d2,
        gamma_m: s.gamma_m,
        front_radius: s.front_radius,
        front_speed: s.front_speed,
        discharged_mass: s.discharged_mass,
        funnel_time: s.funnel_time.unwrap_or(0.0),
        r_m: s.funnel_time.map_or(0.0, |t| 10.0 / t),
        kinetic_energy: s.kinetic_energy,
        mould_load: sim.mould_load(s),
        plate_load: sim.plate_load(s),
        max_overlap_ratio: s.max_overlap_ratio,
        lift_speed: s.inputs[0],
        gate_opening: s.inputs[1],
        f_s: s.inputs[2],
        h: s.inputs[3],
        front_radii: radii,
    }
}

/// Metrics of the newest sample (zeros before the first).
pub fn latest_metrics(c: &Component, run_id: u64) -> Metrics {
    let n = c.simulation().map_or(0, |s| s.samples().len());
    new_metrics(c, n.saturating_sub(1), run_id)
        .pop()
        .unwrap_or_default()
}

/// Metrics for every sample after the first `from` of `c`'s run.
pub fn new_metrics(c: &Component, from: usize, run_id: u64) -> Vec<Metrics> {
    c.simulation().map_or(Vec::new(), |sim| {
        sim.samples()
            .iter()
            .skip(from)
            .map(|s| metrics_from(sim, s, run_id))
            .collect()
    })
}

/// Fill `out` with the elements of `w` (single precision, as a viewer takes them).
pub fn elements_of(w: &crate::model::World, out: &mut Vec<Element>) {
    out.clear();
    out.extend(w.bodies().iter().zip(w.ids()).map(|(b, id)| Element {
        pos: [b.pos.x as f32, b.pos.y as f32, b.pos.z as f32],
        vel: [b.vel.x as f32, b.vel.y as f32, b.vel.z as f32],
        id: *id,
        speed: b.vel.norm() as f32,
    }));
}

/// Fill `out` with the elements of the current state and return the frame's header.
pub fn frame_of(c: &Component, run_id: u64, out: &mut Vec<Element>) -> FrameHeader {
    out.clear();
    let Some(sim) = c.simulation() else {
        return FrameHeader {
            run_id,
            ..Default::default()
        };
    };
    elements_of(sim.world(), out);
    FrameHeader {
        run_id,
        step: sim.world().steps,
        time: sim.time(),
        count: out.len() as u64,
        radius: sim.world().radius(),
        quarter: sim.is_quarter() as u32,
        phase: sim.phase() as i32,
    }
}

/// When a frame is due: every `interval` of simulated time, at the first step within half a
/// step of the mark (0: never). The live service, the recorder and `run` share this rule.
#[derive(Clone, Debug)]
pub struct FrameClock {
    interval: f64,
    next: f64,
}

impl FrameClock {
    /// A clock with the first frame at t = 0.
    pub fn new(interval: f64) -> Self {
        Self {
            interval,
            next: 0.0,
        }
    }

    /// Whether a frame is due at time `t` (step `dt`).
    pub fn due(&self, t: f64, dt: f64) -> bool {
        self.interval > 0.0 && t + 0.5 * dt >= self.next
    }

    /// A frame was taken at `t`: the next is due at the next multiple of the interval.
    pub fn taken(&mut self, t: f64, dt: f64) {
        if self.interval > 0.0 {
            self.next = ((t + 0.5 * dt) / self.interval).floor() * self.interval + self.interval;
        }
    }
}

/// Hands what is new in a run to observers: every new sample as metrics, a frame when the
/// [`FrameClock`] says so (or when forced, at the start and the end).
#[derive(Clone, Debug)]
pub struct Publisher {
    run_id: u64,
    clock: FrameClock,
    published: usize,
    buf: Vec<Element>,
}

impl Publisher {
    /// A publisher for run `run_id` with frames every `frame_interval` (0: none).
    pub fn new(run_id: u64, frame_interval: f64) -> Self {
        Self {
            run_id,
            clock: FrameClock::new(frame_interval),
            published: 0,
            buf: Vec::new(),
        }
    }

    /// The run id stamped on every payload.
    pub fn run_id(&self) -> u64 {
        self.run_id
    }

    /// Publish what is new since the last call.
    pub fn publish(
        &mut self,
        c: &Component,
        force_frame: bool,
        observers: &mut [&mut dyn Observer],
    ) {
        let samples = c.simulation().map_or(0, |s| s.samples().len());
        if samples > self.published {
            for m in new_metrics(c, self.published, self.run_id) {
                for o in observers.iter_mut() {
                    o.metrics(&m);
                }
            }
            self.published = samples;
        }
        let Some(sim) = c.simulation() else { return };
        let (t, dt) = (sim.time(), sim.world().dt());
        if self.clock.interval > 0.0 && (force_frame || self.clock.due(t, dt)) {
            self.clock.taken(t, dt);
            let h = frame_of(c, self.run_id, &mut self.buf);
            for o in observers.iter_mut() {
                o.frame(&h, &self.buf);
            }
        }
    }
}

/// The one driver of every front end: steps a [`Component`] and publishes.
#[derive(Clone, Debug)]
pub struct Driver {
    /// What is handed to the observers.
    pub publisher: Publisher,
}

impl Driver {
    /// A driver for run `run_id`, frames every `frame_interval` (0: none).
    pub fn new(run_id: u64, frame_interval: f64) -> Self {
        Self {
            publisher: Publisher::new(run_id, frame_interval),
        }
    }

    /// Before the first step: `setup` on every observer, then the initial metrics and frame.
    pub fn start(&mut self, c: &Component, observers: &mut [&mut dyn Observer]) {
        for o in observers.iter_mut() {
            o.setup(c, self.publisher.run_id());
        }
        self.publisher.publish(c, true, observers);
    }

    /// Advance `c` from `current` by `size` seconds (`fmi3DoStep`), then publish what is new.
    pub fn advance(
        &mut self,
        c: &mut Component,
        current: f64,
        size: f64,
        observers: &mut [&mut dyn Observer],
    ) -> Result<StepResult, FmiError> {
        let r = c.do_step(current, size);
        self.publisher.publish(c, false, observers);
        r
    }

    /// After the last step: `finish` on every observer; the first error is returned.
    pub fn finish(observers: &mut [&mut dyn Observer]) -> Result<(), OutputError> {
        let mut first = Ok(());
        for o in observers.iter_mut() {
            let r = o.finish();
            if first.is_ok() {
                first = r;
            }
        }
        first
    }
}

/// An observer that keeps every metrics sample (re-simulation compares them; a test or a
/// notebook reads them).
#[derive(Clone, Debug, Default)]
pub struct Collector {
    /// The samples in order.
    pub metrics: Vec<Metrics>,
    /// Frames seen (headers only).
    pub frames: Vec<FrameHeader>,
}

impl Observer for Collector {
    fn metrics(&mut self, m: &Metrics) {
        self.metrics.push(*m);
    }
    fn frame(&mut self, h: &FrameHeader, _: &[Element]) {
        self.frames.push(*h);
    }
    fn control(&mut self, _: &Command, _: &Answer) {}
    fn event(&mut self, _: f64, _: u64, _: &str) {}
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    /// Stepping through the driver in chunks that are not multiples of anything hands the
    /// observer every sample exactly once, in order, and a frame at every frame interval (the
    /// first at t = 0).
    #[test]
    fn the_driver_hands_every_sample_once_and_frames_on_the_clock() {
        let mut sc = Scenario::builtin("mortar-cone").unwrap();
        sc.apply_set("procedure.max_time=0.05").unwrap();
        let mut c = Component::new(&sc);
        c.enter_initialization_mode(0.0, None).unwrap();
        c.exit_initialization_mode().unwrap();
        let mut got = Collector::default();
        let mut d = Driver::new(7, 0.01);
        d.start(&c, &mut [&mut got]);
        loop {
            let now = c.time();
            if d.advance(&mut c, now, 0.0037, &mut [&mut got])
                .unwrap()
                .terminate_simulation
            {
                break;
            }
        }
        let sim = c.simulation().unwrap();
        assert_eq!(got.metrics.len(), sim.samples().len());
        for (m, s) in got.metrics.iter().zip(sim.samples()) {
            assert_eq!(
                (m.step, m.time.to_bits(), m.run_id),
                (s.step, s.t.to_bits(), 7)
            );
        }
        let times: Vec<f64> = got.frames.iter().map(|h| h.time).collect();
        assert_eq!(times.len(), 6, "{times:?}");
        for (k, t) in times.iter().enumerate() {
            // Within a chunk (0.0037 s) after each 0.01 s mark.
            assert!(
                *t >= k as f64 * 0.01 - 1e-9 && *t < k as f64 * 0.01 + 0.0037 + 1e-9,
                "{times:?}"
            );
        }
    }
}
