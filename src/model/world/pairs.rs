//! Stage 4 of a step, the pair pass: every candidate pair evaluates the contact law once and
//! writes its force and torque into its own record (parallel over row blocks; no two tasks
//! write the same memory); before it, surface tension's coordination numbers.

use super::super::law::lanes::{self, evaluate_lanes, Lanes, LANES};
use super::super::law::terms::{LanesOut, PairLanes};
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
    ///
    /// A block first sorts its pairs: the ones apart (not joined, not touching) are passed
    /// over, since their records hold the zero load already (`World::pair_loads`); the
    /// others are evaluated [`LANES`] at a time by the lane law of
    /// [`crate::model::law::lanes`] (bit for bit the scalar law). The row sums follow, in row
    /// order: over the whole rows where most of the block's pairs were evaluated, over the
    /// evaluated pairs alone where most were apart (the same bits, `PairBlocks::block`).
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
        let n = self.bodies.len();
        let nblocks = n.div_ceil(BLOCK);
        self.pair_block_overlap.resize(nblocks, 0.0);
        if self.refill_pair_rows() {
            // A world read back. The sweep leaves the loads of pairs apart as they are: a
            // state from elsewhere must start with the zero load on every pair not joined, as
            // a pass leaves it.
            for (pr, pl) in self.pairs.iter().zip(self.pair_loads.iter_mut()) {
                if !pr.bonded {
                    *pl = Load::default();
                }
            }
        }
        if torques {
            self.pair_torque_j.resize(self.pairs.len(), NO_TORQUE);
        } else {
            self.pair_torque_j.clear();
        }
        let g = self.params.gravity * self.mass;
        let cx = PairBlocks {
            bodies: &self.bodies,
            rows: &self.row_start,
            pair_row: &self.pair_row,
            coordination: &self.coordination,
            terms: &terms,
            coordinated,
            torques,
            p: self.ee,
            r: self.radius,
            two_r: 2.0 * self.radius,
            dt: self.params.dt,
            inertia: self.inertia,
            period: self.period,
            g,
            g_negative_zero: [g.x, g.y, g.z]
                .iter()
                .any(|c| *c == 0.0 && c.is_sign_negative()),
            n,
        };
        let pairs = SharedMut(self.pairs.as_mut_ptr());
        let pair_loads = SharedMut(self.pair_loads.as_mut_ptr());
        let pair_torque_j = SharedMut(self.pair_torque_j.as_mut_ptr());
        let max_ov = SharedMut(self.pair_block_overlap.as_mut_ptr());
        let own = SharedMut(self.loads.as_mut_ptr());
        let mut team = std::mem::take(&mut self.teams[1]);
        let rows = &self.row_start;
        team.run(nblocks, &|b| {
            let i0 = b * BLOCK;
            let i1 = (i0 + BLOCK).min(n);
            let (p0, p1) = (rows[i0] as usize, rows[i1] as usize);
            // SAFETY: rows of different blocks own disjoint pair ranges (CSR is monotone).
            let block = unsafe { pairs.slice(p0, p1) };
            // SAFETY: as above, `pair_loads` is aligned with `pairs`.
            let loads = unsafe { pair_loads.slice(p0, p1) };
            // SAFETY: as above; empty (and untouched) when no pair term adds torques.
            let tj = if torques {
                unsafe { pair_torque_j.slice(p0, p1) }
            } else {
                &mut []
            };
            // SAFETY: blocks own disjoint element ranges, and one overlap slot each.
            let own = unsafe { own.slice(i0, i1) };
            let m = crate::model::isa::dispatch!(cx.block(b, block, loads, tj, own));
            // SAFETY: as above.
            unsafe { *max_ov.at(b) = m };
        });
        self.teams[1] = team;
    }
}

/// What every block of the pair pass reads.
struct PairBlocks<'a> {
    bodies: &'a [Body],
    rows: &'a [u32],
    /// The row of each pair (`World::pair_row`).
    pair_row: &'a [u32],
    coordination: &'a [u16],
    terms: &'a [super::super::law::terms::ActiveTerm],
    coordinated: bool,
    torques: bool,
    p: ContactParams,
    r: Real,
    /// Centre distance at touch, `2r`.
    two_r: Real,
    dt: Real,
    inertia: Real,
    period: [Real; 2],
    g: Vector,
    /// A component of `g` is -0.0 (no gravity along it, written as `-0.0`): the own-row
    /// sums then add every pair of the row, since -0.0 + 0.0 is +0.0.
    g_negative_zero: bool,
    n: usize,
}

/// Pairs of a block waiting for a full set of lanes: their block-local index, their row's
/// element and the centre-to-centre vector already computed; and every pair of the block
/// flushed so far.
struct Pending {
    q: [usize; LANES],
    i: [usize; LANES],
    d: Lanes<LANES>,
    dist2: [Real; LANES],
    len: usize,
    /// The block-local indices of the pairs evaluated, in row order.
    evaluated: Vec<u32>,
}

impl PairBlocks<'_> {
    /// Block `b`: every pair's load (and, with torque terms, j's extra torque), then each
    /// element's own-row sum into `own`; returns the block's largest overlap.
    #[inline(always)]
    fn block(
        &self,
        b: usize,
        block: &mut [Pair],
        loads: &mut [Load],
        tj: &mut [Vector],
        own: &mut [Load],
    ) -> Real {
        let rows = self.rows;
        let i0 = b * BLOCK;
        let i1 = (i0 + BLOCK).min(self.n);
        let p0 = rows[i0] as usize;
        let two_r = self.two_r;
        let periodic = self.period != [0.0; 2];
        let mut m: Real = 0.0;
        // One loop over the block's pairs, in row order, each knowing its row: a loop per
        // row, 0 to 6 pairs long at random, mispredicted its exit once a row (pair stage
        // 1.57 → 1.46 of the element stage on A, four pinned pairs).
        let prow = &self.pair_row[p0..rows[i1] as usize];
        let mut pend = Pending {
            q: [0; LANES],
            i: [0; LANES],
            d: Lanes::default(),
            dist2: [0.0; LANES],
            len: 0,
            // Room for every pair: a mortar evaluates nearly all, and growing the list
            // as it fills cost ≈ 1 % of a gap cone run.
            evaluated: Vec::with_capacity(prow.len()),
        };
        for (q, &i) in prow.iter().enumerate() {
            let i = i as usize;
            let pr = &block[q];
            let mut d = self.bodies[pr.j as usize].pos - self.bodies[i].pos;
            if periodic {
                d = nearest_image(d, &self.period);
            }
            let dist2 = d.norm_squared();
            if !pr.bonded && dist2 >= two_r * two_r {
                // Apart, and apart at the last pass too (not joined): its load is still the
                // zero written then or by the rebuild (nothing else writes a pair's load).
                // (Written without a branch, each pair claiming the next lane only if it is
                // to be evaluated, the sweep ran the gap cone 1.08× slower and bench A no
                // faster, though cachegrind's model of the predictor counted a mispredicted
                // branch here per element of A.)
                continue;
            }
            let l = pend.len;
            pend.q[l] = q;
            pend.i[l] = i;
            pend.d.set(l, &d);
            pend.dist2[l] = dist2;
            pend.len += 1;
            if pend.len == LANES {
                m = m.max(self.flush(&mut pend, block, loads, tj));
            }
        }
        if pend.len > 0 {
            m = m.max(self.flush(&mut pend, block, loads, tj));
        }
        // The element's own row, summed in row order (gravity first): the element pass goes
        // on from this partial sum with the reverse pairs.
        if self.g_negative_zero || 2 * pend.evaluated.len() > prow.len() {
            // Every pair of the row, apart or not, summed in registers. Where most pairs of
            // the block hold (a mortar at rest) this is the cheaper sum: added into memory
            // pair by pair, each element's sum waits on its own last store (≈ 2 % of a gap
            // cone run). And with gravity -0.0 along an axis it is the only exact one:
            // -0.0 + 0.0 is +0.0, so a sum that starts at -0.0 must add the zero loads too.
            for (i, own) in (i0..i1).zip(own.iter_mut()) {
                let (mut f, mut t) = (self.g, Vector::zeros());
                for pl in &loads[rows[i] as usize - p0..rows[i + 1] as usize - p0] {
                    f += pl.force;
                    t += pl.torque;
                }
                own.force = f;
                own.torque = t;
            }
        } else {
            // Where most pairs are apart (a collapsing block), only the pairs evaluated: the
            // others' +0.0 changes no bit of a sum that starts at a value other than -0.0
            // (x + 0.0 = x, and such a sum never becomes -0.0). One loop over a fifth of the
            // pairs instead of one per row over all of them (bench A's pair stage ≈ 3 %
            // shorter).
            for own in own.iter_mut() {
                own.force = self.g;
                own.torque = Vector::zeros();
            }
            for &q in &pend.evaluated {
                let (pl, own) = (&loads[q as usize], &mut own[prow[q as usize] as usize - i0]);
                own.force += pl.force;
                own.torque += pl.torque;
            }
        }
        m
    }

    /// Evaluate the pending pairs (lanes beyond `len` repeat lane 0 and are not written back);
    /// returns their largest overlap among the holding ones.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // a lane indexes several arrays at once
    fn flush(
        &self,
        pend: &mut Pending,
        block: &mut [Pair],
        loads: &mut [Load],
        tj: &mut [Vector],
    ) -> Real {
        let len = pend.len;
        pend.len = 0;
        pend.evaluated
            .extend(pend.q[..len].iter().map(|&q| q as u32));
        for l in len..LANES {
            pend.q[l] = pend.q[0];
            pend.i[l] = pend.i[0];
            let d0 = pend.d.get(0);
            pend.d.set(l, &d0);
            pend.dist2[l] = pend.dist2[0];
        }
        let (mut vi, mut vj, mut wi, mut wj) = (
            Lanes::<LANES>::default(),
            Lanes::default(),
            Lanes::default(),
            Lanes::default(),
        );
        let mut shear = Lanes::<LANES>::default();
        for l in 0..LANES {
            let pr = &block[pend.q[l]];
            let (bi, bj) = (&self.bodies[pend.i[l]], &self.bodies[pr.j as usize]);
            vi.set(l, &bi.vel);
            vj.set(l, &bj.vel);
            wi.set(l, &bi.omega);
            wj.set(l, &bj.omega);
            // A contact that forms now starts with no history.
            if pr.bonded {
                shear.set(l, &pr.shear);
            }
        }
        let dist = pend.dist2.map(Real::sqrt);
        let d = &pend.d;
        let nrm = Lanes {
            x: std::array::from_fn(|l| d.x[l] / dist[l]),
            y: std::array::from_fn(|l| d.y[l] / dist[l]),
            z: std::array::from_fn(|l| d.z[l] / dist[l]),
        };
        let overlap: [Real; LANES] = dist.map(|x| self.two_r - x);
        let v_centre = lanes::sub(&vi, &vj);
        let v_rel = lanes::add(
            &v_centre,
            &lanes::scale_all(&lanes::cross(&lanes::add(&wi, &wj), &nrm), self.r),
        );
        let out = evaluate_lanes(
            &self.p, &nrm, &overlap, &v_rel, &v_centre, &mut shear, self.dt,
        );
        let torque = lanes::cross(&lanes::scale_all(&nrm, self.r), &out.tangential);
        let mut m: Real = 0.0;
        for l in 0..len {
            let q = pend.q[l];
            let pr = &mut block[q];
            let pl = &mut loads[q];
            if out.parted[l] {
                pr.bonded = false;
                pr.shear = Vector::zeros();
                *pl = Load::default();
                if self.torques {
                    tj[q] = NO_TORQUE;
                }
                continue;
            }
            pr.bonded = true;
            pr.shear = shear.get(l);
            pl.force = out.force.get(l);
            pl.torque = torque.get(l);
            m = m.max(overlap[l]);
        }
        if !self.terms.is_empty() {
            let w_rel = lanes::sub(&wi, &wj);
            let cx = TermInput {
                n: &nrm,
                overlap: &overlap,
                out: &out,
                torque: &torque,
                w_rel: &w_rel,
                v_centre: &v_centre,
            };
            self.terms_on_lanes(pend, len, &cx, block, loads, tj);
        }
        m
    }

    /// The effect library's terms on the lanes of one flush (`law::terms`), written back to
    /// the lanes that hold. Kept out of line: inlined, it makes the block too large for the
    /// compiler to inline into its AVX2 copy (`isa::dispatch!`), and the whole pass then runs
    /// on the baseline instruction set.
    #[inline(never)]
    #[allow(clippy::needless_range_loop)] // a lane indexes several arrays at once
    fn terms_on_lanes(
        &self,
        pend: &Pending,
        len: usize,
        cx: &TermInput,
        block: &[Pair],
        loads: &mut [Load],
        tj: &mut [Vector],
    ) {
        let (mut c_i, mut c_j) = ([0u16; LANES], [0u16; LANES]);
        if self.coordinated {
            for l in 0..LANES {
                c_i[l] = self.coordination[pend.i[l]];
                c_j[l] = self.coordination[block[pend.q[l]].j as usize];
            }
        }
        let lanes_in = PairLanes {
            n: cx.n,
            overlap: cx.overlap,
            force: &cx.out.force,
            w_rel: cx.w_rel,
            v_centre: cx.v_centre,
            coordination_i: &c_i,
            coordination_j: &c_j,
            inertia: self.inertia,
            dt: self.dt,
        };
        let mut acc = LanesOut::new(cx.out.force, *cx.torque);
        acc.apply(self.terms, &lanes_in);
        for l in (0..len).filter(|&l| !cx.out.parted[l]) {
            let q = pend.q[l];
            loads[q].force = acc.force.get(l);
            loads[q].torque = acc.torque.get(l);
            if self.torques {
                tj[q] = acc.torque_j.get(l);
            }
        }
    }
}

/// The law's results on the lanes of one flush, as the pair terms need them.
struct TermInput<'a> {
    n: &'a Lanes<LANES>,
    overlap: &'a [Real; LANES],
    out: &'a lanes::LaneOutcome<LANES>,
    torque: &'a Lanes<LANES>,
    w_rel: &'a Lanes<LANES>,
    v_centre: &'a Lanes<LANES>,
}
