//! When to rebuild the neighbour list: the watched shell.
//!
//! The list holds the pairs closer than `2r + skin` at a rebuild. The rule of LAMMPS and of
//! every Verlet code rebuilds it as soon as any element may have moved half the skin, since
//! two elements that each moved less cannot have closed it. But in a flowing mass, neighbours
//! move together: the rule fires on how far the fastest element went, while a new contact
//! needs two elements to close a gap on each other.
//!
//! So the rebuild also keeps the pairs between `2r + skin` and `2r + skin + watch` apart (the
//! watched pairs, `World::watch_pairs`), and `World::watch_says_rebuild` rebuilds when a pair
//! not listed, or an element and a wall it has no contact with, may touch:
//!
//! - a pair beyond the watched shell may touch only once two elements have moved
//!   `(skin + watch) / 2` each: the largest displacement since the rebuild, which every step
//!   has, says when;
//! - a watched pair or an element and a wall: from the smallest gap found at the last watch
//!   (`watch_gap`), each step takes twice the fastest element's drift and the fastest wall's
//!   move (`watch_motion`); while they are short of the gap, no such gap has closed. When they
//!   reach it, the gaps are measured again (`World::watched_gap`: every watched pair and every
//!   element against every active wall it has no contact with), and the list is rebuilt when
//!   the gap found is less than the next two steps may close.
//!
//! No contact is missed either way (`tests::no_contact_is_missed`, against a search of the
//! positions each step). The rebuilds are fewer (bench A 568 → 244, B 118 → 51 with the
//! default watch of 0.4 r; the gaps are measured on ≈ 2.5 steps of 100), and the list is the
//! same list: the pairs within the cut-off at the rebuild. A periodic world (the rheometer's
//! shear cell) keeps the half-skin rule (`World::watch_width` is 0 there), as does a
//! watch of 0.

use super::*;

/// What a drift adds to the gaps' closing beyond the drifts themselves: rounding of the
/// positions (≈ 2⁻⁵² of a coordinate, under 10⁻¹⁵ m in a model of metres) with room to spare.
const ROUNDING: Real = 1e-13;

impl World {
    /// The watched shell's width \[m\]: `WorldParams::watch`, or 0 in a periodic world.
    pub(crate) fn watch_width(&self) -> Real {
        if self.period == [0.0; 2] {
            self.params.watch
        } else {
            0.0
        }
    }

    /// Whether the rebuilds follow the watched shell (module docs) rather than the half skin.
    pub(crate) fn watching(&self) -> bool {
        self.watch_width() > 0.0
    }

    /// After a step's drift: whether a pair not listed, or an element and a wall, may touch
    /// before the step's forces (module docs). `d` is the largest displacement since the
    /// rebuild \[m\], `v` the largest drift velocity of the step \[m/s\], `wall_step` the
    /// largest move of a wall in the step \[m\].
    pub(crate) fn watch_says_rebuild(&mut self, d: Real, v: Real, wall_step: Real) -> bool {
        if 2.0 * d >= self.params.skin + self.params.watch || d.is_nan() {
            // A pair beyond the watched shell may touch (or a displacement is NaN: the
            // element pass reports it; a rebuild loses nothing).
            return true;
        }
        // How much a gap may close in one step: two elements' drifts, or an element's and
        // a wall's move.
        let step = 2.0 * v * self.params.dt + wall_step + ROUNDING;
        self.watch_motion += step;
        if self.watch_motion < self.watch_gap {
            return false;
        }
        let gap = self.watched_gap();
        self.watches += 1;
        self.watch_gap = gap;
        self.watch_motion = 0.0;
        // A NaN gap (a NaN position, which the element pass reports) rebuilds too.
        gap < 2.0 * step || gap.is_nan()
    }

    /// The smallest gap now over the watched pairs (|x_i − x_j| − 2r) and over each element
    /// and each active wall it has no contact with (distance − r) \[m\]; +∞ when there are
    /// none. The exact minimum, so the same on any thread count.
    pub(crate) fn watched_gap(&self) -> Real {
        let bodies = &self.bodies;
        let smaller = |a: Real, b: Real| if b < a { b } else { a };
        let pairs = self
            .watch_pairs
            .par_chunks(4096)
            .map(|c| {
                c.iter().fold(Real::INFINITY, |m, &[i, j]| {
                    smaller(
                        m,
                        (bodies[j as usize].pos - bodies[i as usize].pos).norm_squared(),
                    )
                })
            })
            .reduce(|| Real::INFINITY, smaller);
        let r = self.radius;
        let (walls, starts, contacts) = (&self.walls, &self.wall_start, &self.wall_contacts);
        let to_walls = if walls.iter().any(|w| w.active) {
            (0..bodies.len())
                .into_par_iter()
                .with_min_len(1024)
                .map(|i| {
                    let listed = &contacts[starts[i] as usize..starts[i + 1] as usize];
                    let mut m = Real::INFINITY;
                    for (k, wall) in walls.iter().enumerate() {
                        if !wall.active || listed.iter().any(|c| c.wall as usize == k) {
                            continue;
                        }
                        // No closest point (an element on a frustum's axis): no contact
                        // either, as the wall stage sees it.
                        if let Some(g) = wall.query(&bodies[i].pos) {
                            m = smaller(m, g.distance - r);
                        }
                    }
                    m
                })
                .reduce(|| Real::INFINITY, smaller)
        } else {
            Real::INFINITY
        };
        smaller(pairs.sqrt() - 2.0 * r, to_walls)
    }

    /// The largest squared displacement since the rebuild and squared velocity, from the
    /// elements (what the drift's blocks fold, for a world whose drift was made before it
    /// was read back).
    pub(crate) fn drift_figures(&self) -> [Real; 2] {
        super::step::fold_largest(
            self.bodies
                .iter()
                .zip(&self.pos_at_rebuild)
                .map(|(b, at)| [(b.pos - at).norm_squared(), b.vel.norm_squared()]),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::walls::{Shape, Wall};
    use std::collections::{HashMap, HashSet};

    /// Every element pair closer than 2r and every element closer than r to an active wall
    /// (what the passes would make a force of) that the lists do not hold: a search of the
    /// positions by cells of 2r.
    fn missed(w: &World) -> Vec<String> {
        let two_r = 2.0 * w.radius;
        let listed: HashSet<(usize, usize)> = w.candidate_pairs().collect();
        let cell = |p: &Vector| {
            let c = p / two_r;
            [c.x.floor() as i64, c.y.floor() as i64, c.z.floor() as i64]
        };
        let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
        for (i, b) in w.bodies.iter().enumerate() {
            grid.entry(cell(&b.pos)).or_default().push(i);
        }
        let mut out = Vec::new();
        for (i, b) in w.bodies.iter().enumerate() {
            let c = cell(&b.pos);
            for d in 0..27 {
                let k = [c[0] + d % 3 - 1, c[1] + d / 3 % 3 - 1, c[2] + d / 9 - 1];
                for &j in grid.get(&k).into_iter().flatten() {
                    let near = (w.bodies[j].pos - b.pos).norm_squared() < two_r * two_r;
                    if j > i && near && !listed.contains(&(i, j)) {
                        out.push(format!("pair ({i}, {j})"));
                    }
                }
            }
            let held = &w.wall_contacts[w.wall_start[i] as usize..w.wall_start[i + 1] as usize];
            for (k, wall) in w.walls.iter().enumerate() {
                let touches = wall.query(&b.pos).is_some_and(|g| g.distance < w.radius);
                if wall.active && touches && !held.iter().any(|c| c.wall as usize == k) {
                    out.push(format!("element {i} and wall {k}"));
                }
            }
        }
        out
    }

    /// The block collapse with a piston coming down on it at 0.5 m/s (a wall that moves into
    /// the elements), stepped one step at a time.
    fn collapse_under_piston() -> World {
        let mut w = crate::bench::small_world([10, 10, 6], &[]);
        let top = w.bodies.iter().map(|b| b.pos.z).fold(Real::MIN, Real::max);
        let mut piston = Wall::new(
            "piston",
            Shape::HalfSpace {
                point: Vector::new(0.0, 0.0, top + 3.0 * w.radius),
                normal: -Vector::z(),
            },
        );
        piston.velocity = Vector::new(0.0, 0.0, -0.5);
        let mut walls = w.walls.clone();
        walls.push(piston);
        let mut v = World::new(w.params.clone(), walls).unwrap();
        v.add_elements(&w.bodies.iter().map(|b| b.pos).collect::<Vec<_>>());
        w = v;
        w
    }

    /// No step makes its forces with a contact missing from the lists: after every step of a
    /// collapse (elements falling onto the plate, a wall moving into them), every pair closer
    /// than 2r is listed and every element touching a wall has its contact, and the watch
    /// rebuilds less often than the half skin. With no watched shell, the half-skin rule.
    #[test]
    fn no_contact_is_missed() {
        let mut counts = Vec::new();
        for watch in [0.4, 0.0] {
            let mut w = collapse_under_piston();
            w.params.watch = watch * w.radius;
            assert_eq!(w.watching(), watch > 0.0);
            for step in 0..1500 {
                w.step().unwrap();
                let m = missed(&w);
                assert!(
                    m.is_empty(),
                    "watch {watch}, step {step}: {:?}",
                    &m[..m.len().min(5)]
                );
            }
            // The piston has reached the elements.
            assert!(w.wall_contact_counts()[w.walls.len() - 1] > 0);
            counts.push((w.rebuilds, w.watches));
        }
        let ((with, watches), (without, none)) = (counts[0], counts[1]);
        assert_eq!(none, 0);
        assert!(watches > 0 && 2 * with < without + 10, "{counts:?}");
    }

    /// The same in the quarter-symmetry mortar cone, its mould (a frustum) lifted from the
    /// first step at 0.15 m/s, beside its plate and its two mirror planes: every kind of wall
    /// that moves or mirrors.
    #[test]
    fn no_contact_is_missed_as_the_mould_lifts() {
        let sc = crate::scenario::Scenario::builtin("mortar-cone").unwrap();
        let mut w = crate::apparatus::build(sc.config()).unwrap().world;
        assert!(w.watching() && w.walls.iter().filter(|w| w.symmetry).count() == 2);
        w.set_wall_velocity(0, Vector::new(0.0, 0.0, 0.15));
        for step in 0..4000 {
            w.step().unwrap();
            let m = missed(&w);
            assert!(m.is_empty(), "step {step}: {:?}", &m[..m.len().min(5)]);
        }
        assert!(
            w.watches > 0 && w.rebuilds > 2,
            "{} {}",
            w.watches,
            w.rebuilds
        );
    }

    /// And through a whole test's flow: the quarter cone of the paper's f_s = 10 Pa (a thin
    /// sheet spreading past a metre, its fastest elements far ahead), run by its procedure
    /// (settling, the mould's lift, the spread), every step checked for 25,000 steps (1.1 s).
    #[test]
    fn no_contact_is_missed_in_a_weak_mortars_spread() {
        let mut sc = crate::scenario::Scenario::builtin("mortar-cone").unwrap();
        sc.apply_set("f_s=10").unwrap();
        let mut sim = crate::sim::Simulation::new(&sc).unwrap();
        let mut worst = 0;
        for step in 0..25_000 {
            sim.step().unwrap();
            let m = missed(sim.world());
            assert!(m.is_empty(), "step {step}: {:?}", &m[..m.len().min(5)]);
            worst = worst.max(step);
            if sim.phase().is_final() {
                break;
            }
        }
        let w = sim.world();
        assert!(worst > 20_000 && w.watches > 100, "{worst} {}", w.watches);
    }

    /// A world moved by hand between steps (`World::bodies_mut`) measures the gaps afresh:
    /// an element moved into a watched partner, by less than the displacement that would
    /// rebuild anyway, is in contact with it in the list at the next step.
    #[test]
    fn an_element_moved_by_hand_is_seen() {
        // Stepped until the lattice has collapsed into a heap (a lattice has no pairs in the
        // shell), and then on to just after a rebuild.
        let mut w = crate::bench::small_world([10, 10, 6], &[]);
        for _ in 0..1500 {
            w.step().unwrap();
        }
        let r0 = w.rebuilds;
        while w.rebuilds == r0 {
            w.step().unwrap();
        }
        let (watches, rebuilds) = (w.watches, w.rebuilds);
        // The watched pair closest to touching, its i moved onto j by its gap and 0.02 r.
        let gap = |&(i, j): &(usize, usize)| (w.bodies[j].pos - w.bodies[i].pos).norm();
        let (i, j) = w
            .watched_pairs()
            .min_by(|a, b| gap(a).total_cmp(&gap(b)))
            .unwrap();
        let d = w.bodies[j].pos - w.bodies[i].pos;
        let by = d.norm() - 1.98 * w.radius;
        let since = (w.bodies[i].pos + d.normalize() * by - w.pos_at_rebuild[i]).norm();
        assert!(
            2.0 * since < w.params.skin + w.params.watch,
            "moved {since} m"
        );
        w.bodies_mut()[i].pos += d.normalize() * by;
        w.step().unwrap();
        assert_eq!(w.watches, watches + 1);
        assert_eq!(w.rebuilds, rebuilds + 1);
        assert!(missed(&w).is_empty());
    }
}
