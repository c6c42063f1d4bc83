//! What the world holds, for tests, benchmarks and the outputs: memory, pairs, joined contacts.

use super::*;

impl World {
    /// Zero the stage timers ([`World::stage_times`]) and the threads' busy times
    /// ([`World::thread_busy`]): what a timed loop does after its set-up steps.
    pub fn reset_timers(&mut self) {
        self.stage_times = StageTimes::default();
        for t in &mut self.teams {
            t.busy_s.clear();
            t.wall_s = 0.0;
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

    /// Bytes held by the world's per-element and per-contact arrays (capacities, not lengths).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.ids.capacity() * size_of::<u32>()
            + self.bodies.capacity() * size_of::<Body>()
            + self.loads.capacity() * size_of::<Load>()
            + self.pair_loads.capacity() * size_of::<Load>()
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
            + self.spare.bytes()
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
