//! One time step: the five stages in their order (module docs of `world`), and the checks after
//! it.

use super::*;

impl World {
    /// Advance one time step.
    ///
    /// Its passes run on the current rayon pool. A loop of steps from a thread outside any
    /// pool should run through [`crate::model::on_pool`]: otherwise every pass is handed to
    /// a worker and back (at 800 elements on one thread that cost a third of the CPU time).
    pub fn step(&mut self) -> Result<(), ModelError> {
        self.step_then(false)
    }

    /// Advance `k` time steps, the same bit for bit as `k` calls of [`World::step`] but
    /// cheaper: each step but the last also makes the next one's first half kick and drift in
    /// its element pass, while the bodies and loads are at hand (`World::step_then`).
    ///
    /// If a step fails, the error is the one [`World::step`] gives, and the world is left as
    /// it would have been except that, unless it was the last of the `k`, its elements have
    /// made the next step's half kick and drift already (the next [`World::step`] goes on
    /// from there as it would have).
    pub fn steps(&mut self, k: u64) -> Result<(), ModelError> {
        for s in 0..k {
            self.step_then(s + 1 < k)?;
        }
        Ok(())
    }

    /// One step; with `then_drift` its element pass also makes the next step's first half
    /// kick and drift (velocity Verlet's two half kicks with one force are then taken in one
    /// pass, as leapfrog would, with each operation and its operands those of the separate
    /// passes, so the same bits). The caller promises that nothing reads or changes the
    /// elements before the next step: their positions are then a step ahead of `time`, and
    /// their velocities half a step. The switch [`World::set_drift_ahead`] turns this off.
    pub(crate) fn step_then(&mut self, then_drift: bool) -> Result<(), ModelError> {
        // Lists from elsewhere (a world deserialised): checked once before any pass reads
        // them, the rebuild's carry-over included (`check.rs`).
        self.check_read_back()?;
        let then_drift = then_drift && self.drift_ahead;
        if self.needs_rebuild {
            // First step after set-up: forces of the initial configuration.
            self.rebuild();
            self.pair_element_pass(false, false);
        }
        let t0 = std::time::Instant::now();
        let [max_disp2, max_drift2] = if std::mem::take(&mut self.drifted) {
            self.drifts_ahead += 1;
            if self.block_disp.len() == self.bodies.len().div_ceil(BLOCK) {
                // Made by the last step's element pass: its blocks' largest displacements
                // and drift velocities, folded as `kick_drift` folds them.
                fold_largest(self.block_disp.iter().copied())
            } else {
                // A world read back between a step and the drift it made ahead (its
                // scratch is not state): the same figures from the elements.
                self.drift_figures()
            }
        } else {
            self.kick_drift()
        };
        let dt = self.params.dt;
        let mut max_wall_disp: Real = 0.0;
        let mut wall_step: Real = 0.0;
        for (k, w) in self.walls.iter_mut().enumerate() {
            if w.velocity != Vector::zeros() {
                w.offset += w.velocity * dt;
                wall_step = wall_step.max(w.shape.reach(&(w.velocity * dt)));
            }
            max_wall_disp =
                max_wall_disp.max(w.shape.reach(&(w.offset - self.wall_offset_at_rebuild[k])));
        }
        let d = max_disp2.sqrt();
        let t1 = std::time::Instant::now();
        let rebuild = if self.watching() {
            self.watch_says_rebuild(d, max_drift2.sqrt(), wall_step)
        } else {
            2.0 * d >= self.params.skin || d + max_wall_disp >= self.params.skin
        };
        if rebuild {
            self.rebuild();
        }
        let t2 = std::time::Instant::now();
        let [pairs_s, elements_s] = self.pair_element_pass(true, then_drift);
        self.drifted = then_drift;
        let t4 = std::time::Instant::now();
        let st = &mut self.stage_times;
        st.integrate_s += (t1 - t0).as_secs_f64();
        st.rebuild_s += (t2 - t1).as_secs_f64();
        // One run makes both passes (`fused.rs`): its wall time is split between them as
        // the threads' time in each.
        let both = (t4 - t2).as_secs_f64();
        let share = pairs_s / (pairs_s + elements_s).max(f64::MIN_POSITIVE);
        st.pairs_s += both * share;
        st.elements_s += both * (1.0 - share);
        self.time += dt;
        self.steps += 1;
        let checked = self.check();
        self.stage_times.checks_s += t4.elapsed().as_secs_f64();
        checked
    }

    /// A fingerprint of the whole dynamic state (element ids, positions, velocities, angular
    /// velocities, contact histories, wall offsets, time): equal digests mean bit-identical
    /// states. Two runs that differ in one bit anywhere diverge to different digests.
    pub fn state_digest(&self) -> u64 {
        let mut h = crate::math::Fnv1a::default();
        h.word(self.steps);
        h.word(self.time.to_bits());
        for (id, b) in self.ids.iter().zip(&self.bodies) {
            h.word(u64::from(*id));
            h.vector(&b.pos);
            h.vector(&b.vel);
            h.vector(&b.omega);
        }
        for p in &self.pairs {
            h.word(u64::from(p.j) | (u64::from(p.bonded) << 32));
            h.vector(&p.shear);
        }
        for c in &self.wall_contacts {
            h.word(u64::from(c.wall) | (u64::from(c.bonded) << 16));
            h.vector(&c.shear);
        }
        for w in &self.walls {
            h.vector(&w.offset);
        }
        h.0
    }

    fn check(&mut self) -> Result<(), ModelError> {
        let mut nonfinite = false;
        let mut max_overlap: Real = 0.0;
        let mut ke = 0.0;
        let mut max_speed2: Real = 0.0;
        for s in &self.block_stats {
            nonfinite |= s.nonfinite;
            max_overlap = max_overlap.max(s.max_overlap);
            ke += s.kinetic;
            max_speed2 = max_speed2.max(s.max_speed2);
        }
        for o in &self.pair_block_overlap {
            max_overlap = max_overlap.max(*o);
        }
        for (w, load) in self.wall_loads.iter_mut().enumerate() {
            let mut f = Vector::zeros();
            for s in &self.block_stats {
                f += s.wall_force[w];
            }
            *load = f;
        }
        self.kinetic_energy = ke;
        self.last_max_overlap = max_overlap;
        let ratio = max_overlap / self.radius;
        self.max_overlap_ratio = self.max_overlap_ratio.max(ratio);
        let fail = |what: String, advice: &str| ModelError::Unstable {
            step: self.steps,
            time: self.time,
            what,
            advice: advice.to_string(),
        };
        if nonfinite || !ke.is_finite() {
            return Err(fail(
                "an element position or velocity became non-finite (NaN or infinite)".into(),
                "Lower numerics.dt_safety (or numerics.dt), or check the scenario's walls and velocities",
            ));
        }
        if ratio > self.params.limits.max_overlap_ratio {
            return Err(fail(
                format!(
                    "overlap reached {:.3} r, beyond the limit numerics.max_overlap_ratio = {}",
                    ratio, self.params.limits.max_overlap_ratio
                ),
                "The contacts are too soft for this load (try model.stiffness = \"mm\" or \"literal\") or dt is too large",
            ));
        }
        let vmax = max_speed2.sqrt();
        if vmax > self.params.limits.max_speed {
            return Err(fail(
                format!(
                    "runaway kinetic energy: an element reached {:.3} m/s, beyond numerics.max_speed = {} m/s",
                    vmax, self.params.limits.max_speed
                ),
                "Lower numerics.dt_safety; with h close to 1 or a stiff reading the step must be smaller",
            ));
        }
        Ok(())
    }

    /// First half kick and drift; returns the largest squared displacement since the last
    /// rebuild and the largest squared drift velocity.
    fn kick_drift(&mut self) -> [Real; 2] {
        let dt = self.params.dt;
        let half_inv_m = 0.5 * dt / self.mass;
        let half_inv_i = 0.5 * dt / self.inertia;
        let since = &self.pos_at_rebuild;
        let kinematic = self.kinematic;
        let ids = &self.ids;
        let n = self.bodies.len();
        let nb = n.div_ceil(BLOCK);
        let mut block_max = std::mem::take(&mut self.block_disp);
        block_max.resize(nb, [0.0; 2]);
        let mut team = std::mem::take(&mut self.teams[0]);
        let bodies_all = SharedMut(self.bodies.as_mut_ptr());
        let out = SharedMut(block_max.as_mut_ptr());
        let loads_all = &self.loads;
        team.run(nb, &|b| {
            let i0 = b * BLOCK;
            let i1 = (i0 + BLOCK).min(n);
            // SAFETY: blocks own disjoint element ranges and one slot each.
            let chunk = unsafe { bodies_all.slice(i0, i1) };
            let (loads, since, ids) = (&loads_all[i0..i1], &since[i0..i1], &ids[i0..i1]);
            let m = crate::model::isa::dispatch!(kick_drift_block(
                chunk, loads, since, ids, kinematic, half_inv_m, half_inv_i, dt
            ));
            // SAFETY: as above.
            unsafe { *out.at(b) = m };
        });
        self.teams[0] = team;
        let m = fold_largest(block_max.iter().copied());
        self.block_disp = block_max;
        m
    }
}

/// The first half kick and drift of a block's elements (`chunk`, with their `loads`, their
/// positions at the last rebuild `since` and their `ids`); returns their largest squared
/// displacement since the rebuild and their largest squared drift velocity.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn kick_drift_block(
    chunk: &mut [Body],
    loads: &[Load],
    since: &[Vector],
    ids: &[u32],
    kinematic: u32,
    half_inv_m: Real,
    half_inv_i: Real,
    dt: Real,
) -> [Real; 2] {
    let moving = kinematic == 0;
    let (mut m, mut vm): (Real, Real) = (0.0, 0.0);
    for (((body, load), at), &id) in chunk.iter_mut().zip(loads).zip(since).zip(ids) {
        // In registers from the load to the last use (no read-back of a store just made, see
        // the element pass).
        let (v, w) = (body.vel, body.omega);
        let (d2, v2) = kick_drift_one(
            body,
            v,
            w,
            load,
            at,
            moving || id >= kinematic,
            half_inv_m,
            half_inv_i,
            dt,
        );
        // `Real::max` without its NaN test, which lay on the chain from one element to the
        // next: a NaN displacement is passed over by both (the element pass reports it), and
        // a sum of squares is never -0.0.
        if d2 > m {
            m = d2;
        }
        if v2 > vm {
            vm = v2;
        }
    }
    [m, vm]
}

/// The first half kick (when `free`) and drift of one element, whose velocities `v` and `w`
/// are in hand; returns its squared displacement since the rebuild (from `at`) and its
/// squared drift velocity (what the watch of the pairs beyond the list adds up). The kick-drift
/// runs it, and so does the element pass of a step that makes the next one's
/// (`World::step_then`): one function, so the same bits.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn kick_drift_one(
    body: &mut Body,
    mut v: Vector,
    w: Vector,
    load: &Load,
    at: &Vector,
    free: bool,
    half_inv_m: Real,
    half_inv_i: Real,
    dt: Real,
) -> (Real, Real) {
    if free {
        v += load.force * half_inv_m;
        body.vel = v;
        body.omega = w + load.torque * half_inv_i;
    }
    let p = body.pos + v * dt;
    body.pos = p;
    ((p - at).norm_squared(), v.norm_squared())
}

/// The largest of the blocks' squared displacements and of their squared drift velocities (as
/// in the blocks, a NaN is passed over).
pub(super) fn fold_largest(block_max: impl IntoIterator<Item = [Real; 2]>) -> [Real; 2] {
    let big = |a: Real, b: Real| if b > a { b } else { a };
    block_max
        .into_iter()
        .fold([0.0; 2], |a, b| [big(a[0], b[0]), big(a[1], b[1])])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Everything the two ways of stepping could differ in: the state, the loads and the
    /// statistics of the last step.
    fn shown(w: &World) -> (u64, Vec<[u64; 6]>, [u64; 3], u64) {
        let loads = w
            .loads
            .iter()
            .map(|l| {
                let (f, t) = (l.force, l.torque);
                [f.x, f.y, f.z, t.x, t.y, t.z].map(Real::to_bits)
            })
            .collect();
        let stats = [w.kinetic_energy, w.last_max_overlap, w.max_overlap_ratio].map(Real::to_bits);
        (w.state_digest(), loads, stats, w.rebuilds)
    }

    fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(f)
    }

    /// `World::steps(k)` is `k` calls of `World::step` to the bit, in batches of any length
    /// (a batch of one makes nothing ahead), through a collapse with many rebuilds and
    /// reorders, with a pair term that adds torques on j, with kinematic elements, on one and
    /// two threads; and each step of a batch but its last has its successor's kick and drift
    /// made ahead.
    #[test]
    fn steps_are_single_steps_to_the_bit() {
        for (sets, threads, kinematic) in [
            (&[][..], 1, 0),
            (&["effects.rolling_resistance=0.1"][..], 2, 0),
            (&[][..], 2, 40),
        ] {
            on_threads(threads, || {
                let mut one = crate::bench::small_world([10, 10, 6], sets);
                one.set_kinematic(kinematic);
                let mut batched = one.clone();
                let batches = [1u64, 7, 2, 150, 1, 2339];
                for _ in 0..batches.iter().sum::<u64>() {
                    one.step().unwrap();
                }
                for &k in &batches {
                    batched.steps(k).unwrap();
                }
                assert!(one.rebuilds > 5, "{} rebuilds", one.rebuilds);
                assert!(one.pair_torque_j.is_empty() == sets.is_empty());
                assert!(
                    shown(&one) == shown(&batched),
                    "{sets:?}, {threads} threads"
                );
                let ahead: u64 = batches.iter().map(|k| k - 1).sum();
                assert_eq!(batched.drifts_ahead, ahead);
                assert_eq!(one.drifts_ahead, 0);
            });
        }
    }

    /// A world read back between a step and the drift it made ahead has no per-block drift
    /// figures (scratch, not state); the figures made again from its elements decide the
    /// next rebuild as the blocks' would have, so it steps on to the same bits.
    #[test]
    fn a_world_read_back_mid_drift_steps_as_it_would_have() {
        let mut w = crate::bench::small_world([10, 10, 6], &[]);
        w.steps(200).unwrap();
        let decided = w.rebuilds + w.watches;
        // Until three of the steps have watched or rebuilt on the figures made again.
        while w.rebuilds + w.watches < decided + 3 {
            assert!(w.steps < 5000, "no watch or rebuild by step {}", w.steps);
            w.step_then(true).unwrap();
            assert!(w.drifted);
            let mut read_back = w.clone();
            read_back.block_disp.clear();
            w.step().unwrap();
            read_back.step().unwrap();
            assert_eq!(
                w.state_digest(),
                read_back.state_digest(),
                "step {}",
                w.steps
            );
            assert_eq!(
                (w.rebuilds, w.watches),
                (read_back.rebuilds, read_back.watches)
            );
        }
    }

    /// The reverse sums have the same bits on any number of threads: scattered by the pair
    /// pass within a thread's run, gathered by the element pass in the blocks that a pair of
    /// another run reaches. Twelve blocks on 1, 2, 3, 5 and 12 threads (runs of one block,
    /// where every block with reverse pairs from the block before gathers), through a collapse
    /// with rebuilds and reorders, with and without a pair term that adds torques on j.
    #[test]
    fn reverse_sums_are_the_same_bits_on_any_thread_count() {
        for sets in [&[][..], &["effects.rolling_resistance=0.1"][..]] {
            let world = crate::bench::small_world([16, 16, 12], sets);
            assert_eq!(world.bodies.len().div_ceil(BLOCK), 12);
            let runs: Vec<_> = [1, 2, 3, 5, 12]
                .into_iter()
                .map(|threads| {
                    on_threads(threads, || {
                        let mut w = world.clone();
                        w.steps(1500).unwrap();
                        assert!(w.rebuilds > 3, "{} rebuilds", w.rebuilds);
                        (threads, shown(&w), w.rev_gathered)
                    })
                })
                .collect();
            let (_, one, gathered) = &runs[0];
            assert_eq!(*gathered, 0, "one thread scatters every sum");
            for (threads, other, gathered) in &runs[1..] {
                assert!(*gathered > 0, "{threads} threads: no block gathered");
                assert!(one == other, "{sets:?}: 1 and {threads} threads differ");
            }
        }
    }

    /// A step of a batch that fails fails with the error a single step gives, at the same
    /// step; the world it leaves has made the next kick and drift, and the next
    /// `World::step` goes on from it as from the single step's world.
    #[test]
    fn a_batch_fails_as_its_step_and_goes_on_the_same() {
        // A speed limit the collapse crosses after a few hundred steps.
        let mut one = crate::bench::small_world([8, 8, 5], &["numerics.max_speed=0.05"]);
        let mut batched = one.clone();
        let err_one = loop {
            if let Err(e) = one.step() {
                break e;
            }
            assert!(one.steps < 20_000, "the limit was never crossed");
        };
        let err_batched = batched.steps(20_000).unwrap_err();
        assert!(one.steps > 10, "failed at step {}", one.steps);
        assert_eq!(err_one.to_string(), err_batched.to_string());
        assert!(batched.drifted);
        // And so does its snapshot through bytes (an FMU's state taken after the failure).
        let bytes = bincode::serialize(&batched).unwrap();
        let mut back: World = bincode::deserialize(&bytes).unwrap();
        assert!(back.drifted);
        for _ in 0..3 {
            // (Each goes on failing the same way, past the limit.)
            let (a, b, c) = (one.step(), batched.step(), back.step());
            let a = a.map_err(|e| e.to_string());
            assert_eq!(a, b.map_err(|e| e.to_string()));
            assert_eq!(a, c.map_err(|e| e.to_string()));
        }
        assert!(!batched.drifted);
        assert!(shown(&one) == shown(&batched));
        assert!(shown(&one) == shown(&back));
    }
}
