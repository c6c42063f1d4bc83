//! The virtual rheometer (`scmflow::rheometer`): closed forms, repeatability, thread-count
//! independence and refused input. Small cells (4 × 4 × 4 FCC cubes, 256 elements) and short
//! strains keep each measurement to seconds; the published map uses the default cell.

use scmflow::rheometer::{self, Cell, FlowCurve};
use scmflow::scenario::Scenario;

fn cell(pressure: Option<f64>) -> Cell {
    Cell {
        cubes: [4, 4, 4],
        strain: 1.0,
        preshear: 1.0,
        pressure,
        ..Cell::default()
    }
}

/// The scenario's material with the paper's model as the base (the built-in default carries
/// the calibrated plastic viscosity; the tests set it where they want it).
fn measure(sets: &[&str], rates: &[f64], cell: &Cell) -> FlowCurve {
    let mut sc = Scenario::builtin("mortar-cone").unwrap();
    sc.apply_set("effects.plastic_viscosity=0").unwrap();
    for s in sets {
        sc.apply_set(s).unwrap();
    }
    rheometer::measure(sc.config(), rates, cell, &mut |_| {}).unwrap()
}

fn tau(c: &FlowCurve, k: usize) -> f64 {
    c.points[k].tau_pa
}

/// Without strength (f_s = 0: no slider, no tensile joint) the material has no cohesion:
/// at 2 1/s its stress is only the packing's friction, below a quarter of the normal stress
/// on the plates (μ ≈ 0.1–0.16 measured), and it grows more than fivefold from 2 to 10 1/s.
/// With f_s = 93 Pa at the same 20 Pa it keeps a plateau more than three times the loose
/// stress and above 10 Pa (measured 16.6 against 2.1 Pa).
#[test]
fn zero_strength_has_no_yield_stress_and_strength_gives_one() {
    let c = cell(Some(20.0));
    let loose = measure(&["material.f_s=0", "material.h=0.1"], &[10.0, 2.0], &c);
    let p = &loose.points[1];
    assert!(p.tau_pa < 0.25 * p.normal_stress_pa, "{:?}", loose.points);
    assert!(tau(&loose, 0) > 5.0 * tau(&loose, 1), "{:?}", loose.points);
    let strong = measure(&["material.f_s=93"], &[10.0, 2.0], &c);
    let q = &strong.points[1];
    assert!(
        q.tau_pa > 10.0 && q.tau_pa > 3.0 * p.tau_pa,
        "{:?}",
        strong.points
    );
    assert!(
        tau(&strong, 1) > 0.3 * tau(&strong, 0),
        "{:?}",
        strong.points
    );
}

/// A cell long enough for the noise tests: 5 × 5 × 5 cubes (500 elements), strain 3.
fn cell_500() -> Cell {
    Cell {
        cubes: [5, 5, 5],
        strain: 3.0,
        preshear: 2.0,
        ..Cell::default()
    }
}

/// The viscous term's stress is of the order of its affine closed form: in an affine flow at
/// the bulk rate the term adds c_v γ̇ (2r)² Σ n_z² (1 − n_x²) / V over the contacts present.
/// The measured addition (η_p = 50 Pa s against none, f_s = 93 Pa, 5 1/s) differs from it
/// both ways: the flow is not affine (less sliding), and the term stiffens the contact
/// network (more contacts, a higher plateau). Measured 0.33 of it at 400–550 Pa and 1.6 at
/// 100 Pa (`docs/rheology.md`); the test asks for 0.2–3.
#[test]
fn viscous_term_adds_stress_of_its_affine_closed_form() {
    let c = cell_500();
    let plain = measure(&["material.f_s=93"], &[5.0], &c);
    let viscous = measure(
        &["material.f_s=93", "effects.plastic_viscosity=50"],
        &[5.0],
        &c,
    );
    let added = tau(&viscous, 0) - tau(&plain, 0);
    let closed = viscous.points[0].tau_affine_viscous_pa;
    assert!(closed > 0.0);
    let ratio = added / closed;
    assert!(
        (0.2..=3.0).contains(&ratio),
        "added {added:.1} Pa against the closed form {closed:.1} Pa (ratio {ratio:.2})"
    );
}

/// Three seeds (three jittered fills) give stresses within 25 % of their mean at each rate
/// (measured: ±10 %).
#[test]
fn repeatable_across_seeds() {
    let c = cell_500();
    let runs: Vec<FlowCurve> = (1..=3)
        .map(|s| {
            measure(
                &[
                    "material.f_s=93",
                    "effects.plastic_viscosity=10",
                    &format!("procedure.seed={s}"),
                ],
                &[5.0],
                &c,
            )
        })
        .collect();
    for k in 0..1 {
        let v: Vec<f64> = runs.iter().map(|r| tau(r, k)).collect();
        let mean = v.iter().sum::<f64>() / 3.0;
        for x in &v {
            assert!((x / mean - 1.0).abs() < 0.25, "rate {k}: {v:?}");
        }
    }
}

/// One and two threads give the same flow curve, bit for bit (wall times aside).
#[test]
fn thread_count_does_not_change_the_flow_curve() {
    let c = cell(None);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut curve = pool.install(|| measure(&["material.f_s=93"], &[10.0], &c));
        curve.wall_s = 0.0;
        for p in &mut curve.points {
            p.wall_s = 0.0;
        }
        serde_json::to_string(&curve).unwrap()
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn bad_rates_and_cells_are_refused_by_name() {
    let c = Cell::default();
    for rates in [vec![], vec![0.0], vec![-1.0], vec![f64::NAN], vec![1e9]] {
        let e = rheometer::check(&rates, &c).unwrap_err().to_string();
        assert!(e.contains("--rates"), "{rates:?}: {e}");
    }
    let bad = Cell {
        cubes: [2, 8, 8],
        ..Cell::default()
    };
    let e = rheometer::check(&[1.0], &bad).unwrap_err().to_string();
    assert!(e.contains("cubes") && e.contains('2'), "{e}");
    let bad = Cell {
        pressure: Some(-3.0),
        ..Cell::default()
    };
    let e = rheometer::check(&[1.0], &bad).unwrap_err().to_string();
    assert!(e.contains("--pressure") && e.contains("-3"), "{e}");
}
