//! Stages 4 and 5 of a step in one parallel run: each thread makes the pair pass over its run
//! of blocks and then, with no barrier between them, the element pass over the same run.
//!
//! Two passes with their own runs, balanced each on its own times, left blocks near the cut
//! changing threads between them, and with them their bodies and loads. On this machine's
//! two virtual cores, placed far apart by the host (a cache line 300–700 ns from one core to
//! the other), the blocks around the cut ran 2–7× slower than on one thread (per-block times
//! measured, docs/performance.md "One run for the pair and element passes"). One run, balanced
//! on the two passes together, keeps every block on its thread for the whole step. Alone it
//! gained nothing measurable; with the cut across the pile's spread
//! (`neighbor::slowest_axis_y`), which leaves a third of the pairs crossing, it made A and B
//! at two threads 8 % and 10 % faster with the cores far apart.
//!
//! No barrier is needed but for a few blocks. A thread's pairs have i in its own run and
//! j > i, so they never read or write an earlier run's elements; and the loads of a block's
//! elements are whole once its own thread's pairs are made, unless a pair of an earlier
//! run reached the block. Those blocks, the ones some listed pair of an earlier run has its
//! j in (`World::block_reach`, whether the pair touches or not: the sweep reads every listed
//! j's position), wait with their element work until the earlier runs' pairs are all made:
//! before that, their bodies may still be read, and their sums may miss a part
//! (`World::rev_cross`). `Team::run_two` orders it.

use super::*;

impl World {
    /// The pair pass and then the element pass (`kick`, `then_drift` as
    /// `World::element_pass`), in one run of the pool's threads: the same bits as the two
    /// passes one after the other, on any number of threads.
    pub(crate) fn pair_element_pass(&mut self, kick: bool, then_drift: bool) -> [f64; 2] {
        let mut team = std::mem::take(&mut self.teams[1]);
        let prep = self.pair_prepare(&mut team);
        self.element_prepare(then_drift);
        let nblocks = self.bodies.len().div_ceil(BLOCK);
        let mut waits = std::mem::take(&mut self.block_waits);
        mark_waits(
            &self.pair_cuts,
            &self.block_reach_start,
            &self.block_reach,
            nblocks,
            &mut waits,
        );
        // SAFETY: nothing else touches the world while the runs live; `Team::run_two` runs
        // a block's element work only after every pair that reads or writes its elements
        // (its own run's pairs before it, the earlier runs' before a block in `waits`).
        let (secs, gathered) = unsafe {
            let pairs = self.pair_run(&prep, &waits);
            let elements = self.element_run(kick, then_drift);
            let secs = team.run_two(nblocks, &|b| pairs.block(b), &|b| elements.block(b), &waits);
            (secs, elements.gathered())
        };
        // The runs are gone: the world is this function's again.
        self.rev_gathered += gathered;
        self.block_waits = waits;
        self.teams[1] = team;
        secs
    }

    /// `World::block_reach` from `pair_jb`, where it was emptied (a world read back; a
    /// rebuild lists it itself, from its blocks' candidates).
    pub(super) fn fill_block_reach(&mut self) {
        let n = self.bodies.len();
        let nblocks = n.div_ceil(BLOCK);
        if self.block_reach_start.len() == nblocks + 1 {
            return;
        }
        self.block_reach_start.clear();
        self.block_reach.clear();
        self.block_reach_start.push(0);
        // The last block of `b` to have marked each block (so each is listed once).
        let mut seen = vec![usize::MAX; nblocks];
        for b in 0..nblocks {
            let (i0, i1) = (b * BLOCK, ((b + 1) * BLOCK).min(n));
            let first = self.block_reach.len();
            for &e in &self.pair_jb[self.row_start[i0] as usize..self.row_start[i1] as usize] {
                let c = (e & !JOINED) as usize / BLOCK;
                if c > b && seen[c] != b {
                    seen[c] = b;
                    self.block_reach.push(c as u32);
                }
            }
            self.block_reach[first..].sort_unstable();
            self.block_reach_start.push(self.block_reach.len() as u32);
        }
    }
}

/// `waits[c]` := whether a pair of a run before block c's reaches c (`cuts` the runs, each
/// block's reach its list in `reach`).
fn mark_waits(cuts: &[usize], start: &[u32], reach: &[u32], nblocks: usize, waits: &mut Vec<bool>) {
    waits.clear();
    waits.resize(nblocks, false);
    for run in cuts.windows(2) {
        for b in run[0]..run[1] {
            for &c in &reach[start[b] as usize..start[b + 1] as usize] {
                if c as usize >= run[1] {
                    waits[c as usize] = true;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_block_waits_when_a_pair_of_an_earlier_run_reaches_it() {
        // Six blocks in runs 0..2, 2..5, 5..6. Block 0 reaches 1 (its own run) and 3; block
        // 1 reaches 5; block 3 reaches 4 (its own run) and 5; block 4 reaches nothing.
        let start = [0, 2, 3, 3, 5, 5, 5];
        let reach = [1, 3, 5, 4, 5];
        let mut waits = vec![true; 2];
        mark_waits(&[0, 2, 5, 6], &start, &reach, 6, &mut waits);
        assert_eq!(waits, [false, false, false, true, false, true]);
        // One run: nothing waits.
        mark_waits(&[0, 6], &start, &reach, 6, &mut waits);
        assert_eq!(waits, [false; 6]);
    }

    #[test]
    fn the_reach_lists_each_later_block_of_a_partner_once() {
        // As the rebuild lists it, and as it is listed again for a world read back.
        let mut w = crate::bench::small_world([14, 14, 6], &[]);
        w.step().unwrap();
        assert!(w.len() > 3 * BLOCK, "{} elements", w.len());
        check_reach(&w);
        let rebuilt = (w.block_reach_start.clone(), w.block_reach.clone());
        w.block_reach_start.clear();
        w.block_reach.clear();
        w.fill_block_reach();
        check_reach(&w);
        assert_eq!((w.block_reach_start, w.block_reach), rebuilt);
    }

    /// Each block's reach is the blocks above it of its pairs' partners, each once, in
    /// increasing order.
    fn check_reach(w: &World) {
        let n = w.len();
        let nblocks = n.div_ceil(BLOCK);
        assert_eq!(w.block_reach_start.len(), nblocks + 1);
        let mut some = false;
        for b in 0..nblocks {
            let listed = &w.block_reach
                [w.block_reach_start[b] as usize..w.block_reach_start[b + 1] as usize];
            let mut want: Vec<u32> = (b * BLOCK..((b + 1) * BLOCK).min(n))
                .flat_map(|i| w.row_start[i] as usize..w.row_start[i + 1] as usize)
                .map(|q| w.pairs[q].j / BLOCK as u32)
                .filter(|&c| c as usize > b)
                .collect();
            want.sort_unstable();
            want.dedup();
            assert_eq!(listed, want.as_slice(), "block {b}");
            some |= !listed.is_empty();
        }
        assert!(some, "no block reaches another");
    }
}
