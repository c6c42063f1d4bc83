//! A run of a scenario, step by step: filling, rest, release, flow, and the end of the test.
//!
//! [`Simulation`] owns the world and the procedure; it is the single stepping facade that front
//! ends drive ([`Simulation::step`], [`Simulation::advance_to`], [`Simulation::run_to_end`]). It
//! takes inputs (lift speed, gate opening, f_s, h) at step boundaries, samples the metrics every
//! output interval and ends the run on arrest, an empty or jammed funnel, or `max_time`.

use crate::apparatus::{self, Kind};
use crate::math::{Real, Vector};
use crate::metrics::{front_dropping, gamma_m, main_body, Arrest, Discharge, DischargeState};
use crate::model::params::ParamError;
use crate::model::{ModelError, World};
use crate::scenario::{Scenario, ScenarioConfig};
use serde::Serialize;

mod outcome;
pub use outcome::{EndReason, History, RunOutcome};

/// Phase of the procedure (the catalogue's `phase` output uses these numbers).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Settling in the closed mould.
    Filling = 0,
    /// Resting after levelling.
    Resting = 1,
    /// Mould being lifted / gate opening.
    Releasing = 2,
    /// Flowing freely (a mould that carries mortar on its wall may still be rising).
    Flowing = 3,
    /// Front arrested: the test has ended.
    Arrested = 4,
    /// Funnel empty: the test has ended.
    Empty = 5,
    /// Funnel jammed: the test has ended.
    Jammed = 6,
    /// Stopped at `max_time` or by request.
    Stopped = 7,
}

impl Phase {
    /// Every phase in the order of its number.
    pub const ALL: [Phase; 8] = [
        Phase::Filling,
        Phase::Resting,
        Phase::Releasing,
        Phase::Flowing,
        Phase::Arrested,
        Phase::Empty,
        Phase::Jammed,
        Phase::Stopped,
    ];

    /// The phase as a word (its serde name): `filling` … `stopped`.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Filling => "filling",
            Phase::Resting => "resting",
            Phase::Releasing => "releasing",
            Phase::Flowing => "flowing",
            Phase::Arrested => "arrested",
            Phase::Empty => "empty",
            Phase::Jammed => "jammed",
            Phase::Stopped => "stopped",
        }
    }

    /// The word of an optional phase (`not started` before initialisation).
    pub fn name_of(p: Option<Phase>) -> &'static str {
        p.map_or("not started", Phase::name)
    }

    /// Whether the test has ended.
    pub fn is_final(self) -> bool {
        matches!(
            self,
            Phase::Arrested | Phase::Empty | Phase::Jammed | Phase::Stopped
        )
    }
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Metrics at one instant.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Sample {
    /// Simulated time \[s\].
    pub t: Real,
    /// Phase.
    pub phase: Phase,
    /// Elements in the domain.
    pub elements: usize,
    /// Mean front radius \[m\].
    pub front_radius: Real,
    /// Front radius per angular bin, full circle \[m\].
    pub front_radii: Vec<Real>,
    /// d1 \[m\].
    pub d1: Real,
    /// d2 \[m\].
    pub d2: Real,
    /// Γm \[-\].
    pub gamma_m: Real,
    /// Rate of change of the mean front radius \[m/s\].
    pub front_speed: Real,
    /// Mass that has left the funnel, full-apparatus equivalent \[kg\].
    pub discharged_mass: Real,
    /// Kinetic energy, full-apparatus equivalent \[J\].
    pub kinetic_energy: Real,
    /// Largest overlap so far / r \[-\].
    pub max_overlap_ratio: Real,
    /// Fraction of the elements in the largest connected cluster (1 for a coherent spread;
    /// below 0.5 the flow has broken up and the spread is measured over all elements).
    pub main_body_fraction: Real,
    /// Force of the material on each wall \[N\] (model as run: a quarter model's loads are a quarter).
    pub wall_loads: Vec<[Real; 3]>,
    /// DEM step of the sample.
    #[serde(default)]
    pub step: u64,
    /// Inputs in force: lift speed \[m/s\], gate opening \[-\], f_s \[Pa\], h \[-\].
    #[serde(default)]
    pub inputs: [Real; 4],
    /// Funnel time once known \[s\].
    #[serde(default)]
    pub funnel_time: Option<Real>,
}

/// One run of a scenario.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Simulation {
    #[serde(with = "crate::cosim::toml_config")]
    cfg: ScenarioConfig,
    world: World,
    kind: Kind,
    quarter: bool,
    nominal_volume: Real,
    phase: Phase,
    released_at: Option<Real>,
    levelled: bool,
    fill_elements: usize,
    overlap_before_release: Real,
    lift_speed: Real,
    gate_opening: Real,
    next_sample: Real,
    samples: Vec<Sample>,
    arrest: Arrest,
    discharge: Discharge,
    end_reason: Option<EndReason>,
    until: Real,
    wall_time: Real,
    /// The strength hooks in force (`effects::StrengthHook`: thixotropy), each with its
    /// effect's index in `effects::EFFECTS` and its factor on f_s; empty when none is on.
    strength_hooks: Vec<(usize, Real)>,
    /// f_s before the hooks' factors \[Pa\].
    thix_base_fs: Real,
    /// Front radius at the last breakdown update \[m\].
    thix_front: Real,
}

impl Simulation {
    /// Build the apparatus and fill it.
    pub fn new(scenario: &Scenario) -> Result<Self, ModelError> {
        Self::from_config(scenario.config().clone())
    }

    /// Build from a validated configuration.
    pub fn from_config(cfg: ScenarioConfig) -> Result<Self, ModelError> {
        let app = apparatus::build(&cfg)?;
        let fill = app.world.len();
        if fill == 0 {
            return Err(ModelError::EmptyFill {
                scenario: cfg.name.clone(),
                radius: cfg.material.radius,
            });
        }
        Ok(Self {
            lift_speed: cfg.procedure.lift_speed,
            gate_opening: cfg.procedure.gate_opening,
            until: cfg.procedure.max_time,
            discharge: Discharge::new(0.0, cfg.metrics.empty_fraction, cfg.metrics.jam_time),
            world: app.world,
            kind: app.kind,
            quarter: app.quarter,
            nominal_volume: app.nominal_volume,
            phase: Phase::Filling,
            released_at: None,
            levelled: false,
            fill_elements: fill,
            overlap_before_release: 0.0,
            next_sample: 0.0,
            samples: Vec::new(),
            arrest: Arrest::new(cfg.metrics.arrest_speed, cfg.metrics.arrest_time),
            end_reason: None,
            wall_time: 0.0,
            strength_hooks: Vec::new(),
            thix_base_fs: cfg.material.f_s,
            thix_front: 0.0,
            cfg,
        })
    }

    /// The check of a world read back (`World::check_read_back`), for `deserialize_state`.
    pub(crate) fn check_read_back(&mut self) -> Result<(), ModelError> {
        self.world.check_read_back()
    }

    /// Whether `advance_to` lets a step's element pass make the next step's first half kick
    /// and drift where nothing comes between them ([`World::set_drift_ahead`]; on by
    /// default). The results are the same bit for bit either way (for tests and
    /// measurements).
    pub fn set_drift_ahead(&mut self, on: bool) {
        self.world.set_drift_ahead(on);
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }
    /// The configuration.
    pub fn config(&self) -> &ScenarioConfig {
        &self.cfg
    }
    /// Current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }
    /// Simulated time \[s\].
    pub fn time(&self) -> Real {
        self.world.time
    }
    /// Metric samples so far.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }
    /// Whether this is a quarter model.
    pub fn is_quarter(&self) -> bool {
        self.quarter
    }
    /// Full-apparatus factor (4 for a quarter model).
    pub fn symmetry_factor(&self) -> Real {
        if self.quarter {
            4.0
        } else {
            1.0
        }
    }
    /// The time the run stops at \[s\].
    pub fn end_time(&self) -> Real {
        self.until
    }
    /// Stop at `t` instead of `max_time` (`--until`).
    pub fn set_until(&mut self, t: Real) {
        self.until = t;
    }
    /// Mould lift speed input \[m/s\].
    pub fn set_lift_speed(&mut self, v: Real) -> Result<(), ModelError> {
        if !(v.is_finite() && (0.0..=5.0).contains(&v)) {
            return Err(ParamError::new("lift_speed", v, "in [0, 5] m/s").into());
        }
        self.lift_speed = v;
        if let (Kind::Cone { mould, .. }, Phase::Releasing) = (&self.kind, self.phase) {
            crate::apparatus::cone::lift(&mut self.world, *mould, v);
        }
        Ok(())
    }
    /// Gate opening input \[-\].
    pub fn set_gate_opening(&mut self, g: Real) -> Result<(), ModelError> {
        if !(g.is_finite() && (0.0..=1.0).contains(&g)) {
            return Err(ParamError::new("gate_opening", g, "in [0, 1]").into());
        }
        if !matches!(self.kind, Kind::Funnel { .. }) && g != self.gate_opening {
            // Setting the value it has is fine (FMI hosts set every input's start value).
            return Err(ParamError::new(
                "gate_opening",
                g,
                &format!(
                    "{} as it is: it applies to the V-funnel's gate, and this apparatus ({}) has none",
                    self.gate_opening,
                    self.kind.name()
                ),
            )
            .into());
        }
        self.gate_opening = g;
        Ok(())
    }
    /// Current lift speed \[m/s\].
    pub fn lift_speed(&self) -> Real {
        self.lift_speed
    }
    /// Current gate opening \[-\].
    pub fn gate_opening(&self) -> Real {
        self.gate_opening
    }
    /// Change f_s \[Pa\] and h \[-\] at the next step boundary.
    pub fn set_strength(&mut self, f_s: Real, h: Real) -> Result<(), ModelError> {
        if !self.strength_hooks.is_empty() {
            // A new f_s is the base strength; the built-up factor stays.
            self.world.set_strength(f_s * self.strength_factor(), h)?;
        } else {
            self.world.set_strength(f_s, h)?;
        }
        self.thix_base_fs = f_s;
        Ok(())
    }

    /// The product of the strength hooks' factors on f_s (1 when none is in force).
    fn strength_factor(&self) -> Real {
        self.strength_hooks.iter().fold(1.0, |p, (_, f)| p * f)
    }

    /// f_s as set (before any thixotropic build-up) \[Pa\].
    pub fn base_f_s(&self) -> Real {
        if !self.strength_hooks.is_empty() {
            self.thix_base_fs
        } else {
            self.world.params().material.f_s
        }
    }

    fn release_time(&self) -> Real {
        self.cfg.procedure.settle_time + self.cfg.procedure.rest_time
    }

    /// Advance one DEM step, running the procedure around it.
    pub fn step(&mut self) -> Result<(), ModelError> {
        self.step_before(None)
    }

    /// Whether the procedure between this step and the next, which would end before
    /// `target` (`advance_to`'s), leaves the elements alone: no sample and no end after this
    /// step, and before the next one no levelling, no release and no look at the elements for
    /// the cone's mould. Then this step's element pass may make the next one's first half kick
    /// and drift (`World::step_then`, the same bits): only the walls' velocities are set in
    /// between, and the walls move after the drift. Conservative: a false "no" costs a pass,
    /// a false "yes" would change a result (the tests run the apparatus both ways).
    fn quiet_until_next(&self, target: Real) -> bool {
        let dt = self.world.dt();
        // The time after this step, as the world will make it.
        let t1 = self.world.time + dt;
        let p = &self.cfg.procedure;
        let next_step_follows = t1 < target - 0.5 * dt;
        let no_sample = t1 + 0.5 * dt < self.next_sample;
        let no_end = t1 < self.until - 0.5 * dt;
        let levels = !self.levelled && t1 >= p.settle_time;
        let resting = self.phase == Phase::Resting
            || (self.phase == Phase::Filling && (self.levelled || levels));
        let releases = resting && t1 >= self.release_time();
        // `drive_walls`: a cone's mould looks at the elements every 50th step while it rises
        // (taken as any cone's every 50th step).
        let looks_at_elements =
            matches!(self.kind, Kind::Cone { .. }) && (self.world.steps + 1) % 50 == 0;
        next_step_follows && no_sample && no_end && !levels && !releases && !looks_at_elements
    }

    /// One step (`step`); with `target`, the step of `advance_to` towards it, whose element
    /// pass makes the next step's kick and drift where nothing comes between
    /// (`quiet_until_next`).
    fn step_before(&mut self, target: Option<Real>) -> Result<(), ModelError> {
        if self.phase.is_final() {
            return Ok(());
        }
        let t = self.world.time;
        let p = &self.cfg.procedure;
        // Levelling at the end of settling.
        if !self.levelled && t >= p.settle_time {
            self.level();
        }
        if self.levelled && self.phase == Phase::Filling {
            self.phase = Phase::Resting;
        }
        if self.phase == Phase::Resting && t >= self.release_time() {
            self.release()?;
        }
        self.drive_walls();
        let then_drift = target.is_some_and(|t| self.quiet_until_next(t));
        self.world.step_then(then_drift)?;
        let nothing_filled = self.levelled && self.fill_elements == 0;
        if nothing_filled || (self.world.is_empty() && !matches!(self.kind, Kind::Funnel { .. })) {
            // A run with nothing left to measure must not end as a success with zeros.
            return Err(ModelError::NothingLeft {
                time: self.world.time,
                below: self.world.removed.below,
                sides: self.world.removed.sides,
            });
        }
        if self.world.time <= t {
            // t + dt rounds back to t: the run could never end (validation bounds dt and
            // max_time so that this cannot happen; this is the guard behind it).
            return Err(ModelError::NoProgress {
                dt: self.world.dt(),
                time: t,
            });
        }
        if self.world.time + 0.5 * self.world.dt() >= self.next_sample {
            self.sample();
            self.next_sample += self.cfg.procedure.output_interval;
        }
        if !self.phase.is_final() && self.world.time >= self.until - 0.5 * self.world.dt() {
            self.finish(Phase::Stopped, EndReason::TimeLimit);
            // A sample taken at this very step reports the end.
            let steps = self.world.steps;
            if let Some(s) = self.samples.last_mut().filter(|s| s.step == steps) {
                s.phase = Phase::Stopped;
            }
        }
        Ok(())
    }

    fn level(&mut self) {
        self.levelled = true;
        let rim = match &self.kind {
            Kind::Cone { height, .. } => Some(*height),
            Kind::Funnel { top, .. } => Some(*top),
            Kind::Block { .. } => None,
        };
        if let Some(rim) = rim {
            self.world.retain(|b| b.pos.z <= rim);
        }
        self.fill_elements = self.world.len();
        let m = self.world.element_mass() * self.fill_elements as Real * self.symmetry_factor();
        self.discharge = Discharge::new(
            m,
            self.cfg.metrics.empty_fraction,
            self.cfg.metrics.jam_time,
        );
    }

    fn release(&mut self) -> Result<(), ModelError> {
        // The effect library's strength hooks (thixotropy's build-up during the rest).
        let cfg = &self.cfg;
        let hooks: Vec<(usize, Real)> =
            crate::effects::on(|e| e.strength, |key| cfg.effects.value(key))
                .map(|(k, hook, v)| (k, (hook.at_release)(v, cfg)))
                .filter(|&(_, factor)| factor != 1.0)
                .collect();
        if !hooks.is_empty() {
            let f_s = self.world.params().material.f_s;
            let h = self.world.params().material.h;
            let lambda = hooks.iter().fold(1.0, |p, (_, f)| p * f);
            self.world
                .set_strength(f_s * lambda, h)
                .map_err(|e| ModelError::Thixotropy {
                    factor: lambda,
                    source: Box::new(e),
                })?;
            self.strength_hooks = hooks;
            self.thix_base_fs = f_s;
            self.thix_front = self.samples.last().map_or(0.0, |s| s.front_radius);
        }
        self.overlap_before_release = self.world.max_overlap_ratio;
        let t = self.world.time;
        self.released_at = Some(t);
        match &self.kind {
            Kind::Cone { mould, .. } => {
                crate::apparatus::cone::lift(&mut self.world, *mould, self.lift_speed);
                self.phase = Phase::Releasing;
            }
            Kind::Funnel { .. } => {
                self.discharge.open(t);
                self.phase = Phase::Flowing;
            }
            Kind::Block { .. } => self.phase = Phase::Flowing,
        }
        Ok(())
    }

    /// Prescribed wall motion for this step: the gate slides towards its target opening;
    /// the test is free once the lifted mould clears the mortar on the plate, and the mould is
    /// taken away once it clears every element.
    fn drive_walls(&mut self) {
        if let Kind::Funnel {
            gates,
            gate_travel,
            gate_speed,
            ..
        } = &self.kind
        {
            let opening = if self.released_at.is_some() {
                self.gate_opening
            } else {
                0.0
            };
            crate::apparatus::funnel::drive_gates(
                &mut self.world,
                gates,
                gate_travel,
                *gate_speed,
                opening,
            );
        }
        if let Kind::Cone { mould, .. } = &self.kind {
            // A mould that carries mortar away keeps rising into the flow phase until it is
            // clear of every element too (or what it carries leaves the domain at the top).
            let rising = self.phase == Phase::Releasing
                || (self.phase == Phase::Flowing && self.world.walls()[*mould].active);
            if rising && crate::apparatus::cone::take_away_when_clear(&mut self.world, *mould) {
                self.phase = Phase::Flowing;
            }
        }
    }

    fn discharged_mass(&self) -> Real {
        let below =
            self.world.bodies().iter().filter(|b| b.pos.z < 0.0).count() + self.world.removed.below;
        below as Real * self.world.element_mass() * self.symmetry_factor()
    }

    /// Metrics now.
    pub fn measure(&self) -> Sample {
        self.measure_with_body().0
    }

    /// Metrics now, and on a plate the main body they were measured over.
    fn measure_with_body(&self) -> (Sample, Vec<bool>) {
        let m = &self.cfg.metrics;
        let on_plate = !matches!(self.kind, Kind::Funnel { .. });
        let mut body_fraction = 1.0;
        let mut body = Vec::new();
        let (front_radius, radii, d1, d2, g) = if on_plate {
            let pos: Vec<Vector> = self.world.bodies().iter().map(|b| b.pos).collect();
            body = main_body(&pos, 3.0 * self.world.radius());
            let in_body = body.iter().filter(|k| **k).count();
            body_fraction = if pos.is_empty() {
                0.0
            } else {
                in_body as Real / pos.len() as Real
            };
            let r = self.world.radius();
            // A flow that has broken up (no cluster holds half the elements) is measured over
            // all elements, ignoring the outermost 5 % in each direction.
            let f = if body_fraction >= 0.5 {
                front_dropping(
                    pos.iter().zip(&body).filter(|(_, k)| **k).map(|(p, _)| p),
                    r,
                    self.quarter,
                    m.bins,
                    m.stray_elements,
                    0.0,
                )
            } else {
                front_dropping(pos.iter(), r, self.quarter, m.bins, m.stray_elements, 0.05)
            };
            let g = gamma_m(f.d1, f.d2, m.d0);
            (f.mean_radius, f.radii, f.d1, f.d2, g)
        } else {
            (0.0, vec![0.0; m.bins], 0.0, 0.0, 0.0)
        };
        let front_speed = match (self.samples.last(), on_plate) {
            (Some(prev), true) if self.world.time > prev.t => {
                (front_radius - prev.front_radius) / (self.world.time - prev.t)
            }
            _ => 0.0,
        };
        let sample = Sample {
            t: self.world.time,
            phase: self.phase,
            elements: self.world.len(),
            front_radius,
            front_radii: radii,
            d1,
            d2,
            gamma_m: g,
            front_speed,
            discharged_mass: if on_plate {
                0.0
            } else {
                self.discharged_mass()
            },
            kinetic_energy: self.world.kinetic_energy * self.symmetry_factor(),
            max_overlap_ratio: self.world.max_overlap_ratio,
            main_body_fraction: body_fraction,
            wall_loads: self
                .world
                .wall_loads
                .iter()
                .map(|v| [v.x, v.y, v.z])
                .collect(),
            step: self.world.steps,
            inputs: [
                self.lift_speed,
                self.gate_opening,
                self.world.params().material.f_s,
                self.world.params().material.h,
            ],
            funnel_time: self.discharge.funnel_time,
        };
        (sample, body)
    }

    fn sample(&mut self) {
        let (s, body) = self.measure_with_body();
        if let (Kind::Cone { mould, .. }, Phase::Releasing) = (&self.kind, self.phase) {
            // A body that has broken up is no mortar to clear: wait for the mould to clear all.
            if s.main_body_fraction >= 0.5
                && crate::apparatus::cone::clear_of_mortar(&self.world, *mould, &body)
            {
                self.phase = Phase::Flowing;
            }
        }
        if !self.strength_hooks.is_empty() {
            // Breakdown of the built-up structure with the distance the front travelled.
            let dr = s.front_radius - self.thix_front;
            self.thix_front = s.front_radius;
            for (k, factor) in &mut self.strength_hooks {
                let hook = crate::effects::EFFECTS[*k]
                    .strength
                    .expect("a strength hook");
                *factor = (hook.as_front_travels)(*factor, dr, &self.cfg);
            }
            let h = self.world.params().material.h;
            // A weaker strength always passes the skin check that the stronger one passed.
            let _ = self
                .world
                .set_strength(self.thix_base_fs * self.strength_factor(), h);
        }
        let t = s.t;
        match &self.kind {
            Kind::Funnel { .. } => {
                if self.phase == Phase::Flowing {
                    match self.discharge.sample(t, s.discharged_mass) {
                        DischargeState::Empty => self.finish(Phase::Empty, EndReason::Empty),
                        DischargeState::Jammed => self.finish(Phase::Jammed, EndReason::Jammed),
                        _ => {}
                    }
                }
            }
            _ => {
                if self.phase == Phase::Flowing && self.arrest.sample(t, s.front_radius) {
                    self.finish(Phase::Arrested, EndReason::Arrested);
                }
            }
        }
        let mut s = s;
        s.phase = self.phase;
        s.funnel_time = self.discharge.funnel_time;
        self.samples.push(s);
    }

    fn finish(&mut self, phase: Phase, reason: EndReason) {
        self.phase = phase;
        self.end_reason = Some(reason);
    }

    /// Stop the run now (a user's stop request).
    pub fn stop(&mut self) {
        if !self.phase.is_final() {
            self.finish(Phase::Stopped, EndReason::TimeLimit);
        }
    }

    /// Step until simulated time `t` or the end of the test, whichever comes first (to within
    /// half a step: a target closer than that takes no step).
    pub fn advance_to(&mut self, t: Real) -> Result<(), ModelError> {
        let start = std::time::Instant::now();
        // On a worker of the pool: one thread hand-off per call, not three per step.
        let r = crate::model::on_pool(|| {
            while !self.phase.is_final() && self.world.time < t - 0.5 * self.world.dt() {
                self.step_before(Some(t))?;
            }
            Ok(())
        });
        self.wall_time += start.elapsed().as_secs_f64();
        r
    }

    /// Run to the end of the test; `progress` is called about every output interval.
    pub fn run_to_end(
        mut self,
        mut progress: impl FnMut(&Simulation),
    ) -> Result<RunOutcome, ModelError> {
        while !self.phase.is_final() {
            let next = (self.world.time + self.cfg.procedure.output_interval).min(self.until);
            let before = self.world.steps;
            self.advance_to(next)?;
            if self.world.steps == before && !self.phase.is_final() {
                // The target was within half a step: one step, so that every pass progresses.
                self.step()?;
            }
            progress(&self);
        }
        Ok(self.outcome())
    }

    /// Summary of the run so far.
    pub fn outcome(&self) -> RunOutcome {
        let last = self
            .samples
            .last()
            .cloned()
            .unwrap_or_else(|| self.measure());
        let is_funnel = matches!(self.kind, Kind::Funnel { .. });
        let mat = &self.world.params().material;
        let bulk = mat.density * (1.0 - self.cfg.material.void_ratio);
        let fill_mass =
            self.world.element_mass() * self.fill_elements as Real * self.symmetry_factor();
        let name = |v: &dyn erased::Name| v.name();
        RunOutcome {
            scenario: self.cfg.name.clone(),
            symmetry: if self.quarter { "quarter" } else { "full" }.into(),
            elements: self.fill_elements,
            steps: self.world.steps,
            dt_s: self.world.dt(),
            sim_time_s: self.world.time,
            wall_time_s: self.wall_time,
            steps_per_s: if self.wall_time > 0.0 {
                self.world.steps as Real / self.wall_time
            } else {
                0.0
            },
            max_overlap_ratio: self.world.max_overlap_ratio,
            max_overlap_ratio_before_release: if self.released_at.is_some() {
                self.overlap_before_release
            } else {
                self.world.max_overlap_ratio
            },
            spread_mm: (!is_funnel).then_some([last.d1 * 1000.0, last.d2 * 1000.0]),
            mean_diameter_mm: (!is_funnel).then_some(2000.0 * last.front_radius),
            gamma_m: (!is_funnel).then_some(last.gamma_m),
            funnel_time_s: self.discharge.funnel_time,
            r_m: self.discharge.r_m(),
            jammed: is_funnel.then_some(self.discharge.state == DischargeState::Jammed),
            main_body_fraction: (!is_funnel).then_some(last.main_body_fraction),
            disintegrated: (!is_funnel).then_some(last.main_body_fraction < 0.5),
            end_reason: self.end_reason.unwrap_or(EndReason::TimeLimit),
            fill_mass_kg: fill_mass,
            fill_ratio: fill_mass / (self.nominal_volume * bulk),
            removed: self.world.removed.below + self.world.removed.sides,
            rebuilds: self.world.rebuilds,
            lost_bonds: self.world.lost_bonds,
            f_s: mat.f_s,
            h: mat.h,
            stiffness: name(&mat.stiffness),
            shear_dashpot: name(&mat.shear_dashpot),
            plastic_viscosity: mat.plastic_viscosity,
            k_n: mat.k_n(),
            threads: rayon::current_num_threads(),
            history: self
                .released_at
                .map(|t0| History::from_samples(&self.samples, t0, is_funnel)),
        }
    }

    /// Funnel time once known \[s\].
    pub fn funnel_time(&self) -> Option<Real> {
        self.discharge.funnel_time
    }

    /// Downward force of the material on the mould (cone, pipe) or on the funnel's walls
    /// (everything but the gate) in `s`, for the full apparatus \[N\].
    pub fn mould_load(&self, s: &Sample) -> Real {
        let walls = self.world.walls();
        let pick = |k: usize| match &self.kind {
            Kind::Cone { mould, .. } => k == *mould,
            Kind::Funnel { gates, .. } => !gates.contains(&k) && !walls[k].symmetry,
            Kind::Block { .. } => false,
        };
        self.downward(s, pick)
    }

    /// Downward force of the material on the base plate (cone, pipe, block) or on the gate
    /// (funnel) in `s`, for the full apparatus \[N\].
    pub fn plate_load(&self, s: &Sample) -> Real {
        let pick = |k: usize| match &self.kind {
            Kind::Cone { plate, .. } | Kind::Block { plate } => k == *plate,
            Kind::Funnel { gates, .. } => gates.contains(&k),
        };
        self.downward(s, pick)
    }

    fn downward(&self, s: &Sample, pick: impl Fn(usize) -> bool) -> Real {
        let f: Real = s
            .wall_loads
            .iter()
            .enumerate()
            .filter(|(k, _)| pick(*k))
            .map(|(_, l)| -l[2])
            .sum();
        f * self.symmetry_factor()
    }

    /// Names of the walls, aligned with [`Sample::wall_loads`].
    pub fn wall_names(&self) -> Vec<String> {
        self.world.walls().iter().map(|w| w.name.clone()).collect()
    }
}

mod erased {
    /// The serde name of a unit enum variant.
    pub trait Name {
        fn name(&self) -> String;
    }
    impl<T: serde::Serialize> Name for T {
        fn name(&self) -> String {
            serde_json::to_value(self)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default()
        }
    }
}
