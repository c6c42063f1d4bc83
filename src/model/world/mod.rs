//! The DEM world: elements, walls, contact store and the time step.
//!
//! One step (velocity Verlet, as LAMMPS' `fix nve/sphere`):
//! 1. half kick + drift of every element with last step's forces (`World::kick_drift`);
//! 2. walls move with their prescribed velocities;
//! 3. the neighbour list is rebuilt when an element or a wall may have moved half a skin
//!    (`World::rebuild`, in `neighbor.rs`): elements leaving the domain are removed and counted,
//!    elements are reordered by cell for cache locality, contact history is carried over;
//! 4. pair pass: every candidate pair (i < j) evaluates the contact law once and stores its force
//!    and torque in the pair record (parallel over blocks of rows, no shared writes);
//! 5. element pass: each element gathers its pair forces in a fixed order, adds wall contacts and
//!    gravity, and gets its second half kick; per-block sums (kinetic energy, wall loads, largest
//!    overlap) are reduced in block order.
//!
//! Blocks have a fixed size independent of the number of threads, and every sum runs in a fixed
//! order: the same input gives bit-identical state with any thread count.

use super::law::{evaluate, ContactOutcome};
use super::params::{ContactParams, MaterialParams};
use super::walls::Wall;
use crate::math::{Real, Vector};
use rayon::prelude::*;

mod elements;
mod pairs;

/// Elements per parallel block (fixed: results never depend on the thread count).
pub(crate) const BLOCK: usize = 256;
/// Walls a world can hold.
pub const MAX_WALLS: usize = 16;

/// Stability limits; a step that crosses one stops the run with [`ModelError::Unstable`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StabilityLimits {
    /// Largest allowed overlap as a fraction of the element radius \[-\].
    pub max_overlap_ratio: Real,
    /// Largest allowed element speed \[m/s\] (runaway kinetic energy).
    pub max_speed: Real,
}

impl Default for StabilityLimits {
    fn default() -> Self {
        Self {
            max_overlap_ratio: 0.5,
            max_speed: 20.0,
        }
    }
}

/// An axis-aligned box \[m\]; elements outside it are removed and counted.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Aabb {
    /// Lower corner \[m\].
    pub min: Vector,
    /// Upper corner \[m\].
    pub max: Vector,
}

impl Aabb {
    /// Whether `x` lies inside.
    #[inline]
    pub fn contains(&self, x: &Vector) -> bool {
        x.x >= self.min.x
            && x.y >= self.min.y
            && x.z >= self.min.z
            && x.x <= self.max.x
            && x.y <= self.max.y
            && x.z <= self.max.z
    }
}

/// Validated parameters of a world.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WorldParams {
    /// Material and model options.
    pub material: MaterialParams,
    /// Gravity \[m/s²\].
    pub gravity: Vector,
    /// Time step \[s\].
    pub dt: Real,
    /// Verlet skin \[m\].
    pub skin: Real,
    /// Stability limits.
    pub limits: StabilityLimits,
    /// Domain; elements leaving it are removed.
    pub domain: Aabb,
    /// Periodic in x and y over the domain's extent (the virtual rheometer's shear cell): an
    /// element leaving through one side re-enters through the other, and pairs interact
    /// through the nearest image. Each periodic length must hold at least three neighbour
    /// cells (3 (2r + skin)). False for every apparatus.
    #[serde(default)]
    pub periodic: bool,
}

/// Automatic time step: `safety · √(m_m / k_n)` \[s\]. With the default safety factor 0.1 this is
/// 1/63 of the period of a single element–wall contact, and 1/44 of an element–element one.
pub fn auto_dt(material: &MaterialParams, safety: Real) -> Real {
    safety * (material.mass() / material.k_n()).sqrt()
}

/// Why a step failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// The integration went unstable; the message says what happened and what to change.
    #[error("run unstable at step {step} (t = {time:.6} s): {what}. {advice}")]
    Unstable {
        /// Step at which it was detected.
        step: u64,
        /// Simulated time \[s\].
        time: Real,
        /// What happened, with the numbers.
        what: String,
        /// What to change.
        advice: String,
    },
    /// A value is out of its range.
    #[error(transparent)]
    Param(#[from] super::params::ParamError),
    /// A set-up value is wrong.
    #[error("{0}")]
    Invalid(String),
}

/// Kinematic state of one element \[SI\] (what the pair pass reads; loads live apart).
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[repr(C)]
pub struct Body {
    /// Position of the centre \[m\].
    pub pos: Vector,
    /// Velocity \[m/s\].
    pub vel: Vector,
    /// Angular velocity \[rad/s\].
    pub omega: Vector,
}

/// Force and torque of one evaluation \[N\], \[N·m\].
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[repr(C)]
pub struct Load {
    /// Force \[N\].
    pub force: Vector,
    /// Torque \[N·m\].
    pub torque: Vector,
}

/// A candidate pair (i < j) of the Verlet list and its contact history.
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Pair {
    /// Index of the partner j (> the row's i).
    pub j: u32,
    /// A joined contact exists (formed on touch, dropped when the joint parts).
    pub bonded: bool,
    /// Shear-spring history δ_s from i's side \[m\].
    pub shear: Vector,
}

/// A candidate element–wall contact and its history.
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct WallContact {
    /// Wall index.
    pub wall: u16,
    /// A joined contact exists.
    pub bonded: bool,
    /// Shear-spring history \[m\].
    pub shear: Vector,
}

/// Wall-clock seconds spent in each stage of the step (counters, not log lines).
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct StageTimes {
    /// Kick and drift.
    pub integrate_s: f64,
    /// Neighbour-list rebuilds.
    pub rebuild_s: f64,
    /// Pair pass (contact law).
    pub pairs_s: f64,
    /// Element pass (gather, walls, kick).
    pub elements_s: f64,
    /// Reduction of the per-block statistics and the stability checks.
    #[serde(default)]
    pub checks_s: f64,
}

impl StageTimes {
    /// The five stages in step order, with their names.
    pub fn named(&self) -> [(&'static str, f64); 5] {
        [
            ("integrate", self.integrate_s),
            ("rebuild", self.rebuild_s),
            ("pairs", self.pairs_s),
            ("elements", self.elements_s),
            ("checks", self.checks_s),
        ]
    }
    /// Seconds in all stages.
    pub fn total(&self) -> f64 {
        self.named().iter().map(|s| s.1).sum()
    }
}

/// Counts of elements removed from the domain.
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Removed {
    /// Left through the bottom of the domain.
    pub below: usize,
    /// Left through any other face.
    pub sides: usize,
}

/// Per-block results of the element pass, reduced in block order.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub(crate) struct BlockStats {
    pub kinetic: Real,
    pub max_overlap: Real,
    pub max_speed2: Real,
    pub nonfinite: bool,
    pub wall_force: [Vector; MAX_WALLS],
}

/// The nearest-image separation of `d` in a world with periodic lengths `period` (x, y; 0 =
/// not periodic).
#[inline(always)]
pub(crate) fn nearest_image(mut d: Vector, period: &[Real; 2]) -> Vector {
    if period[0] > 0.0 {
        d.x -= period[0] * (d.x / period[0]).round();
    }
    if period[1] > 0.0 {
        d.y -= period[1] * (d.y / period[1]).round();
    }
    d
}

/// A raw pointer that may be shared between rayon tasks that write disjoint ranges.
#[derive(Clone, Copy)]
pub(crate) struct SharedMut<T>(pub *mut T);
// SAFETY: used only to hand disjoint sub-slices to parallel tasks (see `slice`).
unsafe impl<T: Send> Send for SharedMut<T> {}
unsafe impl<T: Send> Sync for SharedMut<T> {}
impl<T> SharedMut<T> {
    /// # Safety
    /// `start..end` must be in bounds and no other live slice may overlap it.
    #[inline]
    pub unsafe fn slice<'a>(self, start: usize, end: usize) -> &'a mut [T] {
        std::slice::from_raw_parts_mut(self.0.add(start), end - start)
    }
}

/// The DEM world. Cloning it is a full snapshot (rollback).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct World {
    pub(crate) params: WorldParams,
    pub(crate) ee: ContactParams,
    pub(crate) radius: Real,
    pub(crate) mass: Real,
    pub(crate) inertia: Real,
    /// Stable element ids (creation order).
    pub(crate) ids: Vec<u32>,
    pub(crate) bodies: Vec<Body>,
    /// Loads of the last evaluation, aligned with `bodies`.
    pub(crate) loads: Vec<Load>,
    pub(crate) walls: Vec<Wall>,
    // Verlet list (CSR by row i) and its transpose (pair indices by partner j).
    pub(crate) row_start: Vec<u32>,
    pub(crate) pairs: Vec<Pair>,
    /// Load of each pair on its i (j gets −force and the same torque), aligned with `pairs`.
    pub(crate) pair_loads: Vec<Load>,
    /// The torque of each pair on its j beyond its torque on i (a rolling-resistance moment
    /// acts oppositely on the two), aligned with `pairs`; empty when no pair term adds torques
    /// (`law::terms`). Recomputed every step.
    #[serde(skip)]
    pub(crate) pair_torque_j: Vec<Vector>,
    /// Scratch of the surface-tension effect (empty when it is off): whether each pair
    /// touches, and each element's touching neighbours (walls count
    /// `effects::surface_tension::WALL_COORDINATION`). Recomputed every step.
    #[serde(skip)]
    pub(crate) pair_touch: Vec<bool>,
    #[serde(skip)]
    pub(crate) coordination: Vec<u16>,
    pub(crate) rev_start: Vec<u32>,
    pub(crate) rev_pair: Vec<u32>,
    pub(crate) wall_start: Vec<u32>,
    pub(crate) wall_contacts: Vec<WallContact>,
    pub(crate) pos_at_rebuild: Vec<Vector>,
    pub(crate) wall_offset_at_rebuild: Vec<Vector>,
    pub(crate) block_stats: Vec<BlockStats>,
    pub(crate) pair_block_overlap: Vec<Real>,
    pub(crate) needs_rebuild: bool,
    pub(crate) next_id: u32,
    /// Periodic lengths in x and y \[m\] (0 = not periodic), from the domain.
    #[serde(default)]
    pub(crate) period: [Real; 2],
    /// Elements with an id below this are kinematic: they keep the velocity they are given
    /// and feel no forces (the shear cell's rough plates). 0 in every apparatus.
    #[serde(default)]
    pub(crate) kinematic: u32,
    /// Simulated time \[s\].
    pub time: Real,
    /// Steps taken.
    pub steps: u64,
    /// Neighbour-list rebuilds.
    pub rebuilds: u64,
    /// Bonded contacts lost because a rebuild found them beyond the cut-off (should stay 0).
    pub lost_bonds: u64,
    /// Elements removed from the domain.
    pub removed: Removed,
    /// Time spent per stage.
    pub stage_times: StageTimes,
    /// Largest overlap seen since the start, as a fraction of r \[-\].
    pub max_overlap_ratio: Real,
    /// Largest overlap in the last step \[m\].
    pub last_max_overlap: Real,
    /// Kinetic energy (translation + rotation) after the last step \[J\].
    pub kinetic_energy: Real,
    /// Force exerted by the elements on each wall in the last step \[N\].
    pub wall_loads: Vec<Vector>,
}

impl World {
    /// A world with no elements yet.
    pub fn new(params: WorldParams, walls: Vec<Wall>) -> Result<Self, ModelError> {
        params.material.validate()?;
        if !(params.dt.is_finite() && params.dt > 0.0) {
            return Err(ModelError::Invalid(format!(
                "numerics.dt must be a positive time step, got {}",
                params.dt
            )));
        }
        let r = params.material.radius;
        if !(params.skin.is_finite() && params.skin > 0.0) {
            return Err(ModelError::Invalid(format!(
                "numerics.skin must be positive, got {}",
                params.skin
            )));
        }
        let ee = params
            .material
            .contact(params.material.f_s, params.material.h);
        // A joined pair may open by A_m f_n / k_n before it parts; the skin must cover that.
        let reach = ee.tensile_cap / ee.k_n;
        if params.skin < 2.0 * reach {
            return Err(ModelError::Invalid(format!(
                "numerics.skin ({:.3e} m) must exceed twice the tensile opening A_m f_n / k_n = {:.3e} m; \
                 raise the skin or lower f_s",
                params.skin, reach
            )));
        }
        if walls.len() > MAX_WALLS {
            return Err(ModelError::Invalid(format!(
                "at most {MAX_WALLS} walls, got {}",
                walls.len()
            )));
        }
        for w in &walls {
            w.shape.validate(&w.name).map_err(ModelError::Invalid)?;
        }
        let mut period = [0.0; 2];
        if params.periodic {
            let ext = params.domain.max - params.domain.min;
            let cell = 2.0 * r + params.skin;
            for (k, axis) in ["x", "y"].iter().enumerate() {
                if !(ext[k].is_finite() && ext[k] >= 3.0 * cell) {
                    return Err(ModelError::Invalid(format!(
                        "a periodic domain must be at least three neighbour cells (3 x {cell:.4} m) \
                         long in {axis}, got {:.4} m",
                        ext[k]
                    )));
                }
                period[k] = ext[k];
            }
        }
        let nw = walls.len();
        let mut world = Self {
            ee,
            radius: r,
            mass: params.material.mass(),
            inertia: params.material.inertia(),
            params,
            ids: Vec::new(),
            bodies: Vec::new(),
            loads: Vec::new(),
            wall_offset_at_rebuild: walls.iter().map(|w| w.offset).collect(),
            walls,
            row_start: vec![0],
            pairs: Vec::new(),
            pair_loads: Vec::new(),
            pair_torque_j: Vec::new(),
            pair_touch: Vec::new(),
            coordination: Vec::new(),
            rev_start: vec![0],
            rev_pair: Vec::new(),
            wall_start: vec![0],
            wall_contacts: Vec::new(),
            pos_at_rebuild: Vec::new(),
            block_stats: Vec::new(),
            pair_block_overlap: Vec::new(),
            needs_rebuild: true,
            next_id: 0,
            period,
            kinematic: 0,
            time: 0.0,
            steps: 0,
            rebuilds: 0,
            lost_bonds: 0,
            removed: Removed::default(),
            stage_times: StageTimes::default(),
            max_overlap_ratio: 0.0,
            last_max_overlap: 0.0,
            kinetic_energy: 0.0,
            wall_loads: vec![Vector::zeros(); nw],
        };
        world.refresh_wall_params();
        Ok(world)
    }

    /// Add elements at rest at the given centres \[m\].
    pub fn add_elements(&mut self, centres: &[Vector]) {
        for c in centres {
            self.ids.push(self.next_id);
            self.next_id += 1;
            self.bodies.push(Body {
                pos: *c,
                ..Default::default()
            });
            self.loads.push(Load::default());
        }
        self.needs_rebuild = true;
    }

    /// Remove the elements for which `keep` is false (between steps: filling, levelling).
    pub fn retain(&mut self, mut keep: impl FnMut(&Body) -> bool) {
        let mut k = 0;
        for i in 0..self.bodies.len() {
            if keep(&self.bodies[i]) {
                self.bodies[k] = self.bodies[i];
                self.loads[k] = self.loads[i];
                self.ids[k] = self.ids[i];
                k += 1;
            }
        }
        self.bodies.truncate(k);
        self.loads.truncate(k);
        self.ids.truncate(k);
        // Contact history refers to old indices: start it afresh.
        self.row_start = vec![0; k + 1];
        self.pairs.clear();
        self.pair_loads.clear();
        self.rev_start = vec![0; k + 1];
        self.rev_pair.clear();
        self.wall_start = vec![0; k + 1];
        self.wall_contacts.clear();
        self.pos_at_rebuild = self.bodies.iter().map(|b| b.pos).collect();
        self.needs_rebuild = true;
    }

    /// Validated parameters.
    pub fn params(&self) -> &WorldParams {
        &self.params
    }
    /// Element radius \[m\].
    pub fn radius(&self) -> Real {
        self.radius
    }
    /// Element mass \[kg\].
    pub fn element_mass(&self) -> Real {
        self.mass
    }
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.bodies.len()
    }
    /// Whether there are no elements.
    pub fn is_empty(&self) -> bool {
        self.bodies.is_empty()
    }
    /// Element states (order changes at rebuilds; see [`World::ids`]).
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }
    /// Loads of the last step, aligned with [`World::bodies`].
    pub fn loads(&self) -> &[Load] {
        &self.loads
    }
    /// Mutable element states (set-up only: initial velocities).
    pub fn bodies_mut(&mut self) -> &mut [Body] {
        &mut self.bodies
    }
    /// Mutable element states with their stable ids (set a velocity by id, between steps).
    pub fn bodies_and_ids_mut(&mut self) -> (&mut [Body], &[u32]) {
        (&mut self.bodies, &self.ids)
    }
    /// Stable ids, aligned with [`World::bodies`].
    pub fn ids(&self) -> &[u32] {
        &self.ids
    }
    /// Periodic lengths in x and y \[m\] (0 = not periodic).
    pub fn period(&self) -> [Real; 2] {
        self.period
    }
    /// Walls.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }
    /// Time step \[s\].
    pub fn dt(&self) -> Real {
        self.params.dt
    }
    /// The element–element contact parameters.
    pub fn contact_params(&self) -> &ContactParams {
        &self.ee
    }

    /// Make the elements with ids `0..count` kinematic: from now on they move with the
    /// velocity they have (set it through [`World::bodies_mut`]), never rotate and feel no
    /// forces, while their contacts act on the others as usual: a rough boundary made of
    /// elements (the virtual rheometer's plates). Their loads are still computed: the sum over
    /// a plate is the force the material exerts on it.
    pub fn set_kinematic(&mut self, count: u32) {
        self.kinematic = count;
        for (b, id) in self.bodies.iter_mut().zip(&self.ids) {
            if *id < count {
                b.omega = Vector::zeros();
            }
        }
    }

    /// Set gravity \[m/s²\] (a load ramp in tests, a tilted plate).
    pub fn set_gravity(&mut self, g: Vector) {
        self.params.gravity = g;
    }

    /// Set a wall's velocity \[m/s\].
    pub fn set_wall_velocity(&mut self, wall: usize, v: Vector) {
        self.walls[wall].velocity = v;
    }

    /// Activate or deactivate a wall.
    pub fn set_wall_active(&mut self, wall: usize, active: bool) {
        if self.walls[wall].active != active {
            self.walls[wall].active = active;
            self.needs_rebuild = true;
        }
    }

    /// Change the tunable strength and damping (f_s \[Pa\], h \[-\]) at a step boundary. Walls
    /// without overrides follow. Contact histories are kept; a joint whose tension exceeds the
    /// new strength parts at the next step.
    pub fn set_strength(&mut self, f_s: Real, h: Real) -> Result<(), ModelError> {
        super::params::check_f_s("f_s", f_s)?;
        super::params::check_h("h", h)?;
        let reach = 2.0 * self.params.material.contact_area() * f_s / self.ee.k_n;
        if self.params.skin < 2.0 * reach {
            return Err(ModelError::Invalid(format!(
                "f_s = {f_s} Pa opens joints by {reach:.3e} m, more than half the skin {:.3e} m",
                self.params.skin
            )));
        }
        self.params.material.f_s = f_s;
        self.params.material.h = h;
        self.ee = self.params.material.contact(f_s, h);
        self.refresh_wall_params();
        Ok(())
    }

    /// Replace every contact law (element–element, and each wall's but the symmetry planes')
    /// by `law(current)`: the peer benchmark runs LAMMPS' Coulomb law this way
    /// ([`ContactParams::coulomb`]). A later [`World::set_strength`] recomputes the laws from
    /// the material.
    pub fn map_contact_laws(&mut self, law: impl Fn(ContactParams) -> ContactParams) {
        self.ee = law(self.ee);
        for w in &mut self.walls {
            if !w.symmetry {
                w.contact = law(w.contact);
            }
        }
    }

    /// Recompute every wall's contact parameters from the material and its overrides.
    pub(crate) fn refresh_wall_params(&mut self) {
        let m = &self.params.material;
        for w in &mut self.walls {
            let c = m.contact(w.f_s.unwrap_or(m.f_s * w.f_s_factor), w.h.unwrap_or(m.h));
            w.contact = if w.symmetry { c.symmetry() } else { c };
        }
    }

    /// Advance one time step.
    pub fn step(&mut self) -> Result<(), ModelError> {
        if self.needs_rebuild {
            // First step after set-up: forces of the initial configuration.
            self.rebuild();
            self.pair_pass();
            self.element_pass(false);
        }
        let t0 = std::time::Instant::now();
        let max_disp2 = self.kick_drift();
        let dt = self.params.dt;
        let mut max_wall_disp: Real = 0.0;
        for (k, w) in self.walls.iter_mut().enumerate() {
            if w.velocity != Vector::zeros() {
                w.offset += w.velocity * dt;
            }
            max_wall_disp =
                max_wall_disp.max(w.shape.reach(&(w.offset - self.wall_offset_at_rebuild[k])));
        }
        let d = max_disp2.sqrt();
        let t1 = std::time::Instant::now();
        if 2.0 * d >= self.params.skin || d + max_wall_disp >= self.params.skin {
            self.rebuild();
        }
        let t2 = std::time::Instant::now();
        self.pair_pass();
        let t3 = std::time::Instant::now();
        self.element_pass(true);
        let t4 = std::time::Instant::now();
        let st = &mut self.stage_times;
        st.integrate_s += (t1 - t0).as_secs_f64();
        st.rebuild_s += (t2 - t1).as_secs_f64();
        st.pairs_s += (t3 - t2).as_secs_f64();
        st.elements_s += (t4 - t3).as_secs_f64();
        self.time += dt;
        self.steps += 1;
        let checked = self.check();
        self.stage_times.checks_s += t4.elapsed().as_secs_f64();
        checked
    }

    /// A fingerprint of the whole dynamic state (element ids, positions, velocities, angular
    /// velocities, contact histories, wall offsets, time): equal digests mean bit-identical
    /// states. Two runs that differ in one bit anywhere diverge to different digests.
    pub fn state_digest(&self) -> u64 {
        let mut h = crate::math::Fnv1a::default();
        h.word(self.steps);
        h.word(self.time.to_bits());
        for (id, b) in self.ids.iter().zip(&self.bodies) {
            h.word(u64::from(*id));
            h.vector(&b.pos);
            h.vector(&b.vel);
            h.vector(&b.omega);
        }
        for p in &self.pairs {
            h.word(u64::from(p.j) | (u64::from(p.bonded) << 32));
            h.vector(&p.shear);
        }
        for c in &self.wall_contacts {
            h.word(u64::from(c.wall) | (u64::from(c.bonded) << 16));
            h.vector(&c.shear);
        }
        for w in &self.walls {
            h.vector(&w.offset);
        }
        h.0
    }

    fn check(&mut self) -> Result<(), ModelError> {
        let mut nonfinite = false;
        let mut max_overlap: Real = 0.0;
        let mut ke = 0.0;
        let mut max_speed2: Real = 0.0;
        for s in &self.block_stats {
            nonfinite |= s.nonfinite;
            max_overlap = max_overlap.max(s.max_overlap);
            ke += s.kinetic;
            max_speed2 = max_speed2.max(s.max_speed2);
        }
        for o in &self.pair_block_overlap {
            max_overlap = max_overlap.max(*o);
        }
        for (w, load) in self.wall_loads.iter_mut().enumerate() {
            let mut f = Vector::zeros();
            for s in &self.block_stats {
                f += s.wall_force[w];
            }
            *load = f;
        }
        self.kinetic_energy = ke;
        self.last_max_overlap = max_overlap;
        let ratio = max_overlap / self.radius;
        self.max_overlap_ratio = self.max_overlap_ratio.max(ratio);
        let fail = |what: String, advice: &str| ModelError::Unstable {
            step: self.steps,
            time: self.time,
            what,
            advice: advice.to_string(),
        };
        if nonfinite || !ke.is_finite() {
            return Err(fail(
                "an element position or velocity became non-finite (NaN or infinite)".into(),
                "Lower numerics.dt_safety (or numerics.dt), or check the scenario's walls and velocities",
            ));
        }
        if ratio > self.params.limits.max_overlap_ratio {
            return Err(fail(
                format!(
                    "overlap reached {:.3} r, beyond the limit numerics.max_overlap_ratio = {}",
                    ratio, self.params.limits.max_overlap_ratio
                ),
                "The contacts are too soft for this load (try model.stiffness = \"mm\" or \"literal\") or dt is too large",
            ));
        }
        let vmax = max_speed2.sqrt();
        if vmax > self.params.limits.max_speed {
            return Err(fail(
                format!(
                    "runaway kinetic energy: an element reached {:.3} m/s, beyond numerics.max_speed = {} m/s",
                    vmax, self.params.limits.max_speed
                ),
                "Lower numerics.dt_safety; with h close to 1 or a stiff reading the step must be smaller",
            ));
        }
        Ok(())
    }

    /// First half kick and drift; returns the largest squared displacement since the last rebuild.
    fn kick_drift(&mut self) -> Real {
        let dt = self.params.dt;
        let half_inv_m = 0.5 * dt / self.mass;
        let half_inv_i = 0.5 * dt / self.inertia;
        let since = &self.pos_at_rebuild;
        let kinematic = self.kinematic;
        let ids = &self.ids;
        self.bodies
            .par_chunks_mut(BLOCK)
            .zip(self.loads.par_chunks(BLOCK))
            .enumerate()
            .map(|(b, (chunk, loads))| {
                let mut m: Real = 0.0;
                for (k, (body, load)) in chunk.iter_mut().zip(loads).enumerate() {
                    if kinematic == 0 || ids[b * BLOCK + k] >= kinematic {
                        body.vel += load.force * half_inv_m;
                        body.omega += load.torque * half_inv_i;
                    }
                    body.pos += body.vel * dt;
                    m = m.max((body.pos - since[b * BLOCK + k]).norm_squared());
                }
                m
            })
            .reduce(|| 0.0, Real::max)
    }

    /// Bytes held by the world's per-element and per-contact arrays (capacities, not lengths).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.ids.capacity() * size_of::<u32>()
            + self.bodies.capacity() * size_of::<Body>()
            + self.loads.capacity() * size_of::<Load>()
            + self.pair_loads.capacity() * size_of::<Load>()
            + self.row_start.capacity() * size_of::<u32>()
            + self.pairs.capacity() * size_of::<Pair>()
            + self.rev_start.capacity() * size_of::<u32>()
            + self.rev_pair.capacity() * size_of::<u32>()
            + self.wall_start.capacity() * size_of::<u32>()
            + self.wall_contacts.capacity() * size_of::<WallContact>()
            + self.pos_at_rebuild.capacity() * size_of::<Vector>()
            + self.block_stats.capacity() * size_of::<BlockStats>()
            + self.pair_block_overlap.capacity() * size_of::<Real>()
    }

    /// Candidate pairs (i, j) of the Verlet list, by current index: every pair whose centres are
    /// closer than `2r` is among them (and most closer than `2r + skin`).
    pub fn candidate_pairs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        (0..self.bodies.len()).flat_map(move |i| {
            self.pairs[self.row_start[i] as usize..self.row_start[i + 1] as usize]
                .iter()
                .map(move |p| (i, p.j as usize))
        })
    }

    /// Length of the row index (n + 1 once the list is built for the current elements).
    pub fn row_start_len(&self) -> usize {
        self.row_start.len()
    }

    /// Rebuild the neighbour list now (elements are reordered; contact history is carried over).
    pub fn rebuild_now(&mut self) {
        self.rebuild();
    }

    /// Joined element–element contacts by stable ids: (lower id, higher id, shear history seen
    /// from the lower id's element), sorted.
    pub fn joined_contacts(&self) -> Vec<(u32, u32, Vector)> {
        let mut v = Vec::new();
        for i in 0..self
            .bodies
            .len()
            .min(self.row_start.len().saturating_sub(1))
        {
            for p in &self.pairs[self.row_start[i] as usize..self.row_start[i + 1] as usize] {
                if p.bonded {
                    let (a, b) = (self.ids[i], self.ids[p.j as usize]);
                    v.push(if a < b {
                        (a, b, p.shear)
                    } else {
                        (b, a, -p.shear)
                    });
                }
            }
        }
        v.sort_by_key(|e| (e.0, e.1));
        v
    }

    /// Candidate pairs in the Verlet list.
    pub fn pair_count(&self) -> usize {
        self.pairs.len()
    }

    /// Joined element–element contacts (counted on demand, not every step).
    pub fn contact_count(&self) -> usize {
        self.pairs.iter().filter(|p| p.bonded).count()
    }

    /// Joined element–wall contacts, per wall.
    pub fn wall_contact_counts(&self) -> Vec<usize> {
        let mut c = vec![0; self.walls.len()];
        for wc in &self.wall_contacts {
            if wc.bonded {
                c[wc.wall as usize] += 1;
            }
        }
        c
    }
}
