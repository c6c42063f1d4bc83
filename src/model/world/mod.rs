//! The DEM world: elements, walls, contact store and the time step.
//!
//! One step (velocity Verlet, as LAMMPS' `fix nve/sphere`):
//! 1. half kick + drift of every element with last step's forces (`World::kick_drift`), or
//!    nothing where the step before made them in its element pass ([`World::steps`]: the
//!    same operations element by element, one pass over the elements fewer);
//! 2. walls move with their prescribed velocities;
//! 3. the neighbour list is rebuilt when a pair not in it, or an element and a wall, may touch
//!    (`World::watch_says_rebuild`: the pairs just beyond the list are watched; without a
//!    watched shell, when an element or a wall may have moved half a skin), by
//!    `World::rebuild` in `neighbor.rs`: elements leaving the domain are removed and counted,
//!    elements are reordered by cell for cache locality, contact history is carried over;
//! 4. pair pass: every candidate pair (i < j) evaluates the contact law once and stores its force
//!    and torque in the pair record (parallel over blocks of rows, no shared writes);
//! 5. element pass: each element gathers its pair forces in a fixed order, adds wall contacts and
//!    gravity, and gets its second half kick; per-block sums (kinetic energy, wall loads, largest
//!    overlap) are reduced in block order.
//!
//! Stages 4 and 5 run as one parallel run (`World::pair_element_pass`, `fused.rs`): each
//! thread makes the pairs of its run of blocks and then their elements, with no barrier
//! between the passes but for the few blocks an earlier run's pairs reach.
//!
//! Blocks have a fixed size independent of the number of threads, and every sum runs in a fixed
//! order: the same input gives bit-identical state with any thread count.

use super::params::{ContactParams, MaterialParams, ParamError};
use super::walls::Wall;
use crate::math::{Real, Vector};
use rayon::prelude::*;

mod check;
mod elements;
mod fused;
mod inspect;
mod pairs;
#[cfg(target_arch = "x86_64")]
pub(crate) use pairs::{push_lanes, sum_of_squares4};
mod step;
mod team;
mod types;
mod watch;

pub use team::ThreadTime;
pub use types::*;

/// Elements per parallel block (fixed: results never depend on the thread count).
pub(crate) const BLOCK: usize = 256;

/// The bit of a `World::pair_jb` entry that says its pair is joined (j is below it: a world
/// holds fewer than 2³¹ elements, `neighbor`).
pub(crate) const JOINED: u32 = 1 << 31;

/// Walls a world can hold.
pub const MAX_WALLS: usize = 16;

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
    /// Load of each pair on its i (j gets −force and the same torque), aligned with `pairs`,
    /// for the element pass's gather (`rev_cross`): the pair pass makes its sums from a
    /// per-thread scratch and writes a load here only for a pair whose i or j is in a block
    /// that may gather this step (`block_waits`, where a pair of an earlier run reaches it); the
    /// load of a joined pair elsewhere is stale, and is never read. A pair not joined carries
    /// the zero load: the rebuild writes it, and so does the pass at which a joint parts; the
    /// pass writes nothing for a pair apart. Not part of a state (which cuts left which loads
    /// stale depends on the thread count): a world read back has it made, all zero, before
    /// its first pass.
    #[serde(skip)]
    pub(crate) pair_loads: Vec<Load>,
    /// The torque of each pair on its j beyond its torque on i (a rolling-resistance moment
    /// acts oppositely on the two), aligned with `pairs`; empty when no pair term adds torques
    /// (`law::terms`). Like `pair_loads`, it holds the zero torque (−0.0, `pairs::NO_TORQUE`)
    /// on a pair not joined: a rebuild empties it, and the pass refills it with that before
    /// it writes the others.
    #[serde(skip)]
    pub(crate) pair_torque_j: Vec<Vector>,
    /// One flag a block: a pair of another thread's run, evaluated in this pair pass, has its
    /// j in this block, so the element pass makes the block's sums again from `pair_loads`
    /// (its reverse sums along the transposed index, then gravity and its rows: the same
    /// additions in the same order, so the same bits as the pair pass's). Cleared by the
    /// element pass; one left set (a pass run alone) costs that block a gather, not a bit.
    #[serde(skip)]
    pub(crate) rev_cross: Vec<bool>,
    /// The pair pass's runs of blocks, as its last pass ran them (`Team::plan`).
    #[serde(skip)]
    pub(crate) pair_cuts: Vec<usize>,
    /// Blocks whose reverse sums an element pass gathered (`rev_cross`), since the world was
    /// made: a counter, not state.
    #[serde(skip)]
    pub(crate) rev_gathered: u64,
    /// Which later blocks each block's pairs reach: block b's are
    /// `block_reach[block_reach_start[b]..block_reach_start[b + 1]]`, the blocks above b
    /// that hold a j of one of its listed pairs, in order. Listed by each rebuild from its
    /// blocks' candidates; emptied wherever `pair_jb` is made again otherwise, and derived
    /// from it when a pair pass needs it (`World::pair_prepare`); not serialised. The pair
    /// pass zeroes the loads ahead by it, and the fused pass orders its waits by it.
    #[serde(skip)]
    pub(crate) block_reach_start: Vec<u32>,
    #[serde(skip)]
    pub(crate) block_reach: Vec<u32>,
    /// Scratch of `World::pair_element_pass`: the blocks whose element work waits for the
    /// pair work of the earlier threads' runs.
    #[serde(skip)]
    pub(crate) block_waits: Vec<bool>,
    /// Scratch of the surface-tension effect (empty when it is off): whether each pair
    /// touches, and each element's touching neighbours (walls count
    /// `effects::surface_tension::WALL_COORDINATION`). Recomputed every step.
    #[serde(skip)]
    pub(crate) pair_touch: Vec<bool>,
    /// The row (element i) of each pair, aligned with `pairs`: the pair pass's sweep runs over
    /// a block's pairs in one loop instead of a loop per row (whose varying length cost a
    /// mispredicted exit per row). Written by every rebuild; derived from `row_start`, so it
    /// is not serialised, and a world read back refills it (`World::refill_pair_rows`).
    #[serde(skip)]
    pub(crate) pair_row: Vec<u32>,
    /// What the pair pass's sweep reads of each pair, aligned with `pairs`: its partner j,
    /// with [`JOINED`] set while it is joined (`Pair::bonded`). Four bytes a pair read in
    /// order, where the sweep read the whole 32-byte record. Written by every rebuild and
    /// kept by the pair pass when a joint forms or parts; derived, so not serialised (a world
    /// read back refills it, `World::refill_pair_rows`).
    #[serde(skip)]
    pub(crate) pair_jb: Vec<u32>,
    /// The lists keep every rule the passes index by: made by this world (`new`, `retain`,
    /// the rebuild), or checked (`World::check_read_back`, before the first step of a world
    /// deserialised, the only kind that starts without it). Every
    /// pair's j and every row's element are then indices of `bodies`, so the sweep may read
    /// positions without a bounds check. Not serialised: a world read back starts unchecked.
    #[serde(skip)]
    pub(crate) lists_checked: bool,
    #[serde(skip)]
    pub(crate) coordination: Vec<u16>,
    pub(crate) rev_start: Vec<u32>,
    pub(crate) rev_pair: Vec<u32>,
    pub(crate) wall_start: Vec<u32>,
    pub(crate) wall_contacts: Vec<WallContact>,
    pub(crate) pos_at_rebuild: Vec<Vector>,
    pub(crate) wall_offset_at_rebuild: Vec<Vector>,
    /// The watched pairs (i, j), i < j, by current index: not in the list, and between
    /// `2r + skin` and `2r + skin + watch` apart at the last rebuild (`WorldParams::watch`),
    /// in block order. Empty when the world does not watch (`World::watching`).
    #[serde(default)]
    pub(crate) watch_pairs: Vec<[u32; 2]>,
    /// The smallest gap found at the last watch (|x_i - x_j| - 2r over the watched pairs,
    /// distance - r over the element-wall pairs not listed) \[m\], or the skin just after a
    /// rebuild; with `watch_motion`, what `World::watch_says_rebuild` decides on. State: a
    /// world read back rebuilds when the one it was taken from would.
    #[serde(default)]
    pub(crate) watch_gap: Real,
    /// How much any such gap may have closed since then \[m\]: each step adds twice the
    /// fastest element's drift and the fastest wall's move.
    #[serde(default)]
    pub(crate) watch_motion: Real,
    pub(crate) block_stats: Vec<BlockStats>,
    pub(crate) pair_block_overlap: Vec<Real>,
    /// Each block's largest squared displacement since the rebuild and largest squared drift
    /// velocity (the kick-drift's scratch).
    #[serde(skip)]
    pub(crate) block_disp: Vec<[Real; 2]>,
    /// Which thread runs which blocks in the kick-drift, the pair pass and the element pass
    /// (`team`; not state: which thread runs a block changes no bit).
    #[serde(skip)]
    pub(crate) teams: [team::Team; 2],
    pub(crate) needs_rebuild: bool,
    /// The elements have made the next step's first half kick and drift already, in the last
    /// step's element pass (`World::step_then`): the next step skips them. True between the
    /// steps of a batch ([`World::steps`], `Simulation::advance_to`), and after a step of one
    /// that failed.
    /// State (a snapshot of a failed step's world must go on as that world would).
    #[serde(default)]
    pub(crate) drifted: bool,
    /// Whether [`World::steps`] makes each next step's kick and drift in the element pass
    /// (the same bits either way; on unless [`World::set_drift_ahead`] turned it off).
    #[serde(skip, default = "yes")]
    pub(crate) drift_ahead: bool,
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
    /// Measures of the watched gaps (`World::watched_gap`; a count, not state).
    #[serde(skip)]
    pub watches: u64,
    /// Steps whose first half kick and drift the step before made in its element pass
    /// ([`World::steps`]; a count, not state).
    #[serde(skip)]
    pub drifts_ahead: u64,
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
    /// The rebuild's spare buffers (not state).
    #[serde(skip)]
    pub(crate) spare: Spare,
}

impl World {
    /// A world with no elements yet.
    pub fn new(params: WorldParams, walls: Vec<Wall>) -> Result<Self, ModelError> {
        let period = Self::check_params(&params, &walls)?;
        let r = params.material.radius;
        let ee = params
            .material
            .contact(params.material.f_s, params.material.h);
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
            rev_cross: Vec::new(),
            pair_cuts: Vec::new(),
            rev_gathered: 0,
            block_reach_start: Vec::new(),
            block_reach: Vec::new(),
            block_waits: Vec::new(),
            pair_touch: Vec::new(),
            pair_row: Vec::new(),
            pair_jb: Vec::new(),
            // Empty lists, and a rebuild pending: every rule holds.
            lists_checked: true,
            coordination: Vec::new(),
            rev_start: vec![0],
            rev_pair: Vec::new(),
            wall_start: vec![0],
            wall_contacts: Vec::new(),
            pos_at_rebuild: Vec::new(),
            watch_pairs: Vec::new(),
            watch_gap: 0.0,
            watch_motion: 0.0,
            block_stats: Vec::new(),
            pair_block_overlap: Vec::new(),
            block_disp: Vec::new(),
            teams: Default::default(),
            needs_rebuild: true,
            drifted: false,
            drift_ahead: true,
            next_id: 0,
            period,
            kinematic: 0,
            time: 0.0,
            steps: 0,
            rebuilds: 0,
            watches: 0,
            drifts_ahead: 0,
            lost_bonds: 0,
            removed: Removed::default(),
            stage_times: StageTimes::default(),
            max_overlap_ratio: 0.0,
            last_max_overlap: 0.0,
            kinetic_energy: 0.0,
            wall_loads: vec![Vector::zeros(); nw],
            spare: Spare::default(),
        };
        world.refresh_wall_params();
        Ok(world)
    }

    /// The checks of [`World::new`] on its parameters and walls, and the periodic lengths
    /// they give: also made on a world read back (`World::check_read_back`).
    pub(crate) fn check_params(
        params: &WorldParams,
        walls: &[Wall],
    ) -> Result<[Real; 2], ModelError> {
        params.material.validate()?;
        if !(params.dt.is_finite() && params.dt > 0.0) {
            return Err(ParamError::new("numerics.dt", params.dt, "a positive time step").into());
        }
        let r = params.material.radius;
        if !(params.skin.is_finite() && params.skin > 0.0) {
            return Err(ParamError::new("numerics.skin", params.skin, "positive").into());
        }
        if !(params.watch.is_finite() && params.watch >= 0.0) {
            return Err(ParamError::new("numerics.watch", params.watch, "finite and >= 0").into());
        }
        let ee = params
            .material
            .contact(params.material.f_s, params.material.h);
        // A joined pair may open by A_m f_n / k_n before it parts; the skin must cover that.
        let reach = ee.tensile_cap / ee.k_n;
        if params.skin < 2.0 * reach {
            return Err(ParamError::new(
                "numerics.skin",
                params.skin,
                &format!(
                    "more than twice the tensile opening A_m f_n / k_n = {reach:.3e} m (raise the \
                     skin or lower f_s)"
                ),
            )
            .into());
        }
        if walls.len() > MAX_WALLS {
            return Err(ParamError::new(
                "walls (their number)",
                walls.len() as Real,
                &format!("at most {MAX_WALLS}"),
            )
            .into());
        }
        for w in walls {
            w.shape.validate(&w.name)?;
        }
        let mut period = [0.0; 2];
        if params.periodic {
            let ext = params.domain.max - params.domain.min;
            let cell = 2.0 * r + params.skin;
            for (k, axis) in ["x", "y"].iter().enumerate() {
                if !(ext[k].is_finite() && ext[k] >= 3.0 * cell) {
                    return Err(ParamError::new(
                        &format!("the periodic domain's length in {axis} [m]"),
                        ext[k],
                        &format!("at least three neighbour cells (3 x {cell:.4} m)"),
                    )
                    .into());
                }
                period[k] = ext[k];
            }
        }
        Ok(period)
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
        self.pair_row.clear();
        self.pair_jb.clear();
        self.block_reach_start.clear();
        // Reset here, consistently, with a rebuild pending: the lists keep every rule.
        self.lists_checked = true;
        self.pair_loads.clear();
        self.rev_start = vec![0; k + 1];
        self.rev_pair.clear();
        self.wall_start = vec![0; k + 1];
        self.wall_contacts.clear();
        self.watch_pairs.clear();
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
    /// Mutable element states (set-up only: initial velocities). An element moved here is
    /// seen by the next step: it measures the watched gaps afresh (`World::watch_says_rebuild`).
    pub fn bodies_mut(&mut self) -> &mut [Body] {
        self.watch_gap = 0.0;
        &mut self.bodies
    }
    /// Mutable element states with their stable ids (set a velocity by id, between steps;
    /// as with [`World::bodies_mut`], the next step measures the watched gaps afresh).
    pub fn bodies_and_ids_mut(&mut self) -> (&mut [Body], &[u32]) {
        self.watch_gap = 0.0;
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

    /// Whether [`World::steps`] makes each next step's first half kick and drift in the
    /// element pass (on by default). The results are the same bit for bit either way; off,
    /// every step streams the elements once more (for tests and measurements of it).
    pub fn set_drift_ahead(&mut self, on: bool) {
        self.drift_ahead = on;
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
            let most = f_s * 0.5 * self.params.skin / reach;
            return Err(ParamError::new(
                "f_s",
                f_s,
                &format!(
                    "at most {most:.4} Pa: it opens joints by {reach:.3e} m, more than half the \
                     skin {:.3e} m",
                    self.params.skin
                ),
            )
            .into());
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
}

/// `serde`'s default of [`World::drift_ahead`].
fn yes() -> bool {
    true
}
