//! Neighbour search: a cell grid plus a Verlet list with a skin.
//!
//! At a rebuild every element is binned into cubic cells of edge `2r + skin`, and elements are
//! reordered by cell (then by id) so that neighbours sit close in memory. Since the elements are
//! then sorted by cell key, a cell's members form a contiguous range found by binary search: the
//! grid needs no dense array, and memory stays proportional to the number of elements however
//! far the mortar spreads. Contact history (joined flag and shear spring) is carried over by
//! stable element ids; it survives every rebuild and reorder.

use super::world::{nearest_image, Body, Load, Pair, SharedMut, WallContact, World, BLOCK, JOINED};
#[cfg(target_arch = "x86_64")]
use super::world::{push_lanes, sum_of_squares4};
use crate::math::{Real, Vector};
use rayon::prelude::*;

/// Empty `v` for `n` items, keeping its buffer: growing by 1/16 beyond `n` when it must grow
/// at all, so that a list that grows a little each rebuild is not reallocated each time, and
/// is not doubled as `Vec`'s own growth would.
fn reuse<T>(v: &mut Vec<T>, n: usize) {
    v.clear();
    if v.capacity() < n {
        v.reserve_exact(n + n / 16);
    }
}

/// `out` := the row of each pair of the CSR rows `row_start` (its buffer kept): what
/// `World::pair_row` holds, written by every rebuild and refilled for a world read back.
pub(crate) fn fill_pair_rows(row_start: &[u32], out: &mut Vec<u32>) {
    reuse(out, *row_start.last().unwrap_or(&0) as usize);
    for (i, w) in row_start.windows(2).enumerate() {
        out.extend(std::iter::repeat_n(i as u32, (w[1] - w[0]) as usize));
    }
}

/// A pair's entry in `World::pair_jb`: its j, with [`JOINED`] set if it is joined.
#[inline]
fn jb_entry(pr: &Pair) -> u32 {
    pr.j | if pr.bonded { JOINED } else { 0 }
}

/// `out` := each pair's `pair_jb` entry (`World::pair_jb`).
pub(crate) fn fill_pair_jb(pairs: &[Pair], out: &mut Vec<u32>) {
    reuse(out, pairs.len());
    out.extend(pairs.iter().map(jb_entry));
}

impl World {
    /// Refill `pair_row` when it does not match the pairs: a world read back (the index is
    /// not serialised) and not rebuilt since. True when it had to. `pair_jb`, derived and not
    /// serialised either, is refilled with it (or alone, when only it is missing). The lists
    /// it is filled from were checked by the step (`World::check_read_back`).
    pub(crate) fn refill_pair_rows(&mut self) -> bool {
        let stale = self.pair_row.len() != self.pairs.len();
        if stale {
            fill_pair_rows(&self.row_start, &mut self.pair_row);
        }
        if stale || self.pair_jb.len() != self.pairs.len() {
            fill_pair_jb(&self.pairs, &mut self.pair_jb);
            self.block_reach_start.clear();
        }
        stale
    }
}

/// What the rebuild finds for one block of elements (`World::rebuild`, step 5).
struct BlockLists {
    pair_counts: Vec<u32>,
    pairs: Vec<Pair>,
    wall_counts: Vec<u32>,
    walls: Vec<WallContact>,
    /// The blocks above this one that hold the j of one of its pairs, in increasing order,
    /// each once (`World::block_reach`).
    reach: Vec<u32>,
    /// Its watched pairs (`World::watch_pairs`).
    watch: Vec<[u32; 2]>,
    lost: u64,
}

/// `v` emptied with room for `n` items, and a pointer to them for writers in parallel:
/// the caller writes each of the `n` slots before it sets the length.
fn room<T>(v: &mut Vec<T>, n: usize) -> SharedMut<T> {
    reuse(v, n);
    SharedMut(v.as_mut_ptr())
}

/// Elements a task of the rebuild's permutation moves.
const PERMUTE_CHUNK: usize = 2048;

/// The new lists as the rebuild lays the blocks' lists into them (`World::rebuild`,
/// step 6): room for their whole lengths, each slot written once.
#[derive(Clone, Copy)]
struct Laid {
    row_start: SharedMut<u32>,
    wall_start: SharedMut<u32>,
    pairs: SharedMut<Pair>,
    walls: SharedMut<WallContact>,
    pair_row: SharedMut<u32>,
    pair_jb: SharedMut<u32>,
    pair_loads: SharedMut<Load>,
    since: SharedMut<Vector>,
}

impl Laid {
    /// Block `b`'s lists `l`, its pairs and wall contacts from offsets `at`, and its
    /// elements' positions (`bodies`) as those at the rebuild. What the concatenation of the
    /// blocks' lists, `fill_pair_rows` and `fill_pair_jb` write there.
    ///
    /// # Safety
    /// The slots written (block b's elements' starts after the first entry, its pairs and
    /// wall contacts from `at`) must be in the room given, and written by no other block.
    unsafe fn lay(self, b: usize, l: &BlockLists, at: (usize, usize), bodies: &[Body]) {
        let i0 = b * BLOCK;
        let (mut p, mut w) = at;
        for (k, (&np, &nw)) in l.pair_counts.iter().zip(&l.wall_counts).enumerate() {
            let i = i0 + k;
            for pr in &l.pairs[p - at.0..p - at.0 + np as usize] {
                self.pairs.write(p, *pr);
                self.pair_row.write(p, i as u32);
                self.pair_jb.write(p, jb_entry(pr));
                self.pair_loads.write(p, Load::default());
                p += 1;
            }
            w += nw as usize;
            self.row_start.write(i + 1, p as u32);
            self.wall_start.write(i + 1, w as u32);
            self.since.write(i, bodies[i].pos);
        }
        std::ptr::copy_nonoverlapping(l.walls.as_ptr(), self.walls.0.add(at.1), l.walls.len());
    }
}

/// The transposed index of the pairs the blocks' `lists` hold end to end, over `n`
/// elements: `rev_pair[rev_start[j]..rev_start[j + 1]]` the pairs whose partner is j, in
/// increasing pair order (`fill` is scratch).
fn transpose(
    lists: &[BlockLists],
    n: usize,
    total_pairs: usize,
    rev_start: &mut Vec<u32>,
    rev_pair: &mut Vec<u32>,
    fill: &mut Vec<u32>,
) {
    let pairs = || lists.iter().flat_map(|l| &l.pairs);
    reuse(rev_start, n + 1);
    rev_start.resize(n + 1, 0);
    for pr in pairs() {
        rev_start[pr.j as usize + 1] += 1;
    }
    for k in 0..n {
        rev_start[k + 1] += rev_start[k];
    }
    reuse(rev_pair, total_pairs);
    rev_pair.resize(total_pairs, 0);
    reuse(fill, n + 1);
    fill.extend_from_slice(rev_start);
    for (q, pr) in pairs().enumerate() {
        let slot = &mut fill[pr.j as usize];
        rev_pair[*slot as usize] = q as u32;
        *slot += 1;
    }
}

/// The cell `c + d` along an axis of `n` cells: wrapped round on a periodic axis, None past
/// the edge of a bounded one.
#[inline]
fn neighbour_cell(c: u64, d: i64, n: u64, periodic: bool) -> Option<u64> {
    let v = c as i64 + d;
    let v = if periodic { v.rem_euclid(n as i64) } else { v };
    (0..n as i64).contains(&v).then_some(v as u64)
}

/// The cell grid of one rebuild: cells of edge `edge` (the cut-off, or on a periodic axis the
/// period split into whole cells) from the corner `lo`, `dims` cells per axis; a cell's key is
/// `x + nx (y + ny z)`, and elements sorted by key make each x-run of cells one index range.
///
/// With `y_slowest` the grid's second and third axes are z and y: cells, `dims` and keys are
/// of (x, z, y), a key `x + nx (z + nz y)`. The rebuild takes it where the elements spread
/// wider in y than they stand tall (`slowest_axis_y`).
struct Grid {
    lo: Vector,
    edge: Vector,
    dims: nalgebra::Vector3<u64>,
    period: [Real; 2],
    y_slowest: bool,
}

/// Whether the elements' order runs along y rather than z (the key's slowest axis): where
/// they spread wider in y than they stand tall, and no axis is periodic.
///
/// The threads' runs of blocks are runs of that order, so their cuts are planes across the
/// slowest axis, and the pairs that cross a cut are the ones a thread reads of another's
/// elements (`World::pair_element_pass`). A collapsed cone cut at a height is cut across
/// its whole spread: at two threads, bench A's first 0.05 s had ≈ 1,000 of its 7,500 pairs
/// of the first run crossing the cut; cut across y, ≈ 350 (docs/performance.md, "A cut
/// across the spread").
fn slowest_axis_y(lo: &Vector, hi: &Vector, periodic: bool) -> bool {
    !periodic && hi.y - lo.y > hi.z - lo.z
}

/// The nine (dy, dz) offsets of the x-runs of neighbour cells, in search order.
const RUNS: [(i64, i64); 9] = [
    (-1, -1),
    (0, -1),
    (1, -1),
    (-1, 0),
    (0, 0),
    (1, 0),
    (-1, 1),
    (0, 1),
    (1, 1),
];

impl Grid {
    #[inline]
    fn cell_of(&self, p: &Vector) -> (u64, u64, u64) {
        let c = (p - self.lo).component_div(&self.edge);
        let (ny, nz) = if self.y_slowest {
            (self.dims.z, self.dims.y)
        } else {
            (self.dims.y, self.dims.z)
        };
        let (x, y, z) = (
            (c.x.max(0.0) as u64).min(self.dims.x - 1),
            (c.y.max(0.0) as u64).min(ny - 1),
            (c.z.max(0.0) as u64).min(nz - 1),
        );
        if self.y_slowest {
            (x, z, y)
        } else {
            (x, y, z)
        }
    }

    #[inline]
    fn key_of(&self, c: (u64, u64, u64)) -> u64 {
        c.0 + self.dims.x * (c.1 + self.dims.y * c.2)
    }

    /// The keys bounding the x-run `(dy, dz)` around cell `c` (first and last cell, both
    /// inclusive), or None when the run lies outside the grid.
    #[inline]
    fn run(&self, c: (u64, u64, u64), dy: i64, dz: i64) -> Option<(u64, u64)> {
        let y = c.1 as i64 + dy;
        let z = c.2 as i64 + dz;
        if y < 0 || y >= self.dims.y as i64 || z < 0 || z >= self.dims.z as i64 {
            return None;
        }
        let (y, z) = (y as u64, z as u64);
        let x0 = c.0.saturating_sub(1);
        let x1 = (c.0 + 1).min(self.dims.x - 1);
        Some((self.key_of((x0, y, z)), self.key_of((x1, y, z))))
    }

    /// Candidates j > i of element i on a periodic grid: nine (x, y) cells with wrap-around
    /// per z layer, each its own key range found by binary search, at the nearest image.
    fn periodic_candidates(
        &self,
        keys: &[u64],
        bodies: &[Body],
        i: usize,
        cut2: Real,
        cand: &mut Vec<u32>,
    ) {
        let pi = bodies[i].pos;
        let (cx, cy, cz) = self.cell_of(&pi);
        let (nx, ny) = (self.dims.x, self.dims.y);
        for dz in -1i64..=1 {
            let z = cz as i64 + dz;
            if z < 0 || z >= self.dims.z as i64 {
                continue;
            }
            for dy in -1i64..=1 {
                let Some(y) = neighbour_cell(cy, dy, ny, self.period[1] > 0.0) else {
                    continue;
                };
                for dx in -1i64..=1 {
                    let Some(x) = neighbour_cell(cx, dx, nx, self.period[0] > 0.0) else {
                        continue;
                    };
                    let key = self.key_of((x, y, z as u64));
                    let s = keys.partition_point(|&k| k < key);
                    let e = keys.partition_point(|&k| k <= key);
                    let from = s.max(i + 1);
                    for (k, bj) in bodies[from..e.max(from)].iter().enumerate() {
                        if nearest_image(bj.pos - pi, &self.period).norm_squared() < cut2 {
                            cand.push((from + k) as u32);
                        }
                    }
                }
            }
        }
    }
}

/// Cursors over the sorted keys for the nine x-runs around the current element's cell.
///
/// Elements are visited in key order, and the bounds of each run only grow with the key of
/// the cell they surround (the run's offset is fixed and the x-clamp at the grid's edge is
/// monotone), so each cursor only moves forward: a block pays one binary search per cursor
/// at its first element and then O(1) amortised per element, where a binary search per run
/// and element cost ~18 searches of log₂ n steps each.
struct Runs {
    start: [usize; 9],
    end: [usize; 9],
}

impl Runs {
    /// Cursors at or before every bound of the runs around the block's first element (at `p0`).
    fn new(grid: &Grid, keys: &[u64], p0: &Vector) -> Runs {
        let c = grid.cell_of(p0);
        let key = grid.key_of(c) as i64;
        let (nx, ny) = (grid.dims.x as i64, grid.dims.y as i64);
        let mut r = Runs {
            start: [0; 9],
            end: [0; 9],
        };
        for (slot, &(dy, dz)) in RUNS.iter().enumerate() {
            // A lower bound of this run's first key for this and every later element, valid
            // even when the run lies outside the grid here (the key arithmetic is linear).
            let lower = (key + nx * (dy + ny * dz) - 1).max(0) as u64;
            let at = keys.partition_point(|&k| k < lower);
            r.start[slot] = at;
            r.end[slot] = at;
        }
        r
    }

    /// The index ranges (start, end) of the runs around `p` that lie inside the grid and may
    /// hold elements after it: a run whose last cell comes before `p`'s own holds only
    /// elements of lower index (the elements are sorted by cell), which a search for partners
    /// j > i skips anyway. Its cursors then stay behind, to catch up if it is ever needed.
    #[inline]
    fn advance<'a>(
        &'a mut self,
        grid: &'a Grid,
        keys: &'a [u64],
        p: &Vector,
    ) -> impl Iterator<Item = (usize, usize)> + 'a {
        let c = grid.cell_of(p);
        let own = grid.key_of(c);
        RUNS.iter()
            .enumerate()
            .filter_map(move |(slot, &(dy, dz))| {
                let (k0, k1) = grid.run(c, dy, dz)?;
                if k1 < own {
                    return None;
                }
                let s = &mut self.start[slot];
                forward(keys, s, |k| k < k0);
                let e = &mut self.end[slot];
                if *e < *s {
                    *e = *s;
                }
                forward(keys, e, |k| k <= k1);
                Some((*s, *e))
            })
    }
}

/// Move the cursor `at` past the keys that are `before` the bound. Most moves are of zero to
/// two places, at random: two steps are taken without a branch on the key, and a loop takes
/// the rest (a loop alone mispredicted its exit once per element for every two runs).
#[inline(always)]
fn forward(keys: &[u64], at: &mut usize, before: impl Fn(u64) -> bool) {
    for _ in 0..2 {
        if let Some(&k) = keys.get(*at) {
            *at += usize::from(before(k));
        }
    }
    while keys.get(*at).is_some_and(|&k| before(k)) {
        *at += 1;
    }
}

/// The candidates among `bodies[run]` of an element at `pi`: every index of the run is written
/// into the next free place of `cand` (from `found` on), and only the ones closer than the
/// cut-off (`d² < cut2`) claim it, with no branch to mispredict on which do. Returns the new
/// `found`. `cand` must hold `found + run.len() + 4` entries; `wide` (the processor has AVX2)
/// takes four at a time ([`scan_run_avx2`], the same bits).
#[inline(always)]
fn scan_run(
    bodies: &[Body],
    run: std::ops::Range<usize>,
    pi: &Vector,
    cut2: Real,
    cand: &mut [u32],
    found: usize,
    wide: bool,
) -> usize {
    assert!(run.end <= bodies.len() && cand.len() >= found + run.len() + 4);
    #[cfg(target_arch = "x86_64")]
    if wide {
        // SAFETY: AVX2 is there (`wide`); the run and the room in `cand` are checked above.
        return unsafe { scan_run_avx2(bodies, run, pi, cut2, cand, found) };
    }
    let _ = wide;
    scan_run_one_at_a_time(bodies, run, pi, cut2, cand, found)
}

/// [`scan_run`] one element at a time.
#[inline(always)]
fn scan_run_one_at_a_time(
    bodies: &[Body],
    run: std::ops::Range<usize>,
    pi: &Vector,
    cut2: Real,
    cand: &mut [u32],
    mut found: usize,
) -> usize {
    for (k, bj) in bodies[run.clone()].iter().enumerate() {
        cand[found] = (run.start + k) as u32;
        found += usize::from((bj.pos - pi).norm_squared() < cut2);
    }
    found
}

/// [`scan_run`] four elements at a time: each position one 32-byte load (x, y, z and the
/// velocity's x, as in the pair pass's `sweep_avx2`), the squared distance in
/// `Vector::norm_squared`'s order ((x² + y²) + z², so the same bits), the near ones packed
/// into `cand` by the sweep's table (`push_lanes`). The last elements of a run short of four go one at a time.
///
/// # Safety
/// The processor has AVX2; `run.end <= bodies.len()`; `cand` holds `found + run.len() + 4`
/// entries.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn scan_run_avx2(
    bodies: &[Body],
    run: std::ops::Range<usize>,
    pi: &Vector,
    cut2: Real,
    cand: &mut [u32],
    mut found: usize,
) -> usize {
    use std::arch::x86_64::*;
    let base = bodies.as_ptr();
    let out = cand.as_mut_ptr();
    let p = _mm256_set_pd(0.0, pi.z, pi.y, pi.x);
    let limit = _mm256_set1_pd(cut2);
    let sq = |m: usize| {
        let d = _mm256_sub_pd(_mm256_loadu_pd(base.add(m) as *const f64), p);
        _mm256_mul_pd(d, d)
    };
    let mut k = run.start;
    while k + 4 <= run.end {
        let d2 = sum_of_squares4([sq(k), sq(k + 1), sq(k + 2), sq(k + 3)]);
        // Within the cut-off (false for a NaN, as `<` is).
        let near = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(d2, limit)) as usize;
        found = push_lanes(out, found, k, near);
        k += 4;
    }
    scan_run_one_at_a_time(bodies, k..run.end, pi, cut2, cand, found)
}

/// The neighbour lists before a rebuild, read per element by its old index.
struct OldLists<'a> {
    rows: &'a [u32],
    pairs: &'a [Pair],
    /// The row that owns each pair.
    pair_row: &'a [u32],
    rev_start: &'a [u32],
    rev_pair: &'a [u32],
    wall_start: &'a [u32],
    walls: &'a [WallContact],
    old_to_new: &'a [u32],
}

impl OldLists<'_> {
    /// The joined pairs of old element `o` (new index `i`) whose partner's new index is above
    /// `i`: (partner's new index, shear history seen from `i`), sorted by partner. Each joined
    /// pair is found once, from its new lower element, in its old row or its old reverse list.
    fn joined_of(&self, o: usize, i: u32, out: &mut Vec<(u32, Vector)>) {
        out.clear();
        if o + 1 < self.rows.len() {
            for pr in &self.pairs[self.rows[o] as usize..self.rows[o + 1] as usize] {
                let b = self.old_to_new[pr.j as usize];
                if pr.bonded && b != u32::MAX && b > i {
                    out.push((b, pr.shear));
                }
            }
        }
        if o + 1 < self.rev_start.len() {
            for &q in &self.rev_pair[self.rev_start[o] as usize..self.rev_start[o + 1] as usize] {
                let pr = &self.pairs[q as usize];
                if !pr.bonded {
                    continue;
                }
                let b = self.old_to_new[self.pair_row[q as usize] as usize];
                if b != u32::MAX && b > i {
                    out.push((b, -pr.shear));
                }
            }
        }
        out.sort_unstable_by_key(|e| e.0);
    }

    /// The old wall contacts of old element `o`.
    fn walls_of(&self, o: usize) -> &[WallContact] {
        if o + 1 < self.wall_start.len() {
            &self.walls[self.wall_start[o] as usize..self.wall_start[o + 1] as usize]
        } else {
            &[]
        }
    }
}

impl World {
    /// Rebuild the Verlet list: remove escaped elements, reorder by cell, find candidate pairs
    /// and wall contacts, carry contact history over.
    pub(crate) fn rebuild(&mut self) {
        let r = self.radius;
        let skin = self.params.skin;
        let cutoff = 2.0 * r + skin;
        let domain = self.params.domain;
        let n_old = self.bodies.len();
        let period = self.period;
        let periodic = period != [0.0; 2];
        // The cells hold the watched shell too: the candidates of an element are the elements
        // within `reach` of it, those within the cut-off its pairs, the others watched.
        let reach = cutoff + self.watch_width();

        // 0. Periodic axes: every element back into the cell.
        if periodic {
            for b in &mut self.bodies {
                for (k, &len) in period.iter().enumerate() {
                    if len > 0.0 {
                        let lo = domain.min[k];
                        b.pos[k] = lo + (b.pos[k] - lo).rem_euclid(len);
                        // rem_euclid can round up to the period itself.
                        if b.pos[k] >= lo + len {
                            b.pos[k] = lo;
                        }
                    }
                }
            }
        }

        // 1. Removal of elements that left the domain.
        let mut kept = std::mem::take(&mut self.spare.kept);
        reuse(&mut kept, n_old);
        for (i, b) in self.bodies.iter().enumerate() {
            if domain.contains(&b.pos) {
                kept.push(i as u32);
            } else if b.pos.z < domain.min.z {
                self.removed.below += 1;
            } else {
                self.removed.sides += 1;
            }
        }

        // 2. Cell keys over the bounding box of the kept elements, along y or z as it is
        // wider or taller (`slowest_axis_y`).
        let mut lo = Vector::repeat(Real::INFINITY);
        let mut hi = Vector::repeat(Real::NEG_INFINITY);
        for &i in &kept {
            let p = self.bodies[i as usize].pos;
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        }
        if kept.is_empty() {
            lo = Vector::zeros();
            hi = Vector::zeros();
        }
        let mut dims = ((hi - lo) / reach).map(|v| v.floor() as u64 + 1);
        // Cell edges: the cut-off and the watched shell, or on a periodic axis (which watches
        // none) the period split into whole cells of at least the cut-off (three or more:
        // World::new checks).
        let mut edge = Vector::repeat(reach);
        for k in 0..2 {
            if period[k] > 0.0 {
                lo[k] = domain.min[k];
                dims[k] = ((period[k] / cutoff).floor() as u64).max(1);
                edge[k] = period[k] / dims[k] as Real;
            }
        }
        let y_slowest = slowest_axis_y(&lo, &hi, periodic);
        if y_slowest {
            dims = nalgebra::Vector3::new(dims.x, dims.z, dims.y);
        }
        let grid = Grid {
            lo,
            edge,
            dims,
            period,
            y_slowest,
        };
        let (bodies_old, ids_old) = (&self.bodies, &self.ids);
        let mut order = std::mem::take(&mut self.spare.order);
        reuse(&mut order, kept.len());
        order.par_extend(kept.par_iter().map(|&i| {
            let b = &bodies_old[i as usize];
            (grid.key_of(grid.cell_of(&b.pos)), ids_old[i as usize], i)
        }));
        order.par_sort_unstable_by_key(|&(k, id, _)| (k, id));

        // 3. Permute element arrays (in parallel: each new slot reads its old element), into
        // the spare buffers of the rebuild before.
        let n = order.len();
        // The pair pass's `pair_jb` keeps its mark in the top bit of j.
        assert!(
            n < JOINED as usize,
            "{n} elements: a world holds fewer than 2^31"
        );
        let mut old_to_new = std::mem::take(&mut self.spare.old_to_new);
        reuse(&mut old_to_new, n_old);
        old_to_new.resize(n_old, u32::MAX);
        let mut bodies = std::mem::take(&mut self.spare.bodies);
        let mut loads = std::mem::take(&mut self.spare.loads);
        let mut ids = std::mem::take(&mut self.spare.ids);
        let mut keys = std::mem::take(&mut self.spare.keys);
        {
            let (old_bodies, old_loads) = (&self.bodies, &self.loads);
            let to_new = SharedMut(old_to_new.as_mut_ptr());
            let (pb, pl, pi, pk) = (
                room(&mut bodies, n),
                room(&mut loads, n),
                room(&mut ids, n),
                room(&mut keys, n),
            );
            // One pass for the four arrays and the inverse (four passes of their own each
            // handed their chunks to the pool and back).
            order
                .par_chunks(PERMUTE_CHUNK)
                .enumerate()
                .for_each(|(c, chunk)| {
                    for (k, &(key, id, old)) in chunk.iter().enumerate() {
                        let new = c * PERMUTE_CHUNK + k;
                        let old = old as usize;
                        // SAFETY: `new` is below `n` and each is written by this chunk
                        // alone; the old indices of `order` are distinct and below `n_old`.
                        unsafe {
                            pb.write(new, old_bodies[old]);
                            pl.write(new, old_loads[old]);
                            pi.write(new, id);
                            pk.write(new, key);
                            *to_new.at(old) = new as u32;
                        }
                    }
                });
        }
        // SAFETY: the pass above wrote each of the n slots.
        unsafe {
            bodies.set_len(n);
            loads.set_len(n);
            ids.set_len(n);
            keys.set_len(n);
        }

        // 4. What the old lists know of each element, read per new element inside the
        // parallel pass below: its joined pairs (both directions) and its wall contacts.
        // The old pairs' rows (a world read back has none yet).
        self.refill_pair_rows();
        let old = OldLists {
            rows: &self.row_start,
            pairs: &self.pairs,
            pair_row: &self.pair_row,
            rev_start: &self.rev_start,
            rev_pair: &self.rev_pair,
            wall_start: &self.wall_start,
            walls: &self.wall_contacts,
            old_to_new: &old_to_new,
        };

        // 5. Candidate pairs, watched pairs and wall contacts, per block in parallel.
        let cut2 = cutoff * cutoff;
        let reach2 = reach * reach;
        let watching = reach2 > cut2;
        // The candidates' distances four at a time where the processor has AVX2.
        let wide = crate::model::isa::current() == crate::model::isa::Isa::Avx2;
        let wall_reach = r + skin;
        let walls = &self.walls;
        let nblocks = n.div_ceil(BLOCK);
        let lists: Vec<BlockLists> = (0..nblocks)
            .into_par_iter()
            .map(|b| {
                let i0 = b * BLOCK;
                let i1 = (i0 + BLOCK).min(n);
                let mut out = BlockLists {
                    pair_counts: Vec::with_capacity(i1 - i0),
                    pairs: Vec::with_capacity((i1 - i0) * 8),
                    wall_counts: Vec::with_capacity(i1 - i0),
                    walls: Vec::new(),
                    reach: Vec::new(),
                    watch: Vec::new(),
                    lost: 0,
                };
                let mut cand: Vec<u32> = Vec::with_capacity(64);
                let mut hist: Vec<(u32, Vector)> = Vec::with_capacity(16);
                let mut runs = Runs::new(&grid, &keys, &bodies[i0].pos);
                // The index ranges of the runs around the cell `last_key`.
                let mut span = [(0usize, 0usize); RUNS.len()];
                let mut nrun = 0;
                let mut last_key = None;
                for i in i0..i1 {
                    let pi = bodies[i].pos;
                    // The candidates of i: `cand[..found]` (the buffer only grows).
                    let found = if periodic {
                        cand.clear();
                        grid.periodic_candidates(&keys, &bodies, i, reach2, &mut cand);
                        cand.len()
                    } else {
                        let mut found = 0;
                        // The runs depend on the element's cell alone, and the elements
                        // of one cell follow each other: the ranges found for the first
                        // serve the others (≈ 1.3 elements a cell in bench A's block).
                        if last_key != Some(keys[i]) {
                            nrun = 0;
                            for se in runs.advance(&grid, &keys, &pi) {
                                span[nrun] = se;
                                nrun += 1;
                            }
                            last_key = Some(keys[i]);
                        }
                        for &(s, e) in &span[..nrun] {
                            let from = s.max(i + 1);
                            let to = e.max(from);
                            if cand.len() < found + (to - from) + 4 {
                                cand.resize(2 * (found + to - from) + 4, 0);
                            }
                            found =
                                scan_run(&bodies, from..to, &pi, reach2, &mut cand, found, wide);
                        }
                        found
                    };
                    let mut found = found;
                    if watching {
                        // The candidates beyond the cut-off are watched, not listed (the
                        // same squared distance as the scan's, so the same split).
                        let mut kept = 0;
                        for k in 0..found {
                            let j = cand[k];
                            if (bodies[j as usize].pos - pi).norm_squared() < cut2 {
                                cand[kept] = j;
                                kept += 1;
                            } else {
                                out.watch.push([i as u32, j]);
                            }
                        }
                        found = kept;
                    }
                    let cand = &mut cand[..found];
                    cand.sort_unstable();
                    let o = order[i].2 as usize;
                    old.joined_of(o, i as u32, &mut hist);
                    let mut hk = 0;
                    for &j in cand.iter() {
                        let c = j / BLOCK as u32;
                        if c as usize > b && out.reach.last() != Some(&c) {
                            out.reach.push(c);
                        }
                        while hk < hist.len() && hist[hk].0 < j {
                            out.lost += 1;
                            hk += 1;
                        }
                        let mut pr = Pair {
                            j,
                            ..Default::default()
                        };
                        if hk < hist.len() && hist[hk].0 == j {
                            pr.bonded = true;
                            pr.shear = hist[hk].1;
                            hk += 1;
                        }
                        out.pairs.push(pr);
                    }
                    out.lost += (hist.len() - hk) as u64;
                    out.pair_counts.push(cand.len() as u32);

                    // Wall contacts: history from the element's old list.
                    let old_list = old.walls_of(o);
                    let before = out.walls.len();
                    for (w, wall) in walls.iter().enumerate() {
                        if !wall.active {
                            continue;
                        }
                        let prev = old_list.iter().find(|c| c.wall as usize == w && c.bonded);
                        let near = wall.query(&pi).is_some_and(|g| g.distance < wall_reach);
                        if near || prev.is_some() {
                            out.walls.push(prev.copied().unwrap_or(WallContact {
                                wall: w as u16,
                                ..Default::default()
                            }));
                        }
                    }
                    out.wall_counts.push((out.walls.len() - before) as u32);
                }
                out.reach.sort_unstable();
                out.reach.dedup();
                out
            })
            .collect();

        // 6. The blocks' lists laid end to end, in block order, into the old lists' own
        // buffers (nothing reads them any more), each block copying its own in parallel; the
        // transposed index beside them, from the blocks' lists in the same order.
        let mut at = Vec::with_capacity(nblocks);
        let (mut total_pairs, mut total_walls) = (0, 0);
        for l in &lists {
            at.push((total_pairs, total_walls));
            total_pairs += l.pairs.len();
            total_walls += l.walls.len();
            self.lost_bonds += l.lost;
        }
        let mut row_start = std::mem::take(&mut self.row_start);
        let mut wall_start = std::mem::take(&mut self.wall_start);
        let mut pairs = std::mem::take(&mut self.pairs);
        let mut wall_contacts = std::mem::take(&mut self.wall_contacts);
        let mut pair_row = std::mem::take(&mut self.pair_row);
        let mut pair_jb = std::mem::take(&mut self.pair_jb);
        let mut pair_loads = std::mem::take(&mut self.pair_loads);
        let mut since = std::mem::take(&mut self.pos_at_rebuild);
        let mut rev_start = std::mem::take(&mut self.rev_start);
        let mut rev_pair = std::mem::take(&mut self.rev_pair);
        let mut fill = std::mem::take(&mut self.spare.fill);
        {
            let out = Laid {
                row_start: room(&mut row_start, n + 1),
                wall_start: room(&mut wall_start, n + 1),
                pairs: room(&mut pairs, total_pairs),
                walls: room(&mut wall_contacts, total_walls),
                pair_row: room(&mut pair_row, total_pairs),
                pair_jb: room(&mut pair_jb, total_pairs),
                pair_loads: room(&mut pair_loads, total_pairs),
                since: room(&mut since, n),
            };
            let (lists, at, bodies) = (&lists, &at, &bodies);
            rayon::join(
                || {
                    // SAFETY: the first entries of the two CSR starts, written here alone.
                    unsafe {
                        out.row_start.write(0, 0);
                        out.wall_start.write(0, 0);
                    }
                    lists.par_iter().enumerate().for_each(|(b, l)| {
                        // SAFETY: block b writes rows and entries of its own alone, each
                        // once: its elements' starts after the first entry, its pairs and
                        // wall contacts from its offsets in `at`.
                        unsafe { out.lay(b, l, at[b], bodies) }
                    });
                },
                || {
                    transpose(
                        lists,
                        n,
                        total_pairs,
                        &mut rev_start,
                        &mut rev_pair,
                        &mut fill,
                    )
                },
            );
        }
        // SAFETY: the pass above wrote every slot of each (block b its elements' starts
        // `b * BLOCK + 1..`, the first entries before them; its pairs and wall contacts
        // from its offsets, which tile the totals).
        unsafe {
            row_start.set_len(n + 1);
            wall_start.set_len(n + 1);
            pairs.set_len(total_pairs);
            wall_contacts.set_len(total_walls);
            pair_row.set_len(total_pairs);
            pair_jb.set_len(total_pairs);
            pair_loads.set_len(total_pairs);
            since.set_len(n);
        }
        // The blocks each pair of a block reaches, for the pair pass's zeroing and the one
        // run of the pair and element passes (`World::pair_element_pass`), as
        // `World::fill_block_reach` makes them.
        self.block_reach_start.clear();
        self.block_reach.clear();
        self.block_reach_start.push(0);
        for l in &lists {
            self.block_reach.extend_from_slice(&l.reach);
            self.block_reach_start.push(self.block_reach.len() as u32);
        }
        // The watched pairs, in block order (a copy of ≈ 2 pairs an element, against the
        // block pass's ≈ 200 ns an element: not worth a parallel lay).
        self.watch_pairs.clear();
        for l in &lists {
            self.watch_pairs.extend_from_slice(&l.watch);
        }
        // Every pair not listed is at least the skin from touching, and so is every element
        // from a wall it has no contact with (the wall contacts reach r + skin).
        self.watch_gap = skin;
        self.watch_motion = 0.0;

        self.spare.bodies = std::mem::replace(&mut self.bodies, bodies);
        self.spare.loads = std::mem::replace(&mut self.loads, loads);
        self.spare.ids = std::mem::replace(&mut self.ids, ids);
        self.spare.kept = kept;
        self.spare.order = order;
        self.spare.keys = keys;
        self.spare.old_to_new = old_to_new;
        self.spare.fill = fill;
        self.pos_at_rebuild = since;
        self.pair_row = pair_row;
        self.pair_jb = pair_jb;
        // Built here: every j and every row is an element of `bodies`.
        self.lists_checked = true;
        self.row_start = row_start;
        self.pair_loads = pair_loads;
        // New pairs: the pair pass writes j's extra torque afresh (it writes none for the
        // pairs apart, whose entries must hold the zero torque).
        self.pair_torque_j.clear();
        self.pairs = pairs;
        self.rev_start = rev_start;
        self.rev_pair = rev_pair;
        self.wall_start = wall_start;
        self.wall_contacts = wall_contacts;
        self.wall_offset_at_rebuild = self.walls.iter().map(|w| w.offset).collect();
        self.needs_rebuild = false;
        self.rebuilds += 1;
    }
}

#[cfg(test)]
mod tests {
    use crate::math::Real;
    use crate::model::{Load, World};

    /// The bench's block of `counts` elements on its plate, not yet stepped.
    fn block(counts: [u32; 3]) -> World {
        block_with(counts, &[])
    }

    /// [`block`] with these `KEY=VALUE` settings of its scenario.
    fn block_with(counts: [u32; 3], sets: &[&str]) -> World {
        crate::bench::small_world(counts, sets)
    }

    /// The rebuild's candidate scan four at a time lists what it lists one at a time, on runs
    /// of every length up to 9 around one element: distances just inside, at and just outside
    /// the cut-off (the same bits decide), a NaN and an infinite position (never listed).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_wide_candidate_scan_lists_what_the_one_at_a_time_scan_lists() {
        use super::super::world::Body;
        use crate::math::Vector;
        if crate::model::isa::current() != crate::model::isa::Isa::Avx2 {
            return; // nothing to compare on this processor
        }
        let cut: Real = 0.00575;
        let cut2 = cut * cut;
        let pi = Vector::new(0.0123, -0.0456, 0.0078);
        let mut bodies = Vec::new();
        for k in 0..40u32 {
            // Around the cut-off's sphere: a step either side of it in each coordinate, and
            // points well inside and well outside.
            let f = [0.3, 0.999_999_999, 1.0, 1.000_000_001, 1.7][k as usize % 5];
            let dir = Vector::new(1.0, (k % 3) as Real - 1.0, (k % 7) as Real * 0.1).normalize();
            let mut pos = pi + dir * (cut * f);
            if k % 5 == 2 {
                // Exactly on the cut-off where the squares allow it: d² == cut2 is not near.
                pos = pi + Vector::new(cut, 0.0, 0.0);
            }
            if k == 17 {
                pos.y = Real::NAN;
            }
            if k == 23 {
                pos.z = Real::INFINITY;
            }
            bodies.push(Body {
                pos,
                vel: Vector::new(k as Real, 0.0, 0.0),
                ..Default::default()
            });
        }
        let mut listed = 0;
        for start in 0..bodies.len() {
            for len in 0..=9.min(bodies.len() - start) {
                let run = start..start + len;
                let (mut a, mut b) = (vec![u32::MAX; 4 + len + 4], vec![u32::MAX; 4 + len + 4]);
                // Two entries already found before this run, as within an element's runs.
                let na = super::scan_run(&bodies, run.clone(), &pi, cut2, &mut a, 2, false);
                let nb = super::scan_run(&bodies, run.clone(), &pi, cut2, &mut b, 2, true);
                assert_eq!(na, nb, "run {run:?}");
                assert_eq!(a[2..na], b[2..nb], "run {run:?}");
                for &j in &a[2..na] {
                    let d2 = (bodies[j as usize].pos - pi).norm_squared();
                    assert!(
                        d2 < cut2 && run.contains(&(j as usize)),
                        "{j}: {d2} of {cut2}"
                    );
                }
                listed += na - 2;
            }
        }
        // Both sides of the cut-off occur: some are listed, some are not.
        assert!(listed > 100, "{listed}");
        assert!(bodies.iter().any(|b| (b.pos - pi).norm_squared() >= cut2));
    }

    /// A rebuild writes into the buffers of the rebuild before: the element arrays alternate
    /// between two buffers, and the lists stay in theirs while they do not outgrow them. (A
    /// rebuild that allocated its arrays afresh would give new addresses: the old arrays are
    /// still alive when the new ones are made.)
    #[test]
    fn a_rebuild_reuses_the_buffers_of_the_one_before() {
        let mut w = block([10, 10, 6]);
        w.rebuild_now();
        let pairs = w.pair_count();
        assert!(pairs > 1000, "{pairs}");
        let addresses = |w: &World| {
            (
                w.bodies.as_ptr() as usize,
                w.pairs.as_ptr() as usize,
                w.pair_loads.as_ptr() as usize,
                w.rev_pair.as_ptr() as usize,
            )
        };
        let a1 = addresses(&w);
        w.rebuild_now();
        let a2 = addresses(&w);
        w.rebuild_now();
        let a3 = addresses(&w);
        assert_eq!(w.pair_count(), pairs);
        assert_ne!(a1.0, a2.0, "the permuted bodies go to the spare buffer");
        assert_eq!(a1.0, a3.0, "... and back");
        assert_eq!(
            (a1.1, a1.2, a1.3),
            (a2.1, a2.2, a2.3),
            "the lists stay in place"
        );
        assert_eq!((a1.1, a1.2, a1.3), (a3.1, a3.2, a3.3));
    }

    /// The pair pass writes nothing for a pair apart: its load stays the zero that the
    /// rebuild, or the pass at which its joint parted, wrote. So after every step, every pair
    /// not joined carries the zero load, and with a torque term on (rolling resistance) the
    /// zero extra torque on j, through rebuilds and joints that form and part; and a world
    /// read back (its state holds no pair loads) starts from the zero.
    #[test]
    fn a_pair_not_joined_carries_the_zero_load() {
        let mut w = block_with([8, 8, 6], &["effects.rolling_resistance=0.3"]);
        let zero = |w: &World| {
            let torques = !w.pair_torque_j.is_empty();
            w.pairs.iter().enumerate().all(|(q, pr)| {
                pr.bonded
                    || (w.pair_loads[q] == Load::default()
                        && (!torques
                            || w.pair_torque_j[q]
                                .iter()
                                .all(|c| c.to_bits() == (-0.0 as Real).to_bits())))
            })
        };
        let (mut joined, mut parted, rebuilds) = (0, 0, w.rebuilds);
        let mut before: Vec<bool> = Vec::new();
        for _ in 0..1500 {
            let r = w.rebuilds;
            w.step().unwrap();
            if w.rebuilds == r && before.len() == w.pairs.len() {
                for (b, pr) in before.iter().zip(&w.pairs) {
                    joined += usize::from(!b && pr.bonded);
                    parted += usize::from(*b && !pr.bonded);
                }
            }
            before = w.pairs.iter().map(|pr| pr.bonded).collect();
            assert!(!w.pair_torque_j.is_empty(), "the torque term is on");
            assert!(zero(&w), "step {}", w.steps);
            // The sweep's copy of each pair's j and joint follows the joints.
            let mut jb = Vec::new();
            super::fill_pair_jb(&w.pairs, &mut jb);
            assert!(w.pair_jb == jb, "pair_jb stale at step {}", w.steps);
        }
        // (4 with the watched shell, 13 with the half-skin rule.)
        assert!(
            w.rebuilds > rebuilds + 2,
            "{} rebuilds",
            w.rebuilds - rebuilds
        );
        assert!(
            joined > 100 && parted > 0,
            "joined {joined}, parted {parted}"
        );
        // A state holds no pair loads (which are stale where no block gathers): read back,
        // the first pass makes them, and the steps go on as from the state written.
        let json = serde_json::to_string(&w).unwrap();
        let mut back: World = serde_json::from_str(&json).unwrap();
        assert!(back.pair_loads.is_empty());
        for _ in 0..50 {
            w.step().unwrap();
            back.step().unwrap();
            assert!(zero(&back));
            assert_eq!(back.state_digest(), w.state_digest());
        }
    }

    /// The pair pass leaves in each element's load its reverse pairs (from +0, in pair order),
    /// gravity, then its whole row in row order, bit for bit: whether it sums the whole rows
    /// (most pairs touch) or only the pairs it evaluated (most are apart), and for a gravity
    /// with a -0.0 component too (a sum that starts at -0.0 would turn into +0.0 at the
    /// first zero load; these never start there). On every block the pass completed (one
    /// reached by another thread's run is the element pass's to make).
    #[test]
    fn the_own_row_sums_are_the_whole_rows_bit_for_bit() {
        use crate::math::Vector;
        let bits = |v: &Vector| v.map(|c| c.to_bits());
        for g in [
            Vector::new(0.0, 0.0, -9.81),
            Vector::new(-0.0, 0.0, -9.81),
            Vector::new(-0.0, -0.0, -0.0),
        ] {
            // The block collapsing (its lattice is looser than a diameter: most pairs apart),
            // then squeezed by 5 % about its centre (most pairs touch).
            for squeeze in [1.0, 0.95] {
                let mut w = block([8, 8, 6]);
                for _ in 0..1500 {
                    w.step().unwrap();
                }
                let centre = w.bodies().iter().map(|b| b.pos).sum::<Vector>() / w.len() as Real;
                for b in w.bodies_mut() {
                    b.pos = centre + (b.pos - centre) * squeeze;
                }
                w.set_gravity(g);
                w.pair_pass();
                let loaded = w
                    .pair_loads
                    .iter()
                    .filter(|pl| **pl != Load::default())
                    .count();
                assert!(
                    loaded > 100 && (2 * loaded > w.pairs.len()) == (squeeze < 1.0),
                    "{loaded} of {} pairs loaded",
                    w.pairs.len()
                );
                let mut apart_only = 0;
                for i in 0..w.len() {
                    let (r0, r1) = (w.row_start[i] as usize, w.row_start[i + 1] as usize);
                    if w.rev_cross[i / super::BLOCK] {
                        continue;
                    }
                    let (mut f, mut t) = (Vector::zeros(), Vector::zeros());
                    for &q in &w.rev_pair[w.rev_start[i] as usize..w.rev_start[i + 1] as usize] {
                        f -= w.pair_loads[q as usize].force;
                        t += w.pair_loads[q as usize].torque;
                    }
                    f += g * w.mass;
                    for pl in &w.pair_loads[r0..r1] {
                        f += pl.force;
                        t += pl.torque;
                    }
                    let at = format!("element {i}, g {g:?}, squeeze {squeeze}");
                    assert_eq!(bits(&w.loads[i].force), bits(&f), "{at}");
                    assert_eq!(bits(&w.loads[i].torque), bits(&t), "{at}");
                    apart_only += usize::from(
                        r1 > r0 && w.pair_loads[r0..r1].iter().all(|pl| *pl == Load::default()),
                    );
                }
                // Rows of pairs apart only are where a sum of the evaluated pairs alone
                // would keep a -0.0 that the whole row turns into +0.0.
                if squeeze == 1.0 {
                    assert!(apart_only > 20, "{apart_only} rows of pairs apart only");
                }
            }
        }
    }

    /// Every pair knows its row after a rebuild, and a world read back (the index is not
    /// serialised) refills it before its pair pass, with the same steps after.
    #[test]
    fn each_pair_knows_its_row_after_a_rebuild_and_a_read_back() {
        let mut w = block([8, 8, 6]);
        for _ in 0..300 {
            w.step().unwrap();
        }
        w.rebuild_now();
        let rows = |w: &World| {
            (0..w.len())
                .flat_map(|i| {
                    std::iter::repeat_n(i as u32, (w.row_start[i + 1] - w.row_start[i]) as usize)
                })
                .collect::<Vec<u32>>()
        };
        assert!(w.pair_count() > 300);
        assert_eq!(w.pair_row, rows(&w));
        let json = serde_json::to_string(&w).unwrap();
        let mut back: World = serde_json::from_str(&json).unwrap();
        assert!(back.pair_row.is_empty(), "not serialised");
        for _ in 0..50 {
            w.step().unwrap();
            back.step().unwrap();
        }
        assert_eq!(back.pair_row, rows(&back));
        assert_eq!(back.state_digest(), w.state_digest());
    }
}
