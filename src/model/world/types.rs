//! The world's data: its parameters and limits, its errors, and the records of elements,
//! loads, pairs and wall contacts.

use super::*;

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
    /// The watched shell beyond the skin \[m\]: the pairs between `2r + skin` and
    /// `2r + skin + watch` apart at a rebuild are kept beside the list, and the list is rebuilt
    /// when one of them, or an element and a wall, may touch (`World::watch_says_rebuild`);
    /// 0 (and every periodic world) rebuilds when an element may have moved half the skin.
    #[serde(default)]
    pub watch: Real,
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
    Param(#[from] crate::model::params::ParamError),
    /// A wall's shape is not well formed.
    #[error(transparent)]
    Shape(#[from] crate::model::walls::ShapeError),
    /// The apparatus of a scenario holds no element.
    #[error("scenario `{scenario}`: the apparatus holds no element of radius {radius} m")]
    EmptyFill {
        /// The scenario's name.
        scenario: String,
        /// The element radius \[m\].
        radius: Real,
    },
    /// Every element has left the domain: nothing to measure.
    #[error(
        "no elements left in the domain at t = {time:.4} s ({below} removed below, {sides} at the sides): \
         nothing to measure; check the apparatus size, material.radius and numerics.gravity"
    )]
    NothingLeft {
        /// Simulated time \[s\].
        time: Real,
        /// Elements removed below the domain.
        below: usize,
        /// Elements removed at its sides.
        sides: usize,
    },
    /// A step does not advance the simulated time (t + dt rounds back to t).
    #[error("no progress: a step of {dt:e} s does not advance the simulated time {time} s")]
    NoProgress {
        /// The time step \[s\].
        dt: Real,
        /// Simulated time \[s\].
        time: Real,
    },
    /// A world from elsewhere (deserialised) breaks a rule its passes index by
    /// (`World::check_read_back`): the first broken rule, by field and value.
    #[error("the world's state is not consistent: {0}")]
    Inconsistent(String),
    /// The thixotropic build-up at release raises f_s beyond what the world allows.
    #[error("thixotropic build-up to {factor:.3} x f_s at release: {source}")]
    Thixotropy {
        /// The build-up factor.
        factor: Real,
        /// Why the stronger material is refused.
        #[source]
        source: Box<ModelError>,
    },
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
    /// Kick and drift, where the step before did not make them in its element pass
    /// ([`World::steps`]), and the walls' move.
    pub integrate_s: f64,
    /// Neighbour-list rebuilds.
    pub rebuild_s: f64,
    /// Pair pass (contact law).
    pub pairs_s: f64,
    /// Element pass (gather, walls, kick, and the next step's kick and drift where it makes
    /// them).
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
    /// # Safety
    /// `k` must be in bounds and no other live reference may point at it.
    #[inline]
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn at<'a>(self, k: usize) -> &'a mut T {
        &mut *self.0.add(k)
    }
    /// Write `v` into slot `k` without reading or dropping what it held (room reserved
    /// and not yet written).
    ///
    /// # Safety
    /// `k` must be in bounds of the allocation and no other live reference may point at it.
    #[inline]
    pub unsafe fn write(self, k: usize, v: T) {
        self.0.add(k).write(v)
    }
}

/// The buffers a neighbour-list rebuild permutes the element arrays into, and its own
/// scratch, kept from one rebuild to the next. A rebuild of 50,000 elements writes ≈ 20 MB of
/// new arrays; allocated afresh each time, glibc hands that memory back to the kernel and
/// takes it again, and the passes after every rebuild pay it as page faults (at 50,784
/// elements, one thread: 1.08× faster with the buffers kept, docs/performance.md). With
/// these, and the lists rebuilt in their own buffers, a rebuild allocates nothing large once
/// the sizes have settled (each block's candidate lists, a few kB, are its own, between the
/// block pass and their copy into the world's lists).
///
/// Not state: a clone gets empty buffers, and they are never serialised.
#[derive(Debug, Default)]
pub(crate) struct Spare {
    pub bodies: Vec<Body>,
    pub loads: Vec<Load>,
    pub ids: Vec<u32>,
    /// Indices of the elements still in the domain.
    pub kept: Vec<u32>,
    /// (cell key, id, old index) of each kept element, sorted.
    pub order: Vec<(u64, u32, u32)>,
    /// Each new element's cell key.
    pub keys: Vec<u64>,
    pub old_to_new: Vec<u32>,
    /// The transpose's fill cursors.
    pub fill: Vec<u32>,
}

impl Clone for Spare {
    fn clone(&self) -> Self {
        Spare::default()
    }
}

impl Spare {
    /// Bytes held (capacity).
    pub fn bytes(&self) -> usize {
        use std::mem::size_of;
        self.bodies.capacity() * size_of::<Body>()
            + self.loads.capacity() * size_of::<Load>()
            + (self.ids.capacity()
                + self.kept.capacity()
                + self.old_to_new.capacity()
                + self.fill.capacity())
                * size_of::<u32>()
            + self.order.capacity() * size_of::<(u64, u32, u32)>()
            + self.keys.capacity() * size_of::<u64>()
    }
}
