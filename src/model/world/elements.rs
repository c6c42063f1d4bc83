//! Stage 5 of a step, the element pass: each element sums its pair loads in a fixed order
//! (its row, summed by the pair pass, then its transposed entries), adds its wall contacts and gravity, and gets the
//! second half kick; per-block statistics are reduced in block order (bit-identical for any
//! thread count).
//!
//! A block runs three loops over its elements, one per kind of work: the reverse rows, the
//! wall contacts (only the elements that have any), then the kick and the statistics. An
//! element's sums are the same additions in the same order as in one loop that did all three,
//! since no element's sums read another's; the block's statistics are folded in element order
//! as before. Apart, each loop keeps its few values in registers: in one loop the
//! statistics, the constants and the walls' CSR lived on the stack.

use super::*;

impl World {
    /// Gather pair forces, add walls and gravity, second half kick (when `kick`).
    pub(crate) fn element_pass(&mut self, kick: bool) {
        let n = self.bodies.len();
        let nblocks = n.div_ceil(BLOCK);
        self.block_stats.resize(nblocks, BlockStats::default());
        let dt = self.params.dt;
        let mass = self.mass;
        let half_inv_m = 0.5 * dt / self.mass;
        let half_inv_i = 0.5 * dt / self.inertia;
        let inertia = self.inertia;
        let r = self.radius;
        let pairs = &self.pair_loads;
        let torque_j = &self.pair_torque_j;
        let rev_start = &self.rev_start;
        let rev_pair = &self.rev_pair;
        let walls = &self.walls;
        let ee = self.ee;
        let wall_start = &self.wall_start;
        let kinematic = self.kinematic;
        let ids = &self.ids;
        let wcs = SharedMut(self.wall_contacts.as_mut_ptr());
        self.bodies
            .par_chunks_mut(BLOCK)
            .zip(self.loads.par_chunks_mut(BLOCK))
            .zip(self.block_stats.par_iter_mut())
            .enumerate()
            .with_max_len(super::split_blocks())
            .for_each(|(b, ((chunk, loads), stats))| {
                crate::model::isa::dispatch!({
                    let i0 = b * BLOCK;
                    let i1 = i0 + chunk.len();
                    // 1. The reverse rows, added to gravity and the element's own row (summed
                    // by the pair pass). The block's window of the CSR starts is walked in
                    // step with its elements (no index to check per element).
                    let rev_of = rev_start[i0..=i1].windows(2);
                    if torque_j.is_empty() {
                        for (load, rev) in loads.iter_mut().zip(rev_of) {
                            let (mut f, mut t) = (load.force, load.torque);
                            for &q in &rev_pair[rev[0] as usize..rev[1] as usize] {
                                let pr = &pairs[q as usize];
                                f -= pr.force;
                                t += pr.torque;
                            }
                            load.force = f;
                            load.torque = t;
                        }
                    } else {
                        for (load, rev) in loads.iter_mut().zip(rev_of) {
                            let (mut f, mut t) = (load.force, load.torque);
                            for &q in &rev_pair[rev[0] as usize..rev[1] as usize] {
                                let pr = &pairs[q as usize];
                                f -= pr.force;
                                t += pr.torque;
                                // What the pair terms (rolling resistance) give j beyond i's
                                // torque.
                                t += torque_j[q as usize];
                            }
                            load.force = f;
                            load.torque = t;
                        }
                    }
                    let mut s = BlockStats::default();
                    // 2. The wall contacts, element by element in order.
                    let (w0, w1) = (wall_start[i0] as usize, wall_start[i1] as usize);
                    if w1 > w0 {
                        // SAFETY: wall contacts of different blocks are disjoint CSR ranges.
                        let block_wc = unsafe { wcs.slice(w0, w1) };
                        let walls_of = wall_start[i0..=i1].windows(2);
                        for ((body, load), wall_range) in
                            chunk.iter().zip(loads.iter_mut()).zip(walls_of)
                        {
                            let (lo, hi) =
                                (wall_range[0] as usize - w0, wall_range[1] as usize - w0);
                            if lo == hi {
                                continue;
                            }
                            let cx = WallPass {
                                walls,
                                ee: &ee,
                                r,
                                dt,
                            };
                            cx.element(body, load, &mut block_wc[lo..hi], &mut s);
                        }
                    }
                    // 3. The second half kick and the block's statistics, in element order.
                    let (mut kinetic, mut max_speed2, mut nonfinite) =
                        (s.kinetic, s.max_speed2, s.nonfinite);
                    let moving = kinematic == 0;
                    for ((body, load), &id) in chunk.iter_mut().zip(loads.iter()).zip(&ids[i0..i1])
                    {
                        // The kicked velocities stay in registers for the statistics: read
                        // back from the body just stored, one wide load over the narrower
                        // stores stalled on the store forwarding (element stage 1.3× longer).
                        let (mut v, mut w) = (body.vel, body.omega);
                        if kick && (moving || id >= kinematic) {
                            v += load.force * half_inv_m;
                            w += load.torque * half_inv_i;
                            body.vel = v;
                            body.omega = w;
                        }
                        let v2 = v.norm_squared();
                        kinetic += 0.5 * mass * v2 + 0.5 * inertia * w.norm_squared();
                        max_speed2 = max_speed2.max(v2);
                        nonfinite |= !(body.pos.x.is_finite()
                            & body.pos.y.is_finite()
                            & body.pos.z.is_finite()
                            & v2.is_finite());
                    }
                    s.kinetic = kinetic;
                    s.max_speed2 = max_speed2;
                    s.nonfinite = nonfinite;
                    *stats = s;
                })
            });
    }
}

/// What the wall loop of a block reads.
struct WallPass<'a> {
    walls: &'a [Wall],
    ee: &'a ContactParams,
    r: Real,
    dt: Real,
}

impl WallPass<'_> {
    /// One element's wall contacts, in their order: their forces and torques added to its
    /// load, their reactions and overlaps to the block's statistics.
    #[inline(always)]
    fn element(
        &self,
        body: &Body,
        load: &mut Load,
        contacts: &mut [WallContact],
        s: &mut BlockStats,
    ) {
        let (r, dt) = (self.r, self.dt);
        let (mut f, mut t) = (load.force, load.torque);
        for wc in contacts {
            let wall = &self.walls[wc.wall as usize];
            if !wall.active {
                continue;
            }
            let Some(geom) = wall.query(&body.pos) else {
                continue;
            };
            // A symmetry plane is a mirror: the element meets its own mirror image
            // (centre 2d away, velocity reflected) with the element–element law.
            // The image's contact point moves with the element's tangentially, so
            // only the normal part acts: no friction, but the joint (cohesion)
            // across the plane is kept, as in the full model.
            let mirror = wall.symmetry;
            let overlap = if mirror {
                2.0 * (r - geom.distance)
            } else {
                r - geom.distance
            };
            if !wc.bonded {
                if overlap <= 0.0 {
                    continue;
                }
                wc.bonded = true;
                wc.shear = Vector::zeros();
            }
            let nrm = geom.normal;
            let (law, v_rel) = if mirror {
                (self.ee, nrm * (2.0 * (body.vel - wall.velocity).dot(&nrm)))
            } else {
                (
                    &wall.contact,
                    body.vel + body.omega.cross(&nrm) * r - wall.velocity,
                )
            };
            // A mirror image moves with the element tangentially: no viscous shear.
            let v_centre = if mirror {
                Vector::zeros()
            } else {
                body.vel - wall.velocity
            };
            match evaluate(law, &nrm, overlap, &v_rel, &v_centre, &mut wc.shear, dt) {
                ContactOutcome::Holds { force, tangential } => {
                    f += force;
                    t += (nrm * r).cross(&tangential);
                    s.wall_force[wc.wall as usize] -= force;
                    s.max_overlap = s
                        .max_overlap
                        .max(if mirror { 0.5 * overlap } else { overlap });
                }
                ContactOutcome::Parted => {
                    wc.bonded = false;
                    wc.shear = Vector::zeros();
                }
            }
        }
        load.force = f;
        load.torque = t;
    }
}
