//! The contact law and the integrator against closed forms.

use scmflow::math::{Real, Vector};
use scmflow::model::{Aabb, MaterialParams, Shape, StabilityLimits, Wall, World, WorldParams};

/// A bare world: paper material (with the given f_s and h), no gravity, a large domain, at
/// dt = 0.05·√(m/k_n).
fn world(f_s: Real, h: Real, walls: Vec<Wall>) -> World {
    world_dt(f_s, h, walls, 0.05)
}

fn world_dt(f_s: Real, h: Real, walls: Vec<Wall>, safety: Real) -> World {
    let mut material = MaterialParams::paper();
    material.f_s = f_s;
    material.h = h;
    let dt = scmflow::model::auto_dt(&material, safety);
    let params = WorldParams {
        material,
        gravity: Vector::zeros(),
        dt,
        skin: 0.3 * 0.0025,
        watch: 0.4 * 0.0025,
        limits: StabilityLimits::default(),
        domain: Aabb {
            min: Vector::repeat(-1.0),
            max: Vector::repeat(1.0),
        },
        periodic: false,
    };
    World::new(params, walls).unwrap()
}

fn plate() -> Wall {
    Wall::new(
        "plate",
        Shape::HalfSpace {
            point: Vector::zeros(),
            normal: Vector::z(),
        },
    )
}

fn by_id(w: &World, id: u32) -> scmflow::model::Body {
    let k = w.ids().iter().position(|&x| x == id).unwrap();
    w.bodies()[k]
}

fn restitution(zeta: Real) -> Real {
    (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp()
}

/// Rebound ratio of a head-on impact at 0.05 m/s, at dt = safety·√(m/k_n): two equal elements
/// (`pair`) or one element against a plate.
fn rebound(h: Real, pair: bool, safety: Real) -> Real {
    let walls = if pair { vec![] } else { vec![plate()] };
    let mut w = world_dt(0.0, h, walls, safety);
    let v0 = 0.05;
    if pair {
        w.add_elements(&[
            Vector::new(-0.0026, 0.0, 0.0),
            Vector::new(0.0026, 0.0, 0.0),
        ]);
        w.bodies_mut()[0].vel.x = v0;
        w.bodies_mut()[1].vel.x = -v0;
    } else {
        w.add_elements(&[Vector::new(0.0, 0.0, 0.0026)]);
        w.bodies_mut()[0].vel.z = -v0;
    }
    let steps = (0.03 / w.dt()) as usize;
    for _ in 0..steps {
        w.step().unwrap();
    }
    if pair {
        (by_id(&w, 1).vel.x - by_id(&w, 0).vel.x) / (2.0 * v0)
    } else {
        w.bodies()[0].vel.z / v0
    }
}

/// Head-on impact with a linear spring–dashpot: the coefficient of restitution is
/// e = exp(−πζ/√(1−ζ²)), with ζ = c_n / (2√(k_n m*)): ζ = √2·h for two equal elements (reduced
/// mass m/2), ζ = h against a wall (infinite mass). f_s = 0, so the joint carries no tension and
/// the contact ends when the overlap returns to zero, as the closed form assumes.
///
/// The dashpots see velocity Verlet's half-step velocity, an O(dt) error. Checked: at
/// dt = 0.005√(m/k) the rebound is within 3 % of e, and the Richardson extrapolation
/// 2 e(dt/2) − e(dt) from 0.01 and 0.005 is within 1 % — first-order convergence to the
/// closed form.
#[test]
fn impact_restitution_converges_to_closed_form() {
    for (h, pair) in [
        (0.05, true),
        (0.2, true),
        (0.4, true),
        (0.1, false),
        (0.5, false),
        (0.8, false),
    ] {
        let zeta = if pair { 2f64.sqrt() * h } else { h };
        let expect = restitution(zeta);
        let e1 = rebound(h, pair, 0.01);
        let e2 = rebound(h, pair, 0.005);
        let extrapolated = 2.0 * e2 - e1;
        assert!(
            (e2 / expect - 1.0).abs() < 0.03,
            "h = {h}, pair {pair}: e = {e2}, closed form {expect}"
        );
        assert!(
            (extrapolated / expect - 1.0).abs() < 0.01,
            "h = {h}, pair {pair}: extrapolated {extrapolated}, closed form {expect} (e1 {e1}, e2 {e2})"
        );
    }
}

/// Quasi-static pull: element B hangs from element A, which is held by a ceiling with a strong
/// joint (wall f_s override). Gravity is ramped slowly; the A–B joint parts when B's weight
/// reaches A_m·f_n = 2·A_m·f_s (eq. 6, 8). Tolerance 1 %. Then gravity is reversed: B flies
/// back, touches A and the two join again; a downward load of half the strength then leaves
/// them joined.
#[test]
fn tensile_joint_breaks_at_strength_and_rejoins() {
    let f_s = 10.0;
    let mut ceiling = Wall::new(
        "ceiling",
        Shape::HalfSpace {
            point: Vector::new(0.0, 0.0, 0.1),
            normal: -Vector::z(),
        },
    );
    ceiling.f_s = Some(1.0e4);
    let mut w = world(f_s, 0.5, vec![ceiling]);
    let r = 0.0025;
    // A just touching the ceiling, B just touching A (tiny overlaps so both joints form).
    w.add_elements(&[
        Vector::new(0.0, 0.0, 0.1 - r + 1e-8),
        Vector::new(0.0, 0.0, 0.1 - 3.0 * r + 2e-8),
    ]);
    let m = w.element_mass();
    let cap = 2.0 * MaterialParams::paper().contact_area() * f_s;
    let g_break = cap / m;
    let ramp = 2.0 * g_break; // [m/s² per s]: reaches the strength after 0.5 s
    let mut parted_at = None;
    for _ in 0..200_000 {
        let g = ramp * w.time;
        w.set_gravity(Vector::new(0.0, 0.0, -g));
        w.step().unwrap();
        let (a, b) = (by_id(&w, 0), by_id(&w, 1));
        if (a.pos - b.pos).norm() > 2.0 * r + 1e-6 {
            parted_at = Some(g);
            break;
        }
    }
    let g = parted_at.expect("the joint never parted");
    let f = m * g;
    assert!(
        (f / cap - 1.0).abs() < 0.01,
        "parted at {f} N, strength {cap} N"
    );
    // Reverse: B is thrown back up against A and joins again.
    w.set_gravity(Vector::new(0.0, 0.0, 0.5 * g_break));
    for _ in 0..40_000 {
        w.step().unwrap();
    }
    assert_eq!(w.contact_count(), 1, "B did not re-join A on touch");
    // Half the strength downwards: the new joint holds.
    w.set_gravity(Vector::new(0.0, 0.0, -0.5 * g_break));
    for _ in 0..40_000 {
        w.step().unwrap();
    }
    assert_eq!(
        w.contact_count(),
        1,
        "the re-formed joint did not hold half its strength"
    );
    let (a, b) = (by_id(&w, 0), by_id(&w, 1));
    assert!((a.pos - b.pos).norm() < 2.0 * r + 1e-6);
}

/// h = 0 and f_s = 0: frictionless elastic collisions of a cloud of elements conserve the total
/// energy (kinetic; the springs store nothing once all contacts have ended). Velocity Verlet
/// with linear springs: stated drift below 0.5 % over 400 collisions' worth of steps.
#[test]
fn elastic_collisions_conserve_energy() {
    let mut w = world(0.0, 0.0, vec![]);
    let mut rng = scmflow::apparatus::Rng::new(3);
    let mut pts = Vec::new();
    for i in 0..4 {
        for j in 0..4 {
            for k in 0..4 {
                pts.push(Vector::new(i as Real, j as Real, k as Real) * 0.0055);
            }
        }
    }
    w.add_elements(&pts);
    for b in w.bodies_mut() {
        b.vel = Vector::new(
            rng.uniform() - 0.5,
            rng.uniform() - 0.5,
            rng.uniform() - 0.5,
        ) * 0.1;
    }
    let ke = |w: &World| -> Real {
        w.bodies()
            .iter()
            .map(|b| 0.5 * w.element_mass() * b.vel.norm_squared())
            .sum()
    };
    let e0 = ke(&w);
    for _ in 0..30_000 {
        w.step().unwrap();
    }
    // Let every contact end: the cloud is expanding.
    let mut k = 0;
    while w.contact_count() > 0 && k < 100_000 {
        w.step().unwrap();
        k += 1;
    }
    assert_eq!(w.contact_count(), 0);
    let e1 = ke(&w);
    assert!(((e1 - e0) / e0).abs() < 0.005, "energy {e0} -> {e1}");
}

/// An element resting on a plate carries its weight on the normal spring: the overlap is
/// m·g / k_n. Tolerance 0.5 % after the oscillation has decayed (h = 0.5).
#[test]
fn resting_overlap_is_weight_over_stiffness() {
    let mut w = world(10.0, 0.5, vec![plate()]);
    w.set_gravity(Vector::new(0.0, 0.0, -9.81));
    w.add_elements(&[Vector::new(0.0, 0.0, 0.0025)]);
    for _ in 0..20_000 {
        w.step().unwrap();
    }
    let overlap = 0.0025 - w.bodies()[0].pos.z;
    let expect = w.element_mass() * 9.81 / w.contact_params().k_n;
    assert!(
        (overlap / expect - 1.0).abs() < 0.005,
        "{overlap} vs {expect}"
    );
    assert!((w.max_overlap_ratio - 0.0).abs() < 1.0, "reported");
}

/// A tangential load makes a sphere roll: on a plate tilted by sinθ = 0.05 (gravity tilted), a
/// sphere that rolls without slipping accelerates at a = (5/7) g sinθ and spins at ω = v/r.
/// The friction needed, (2/7) m g sinθ, is below the slider cap A_m f_s. Tolerance 2 %.
#[test]
fn shear_force_makes_an_element_roll() {
    let mut w = world(10.0, 0.5, vec![plate()]);
    let (g, s): (Real, Real) = (9.81, 0.05);
    let c = (1.0 - s * s).sqrt();
    w.set_gravity(Vector::new(g * s, 0.0, -g * c));
    w.add_elements(&[Vector::new(0.0, 0.0, 0.0025)]);
    for _ in 0..4_000 {
        w.step().unwrap();
    }
    let t0 = w.time;
    let v0 = w.bodies()[0].vel.x;
    for _ in 0..20_000 {
        w.step().unwrap();
    }
    let b = w.bodies()[0];
    let a = (b.vel.x - v0) / (w.time - t0);
    let expect = 5.0 / 7.0 * g * s;
    assert!(
        (a / expect - 1.0).abs() < 0.02,
        "a = {a}, closed form {expect}"
    );
    assert!(
        (b.omega.y * 0.0025 / b.vel.x - 1.0).abs() < 0.02,
        "not rolling: ω = {:?}, v = {:?}",
        b.omega,
        b.vel
    );
}

/// The slider (eq. 7), in both readings of where the dashpot sits: a contact sheared steadily
/// carries at most A_m·f_s on its spring (dashpot parallel: the total is cap + c_s v), or in
/// total (dashpot inside the cap). Tolerance 1e-9 relative.
#[test]
fn shear_force_caps_at_strength() {
    use scmflow::model::law::shear_force;
    for inside in [false, true] {
        let mut p = MaterialParams::paper().contact(10.0, 0.5);
        p.dashpot_inside_cap = inside;
        let v = Vector::new(0.01, 0.0, 0.0);
        let mut s = Vector::zeros();
        let mut peak: Real = 0.0;
        let mut peak_spring: Real = 0.0;
        for _ in 0..100_000 {
            let f = shear_force(&p, &Vector::z(), &v, &v, &mut s, 1e-5, p.shear_cap);
            peak = peak.max(f.norm());
            peak_spring = peak_spring.max(p.k_s * s.norm());
        }
        if inside {
            assert!(
                (peak / p.shear_cap - 1.0).abs() < 1e-9,
                "total {peak} vs cap {}",
                p.shear_cap
            );
        } else {
            assert!(
                (peak_spring / p.shear_cap - 1.0).abs() < 1e-9,
                "spring {peak_spring} vs cap {}",
                p.shear_cap
            );
            assert!((peak - (p.shear_cap + p.c_s * 0.01)).abs() < 1e-9 * peak);
        }
    }
}

/// Contact history survives a neighbour-list rebuild and the spatial reorder that comes with it:
/// the same joined pairs, by stable id, with the same shear-spring history (bit for bit, the sign
/// following the pair's orientation).
#[test]
fn contact_history_survives_rebuild_and_reorder() {
    let mut w = world(100.0, 0.5, vec![plate()]);
    w.set_gravity(Vector::new(2.0, 1.0, -9.81));
    let mut pts = Vec::new();
    for i in 0..6 {
        for j in 0..6 {
            for k in 0..4 {
                pts.push(Vector::new(
                    i as Real * 0.005,
                    j as Real * 0.005,
                    0.0025 + k as Real * 0.005,
                ));
            }
        }
    }
    // Reverse the order so the first rebuild's reorder really permutes the elements.
    pts.reverse();
    w.add_elements(&pts);
    for _ in 0..10_000 {
        w.step().unwrap();
    }
    let before = w.joined_contacts();
    assert!(before.len() > 100, "too few contacts: {}", before.len());
    assert!(
        before.iter().any(|c| c.2.norm() > 0.0),
        "no shear history to carry"
    );
    w.rebuild_now();
    let after = w.joined_contacts();
    assert_eq!(before, after);
}

/// Surface tension (`effects::surface_tension`): two lone touching elements (one neighbour
/// each, surface weight 5/6) attract with γ·2r·5/6 and settle where the normal spring carries
/// it: overlap = γ·2r·(5/6) / k_n (±0.5 %), with their total momentum zero throughout.
#[test]
fn surface_tension_pulls_a_lone_pair_to_the_closed_form_overlap() {
    let gamma = 0.2;
    let mut material = MaterialParams::paper();
    material.f_s = 100.0;
    material.h = 0.5;
    material.surface_tension = gamma;
    let params = WorldParams {
        dt: scmflow::model::auto_dt(&material, 0.05),
        material,
        gravity: Vector::zeros(),
        skin: 0.3 * 0.0025,
        watch: 0.4 * 0.0025,
        limits: StabilityLimits::default(),
        domain: Aabb {
            min: Vector::repeat(-1.0),
            max: Vector::repeat(1.0),
        },
        periodic: false,
    };
    let mut w = World::new(params, vec![]).unwrap();
    // Just touching: the pull closes them from zero overlap (the spring never goes into tension).
    w.add_elements(&[Vector::zeros(), Vector::new(0.005 - 1e-9, 0.0, 0.0)]);
    for _ in 0..20_000 {
        w.step().unwrap();
        let p: Vector = w.bodies().iter().map(|b| b.vel).sum();
        assert!(p.norm() < 1e-12, "momentum {p:?}");
    }
    let d = (w.bodies()[1].pos - w.bodies()[0].pos).norm();
    let overlap = 0.005 - d;
    let expect = gamma * 0.005 * (5.0 / 6.0) / w.contact_params().k_n;
    assert!(
        (overlap / expect - 1.0).abs() < 0.005,
        "{overlap} vs {expect}"
    );
}

/// Periodic x and y (the rheometer's cell): two elements that overlap only through the
/// boundary push each other apart across it, with the force of the same overlap inside the
/// box (nearest image), and a wrap-around in y holds too.
#[test]
fn periodic_boundaries_act_through_the_nearest_image() {
    let material = MaterialParams::paper();
    let r = material.radius;
    let l = 0.05;
    let params = |max: Vector| WorldParams {
        dt: scmflow::model::auto_dt(&material, 0.1),
        material: material.clone(),
        gravity: Vector::zeros(),
        skin: 0.3 * r,
        watch: 0.4 * r,
        limits: StabilityLimits::default(),
        domain: Aabb {
            min: Vector::zeros(),
            max,
        },
        periodic: true,
    };
    let world_with = |a: Vector, b: Vector| {
        let mut w = World::new(params(Vector::new(l, l, l)), vec![]).unwrap();
        w.add_elements(&[a, b]);
        w.step().unwrap();
        w
    };
    let overlap = 1e-4;
    let gap = 2.0 * r - overlap;
    // Across the x boundary: centres at 0.2 gap and l − 0.8 gap.
    let w = world_with(
        Vector::new(0.2 * gap, 0.02, 0.02),
        Vector::new(l - 0.8 * gap, 0.02, 0.02),
    );
    // The same pair inside the box.
    let inside = world_with(
        Vector::new(0.02 + gap, 0.02, 0.02),
        Vector::new(0.02, 0.02, 0.02),
    );
    let f_in = inside
        .loads()
        .iter()
        .map(|l| l.force.x.abs())
        .fold(0.0, f64::max);
    assert!(f_in > 0.0);
    for (b, ld) in w.bodies().iter().zip(w.loads()) {
        // The element near x = 0 is pushed toward +x, the one near x = l toward −x.
        let expect = if b.pos.x < 0.5 * l { 1.0 } else { -1.0 };
        assert!(ld.force.x * expect > 0.0, "{:?}", w.loads());
        assert!((ld.force.x.abs() / f_in - 1.0).abs() < 1e-9);
    }
    // Across the y boundary.
    let w = world_with(
        Vector::new(0.02, 0.3 * gap, 0.02),
        Vector::new(0.02, l - 0.7 * gap, 0.02),
    );
    assert!(w.loads().iter().all(|ld| ld.force.y.abs() > 0.5 * f_in));
    // A periodic box shorter than three neighbour cells is refused.
    let e = World::new(params(Vector::new(0.01, l, l)), vec![])
        .unwrap_err()
        .to_string();
    assert!(e.contains("periodic") && e.contains("x"), "{e}");
}

/// The neighbour search finds exactly the pairs of a brute-force O(n²) search: every pair
/// whose centres are closer than the cut-off 2r + skin, each once, and as watched pairs every
/// pair between the cut-off and the cut-off plus the watched shell, in clouds that are dense in
/// one place and sparse in another (runs of empty cells, elements at the grid's edges), after
/// elements have moved and the list was rebuilt again; in clouds wider than tall (the elements
/// ordered along y) and taller than wide (along z).
#[test]
fn neighbour_list_equals_brute_force() {
    use scmflow::apparatus::filling::Rng;
    let r = 0.0025;
    for seed in 1..=4u64 {
        let mut w = world(10.0, 0.5, vec![]);
        let cut = 2.0 * r + w.params().skin;
        let reach = cut + w.params().watch;
        assert!(reach > cut);
        let mut rng = Rng::new(seed);
        let mut pts = Vec::new();
        let tall = seed % 2 == 0;
        let height = if tall { 2.0 } else { 0.5 };
        // A dense core and a sparse halo, 1,500 elements.
        for k in 0..1500 {
            let size = if k < 1000 { 0.04 } else { 0.3 };
            pts.push(Vector::new(
                size * (rng.uniform() - 0.5),
                size * (rng.uniform() - 0.5),
                height * size * rng.uniform(),
            ));
        }
        w.add_elements(&pts);
        for round in 0..2 {
            w.rebuild_now();
            let b = w.bodies();
            // Ordered by cells along the longer of y and z: its cell never steps back.
            let along = |p: &Vector| if tall { p.z } else { p.y };
            let lo = b
                .iter()
                .map(|b| along(&b.pos))
                .fold(f64::INFINITY, f64::min);
            let cells: Vec<i64> = b
                .iter()
                .map(|b| ((along(&b.pos) - lo) / reach).floor() as i64)
                .collect();
            assert!(
                cells.windows(2).all(|c| c[0] <= c[1]),
                "seed {seed}, round {round}: not ordered along {}",
                if tall { "z" } else { "y" }
            );
            let (mut brute, mut brute_watched) = (Vec::new(), Vec::new());
            for i in 0..b.len() {
                for j in i + 1..b.len() {
                    let d = (b[j].pos - b[i].pos).norm();
                    if d < cut {
                        brute.push((i, j));
                    } else if d < reach {
                        brute_watched.push((i, j));
                    }
                }
            }
            let mut found: Vec<(usize, usize)> = w.candidate_pairs().collect();
            found.sort_unstable();
            assert_eq!(found, brute, "seed {seed}, round {round}");
            let mut watched: Vec<(usize, usize)> = w.watched_pairs().collect();
            watched.sort_unstable();
            assert!(!watched.is_empty());
            assert_eq!(
                watched, brute_watched,
                "seed {seed}, round {round}: watched"
            );
            // Move every element a little before the next rebuild.
            for body in w.bodies_mut() {
                body.pos.x += 0.004 * (rng.uniform() - 0.5);
                body.pos.z += 0.004 * (rng.uniform() - 0.5);
            }
        }
    }
}
