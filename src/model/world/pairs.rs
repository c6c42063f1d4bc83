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
    /// each element's pair sums in its load: first its reverse pairs (those whose j it is:
    /// −force, the torque, and j's extra torque, in pair order from +0), then gravity, then
    /// its own row in row order. The element pass adds the walls.
    ///
    /// A block first sorts its pairs: the ones apart (not joined, not touching) are passed
    /// over, since their records hold the zero load already (`World::pair_loads`); the
    /// others are evaluated [`LANES`] at a time by the lane law of
    /// [`crate::model::law::lanes`] (bit for bit the scalar law). Each evaluated pair's load
    /// then goes into its j's load, as Newton's third law (LAMMPS' `newton on`), where j is
    /// in the run of blocks of this thread (`Team::plan`); pairs are visited in order, and
    /// a thread's run comes before any later element's row, so every reverse sum is complete
    /// and in pair order before its element's own row is added. A j in another thread's run
    /// flags its block instead, whose sums the element pass makes again from the pairs' loads
    /// in the same order (`World::rev_cross`); so the loads are the same bits on any number
    /// of threads. The row sums follow, in row order: over the whole rows where most of the
    /// block's pairs were evaluated, over the evaluated pairs alone where most were apart
    /// (the same bits, `PairBlocks::own_rows`).
    ///
    /// The loads start at +0: each thread zeroes its run's blocks just before their first
    /// sum (`PairRun::zero_ahead`).
    ///
    /// A step runs this pass through `World::pair_element_pass` (`fused.rs`), the pair and
    /// element passes in one run; this function runs it alone, for tests.
    #[cfg(test)]
    pub(crate) fn pair_pass(&mut self) {
        let mut team = std::mem::take(&mut self.teams[1]);
        let prep = self.pair_prepare(&mut team);
        // Alone, the pass keeps every pair's load in its record (as if every block gathered
        // its sums), which the tests read.
        let every = vec![true; self.bodies.len().div_ceil(BLOCK)];
        // SAFETY: nothing else reads or writes the world while `run` lives.
        let run = unsafe { self.pair_run(&prep, &every) };
        team.run(self.bodies.len().div_ceil(BLOCK), &|b| run.block(b));
        self.teams[1] = team;
    }

    /// Everything the pair pass changes before its blocks run: surface tension's
    /// coordination numbers, the sizes of its arrays, each block's reach
    /// (`World::block_reach`, which the zeroing of the loads follows), and its runs of blocks
    /// (`team`'s next plan) into `World::pair_cuts`.
    pub(super) fn pair_prepare(&mut self, team: &mut super::team::Team) -> PairPrep {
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
        if self.refill_pair_rows() || self.pair_loads.len() != self.pairs.len() {
            // A world read back. The sweep leaves the loads of pairs apart as they are, and a
            // state holds none: every pair starts with the zero load (a joined pair's is made
            // by this pass before anything reads it).
            self.pair_loads.clear();
            self.pair_loads.resize(self.pairs.len(), Load::default());
        }
        if torques {
            self.pair_torque_j.resize(self.pairs.len(), NO_TORQUE);
        } else {
            self.pair_torque_j.clear();
        }
        if self.rev_cross.len() != nblocks {
            self.rev_cross.clear();
            self.rev_cross.resize(nblocks, false);
        }
        self.fill_block_reach();
        let plan = team.plan(nblocks);
        self.pair_cuts.clear();
        self.pair_cuts.extend_from_slice(plan);
        PairPrep {
            terms,
            coordinated,
            torques,
        }
    }

    /// The pair pass's blocks, ready to run (after [`World::pair_prepare`]).
    ///
    /// # Safety
    /// The result reads and writes the world's arrays through pointers, not borrows: while
    /// it lives, nothing may touch the world but the blocks of this pass and of an element
    /// pass run with it (`World::pair_element_pass`), as that function orders them.
    pub(super) unsafe fn pair_run<'x>(
        &mut self,
        prep: &'x PairPrep,
        waits: &'x [bool],
    ) -> PairRun<'x> {
        assert_eq!(
            waits.len(),
            self.bodies.len().div_ceil(BLOCK),
            "one flag a block"
        );
        let n = self.bodies.len();
        let pairs = SharedMut(self.pairs.as_mut_ptr());
        let pair_jb = SharedMut(self.pair_jb.as_mut_ptr());
        let pair_loads = SharedMut(self.pair_loads.as_mut_ptr());
        let pair_torque_j = SharedMut(self.pair_torque_j.as_mut_ptr());
        let max_ov = SharedMut(self.pair_block_overlap.as_mut_ptr());
        let rev = SharedMut(self.loads.as_mut_ptr());
        let cross = SharedMut(self.rev_cross.as_mut_ptr());
        // Detached from the borrow of `self` (see the safety contract): an element pass run
        // with this one writes other elements of `bodies` meanwhile, never one a block of
        // this pass reads then.
        let me: &'x World = &*(self as *const World);
        let g = me.params.gravity * me.mass;
        let cx = PairBlocks {
            bodies: &me.bodies,
            rows: &me.row_start,
            pair_row: &me.pair_row,
            coordination: &me.coordination,
            terms: &prep.terms,
            coordinated: prep.coordinated,
            torques: prep.torques,
            p: me.ee,
            r: me.radius,
            two_r: 2.0 * me.radius,
            dt: me.params.dt,
            inertia: me.inertia,
            period: me.period,
            g,
            n,
            // Positions read by index without a bounds check: only through lists checked
            // against `bodies` (`World::lists_checked`), and not across a periodic boundary
            // (the shear cell keeps the one-at-a-time sweep).
            wide_sweep: crate::model::isa::current() == crate::model::isa::Isa::Avx2
                && me.lists_checked
                && me.period == [0.0; 2],
            rev,
            cross,
            waits,
        };
        PairRun {
            cx,
            reach_start: &me.block_reach_start,
            reach: &me.block_reach,
            // One mark a run, at its first block.
            zeroed: me.pair_cuts[..me.pair_cuts.len() - 1]
                .iter()
                .map(|&c| OwnLine(std::sync::atomic::AtomicUsize::new(c)))
                .collect(),
            cuts: &me.pair_cuts,
            pairs,
            pair_jb,
            pair_loads,
            pair_torque_j,
            max_ov,
        }
    }
}

/// What [`World::pair_prepare`] found: the pair terms that are on.
pub(super) struct PairPrep {
    terms: Vec<super::super::law::terms::ActiveTerm>,
    coordinated: bool,
    torques: bool,
}

/// The pair pass's blocks ([`World::pair_run`]).
pub(super) struct PairRun<'x> {
    cx: PairBlocks<'x>,
    /// Which later blocks each block's listed pairs reach (`World::block_reach`).
    reach_start: &'x [u32],
    reach: &'x [u32],
    /// Each run's first block whose loads are not yet zeroed (`PairRun::zero_ahead`; only
    /// the run's own thread reads or writes its entry, on a line of its own).
    zeroed: Vec<OwnLine>,
    /// The runs of blocks of the pass's threads (`World::pair_cuts`).
    cuts: &'x [usize],
    pairs: SharedMut<Pair>,
    pair_jb: SharedMut<u32>,
    pair_loads: SharedMut<Load>,
    pair_torque_j: SharedMut<Vector>,
    max_ov: SharedMut<Real>,
}

impl PairRun<'_> {
    /// Block `b`'s pairs.
    pub fn block(&self, b: usize) {
        let cx = &self.cx;
        let (n, rows) = (cx.n, cx.rows);
        let i0 = b * BLOCK;
        let i1 = (i0 + BLOCK).min(n);
        let (p0, p1) = (rows[i0] as usize, rows[i1] as usize);
        // SAFETY: rows of different blocks own disjoint pair ranges (CSR is monotone).
        let block = unsafe { self.pairs.slice(p0, p1) };
        // SAFETY: as above, `pair_loads` is aligned with `pairs`.
        let kept = unsafe { self.pair_loads.slice(p0, p1) };
        // SAFETY: as above, `pair_jb` is aligned with `pairs`.
        let jb = unsafe { self.pair_jb.slice(p0, p1) };
        // SAFETY: as above; empty (and untouched) when no pair term adds torques.
        let tj = if cx.torques {
            unsafe { self.pair_torque_j.slice(p0, p1) }
        } else {
            &mut []
        };
        // The end of the run of blocks this thread runs (`Team::plan`): a pair whose j
        // lies beyond it is another thread's to sum.
        let cuts = self.cuts;
        let k = cuts.partition_point(|&c| c <= b);
        let run_end = (cuts[k] * BLOCK).min(n);
        self.zero_ahead(b, k - 1, cuts[k]);
        let m = crate::model::isa::dispatch!(cx.block(b, block, jb, kept, tj, run_end));
        // SAFETY: one overlap slot a block.
        unsafe { *self.max_ov.at(b) = m };
    }

    /// Zero the loads of block `b` and of the blocks of its run (`k`, up to block `end`) that
    /// its listed pairs reach, where not zeroed yet: each element's sum then starts at +0
    /// before the first reverse sum or own row reaches it. A run's blocks go in order, and a
    /// block's pairs reach only blocks after it, so the blocks zeroed are always the next
    /// ones of the run, up to the farthest block reached so far: a block is zeroed before
    /// the first block that writes it, and never again in the pass.
    ///
    /// The element pass used to zero each load after its kick, for the next step's pass. At
    /// formwork scale, where the loads do not stay in cache between the two passes, that
    /// wrote every load back to memory once more each step; zeroed here, a block's loads are
    /// written just before its sums are made in them.
    #[inline]
    fn zero_ahead(&self, b: usize, k: usize, end: usize) {
        let listed = &self.reach[self.reach_start[b] as usize..self.reach_start[b + 1] as usize];
        // The farthest block of the run that b's pairs reach (the list is in order).
        let far = listed[..listed.partition_point(|&c| (c as usize) < end)]
            .last()
            .map_or(b, |&c| c as usize);
        let z = &self.zeroed[k].0;
        let from = z.load(std::sync::atomic::Ordering::Relaxed);
        if far >= from {
            let (e0, e1) = (from * BLOCK, ((far + 1) * BLOCK).min(self.cx.n));
            // SAFETY: blocks from..=far are this run's (far < end), and nothing reads or
            // writes their loads in this pass before this thread's reverse sums and rows;
            // the zero load is all zero bits (+0.0 in every component).
            unsafe { std::ptr::write_bytes(self.cx.rev.0.add(e0), 0, e1 - e0) };
            z.store(far + 1, std::sync::atomic::Ordering::Relaxed);
        }
    }
}

/// A run's mark in `PairRun::zeroed`, on a 128-byte pair of lines of its own. A thread moves
/// its mark at most once a block, and marks side by side took their line from one core to
/// the other each time (in-process alternation at two threads,
/// `studies/performance/session-1225q/abx-pad.txt`: A, B and C 1.001–1.020× faster with
/// the marks apart, all nine runs above 1).
#[repr(align(128))]
struct OwnLine(std::sync::atomic::AtomicUsize);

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
    n: usize,
    /// The sweep runs four pairs at a time on AVX2 (`sweep_avx2`).
    wide_sweep: bool,
    /// The element loads (`World::loads`): a block writes its own elements' sums, and the
    /// reverse sums of the later elements of its thread's run.
    rev: SharedMut<Load>,
    /// The blocks' flags (`World::rev_cross`), set by any thread (as atomics).
    cross: SharedMut<bool>,
    /// The blocks whose sums the element pass may gather (`World::block_waits`): a pair with
    /// its i or its j in one keeps its load in `World::pair_loads`.
    waits: &'a [bool],
}

thread_local! {
    /// The pairs of the block in hand to evaluate (block-local indices, in order), between
    /// the sweep and the law: one buffer per thread, grown, never shrunk.
    static PAIR_LIST: std::cell::RefCell<Vec<u32>> = const { std::cell::RefCell::new(Vec::new()) };
    /// The loads of the block in hand's pairs (block-local indices; only the evaluated ones
    /// are written and read), for its reverse and row sums: one buffer per thread, in cache
    /// from block to block, where `World::pair_loads` is a stream to memory.
    static PAIR_SCRATCH: std::cell::RefCell<Vec<Load>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

/// This thread's pair list and pair loads, in entries (`World::scratch_bytes`' test).
#[cfg(test)]
pub(super) fn pair_scratch_lens() -> [usize; 2] {
    [
        PAIR_LIST.with_borrow(|l| l.len()),
        PAIR_SCRATCH.with_borrow(|l| l.len()),
    ]
}

/// The sweep one pair at a time: the block-local indices of the pairs to evaluate (joined,
/// or not apart: a NaN distance counts as not apart) into `list`, in order; returns how
/// many. `prow` and `jb` are the block's slices of `World::pair_row` and `World::pair_jb`.
/// Branch-free: each pair is written into the next place, and claims it only if it is to be
/// evaluated (which pairs touch follows no pattern in a collapsing mortar).
#[inline(always)]
fn sweep(
    bodies: &[Body],
    prow: &[u32],
    jb: &[u32],
    two_r2: Real,
    period: &[Real; 2],
    list: &mut [u32],
) -> usize {
    let periodic = *period != [0.0; 2];
    let mut n = 0;
    for (q, (&i, &e)) in prow.iter().zip(jb).enumerate() {
        let j = (e & !JOINED) as usize;
        let mut d = bodies[j].pos - bodies[i as usize].pos;
        if periodic {
            d = nearest_image(d, period);
        }
        let apart = e & JOINED == 0 && d.norm_squared() >= two_r2;
        list[n] = q as u32;
        n += usize::from(!apart);
    }
    n
}

/// Writes `first + k` for each set bit k of the 4-bit `mask`, in order, at `out[n..]`, and
/// returns `n` plus their number: the lanes kept of four, packed by the [`PACK`] table with
/// no branch on which they are (`sweep_avx2`, and the rebuild's candidate scan,
/// `neighbor::scan_run_avx2`).
///
/// # Safety
/// The processor has AVX2; `out[n..n + 4]` is writable (all four entries are written).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn push_lanes(out: *mut u32, n: usize, first: usize, mask: usize) -> usize {
    use std::arch::x86_64::*;
    let at = _mm_add_epi32(
        _mm_set1_epi32(first as i32),
        _mm_loadu_si128(PACK[mask].as_ptr() as *const __m128i),
    );
    _mm_storeu_si128(out.add(n) as *mut __m128i, at);
    n + mask.count_ones() as usize
}

/// The squared lengths of four vectors from their squared components, one vector a register
/// (x², y², z² and a fourth lane, which is ignored): lane k is vector k's (x² + y²) + z², in
/// `Vector::norm_squared`'s order, so the same bits (`sweep_avx2`, and the rebuild's candidate
/// scan, `neighbor::scan_run_avx2`).
///
/// # Safety
/// The processor has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn sum_of_squares4(
    s: [std::arch::x86_64::__m256d; 4],
) -> std::arch::x86_64::__m256d {
    use std::arch::x86_64::*;
    let (a, b) = (
        _mm256_unpacklo_pd(s[0], s[1]),
        _mm256_unpackhi_pd(s[0], s[1]),
    );
    let (c, d) = (
        _mm256_unpacklo_pd(s[2], s[3]),
        _mm256_unpackhi_pd(s[2], s[3]),
    );
    let xx = _mm256_permute2f128_pd::<0x20>(a, c);
    let yy = _mm256_permute2f128_pd::<0x20>(b, d);
    let zz = _mm256_permute2f128_pd::<0x31>(a, c);
    _mm256_add_pd(_mm256_add_pd(xx, yy), zz)
}

/// Block-local offsets of the set bits of a 4-bit mask, packed low ([`push_lanes`]).
#[cfg(target_arch = "x86_64")]
static PACK: [[u32; 4]; 16] = {
    let mut t = [[0u32; 4]; 16];
    let mut m = 0;
    while m < 16 {
        let (mut k, mut n) = (0, 0);
        while k < 4 {
            if m & (1 << k) != 0 {
                t[m][n] = k as u32;
                n += 1;
            }
            k += 1;
        }
        m += 1;
    }
    t
};

/// The sweep four pairs at a time (the list [`sweep`] gives, without its periodic images):
/// each pair's two positions loaded, the squared distance in the same order of operations as
/// `Vector::norm_squared` ((x² + y²) + z², so the same bits), and the pairs to evaluate
/// packed into `list` by a table, with no branch on which they are. The last pairs of a block
/// short of four go through [`sweep`] itself.
///
/// # Safety
/// The processor has AVX2; every `prow` entry and every j of `jb` is an index of `bodies`;
/// `list` holds at least `prow.len() + 4` entries.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn sweep_avx2(
    bodies: &[Body],
    prow: &[u32],
    jb: &[u32],
    two_r2: Real,
    list: &mut [u32],
) -> usize {
    use std::arch::x86_64::*;
    debug_assert!(list.len() >= prow.len() + 4 && jb.len() == prow.len());
    let base = bodies.as_ptr();
    let low = _mm_set1_epi32(!JOINED as i32);
    let limit = _mm256_set1_pd(two_r2);
    let out = list.as_mut_ptr();
    // A position as one 32-byte load: x, y, z and the velocity's x after them (`Body` is
    // `repr(C)`, position first), the fourth lane unused.
    let pos = |k: usize| _mm256_loadu_pd(base.add(k) as *const f64);
    let (mut n, mut q) = (0usize, 0usize);
    while q + 4 <= prow.len() {
        let e = _mm_loadu_si128(jb.as_ptr().add(q) as *const __m128i);
        let ev: [u32; 4] = std::mem::transmute(_mm_and_si128(e, low));
        let pr = prow.as_ptr().add(q);
        // Squares of the four vectors i → j, one pair a register, then transposed so that
        // each coordinate's squares share one: (x² + y²) + z² lane by lane.
        let sq = |k: usize| {
            let d = _mm256_sub_pd(pos(ev[k] as usize), pos(*pr.add(k) as usize));
            _mm256_mul_pd(d, d)
        };
        let d2 = sum_of_squares4([sq(0), sq(1), sq(2), sq(3)]);
        // Apart: not joined and d² ≥ (2r)² (false for a NaN, which is evaluated, as in the
        // scalar sweep).
        let far = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_GE_OQ>(d2, limit)) as usize;
        let joined = _mm_movemask_ps(_mm_castsi128_ps(e)) as usize;
        let keep = !(far & !joined) & 0xF;
        n = push_lanes(out, n, q, keep);
        q += 4;
    }
    let tail = sweep(
        bodies,
        &prow[q..],
        &jb[q..],
        two_r2,
        &[0.0; 2],
        &mut list[n..],
    );
    for e in &mut list[n..n + tail] {
        *e += q as u32;
    }
    n + tail
}

// `sweep_avx2` loads a position as the first 32 bytes of its `Body`.
#[cfg(target_arch = "x86_64")]
const _: () = assert!(
    std::mem::offset_of!(Body, pos) == 0 && std::mem::size_of::<Body>() >= 4 * 8,
    "Body must start with its position and hold at least four f64"
);

/// One set of lanes of listed pairs: their block-local index, their row's element, the
/// centre-to-centre vector and its square; `len` of them in use.
struct Pending {
    q: [usize; LANES],
    i: [usize; LANES],
    d: Lanes<LANES>,
    dist2: [Real; LANES],
    len: usize,
}

impl PairBlocks<'_> {
    /// Block `b`: every pair's load (and, with torque terms, j's extra torque), then each
    /// element's own-row sum into `own`; returns the block's largest overlap. Two loops: the
    /// sweep lists the pairs to evaluate (joined, or touching), then the law takes them
    /// [`LANES`] at a time from the list.
    ///
    /// The loads go into the thread's scratch ([`PAIR_SCRATCH`]), from which the block's
    /// reverse and row sums are made; `kept` (the block's part of `World::pair_loads`) gets
    /// the load of each pair whose i's or j's block may gather (`waits`: the element pass
    /// makes such a block's sums again, its reverse pairs and its rows), and the zero load
    /// of each pair whose joint parts (so every pair not joined still holds the zero there).
    #[inline(always)]
    fn block(
        &self,
        b: usize,
        block: &mut [Pair],
        jb: &mut [u32],
        kept: &mut [Load],
        tj: &mut [Vector],
        run_end: usize,
    ) -> Real {
        let rows = self.rows;
        let i0 = b * BLOCK;
        let i1 = (i0 + BLOCK).min(self.n);
        let p0 = rows[i0] as usize;
        let prow = &self.pair_row[p0..rows[i1] as usize];
        let mut list = PAIR_LIST.take();
        // Grown, never shrunk; room for a full set of lanes written past the end.
        if list.len() < prow.len() + LANES {
            list.resize(prow.len() + LANES, 0);
        }
        let mut scratch = PAIR_SCRATCH.take();
        if scratch.len() < prow.len() {
            scratch.resize(prow.len(), Load::default());
        }
        let loads = &mut scratch[..prow.len()];
        // A block that may gather makes its own rows' sums again too, from every load of
        // its rows.
        let keep_all = self.waits[b];
        let two_r2 = self.two_r * self.two_r;
        let listed = if self.wide_sweep {
            // SAFETY: AVX2 is in use (`wide_sweep`), every row and partner is an element of
            // `bodies` (`World::lists_checked`), and `list` has room for every pair + LANES.
            #[cfg(target_arch = "x86_64")]
            unsafe {
                sweep_avx2(self.bodies, prow, jb, two_r2, &mut list)
            }
            #[cfg(not(target_arch = "x86_64"))]
            unreachable!("AVX2 only on x86-64")
        } else {
            sweep(self.bodies, prow, jb, two_r2, &self.period, &mut list)
        };
        let list_in = &list[..listed];
        let periodic = self.period != [0.0; 2];
        let mut m: Real = 0.0;
        let mut pend = Pending {
            q: [0; LANES],
            i: [0; LANES],
            d: Lanes::default(),
            dist2: [0.0; LANES],
            len: 0,
        };
        for set in list_in.chunks(LANES) {
            for (l, &q) in set.iter().enumerate() {
                let q = q as usize;
                let i = prow[q] as usize;
                let j = (jb[q] & !JOINED) as usize;
                // The sweep's vector again: the same operations, so the same bits.
                let mut d = self.bodies[j].pos - self.bodies[i].pos;
                if periodic {
                    d = nearest_image(d, &self.period);
                }
                pend.q[l] = q;
                pend.i[l] = i;
                pend.d.set(l, &d);
                pend.dist2[l] = d.norm_squared();
            }
            pend.len = set.len();
            m = m.max(self.flush(&mut pend, block, jb, loads, kept, keep_all, tj));
        }
        // The reverse sums first (they come first in every element's sum, and some of the
        // block's own elements receive them), then the block's own rows.
        self.reverse_sums(jb, loads, tj, list_in, run_end);
        // SAFETY: blocks own disjoint element ranges; the reverse sums wrote through `rev`
        // one element at a time and hold no reference.
        let own = unsafe { self.rev.slice(i0, i1) };
        self.own_rows(i0, i1, p0, prow, loads, list_in, own);
        PAIR_LIST.set(list);
        PAIR_SCRATCH.set(scratch);
        m
    }

    /// Each evaluated pair's load into its j's reverse sum, in pair order (`evaluated` is in
    /// row order), where j is in this thread's run (below `run_end`); a j beyond it flags its
    /// block, whose sums the element pass then gathers. A pair not evaluated holds the zero
    /// load, which changes no bit of a sum that starts at +0 (the gather adds it; this leaves
    /// it out).
    #[inline(always)]
    fn reverse_sums(
        &self,
        jb: &[u32],
        loads: &[Load],
        tj: &[Vector],
        evaluated: &[u32],
        run_end: usize,
    ) {
        for &q in evaluated {
            let q = q as usize;
            let j = (jb[q] & !JOINED) as usize;
            if j < run_end {
                // SAFETY: j is an element of this thread's run (i < j < run_end), whose sums
                // no other thread writes in this pass.
                let r = unsafe { self.rev.at(j) };
                let pl = &loads[q];
                r.force -= pl.force;
                r.torque += pl.torque;
                if self.torques {
                    r.torque += tj[q];
                }
            } else {
                // SAFETY: j / BLOCK is a block of this world; other threads may set the same
                // flag, so it is set as an atomic (and read after the pass has joined).
                let flag =
                    unsafe { std::sync::atomic::AtomicBool::from_ptr(self.cross.0.add(j / BLOCK)) };
                // Stored once: the flags share a cache line, which a store takes from the
                // other cores each time.
                if !flag.load(std::sync::atomic::Ordering::Relaxed) {
                    flag.store(true, std::sync::atomic::Ordering::Relaxed);
                }
            }
        }
    }

    /// The block's own-row sums into `own` (its elements' loads), from the pairs' loads
    /// (block-local, only the evaluated ones written); `evaluated` lists the pairs evaluated,
    /// in row order.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn own_rows(
        &self,
        i0: usize,
        i1: usize,
        p0: usize,
        prow: &[u32],
        loads: &[Load],
        evaluated: &[u32],
        own: &mut [Load],
    ) {
        let rows = self.rows;
        // Each element's sum goes on from its reverse sums with gravity, then its own row in
        // row order. It never starts at -0.0 (a sum from +0 never becomes -0.0, nor does one
        // with gravity added), so leaving out the zero loads of the pairs apart changes no
        // bit of it (x + 0.0 = x for every other x): both forms below give the same bits as
        // the whole row's sum.
        if 2 * evaluated.len() > prow.len() {
            // Row by row, summed in registers. Where most pairs of the block hold (a mortar
            // at rest) this is the cheaper sum: added into memory pair by pair, each
            // element's sum waits on its own last store (≈ 2 % of a gap cone run).
            let mut k = 0;
            for (i, own) in (i0..i1).zip(own.iter_mut()) {
                let end = (rows[i + 1] as usize - p0) as u32;
                let (mut f, mut t) = (own.force + self.g, own.torque);
                while let Some(&q) = evaluated.get(k) {
                    if q >= end {
                        break;
                    }
                    let pl = &loads[q as usize];
                    f += pl.force;
                    t += pl.torque;
                    k += 1;
                }
                own.force = f;
                own.torque = t;
            }
        } else {
            // Where most pairs are apart (a collapsing block), pair by pair into memory: one
            // loop over a fifth of the pairs instead of one per row (bench A's pair stage
            // ≈ 3 % shorter).
            for own in own.iter_mut() {
                own.force += self.g;
            }
            for &q in evaluated {
                let (pl, own) = (&loads[q as usize], &mut own[prow[q as usize] as usize - i0]);
                own.force += pl.force;
                own.torque += pl.torque;
            }
        }
    }

    /// Evaluate the pending pairs (lanes beyond `len` repeat lane 0 and are not written back);
    /// returns their largest overlap among the holding ones. Their loads go into `loads`
    /// (the block's scratch), and into `kept` (`World::pair_loads`) where the element pass
    /// may read them: a pair with its i or its j in a block that may gather (`keep_all`,
    /// `waits`), and a pair whose joint parts (the zero load, so that a pair not joined
    /// holds the zero wherever the next passes' cuts fall).
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // a lane indexes several arrays at once
    #[allow(clippy::too_many_arguments)]
    fn flush(
        &self,
        pend: &mut Pending,
        block: &mut [Pair],
        jb: &mut [u32],
        loads: &mut [Load],
        kept: &mut [Load],
        keep_all: bool,
        tj: &mut [Vector],
    ) -> Real {
        let len = pend.len;
        pend.len = 0;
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
        // The lanes whose load goes into `kept` too.
        let mut keep = [false; LANES];
        for l in 0..len {
            let q = pend.q[l];
            let pr = &mut block[q];
            let pl = &mut loads[q];
            if out.parted[l] {
                jb[q] = pr.j;
                pr.bonded = false;
                pr.shear = Vector::zeros();
                *pl = Load::default();
                kept[q] = Load::default();
                if self.torques {
                    tj[q] = NO_TORQUE;
                }
                continue;
            }
            keep[l] = keep_all || self.waits[pr.j as usize / BLOCK];
            jb[q] = pr.j | JOINED;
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
        for l in 0..len {
            if keep[l] {
                kept[pend.q[l]] = loads[pend.q[l]];
            }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The bench's block of `counts` elements on its plate, set up (first list and forces).
    fn block(counts: [u32; 3]) -> World {
        let mut w = crate::bench::small_world(counts, &[]);
        w.step().unwrap();
        w
    }

    /// Every block's list from the one-at-a-time sweep and, where the processor has AVX2,
    /// from the wide one.
    fn lists(w: &World) -> Vec<(Vec<u32>, Option<Vec<u32>>)> {
        let two_r2 = (2.0 * w.radius) * (2.0 * w.radius);
        let n = w.bodies.len();
        (0..n.div_ceil(BLOCK))
            .map(|b| {
                let (i0, i1) = (b * BLOCK, ((b + 1) * BLOCK).min(n));
                let (p0, p1) = (w.row_start[i0] as usize, w.row_start[i1] as usize);
                let (prow, jb) = (&w.pair_row[p0..p1], &w.pair_jb[p0..p1]);
                let mut one = vec![0; prow.len() + LANES];
                let k = sweep(&w.bodies, prow, jb, two_r2, &w.period, &mut one);
                one.truncate(k);
                #[cfg(target_arch = "x86_64")]
                let wide = std::arch::is_x86_feature_detected!("avx2").then(|| {
                    let mut wide = vec![0; prow.len() + LANES];
                    // SAFETY: AVX2 checked; the world's own lists; room for every pair + 4.
                    let k = unsafe { sweep_avx2(&w.bodies, prow, jb, two_r2, &mut wide) };
                    wide.truncate(k);
                    wide
                });
                #[cfg(not(target_arch = "x86_64"))]
                let wide = None;
                (one, wide)
            })
            .collect()
    }

    /// The sweep four pairs at a time lists exactly the pairs the one-at-a-time sweep lists,
    /// in the same order: through a collapse (pairs that touch, join, part, stand apart, and
    /// rows of every length, so blocks end mid-set), and with an element whose position is
    /// NaN (its pairs are all evaluated, as `dist2 >= (2r)²` is false for a NaN). The
    /// one-at-a-time list is checked against its definition too.
    #[test]
    fn the_wide_sweep_lists_what_the_one_at_a_time_sweep_lists() {
        let mut w = block([10, 10, 6]);
        let (mut listed, mut apart, mut odd_blocks) = (0, 0, 0);
        let check = |w: &World, listed: &mut usize, apart: &mut usize, odd: &mut usize| {
            let two_r2 = (2.0 * w.radius) * (2.0 * w.radius);
            for (b, (one, wide)) in lists(w).into_iter().enumerate() {
                let n = w.bodies.len();
                let (i0, i1) = (b * BLOCK, ((b + 1) * BLOCK).min(n));
                let p0 = w.row_start[i0] as usize;
                let p1 = w.row_start[i1] as usize;
                *odd += usize::from((p1 - p0) % 4 != 0);
                let expect: Vec<u32> = (p0..p1)
                    .filter(|&q| {
                        let pr = &w.pairs[q];
                        let d = w.bodies[pr.j as usize].pos - w.bodies[w.pair_row[q] as usize].pos;
                        // Not apart: closer than 2r, or a NaN distance.
                        let d2 = d.norm_squared();
                        pr.bonded || d2 < two_r2 || d2.is_nan()
                    })
                    .map(|q| (q - p0) as u32)
                    .collect();
                assert_eq!(one, expect, "block {b}, step {}", w.steps);
                if let Some(wide) = wide {
                    assert_eq!(wide, one, "block {b}, step {}", w.steps);
                }
                *listed += one.len();
                *apart += (p1 - p0) - one.len();
            }
        };
        for s in 0..1500 {
            w.step().unwrap();
            if s % 50 == 0 {
                check(&w, &mut listed, &mut apart, &mut odd_blocks);
            }
        }
        assert!(
            listed > 1000 && apart > 1000,
            "listed {listed}, apart {apart}"
        );
        assert!(odd_blocks > 0, "every block's pairs a multiple of four");
        let joined = w.pairs.iter().filter(|pr| pr.bonded).count();
        assert!(joined > 100, "{joined} joined");
        // An element at NaN, the one with the most candidates: every pair of it is listed.
        let mut count = vec![0usize; w.bodies.len()];
        for (i, j) in w.candidate_pairs() {
            count[i] += 1;
            count[j] += 1;
        }
        let k = (0..count.len()).max_by_key(|&i| count[i]).unwrap();
        w.bodies[k].pos.y = Real::NAN;
        let (mut l2, mut a2, mut o2) = (0, 0, 0);
        check(&w, &mut l2, &mut a2, &mut o2);
        let of_k = w
            .candidate_pairs()
            .filter(|&(i, j)| i == k || j == k)
            .count();
        assert!(of_k > 3, "{of_k} pairs of the NaN element");
    }

    /// The pair pass makes its sums from +0 whatever the loads held before it: each thread
    /// zeroes its run's blocks before their first sum (`PairRun::zero_ahead`), the blocks that
    /// earlier blocks' pairs reach among them. Loads filled with NaN beforehand give the same
    /// bits as loads zeroed beforehand, on 1, 2, 3, 5 and 12 threads (runs of one block, each
    /// zeroed by its own thread, and runs whose first blocks are reached from another run).
    #[test]
    fn the_pair_pass_sums_from_zero_whatever_the_loads_held() {
        let mut world = crate::bench::small_world([16, 16, 12], &[]);
        world.steps(600).unwrap();
        // Squeezed by 5 % about its centre, so that most pairs touch, across blocks too.
        let centre = world.bodies.iter().map(|b| b.pos).sum::<Vector>() / world.len() as Real;
        for b in world.bodies_mut() {
            b.pos = centre + (b.pos - centre) * 0.95;
        }
        assert_eq!(world.bodies.len().div_ceil(BLOCK), 12);
        let bits_of = |l: &Load| {
            let (f, t) = (l.force, l.torque);
            [f.x, f.y, f.z, t.x, t.y, t.z].map(Real::to_bits)
        };
        let bits = |w: &World| -> Vec<[u64; 6]> { w.loads.iter().map(bits_of).collect() };
        let nan = Load {
            force: Vector::repeat(Real::NAN),
            torque: Vector::repeat(Real::NAN),
        };
        // Pairs across blocks hold: a block's loads get sums before its own pairs are made.
        let crossing = world
            .candidate_pairs()
            .filter(|&(i, j)| {
                i / BLOCK != j / BLOCK
                    && (world.bodies[j].pos - world.bodies[i].pos).norm() < 2.0 * world.radius
            })
            .count();
        assert!(crossing > 100, "{crossing} pairs across blocks touch");
        for threads in [1, 2, 3, 5, 12] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let (mut zeroed, mut filled) = (world.clone(), world.clone());
                zeroed.loads.fill(Load::default());
                filled.loads.fill(nan);
                zeroed.pair_pass();
                filled.pair_pass();
                assert!(
                    filled
                        .loads
                        .iter()
                        .all(|l| l.force.iter().all(|c| c.is_finite())),
                    "{threads} threads: a load was summed onto what it held"
                );
                assert!(bits(&zeroed) == bits(&filled), "{threads} threads");
                // And they are the sums made again from the pairs' loads, as the element
                // pass's gather makes them (the pass alone keeps every pair's load), where
                // no pair of another thread's run reached the block.
                let w = &filled;
                let mut checked = 0;
                let got = bits(w);
                for (e, got) in got.iter().enumerate() {
                    if w.rev_cross[e / BLOCK] {
                        continue;
                    }
                    let (mut f, mut t) = (Vector::zeros(), Vector::zeros());
                    for &q in &w.rev_pair[w.rev_start[e] as usize..w.rev_start[e + 1] as usize] {
                        f -= w.pair_loads[q as usize].force;
                        t += w.pair_loads[q as usize].torque;
                    }
                    f += w.params.gravity * w.mass;
                    for pl in &w.pair_loads[w.row_start[e] as usize..w.row_start[e + 1] as usize] {
                        f += pl.force;
                        t += pl.torque;
                    }
                    let want = Load {
                        force: f,
                        torque: t,
                    };
                    assert_eq!(*got, bits_of(&want), "{threads} threads, element {e}");
                    checked += 1;
                }
                // (Block 0 is never reached from another run.)
                assert!(checked >= BLOCK, "{threads} threads: {checked} checked");
                assert!(
                    zeroed.loads.iter().any(|l| l.torque != Vector::zeros()),
                    "no pair holds"
                );
            });
        }
    }
}
