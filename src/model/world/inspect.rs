//! What the world holds, for tests, benchmarks and the outputs: memory, pairs, joined contacts.

use super::*;

impl World {
    /// Zero the stage timers ([`World::stage_times`]) and the threads' busy times
    /// ([`World::thread_busy`]): what a timed loop does after its set-up steps.
    pub fn reset_timers(&mut self) {
        self.stage_times = StageTimes::default();
        for t in &mut self.teams {
            t.reset_times();
        }
    }

    /// How busy the pool's threads were in the kick-drift and in the pair and element passes
    /// (one run, `World::pair_element_pass`) since the world was made or its timers reset:
    /// the seconds spent in their blocks over threads × the passes' wall seconds (1 = no
    /// thread ever waited; NaN for a pass that has not run on more than one thread).
    pub fn thread_busy(&self) -> [f64; 2] {
        self.teams.each_ref().map(|t| {
            let busy: f64 = t.busy_s.iter().sum();
            busy / (t.busy_s.len() as f64 * t.wall_s)
        })
    }

    /// Where the threads' time in the pair and element passes went since the timers were
    /// reset (in their blocks, waiting for an earlier run's pairs, handed the pass late, idle
    /// at its end, handing it back), and how often a cut moved; None on one thread.
    pub fn thread_time(&self) -> Option<ThreadTime> {
        self.teams[1].thread_time()
    }

    /// Bytes held by the world's per-element and per-contact arrays (capacities, not lengths).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.ids.capacity() * size_of::<u32>()
            + self.bodies.capacity() * size_of::<Body>()
            + self.loads.capacity() * size_of::<Load>()
            + self.pair_loads.capacity() * size_of::<Load>()
            + self.pair_torque_j.capacity() * size_of::<Vector>()
            + self.pair_touch.capacity() * size_of::<bool>()
            + self.coordination.capacity() * size_of::<u16>()
            + self.row_start.capacity() * size_of::<u32>()
            + self.pairs.capacity() * size_of::<Pair>()
            + self.pair_row.capacity() * size_of::<u32>()
            + self.pair_jb.capacity() * size_of::<u32>()
            + (self.block_reach_start.capacity() + self.block_reach.capacity()) * size_of::<u32>()
            + self.rev_start.capacity() * size_of::<u32>()
            + self.rev_pair.capacity() * size_of::<u32>()
            + self.wall_start.capacity() * size_of::<u32>()
            + self.wall_contacts.capacity() * size_of::<WallContact>()
            + self.pos_at_rebuild.capacity() * size_of::<Vector>()
            + self.watch_pairs.capacity() * size_of::<[u32; 2]>()
            + self.block_stats.capacity() * size_of::<BlockStats>()
            + self.pair_block_overlap.capacity() * size_of::<Real>()
            + self.block_disp.capacity() * size_of::<[Real; 2]>()
            + (self.rev_cross.capacity() + self.block_waits.capacity()) * size_of::<bool>()
            + self.spare.bytes()
    }

    /// Bytes of the per-thread buffers the pair and element passes need for the current lists
    /// on `threads` threads: each thread's pair list and pair loads hold the largest block's
    /// pairs (+ a set of lanes of room), and its wall lanes the largest block's wall contacts.
    /// Not in [`World::memory_bytes`]: the buffers belong to the pool's threads, grow to the
    /// largest block any world has given them and are never shrunk, so this is what the world
    /// asks of them, not what a thread may hold from an earlier one.
    pub fn scratch_bytes(&self, threads: usize) -> usize {
        use std::mem::size_of;
        let n = self.bodies.len();
        let largest = |start: &[u32]| {
            if start.len() != n + 1 {
                return 0;
            }
            (0..n.div_ceil(BLOCK))
                .map(|b| (start[((b + 1) * BLOCK).min(n)] - start[b * BLOCK]) as usize)
                .max()
                .unwrap_or(0)
        };
        let pairs = largest(&self.row_start);
        let walls = largest(&self.wall_start);
        threads
            * ((pairs + crate::model::law::lanes::LANES) * size_of::<u32>()
                + pairs * size_of::<Load>()
                + walls * super::elements::wall_lane_bytes())
    }

    /// Candidate pairs (i, j) of the Verlet list, by current index: every pair whose centres are
    /// closer than `2r` is among them (and most closer than `2r + skin`).
    pub fn candidate_pairs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        (0..self.bodies.len()).flat_map(move |i| {
            self.pairs[self.row_start[i] as usize..self.row_start[i + 1] as usize]
                .iter()
                .map(move |p| (i, p.j as usize))
        })
    }

    /// The watched pairs (i, j), i < j, by current index: those between `2r + skin` and
    /// `2r + skin + watch` apart at the last rebuild (`WorldParams::watch`), which decide the
    /// next rebuild with the walls (`World::watch_says_rebuild`).
    pub fn watched_pairs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.watch_pairs
            .iter()
            .map(|&[i, j]| (i as usize, j as usize))
    }

    /// Length of the row index (n + 1 once the list is built for the current elements).
    pub fn row_start_len(&self) -> usize {
        self.row_start.len()
    }

    /// Rebuild the neighbour list now (elements are reordered; contact history is carried over).
    pub fn rebuild_now(&mut self) {
        self.rebuild();
    }

    /// Joined element–element contacts by stable ids: (lower id, higher id, shear history seen
    /// from the lower id's element), sorted.
    pub fn joined_contacts(&self) -> Vec<(u32, u32, Vector)> {
        let mut v = Vec::new();
        for i in 0..self
            .bodies
            .len()
            .min(self.row_start.len().saturating_sub(1))
        {
            for p in &self.pairs[self.row_start[i] as usize..self.row_start[i + 1] as usize] {
                if p.bonded {
                    let (a, b) = (self.ids[i], self.ids[p.j as usize]);
                    v.push(if a < b {
                        (a, b, p.shear)
                    } else {
                        (b, a, -p.shear)
                    });
                }
            }
        }
        v.sort_by_key(|e| (e.0, e.1));
        v
    }

    /// Candidate pairs in the Verlet list.
    pub fn pair_count(&self) -> usize {
        self.pairs.len()
    }

    /// Joined element–element contacts (counted on demand, not every step).
    pub fn contact_count(&self) -> usize {
        self.pairs.iter().filter(|p| p.bonded).count()
    }

    /// Joined element–wall contacts, per wall.
    pub fn wall_contact_counts(&self) -> Vec<usize> {
        let mut c = vec![0; self.walls.len()];
        for wc in &self.wall_contacts {
            if wc.bonded {
                c[wc.wall as usize] += 1;
            }
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scratch_figure_is_what_a_fresh_thread_grows_its_buffers_to() {
        // A pool of one fresh thread runs every block itself, so its buffers grow to the
        // largest block's need exactly, and no further: what `scratch_bytes(1)` counts.
        let mut w = crate::bench::small_world([14, 14, 6], &[]);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let (lens, walls) = pool.install(|| {
            w.steps(20).unwrap();
            (
                super::super::pairs::pair_scratch_lens(),
                super::super::elements::wall_lanes_len(),
            )
        });
        assert!(w.len() > 3 * BLOCK, "{} elements", w.len());
        assert!(walls > 0 && lens[1] > 0, "{lens:?} {walls}");
        use std::mem::size_of;
        let held = lens[0] * size_of::<u32>()
            + lens[1] * size_of::<Load>()
            + walls * super::super::elements::wall_lane_bytes();
        assert_eq!(w.scratch_bytes(1), held);
        assert_eq!(w.scratch_bytes(2), 2 * held);
        // Small beside the world's arrays, but not nothing.
        assert!(
            held * 10 < w.memory_bytes(),
            "{held} of {}",
            w.memory_bytes()
        );
    }

    #[test]
    fn the_effects_arrays_count_in_the_memory_figure() {
        // Rolling resistance keeps a torque a pair, surface tension a touch flag a pair and a
        // count an element. After one step both worlds hold the lists of the same fill.
        let mut plain = crate::bench::small_world([14, 14, 6], &[]);
        let mut fx = crate::bench::small_world(
            [14, 14, 6],
            &[
                "effects.rolling_resistance=0.1",
                "effects.surface_tension=0.05",
            ],
        );
        plain.step().unwrap();
        fx.step().unwrap();
        assert_eq!(fx.pair_count(), plain.pair_count(), "the same lists");
        assert!(
            fx.memory_bytes() >= plain.memory_bytes() + fx.pair_count() * (24 + 1) + fx.len() * 2,
            "{} against {} without the effects, {} pairs",
            fx.memory_bytes(),
            plain.memory_bytes(),
            fx.pair_count()
        );
    }
}
