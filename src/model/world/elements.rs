//! Stage 5 of a step, the element pass: each element takes the pair sums the pair pass made
//! in its load (its reverse pairs, gravity, its own row, in that fixed order), adds its wall
//! contacts, and gets the second half kick; per-block statistics are reduced in block order
//! (bit-identical for any thread count).
//!
//! A block runs three loops over its elements, one per kind of work: the pair sums made again
//! (only in a block that a pair of another thread's run reached, `World::rev_cross`), the
//! wall contacts (only the elements that have any), then the kick and the statistics. An
//! element's sums are the same additions in the same order as in one loop that did all three,
//! since no element's sums read another's; the block's statistics are folded in element order
//! as before. Apart, each loop keeps its few values in registers: in one loop the
//! statistics, the constants and the walls' CSR lived on the stack.

use super::super::law::lanes::{evaluate_lanes, Lanes, LANES};
use super::*;

impl World {
    /// Gather pair forces, add walls and gravity, second half kick (when `kick`); with
    /// `then_drift`, also the next step's first half kick and drift, element by element as
    /// `World::kick_drift` makes them (the same operations on the same values, so the same
    /// bits), each block's largest squared displacement since the rebuild into
    /// `World::block_disp`. The bodies and loads are then read once a step instead of twice.
    ///
    /// A step runs this pass through `World::pair_element_pass` (`fused.rs`), the pair and
    /// element passes in one run; this function runs it alone, for tests.
    #[cfg(test)]
    pub(crate) fn element_pass(&mut self, kick: bool, then_drift: bool) {
        self.element_prepare(then_drift);
        let mut team = std::mem::take(&mut self.teams[1]);
        // SAFETY: nothing else reads or writes the world while `run` lives.
        let run = unsafe { self.element_run(kick, then_drift) };
        team.run(self.bodies.len().div_ceil(BLOCK), &|b| run.block(b));
        let gathered = run.gathered();
        // The run is gone: the world is this function's again.
        self.rev_gathered += gathered;
        self.teams[1] = team;
    }

    /// The sizes of the element pass's arrays, before its blocks run.
    pub(super) fn element_prepare(&mut self, then_drift: bool) {
        let nblocks = self.bodies.len().div_ceil(BLOCK);
        self.block_stats.resize(nblocks, BlockStats::default());
        if then_drift {
            self.block_disp.resize(nblocks, [0.0; 2]);
        }
        if self.rev_cross.len() != nblocks {
            // No pair pass before this one (a test's pass alone): every block makes its sums
            // from the pairs' loads.
            self.rev_cross.clear();
            self.rev_cross.resize(nblocks, true);
        }
    }

    /// The element pass's blocks, ready to run (after [`World::element_prepare`]).
    ///
    /// # Safety
    /// As [`World::pair_run`]'s: while the result lives, nothing may touch the world but the
    /// blocks of this pass and of a pair pass run with it, as `World::pair_element_pass`
    /// orders them.
    pub(super) unsafe fn element_run<'x>(
        &mut self,
        kick: bool,
        then_drift: bool,
    ) -> ElementRun<'x> {
        let n = self.bodies.len();
        let rev_cross = SharedMut(self.rev_cross.as_mut_ptr());
        let wcs = SharedMut(self.wall_contacts.as_mut_ptr());
        let disp = SharedMut(self.block_disp.as_mut_ptr());
        let bodies = SharedMut(self.bodies.as_mut_ptr());
        let loads = SharedMut(self.loads.as_mut_ptr());
        let stats = SharedMut(self.block_stats.as_mut_ptr());
        // Detached from the borrow of `self` (see the safety contract); none of these arrays
        // is written while the result lives.
        let me: &'x World = &*(self as *const World);
        let cx = ElementBlocks {
            rev_cross,
            rows: &me.row_start,
            g: me.params.gravity * me.mass,
            pairs: &me.pair_loads,
            torque_j: &me.pair_torque_j,
            rev_start: &me.rev_start,
            rev_pair: &me.rev_pair,
            walls: &me.walls,
            ee: &me.ee,
            wall_start: &me.wall_start,
            wcs,
            kinematic: me.kinematic,
            ids: &me.ids,
            kick,
            then_drift,
            since: &me.pos_at_rebuild,
            disp,
            dt: me.params.dt,
            r: me.radius,
            mass: me.mass,
            inertia: me.inertia,
            half_inv_m: 0.5 * me.params.dt / me.mass,
            half_inv_i: 0.5 * me.params.dt / me.inertia,
        };
        ElementRun {
            cx,
            n,
            bodies,
            loads,
            stats,
            gathered: std::sync::atomic::AtomicU64::new(0),
        }
    }
}

/// The element pass's blocks ([`World::element_run`]).
pub(super) struct ElementRun<'x> {
    cx: ElementBlocks<'x>,
    n: usize,
    bodies: SharedMut<Body>,
    loads: SharedMut<Load>,
    stats: SharedMut<BlockStats>,
    /// The blocks that made their pair sums again (`World::rev_gathered`).
    gathered: std::sync::atomic::AtomicU64,
}

impl ElementRun<'_> {
    /// Block `b`'s elements.
    pub fn block(&self, b: usize) {
        let i0 = b * BLOCK;
        let i1 = (i0 + BLOCK).min(self.n);
        // SAFETY: blocks own disjoint element ranges, one stats slot and one flag each.
        let (chunk, loads, stats, flagged) = unsafe {
            (
                self.bodies.slice(i0, i1),
                self.loads.slice(i0, i1),
                self.stats.at(b),
                *self.cx.rev_cross.at(b),
            )
        };
        if flagged {
            self.gathered
                .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        let cx = &self.cx;
        crate::model::isa::dispatch!(cx.block(b, chunk, loads, stats));
    }

    /// How many blocks made their pair sums again.
    pub fn gathered(&self) -> u64 {
        self.gathered.load(std::sync::atomic::Ordering::Relaxed)
    }
}

/// What every block of the element pass reads.
#[derive(Clone, Copy)]
struct ElementBlocks<'a> {
    /// The blocks whose sums are made here again (`World::rev_cross`; each block reads and
    /// clears its own).
    rev_cross: SharedMut<bool>,
    rows: &'a [u32],
    /// Gravity on an element \[N\].
    g: Vector,
    pairs: &'a [Load],
    torque_j: &'a [Vector],
    rev_start: &'a [u32],
    rev_pair: &'a [u32],
    walls: &'a [Wall],
    ee: &'a ContactParams,
    wall_start: &'a [u32],
    /// The wall contacts (each block writes its own CSR range).
    wcs: SharedMut<WallContact>,
    kinematic: u32,
    ids: &'a [u32],
    kick: bool,
    /// The next step's kick and drift too (`World::element_pass`).
    then_drift: bool,
    /// The positions at the last rebuild (what the drift's displacement is measured from).
    since: &'a [Vector],
    /// Each block's largest squared displacement and squared drift velocity (one slot a
    /// block; written with `then_drift` alone).
    disp: SharedMut<[Real; 2]>,
    dt: Real,
    r: Real,
    mass: Real,
    inertia: Real,
    half_inv_m: Real,
    half_inv_i: Real,
}

impl ElementBlocks<'_> {
    /// Block `b` (its elements `chunk`, their loads, its statistics): the three loops of the
    /// module's docs.
    #[inline(always)]
    fn block(&self, b: usize, chunk: &mut [Body], loads: &mut [Load], stats: &mut BlockStats) {
        let i0 = b * BLOCK;
        let i1 = i0 + chunk.len();
        // Every field in a local: read through `self` inside the loops, they were reloaded
        // after each store to an element (the compiler cannot tell the stores miss them):
        // ≈ 5 % more instructions in the pass (cachegrind, bench A/40 with the mortar law).
        let Self {
            rev_cross,
            rows,
            g,
            pairs,
            torque_j,
            rev_start,
            rev_pair,
            walls,
            ee,
            wall_start,
            wcs,
            kinematic,
            ids,
            kick,
            then_drift,
            since,
            disp,
            dt,
            r,
            mass,
            inertia,
            half_inv_m,
            half_inv_i,
        } = *self;
        // 1. The pair sums. The pair pass made each element's load: its reverse sums (the
        // loads of the pairs whose j it is, in pair order from +0), then gravity, then its
        // own row. Where a pair of another thread's run reached the block, that run could not
        // add its part, and the block makes its sums here again from the pairs' loads, in the
        // same order (the pairs not evaluated add their zero loads, which change no bit), so
        // a load has the same bits on any number of threads.
        // SAFETY: blocks own disjoint element ranges, and one flag each.
        // Cleared only where set: the flags share a cache line, and a store would take it
        // from a thread still setting flags of its own (`World::pair_element_pass`).
        if unsafe { *rev_cross.at(b) } {
            // SAFETY: as above.
            unsafe { *rev_cross.at(b) = false };
            // The block's windows of the CSR starts are walked in step with its elements (no
            // index to check per element).
            let rev_of = rev_start[i0..=i1].windows(2);
            let row_of = rows[i0..=i1].windows(2);
            for ((load, rev), row) in loads.iter_mut().zip(rev_of).zip(row_of) {
                let (mut f, mut t) = (Vector::zeros(), Vector::zeros());
                for &q in &rev_pair[rev[0] as usize..rev[1] as usize] {
                    let pr = &pairs[q as usize];
                    f -= pr.force;
                    t += pr.torque;
                    if !torque_j.is_empty() {
                        // What the pair terms (rolling resistance) give j beyond i's torque.
                        t += torque_j[q as usize];
                    }
                }
                f += g;
                for pr in &pairs[row[0] as usize..row[1] as usize] {
                    f += pr.force;
                    t += pr.torque;
                }
                load.force = f;
                load.torque = t;
            }
        }
        let mut s = BlockStats::default();
        // 2. The wall contacts: their law LANES at a time, wall by wall, then
        // their sums element by element in order.
        let (w0, w1) = (wall_start[i0] as usize, wall_start[i1] as usize);
        if w1 > w0 {
            // SAFETY: wall contacts of different blocks are disjoint CSR ranges.
            let block_wc = unsafe { wcs.slice(w0, w1) };
            let cx = WallPass { walls, ee, r, dt };
            // Taken out of the thread's slot and put back, not borrowed in a closure: the
            // closure fell out of line of the pass's AVX2 copy (`isa::dispatch!`), and the
            // wall law with it (+1.7 % instructions on bench A, the gap cone 1.01-1.03x
            // slower).
            let mut scratch = WALL_LANES.take();
            // Grown, never shrunk (rewriting the defaults of the entries a smaller block
            // left cost more than the lanes gained): every entry in use is written before
            // it is read (`WallPass::block`).
            if scratch.len() < w1 - w0 {
                scratch.resize(w1 - w0, WallLane::default());
            }
            let lanes = &mut scratch[..w1 - w0];
            cx.block(chunk, loads, &wall_start[i0..=i1], block_wc, lanes, &mut s);
            WALL_LANES.set(scratch);
        }
        // 3. The second half kick and the block's statistics, in element order (and with
        // `then_drift`, the next step's kick and drift).
        let moving = kinematic == 0;
        let kx = KickStats {
            kick,
            moving,
            kinematic,
            half_inv_m,
            half_inv_i,
            mass,
            inertia,
            dt,
        };
        let ids = &ids[i0..i1];
        let (kinetic, max_speed2, bad) = if then_drift {
            let (k, v, bad, m) = kx.run::<true>(chunk, loads, ids, &since[i0..i1], &s);
            // SAFETY: one slot a block.
            unsafe { *disp.at(b) = m };
            (k, v, bad)
        } else {
            let (k, v, bad, _) = kx.run::<false>(chunk, loads, ids, &[], &s);
            (k, v, bad)
        };
        s.kinetic = kinetic;
        s.max_speed2 = max_speed2;
        s.nonfinite |= bad != 0.0;
        *stats = s;
    }
}

/// The constants of a block's last loop: the second half kick and the statistics, and the
/// next step's kick and drift (`ElementBlocks::block`, loop 3).
#[derive(Clone, Copy)]
struct KickStats {
    kick: bool,
    moving: bool,
    kinematic: u32,
    half_inv_m: Real,
    half_inv_i: Real,
    mass: Real,
    inertia: Real,
    dt: Real,
}

impl KickStats {
    /// The loop over a block's elements; returns its kinetic energy, largest squared speed and
    /// non-finite sum (from `s`'s, which the wall stage began), and with `DRIFT` the largest
    /// squared displacement since the rebuild after the next step's kick and drift (`since`
    /// holds the block's positions at the rebuild; unread without `DRIFT`).
    #[inline(always)]
    fn run<const DRIFT: bool>(
        &self,
        chunk: &mut [Body],
        loads: &mut [Load],
        ids: &[u32],
        since: &[Vector],
        s: &BlockStats,
    ) -> (Real, Real, Real, [Real; 2]) {
        let Self {
            kick,
            moving,
            kinematic,
            half_inv_m,
            half_inv_i,
            mass,
            inertia,
            dt,
        } = *self;
        if DRIFT {
            // (And so no index check on `since` in the loop.)
            assert_eq!(
                since.len(),
                chunk.len(),
                "positions at the rebuild, a block's worth"
            );
        }
        let (mut kinetic, mut max_speed2) = (s.kinetic, s.max_speed2);
        // Whether a position or a speed is not finite, as one sum over the block: x − x is
        // +0 for a finite x and NaN for an infinite or NaN one, and a sum of zeros stays zero
        // while a NaN stays NaN. Four `is_finite` tests an element, folded by `&` and `|`,
        // were a fifth of the element pass (`perf`, bench A). The largest speed by a plain
        // comparison: it starts at +0.0 and a NaN never passes `>`, so it is the NaN-aware
        // `max` to the bit (a NaN speed is caught by the sum).
        let mut bad: Real = 0.0;
        let (mut m, mut vm): (Real, Real) = (0.0, 0.0);
        for (k, ((body, load), &id)) in chunk.iter_mut().zip(loads.iter_mut()).zip(ids).enumerate()
        {
            // The kicked velocities stay in registers for the statistics: read
            // back from the body just stored, one wide load over the narrower
            // stores stalled on the store forwarding (element stage 1.3× longer).
            let (mut v, mut w) = (body.vel, body.omega);
            let free = moving || id >= kinematic;
            if kick && free {
                v += load.force * half_inv_m;
                w += load.torque * half_inv_i;
                body.vel = v;
                body.omega = w;
            }
            let v2 = v.norm_squared();
            kinetic += 0.5 * mass * v2 + 0.5 * inertia * w.norm_squared();
            max_speed2 = if v2 > max_speed2 { v2 } else { max_speed2 };
            let p = body.pos;
            bad += (zero_if_finite(p.x) + zero_if_finite(p.y))
                + (zero_if_finite(p.z) + zero_if_finite(v2));
            if DRIFT {
                // The next step's, as `World::kick_drift` makes it (the same function). In
                // a loop of its own after this one it cost as much as the pass it replaces.
                let (d2, v2) = super::step::kick_drift_one(
                    body, v, w, load, &since[k], free, half_inv_m, half_inv_i, dt,
                );
                if d2 > m {
                    m = d2;
                }
                if v2 > vm {
                    vm = v2;
                }
            }
        }
        (kinetic, max_speed2, bad, [m, vm])
    }
}

/// +0.0 for a finite `x`, NaN for an infinite or NaN one (∞ − ∞ and NaN − NaN are NaN).
#[inline(always)]
#[allow(clippy::eq_op)] // x − x is the point
fn zero_if_finite(x: Real) -> Real {
    x - x
}

/// What the wall stage of a block reads.
struct WallPass<'a> {
    walls: &'a [Wall],
    ee: &'a ContactParams,
    r: Real,
    dt: Real,
}

thread_local! {
    /// The wall contacts of the block in hand, between their geometry and their sums: one
    /// buffer per thread, reused block after block (a few kB, in cache; as an array beside
    /// the contacts it cost the pair pass ≈ 4 % on bench A with the mortar law).
    static WALL_LANES: std::cell::RefCell<Vec<WallLane>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Bytes of one entry of a thread's `WALL_LANES` (`World::scratch_bytes`).
pub(super) fn wall_lane_bytes() -> usize {
    std::mem::size_of::<WallLane>()
}

/// This thread's wall lanes, in entries (`World::scratch_bytes`' test).
#[cfg(test)]
pub(super) fn wall_lanes_len() -> usize {
    WALL_LANES.with_borrow(|l| l.len())
}

/// A wall contact of the block, between its geometry and its sum (`WALL_LANES`).
#[derive(Clone, Copy, Debug, Default)]
struct WallLane {
    state: WallState,
    overlap: Real,
    normal: Vector,
    /// The law's relative velocity, then (once evaluated) the force on the element.
    v_rel_then_force: Vector,
    /// The centre's relative velocity, then the torque on the element.
    v_centre_then_torque: Vector,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
enum WallState {
    /// Inactive wall, out of its reach, or apart and not joined: nothing to add.
    #[default]
    Passed,
    /// Waiting for the law.
    Pending,
    /// The contact holds: its force and torque are to be added.
    Holds,
}

impl WallPass<'_> {
    /// A block's wall contacts (`starts` is its window of `World::wall_start`). The law is
    /// evaluated [`LANES`] contacts of one wall at a time (the lane law is the scalar law bit
    /// for bit, `law::lanes`), and then each element adds its contacts' forces and torques
    /// in their order, as one element at a time did, and so do the wall reactions and the
    /// largest overlap. A mortar in its mould has most elements on a wall, and their one-
    /// at-a-time law was a chain of roots and divisions.
    #[inline(always)]
    fn block(
        &self,
        bodies: &[Body],
        loads: &mut [Load],
        starts: &[u32],
        wcs: &mut [WallContact],
        lanes: &mut [WallLane],
        s: &mut BlockStats,
    ) {
        let w0 = starts[0] as usize;
        // 1. Geometry, and which contacts the law must see.
        let mut pending_walls: u32 = 0;
        for (body, range) in bodies.iter().zip(starts.windows(2)) {
            let (lo, hi) = (range[0] as usize - w0, range[1] as usize - w0);
            for (wc, wl) in wcs[lo..hi].iter_mut().zip(&mut lanes[lo..hi]) {
                match self.inputs(body, wc) {
                    Some(lane) => {
                        *wl = lane;
                        pending_walls |= 1 << wc.wall;
                    }
                    None => wl.state = WallState::Passed,
                }
            }
        }
        // 2. The law, wall by wall (each has its own), LANES contacts at a time.
        while pending_walls != 0 {
            let w = pending_walls.trailing_zeros() as usize;
            pending_walls &= pending_walls - 1;
            let wall = &self.walls[w];
            let law = if wall.symmetry {
                self.ee
            } else {
                &wall.contact
            };
            let mut queued = [0usize; LANES];
            let mut len = 0;
            // (By index: a flush writes the contacts queued before `c`.)
            for c in 0..wcs.len() {
                if wcs[c].wall as usize == w && lanes[c].state == WallState::Pending {
                    queued[len] = c;
                    len += 1;
                    if len == LANES {
                        self.flush(law, &queued, len, wcs, lanes);
                        len = 0;
                    }
                }
            }
            if len > 0 {
                self.flush(law, &queued, len, wcs, lanes);
            }
        }
        // 3. Each element's sums, its contacts in their order.
        for (load, range) in loads.iter_mut().zip(starts.windows(2)) {
            let (lo, hi) = (range[0] as usize - w0, range[1] as usize - w0);
            if lo == hi {
                continue;
            }
            let (mut f, mut t) = (load.force, load.torque);
            for (wc, wl) in wcs[lo..hi].iter().zip(&lanes[lo..hi]) {
                if wl.state != WallState::Holds {
                    continue;
                }
                let force = wl.v_rel_then_force;
                f += force;
                t += wl.v_centre_then_torque;
                s.wall_force[wc.wall as usize] -= force;
                let mirror = self.walls[wc.wall as usize].symmetry;
                s.max_overlap =
                    s.max_overlap
                        .max(if mirror { 0.5 * wl.overlap } else { wl.overlap });
            }
            load.force = f;
            load.torque = t;
        }
    }

    /// The law's inputs for one wall contact of `body`, which it joins if they touch now; None
    /// when the contact adds nothing (inactive wall, out of its reach, apart and not joined).
    #[inline(always)]
    fn inputs(&self, body: &Body, wc: &mut WallContact) -> Option<WallLane> {
        let r = self.r;
        let wall = &self.walls[wc.wall as usize];
        if !wall.active {
            return None;
        }
        let geom = wall.query(&body.pos)?;
        // A symmetry plane is a mirror: the element meets its own mirror image (centre 2d
        // away, velocity reflected) with the element–element law. The image's contact point
        // moves with the element's tangentially, so only the normal part acts: no friction,
        // but the joint (cohesion) across the plane is kept, as in the full model.
        let mirror = wall.symmetry;
        let overlap = if mirror {
            2.0 * (r - geom.distance)
        } else {
            r - geom.distance
        };
        if !wc.bonded {
            if overlap <= 0.0 {
                return None;
            }
            wc.bonded = true;
            wc.shear = Vector::zeros();
        }
        let nrm = geom.normal;
        let v_rel = if mirror {
            nrm * (2.0 * (body.vel - wall.velocity).dot(&nrm))
        } else {
            body.vel + body.omega.cross(&nrm) * r - wall.velocity
        };
        // A mirror image moves with the element tangentially: no viscous shear.
        let v_centre = if mirror {
            Vector::zeros()
        } else {
            body.vel - wall.velocity
        };
        Some(WallLane {
            state: WallState::Pending,
            overlap,
            normal: nrm,
            v_rel_then_force: v_rel,
            v_centre_then_torque: v_centre,
        })
    }

    /// The law on the queued contacts of one wall (lanes beyond `len` repeat lane 0 and are
    /// not written back).
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // a lane indexes several arrays at once
    fn flush(
        &self,
        law: &ContactParams,
        queued: &[usize; LANES],
        len: usize,
        wcs: &mut [WallContact],
        lanes: &mut [WallLane],
    ) {
        let (mut n, mut v_rel, mut v_centre, mut shear) = (
            Lanes::<LANES>::default(),
            Lanes::default(),
            Lanes::default(),
            Lanes::default(),
        );
        let mut overlap = [0.0; LANES];
        for l in 0..LANES {
            let c = queued[if l < len { l } else { 0 }];
            let wl = &lanes[c];
            n.set(l, &wl.normal);
            v_rel.set(l, &wl.v_rel_then_force);
            v_centre.set(l, &wl.v_centre_then_torque);
            shear.set(l, &wcs[c].shear);
            overlap[l] = wl.overlap;
        }
        let out = evaluate_lanes(law, &n, &overlap, &v_rel, &v_centre, &mut shear, self.dt);
        for l in 0..len {
            let (wc, wl) = (&mut wcs[queued[l]], &mut lanes[queued[l]]);
            if out.parted[l] {
                wc.bonded = false;
                wc.shear = Vector::zeros();
                wl.state = WallState::Passed;
                continue;
            }
            wc.shear = shear.get(l);
            wl.state = WallState::Holds;
            wl.v_rel_then_force = out.force.get(l);
            wl.v_centre_then_torque = (wl.normal * self.r).cross(&out.tangential.get(l));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The wall stage as it was, one contact at a time with the scalar law: the reference.
    fn one_at_a_time(
        cx: &WallPass,
        bodies: &[Body],
        loads: &mut [Load],
        starts: &[u32],
        wcs: &mut [WallContact],
        s: &mut BlockStats,
    ) {
        let (r, w0) = (cx.r, starts[0] as usize);
        for ((body, load), range) in bodies.iter().zip(loads.iter_mut()).zip(starts.windows(2)) {
            let (mut f, mut t) = (load.force, load.torque);
            for wc in &mut wcs[range[0] as usize - w0..range[1] as usize - w0] {
                // The geometry is the stage's own (`WallPass::inputs`); the law and the sums
                // are the one-at-a-time forms.
                let Some(x) = cx.inputs(body, wc) else {
                    continue;
                };
                let wall = &cx.walls[wc.wall as usize];
                let mirror = wall.symmetry;
                let law = if mirror { cx.ee } else { &wall.contact };
                let (nrm, overlap) = (x.normal, x.overlap);
                let (v_rel, v_centre) = (x.v_rel_then_force, x.v_centre_then_torque);
                let outcome = crate::model::law::evaluate(
                    law,
                    &nrm,
                    overlap,
                    &v_rel,
                    &v_centre,
                    &mut wc.shear,
                    cx.dt,
                );
                match outcome {
                    crate::model::law::ContactOutcome::Holds { force, tangential } => {
                        f += force;
                        t += (nrm * r).cross(&tangential);
                        s.wall_force[wc.wall as usize] -= force;
                        s.max_overlap =
                            s.max_overlap
                                .max(if mirror { 0.5 * overlap } else { overlap });
                    }
                    crate::model::law::ContactOutcome::Parted => {
                        wc.bonded = false;
                        wc.shear = Vector::zeros();
                    }
                }
            }
            load.force = f;
            load.torque = t;
        }
    }

    /// The wall stage on lanes gives every element's load, every contact's history and
    /// joint, and the block's wall reactions and largest overlap bit for bit as the law one
    /// contact at a time. The mortar cone in quarter symmetry has all three kinds of wall (its
    /// mould, a frustum; the plate; two mirror planes); it is checked as it settles, with
    /// its walls moved 0.2 mm away (so that joints part), with the mould taken away, and with
    /// the mirrors alone.
    #[test]
    fn the_wall_lanes_are_the_one_at_a_time_law_bit_for_bit() {
        let sc = crate::scenario::Scenario::builtin("mortar-cone").unwrap();
        let mut w = crate::apparatus::build(sc.config()).unwrap().world;
        let bits = |v: &Vector| v.map(|c| c.to_bits());
        let (mut held, mut parted, mut mirrors) = (0usize, 0usize, 0usize);
        for round in 0..6 {
            for _ in 0..1500 {
                w.step().unwrap();
            }
            let mut v = w.clone();
            if round >= 2 {
                for wall in &mut v.walls {
                    let away = if wall.symmetry { 0.0 } else { 2e-4 };
                    wall.offset.z -= away;
                }
            }
            if round >= 4 {
                v.walls[0].active = false;
            }
            if round == 5 {
                // The mirrors alone: their overlaps (counted halved) make the largest.
                for wall in &mut v.walls {
                    wall.active &= wall.symmetry;
                }
            }
            let cx = WallPass {
                walls: &v.walls,
                ee: &v.ee,
                r: v.radius,
                dt: v.params.dt,
            };
            let n = v.bodies.len();
            for i0 in (0..n).step_by(BLOCK) {
                let i1 = (i0 + BLOCK).min(n);
                let starts = &v.wall_start[i0..=i1];
                let (w0, w1) = (starts[0] as usize, starts[i1 - i0] as usize);
                let bodies = &v.bodies[i0..i1];
                let (mut loads_a, mut loads_b) =
                    (v.loads[i0..i1].to_vec(), v.loads[i0..i1].to_vec());
                let mut wc_a = v.wall_contacts[w0..w1].to_vec();
                let mut wc_b = wc_a.clone();
                let (mut s_a, mut s_b) = (BlockStats::default(), BlockStats::default());
                let mut lanes = vec![WallLane::default(); w1 - w0];
                cx.block(
                    bodies,
                    &mut loads_a,
                    starts,
                    &mut wc_a,
                    &mut lanes,
                    &mut s_a,
                );
                one_at_a_time(&cx, bodies, &mut loads_b, starts, &mut wc_b, &mut s_b);
                for (a, b) in loads_a.iter().zip(&loads_b) {
                    assert_eq!(bits(&a.force), bits(&b.force), "round {round}");
                    assert_eq!(bits(&a.torque), bits(&b.torque), "round {round}");
                }
                for ((a, b), before) in wc_a.iter().zip(&wc_b).zip(&v.wall_contacts[w0..w1]) {
                    assert_eq!(a.bonded, b.bonded, "round {round}");
                    assert_eq!(bits(&a.shear), bits(&b.shear), "round {round}");
                    held += usize::from(a.bonded);
                    parted += usize::from(before.bonded && !a.bonded);
                    mirrors += usize::from(a.bonded && v.walls[a.wall as usize].symmetry);
                }
                for (a, b) in s_a.wall_force.iter().zip(&s_b.wall_force) {
                    assert_eq!(bits(a), bits(b), "round {round}");
                }
                assert_eq!(s_a.max_overlap.to_bits(), s_b.max_overlap.to_bits());
            }
        }
        // Contacts that hold, on the mirrors too, and joints that part, in numbers.
        assert!(
            held > 1000 && mirrors > 100 && parted > 50,
            "{held} {mirrors} {parted}"
        );
    }

    /// The block statistics flag an element whose position (any coordinate) or speed is not
    /// finite, +∞, −∞ or NaN, in whichever block it is and wherever in the block; and flag
    /// nothing in a finite world (a sum of the zeros x − x, `zero_if_finite`).
    #[test]
    fn a_non_finite_position_or_speed_is_flagged_in_its_block() {
        let mut w = crate::bench::small_world([10, 10, 6], &[]);
        for _ in 0..50 {
            w.step().unwrap();
        }
        let flagged = |w: &World| -> Vec<usize> {
            (0..w.block_stats.len())
                .filter(|&b| w.block_stats[b].nonfinite)
                .collect()
        };
        let mut probe = w.clone();
        probe.element_pass(false, false);
        assert!(flagged(&probe).is_empty(), "a finite world flagged");
        let n = w.bodies.len();
        assert!(n > 2 * BLOCK, "{n} elements: want three blocks");
        for (k, value, what) in [
            (0, Real::INFINITY, "x"),
            (BLOCK + 17, Real::NEG_INFINITY, "y"),
            (n - 1, Real::NAN, "z"),
            (BLOCK - 1, Real::NAN, "v"),
            (2 * BLOCK, Real::INFINITY, "v"),
        ] {
            let mut probe = w.clone();
            let body = &mut probe.bodies[k];
            match what {
                "x" => body.pos.x = value,
                "y" => body.pos.y = value,
                "z" => body.pos.z = value,
                _ => body.vel.z = value,
            }
            probe.element_pass(false, false);
            assert_eq!(
                flagged(&probe),
                vec![k / BLOCK],
                "{what} = {value} at element {k}"
            );
        }
    }
}
