//! Stage 4 of a step, the pair pass: every candidate pair evaluates the contact law once and
//! writes its force and torque into its own record (parallel over row blocks; no two tasks
//! write the same memory); before it, surface tension's coordination numbers.

use super::super::law::terms::{PairContext, PairOut};
use super::*;

/// The extra torque on j of a pair with none: −0 in every component, the identity of `+`
/// (so adding it leaves every bit of the element's torque as it was, signed zeros included).
const NO_TORQUE: Vector = Vector::new(-0.0, -0.0, -0.0);

impl World {
    /// Surface tension's coordination numbers: which pairs touch (or are joined) and how many
    /// touching neighbours each element has, walls included. Two parallel passes in fixed
    /// blocks (forward pairs, then each element's gather over its forward and reverse pairs
    /// and its wall contacts), so the counts do not depend on the thread count.
    pub(super) fn coordination_pass(&mut self) {
        let n = self.bodies.len();
        let two_r2 = (2.0 * self.radius).powi(2);
        let bodies = &self.bodies;
        let rows = &self.row_start;
        let pairs = &self.pairs;
        let period = self.period;
        self.pair_touch.resize(pairs.len(), false);
        let touch = SharedMut(self.pair_touch.as_mut_ptr());
        (0..n.div_ceil(BLOCK)).into_par_iter().for_each(|b| {
            let i0 = b * BLOCK;
            let i1 = (i0 + BLOCK).min(n);
            let (p0, p1) = (rows[i0] as usize, rows[i1] as usize);
            // SAFETY: rows of different blocks own disjoint pair ranges (CSR is monotone).
            let t = unsafe { touch.slice(p0, p1) };
            for i in i0..i1 {
                for q in rows[i] as usize..rows[i + 1] as usize {
                    let pr = &pairs[q];
                    let d = nearest_image(bodies[pr.j as usize].pos - bodies[i].pos, &period);
                    t[q - p0] = pr.bonded || d.norm_squared() < two_r2;
                }
            }
        });
        let touch = &self.pair_touch;
        let (rev_start, rev_pair) = (&self.rev_start, &self.rev_pair);
        let (wall_start, wcs, walls) = (&self.wall_start, &self.wall_contacts, &self.walls);
        self.coordination.resize(n, 0);
        self.coordination
            .par_chunks_mut(BLOCK)
            .enumerate()
            .for_each(|(b, chunk)| {
                for (k, c) in chunk.iter_mut().enumerate() {
                    let i = b * BLOCK + k;
                    let fwd = (rows[i] as usize..rows[i + 1] as usize)
                        .filter(|&q| touch[q])
                        .count();
                    let rev = rev_pair[rev_start[i] as usize..rev_start[i + 1] as usize]
                        .iter()
                        .filter(|&&q| touch[q as usize])
                        .count();
                    let wall = wcs[wall_start[i] as usize..wall_start[i + 1] as usize]
                        .iter()
                        .filter(|wc| wc.bonded && walls[wc.wall as usize].active)
                        .count();
                    *c = (fwd + rev).min(u16::MAX as usize / 2) as u16
                        + (wall.min(8) as u16) * crate::effects::surface_tension::WALL_COORDINATION;
                }
            });
    }

    /// Evaluate every candidate pair once; store forces and torques in the pair records, and
    /// each element's sum over its own row (plus gravity) in its load, which the element pass
    /// completes (the same additions in the same order as a gather of the whole row there).
    pub(crate) fn pair_pass(&mut self) {
        // The effect library's pair terms that are on (`law::terms`), in registration order.
        let terms = super::super::law::terms::active(&self.params.material);
        let coordinated = terms.iter().any(|t| t.term.coordination);
        let torques = terms.iter().any(|t| t.term.torques);
        if coordinated {
            self.coordination_pass();
        } else {
            self.pair_touch.clear();
            self.coordination.clear();
        }
        let coordination = &self.coordination;
        let n = self.bodies.len();
        let nblocks = n.div_ceil(BLOCK);
        self.pair_block_overlap.resize(nblocks, 0.0);
        let bodies = &self.bodies;
        let rows = &self.row_start;
        let p = self.ee;
        let r = self.radius;
        let two_r = 2.0 * r;
        let dt = self.params.dt;
        if torques {
            self.pair_torque_j.resize(self.pairs.len(), NO_TORQUE);
        } else {
            self.pair_torque_j.clear();
        }
        let terms = &terms[..];
        let inertia = self.inertia;
        let period = self.period;
        let periodic = period != [0.0; 2];
        let g = self.params.gravity * self.mass;
        let pairs = SharedMut(self.pairs.as_mut_ptr());
        let pair_loads = SharedMut(self.pair_loads.as_mut_ptr());
        let pair_torque_j = SharedMut(self.pair_torque_j.as_mut_ptr());
        self.pair_block_overlap
            .par_iter_mut()
            .zip(self.loads.par_chunks_mut(BLOCK))
            .enumerate()
            .for_each(|(b, (max_ov, own))| {
                let i0 = b * BLOCK;
                let i1 = (i0 + BLOCK).min(n);
                let (p0, p1) = (rows[i0] as usize, rows[i1] as usize);
                // SAFETY: rows of different blocks own disjoint pair ranges (CSR is monotone).
                let block = unsafe { pairs.slice(p0, p1) };
                // SAFETY: as above, `pair_loads` is aligned with `pairs`.
                let block_loads = unsafe { pair_loads.slice(p0, p1) };
                // SAFETY: as above; empty (and untouched) when no pair term adds torques.
                let block_tj = if torques {
                    unsafe { pair_torque_j.slice(p0, p1) }
                } else {
                    &mut []
                };
                let mut m: Real = 0.0;
                for (i, own) in (i0..i1).zip(own.iter_mut()) {
                    // The element's own row, summed here in row order (gravity first): the
                    // element pass goes on from this partial sum with the reverse pairs.
                    let (mut f_own, mut t_own) = (g, Vector::zeros());
                    let bi = &bodies[i];
                    let lo = rows[i] as usize - p0;
                    let hi = rows[i + 1] as usize - p0;
                    for (q, (pr, pl)) in block[lo..hi]
                        .iter_mut()
                        .zip(&mut block_loads[lo..hi])
                        .enumerate()
                    {
                        let bj = &bodies[pr.j as usize];
                        let mut d = bj.pos - bi.pos;
                        if periodic {
                            d = nearest_image(d, &period);
                        }
                        let dist2 = d.norm_squared();
                        if !pr.bonded && dist2 >= two_r * two_r {
                            *pl = Load::default();
                            if torques {
                                block_tj[lo + q] = NO_TORQUE;
                            }
                            // The zero is added too: the same additions as a gather of the
                            // whole row (a sum of -0.0 stays the same bits).
                            f_own += pl.force;
                            t_own += pl.torque;
                            continue;
                        }
                        let dist = dist2.sqrt();
                        let nrm = d / dist;
                        let overlap = two_r - dist;
                        if !pr.bonded {
                            pr.bonded = true;
                            pr.shear = Vector::zeros();
                        }
                        let v_rel = bi.vel - bj.vel + (bi.omega + bj.omega).cross(&nrm) * r;
                        let v_centre = bi.vel - bj.vel;
                        match evaluate(&p, &nrm, overlap, &v_rel, &v_centre, &mut pr.shear, dt) {
                            ContactOutcome::Holds { force, tangential } => {
                                pl.force = force;
                                pl.torque = (nrm * r).cross(&tangential);
                                m = m.max(overlap);
                                if !terms.is_empty() {
                                    let cx = PairContext {
                                        n: &nrm,
                                        overlap,
                                        force: &force,
                                        w_rel: &(bi.omega - bj.omega),
                                        v_centre: &v_centre,
                                        coordination: if coordinated {
                                            (coordination[i], coordination[pr.j as usize])
                                        } else {
                                            (0, 0)
                                        },
                                        inertia,
                                        dt,
                                    };
                                    let mut tj = NO_TORQUE;
                                    let mut out =
                                        PairOut::new(&mut pl.force, &mut pl.torque, &mut tj);
                                    for t in terms {
                                        (t.term.apply)(t.c, &cx, &mut out);
                                    }
                                    if torques {
                                        block_tj[lo + q] = tj;
                                    }
                                }
                            }
                            ContactOutcome::Parted => {
                                pr.bonded = false;
                                pr.shear = Vector::zeros();
                                *pl = Load::default();
                                if torques {
                                    block_tj[lo + q] = NO_TORQUE;
                                }
                            }
                        }
                        f_own += pl.force;
                        t_own += pl.torque;
                    }
                    own.force = f_own;
                    own.torque = t_own;
                }
                *max_ov = m;
            });
    }
}
