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
        // Lists from elsewhere (a world deserialised): checked once before any pass reads
        // them, the rebuild's carry-over included (`check.rs`).
        self.check_read_back()?;
        if self.needs_rebuild {
            // First step after set-up: forces of the initial configuration.
            self.rebuild();
            self.pair_pass();
            self.element_pass(false);
        }
        let t0 = std::time::Instant::now();
        let max_disp2 = self.kick_drift();
        let dt = self.params.dt;
        let mut max_wall_disp: Real = 0.0;
        for (k, w) in self.walls.iter_mut().enumerate() {
            if w.velocity != Vector::zeros() {
                w.offset += w.velocity * dt;
            }
            max_wall_disp =
                max_wall_disp.max(w.shape.reach(&(w.offset - self.wall_offset_at_rebuild[k])));
        }
        let d = max_disp2.sqrt();
        let t1 = std::time::Instant::now();
        if 2.0 * d >= self.params.skin || d + max_wall_disp >= self.params.skin {
            self.rebuild();
        }
        let t2 = std::time::Instant::now();
        self.pair_pass();
        let t3 = std::time::Instant::now();
        self.element_pass(true);
        let t4 = std::time::Instant::now();
        let st = &mut self.stage_times;
        st.integrate_s += (t1 - t0).as_secs_f64();
        st.rebuild_s += (t2 - t1).as_secs_f64();
        st.pairs_s += (t3 - t2).as_secs_f64();
        st.elements_s += (t4 - t3).as_secs_f64();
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

    /// First half kick and drift; returns the largest squared displacement since the last rebuild.
    fn kick_drift(&mut self) -> Real {
        let dt = self.params.dt;
        let half_inv_m = 0.5 * dt / self.mass;
        let half_inv_i = 0.5 * dt / self.inertia;
        let since = &self.pos_at_rebuild;
        let kinematic = self.kinematic;
        let ids = &self.ids;
        let n = self.bodies.len();
        let nb = n.div_ceil(BLOCK);
        let mut block_max = std::mem::take(&mut self.block_disp);
        block_max.resize(nb, 0.0);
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
            let m = crate::model::isa::dispatch!({
                let mut m: Real = 0.0;
                let moving = kinematic == 0;
                for (((body, load), at), &id) in chunk.iter_mut().zip(loads).zip(since).zip(ids) {
                    // In registers from the load to the last use (no read-back of a store
                    // just made, see the element pass).
                    let mut v = body.vel;
                    if moving || id >= kinematic {
                        v += load.force * half_inv_m;
                        body.vel = v;
                        body.omega += load.torque * half_inv_i;
                    }
                    let p = body.pos + v * dt;
                    body.pos = p;
                    // `Real::max` without its NaN test, which lay on the chain from one
                    // element to the next: a NaN displacement is passed over by both (the
                    // element pass reports it), and a sum of squares is never -0.0.
                    let d2 = (p - at).norm_squared();
                    if d2 > m {
                        m = d2;
                    }
                }
                m
            });
            // SAFETY: as above.
            unsafe { *out.at(b) = m };
        });
        self.teams[0] = team;
        // (As in the blocks: a NaN is passed over.)
        let m = block_max
            .iter()
            .fold(0.0, |a: Real, &b| if b > a { b } else { a });
        self.block_disp = block_max;
        m
    }
}
