//! Stage 5 of a step, the element pass: each element sums its pair loads in a fixed order
//! (its row, summed by the pair pass, then its transposed entries), adds its wall contacts and gravity, and gets the
//! second half kick; per-block statistics are reduced in block order (bit-identical for any
//! thread count).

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
                    let (w0, w1) = (
                        wall_start[i0] as usize,
                        wall_start[i0 + chunk.len()] as usize,
                    );
                    // SAFETY: wall contacts of different blocks are disjoint CSR ranges.
                    let block_wc = unsafe { wcs.slice(w0, w1) };
                    let mut s = BlockStats::default();
                    // The block's own windows of the CSR starts, walked in step with its
                    // elements (no index to check per element).
                    let rev_of = rev_start[i0..=i0 + chunk.len()].windows(2);
                    let walls_of = wall_start[i0..=i0 + chunk.len()].windows(2);
                    let elements = chunk
                        .iter_mut()
                        .zip(loads.iter_mut())
                        .zip(rev_of.zip(walls_of));
                    for (k, ((body, load), (rev, wall_range))) in elements.enumerate() {
                        let i = i0 + k;
                        // Gravity and the element's own row, summed by the pair pass.
                        let mut f = load.force;
                        let mut t = load.torque;
                        let revs = &rev_pair[rev[0] as usize..rev[1] as usize];
                        if torque_j.is_empty() {
                            for &q in revs {
                                let pr = &pairs[q as usize];
                                f -= pr.force;
                                t += pr.torque;
                            }
                        } else {
                            for &q in revs {
                                let pr = &pairs[q as usize];
                                f -= pr.force;
                                t += pr.torque;
                                // What the pair terms (rolling resistance) give j beyond i's
                                // torque.
                                t += torque_j[q as usize];
                            }
                        }
                        let lo = wall_range[0] as usize - w0;
                        let hi = wall_range[1] as usize - w0;
                        for wc in &mut block_wc[lo..hi] {
                            let wall = &walls[wc.wall as usize];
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
                                (&ee, nrm * (2.0 * (body.vel - wall.velocity).dot(&nrm)))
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
                            match evaluate(law, &nrm, overlap, &v_rel, &v_centre, &mut wc.shear, dt)
                            {
                                ContactOutcome::Holds { force, tangential } => {
                                    f += force;
                                    t += (nrm * r).cross(&tangential);
                                    s.wall_force[wc.wall as usize] -= force;
                                    s.max_overlap = s.max_overlap.max(if mirror {
                                        0.5 * overlap
                                    } else {
                                        overlap
                                    });
                                }
                                ContactOutcome::Parted => {
                                    wc.bonded = false;
                                    wc.shear = Vector::zeros();
                                }
                            }
                        }
                        load.force = f;
                        load.torque = t;
                        if kick && (kinematic == 0 || ids[i] >= kinematic) {
                            body.vel += f * half_inv_m;
                            body.omega += t * half_inv_i;
                        }
                        let v2 = body.vel.norm_squared();
                        s.kinetic += 0.5 * mass * v2 + 0.5 * inertia * body.omega.norm_squared();
                        s.max_speed2 = s.max_speed2.max(v2);
                        if !body.pos.x.is_finite()
                            || !body.pos.y.is_finite()
                            || !body.pos.z.is_finite()
                            || !v2.is_finite()
                        {
                            s.nonfinite = true;
                        }
                    }
                    *stats = s;
                })
            });
    }
}
