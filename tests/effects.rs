//! The effect library: each candidate, switched on alone, moves the spread of a small pipe cone
//! the way its documentation says (mould adhesion, which this pipe's spread does not resolve,
//! the mould's drag); switched off, the run is the paper's model bit for bit.
//!
//! The spread read here is the pile's bulk spread, not its extent. The extent d1 × d2 of a
//! 210-element pile is set by the few elements that roll furthest: from seed to seed it goes
//! from 156 to 214 mm, and a change of f_s by 1e-8 moves it by up to 44 mm (measured over six
//! seeds, 2026-12-24). The bulk spread is the elements' RMS distance from the axis, averaged
//! over the flow (0.3–1.2 s) and over three seeds (independent realisations). The same change of
//! f_s moves one seed's figure by 2.2 mm RMS (at most 3.4), so the mean of three by ≈ 1.3 mm.
//! Every effect below moves it by 4.6 mm or more on seeds 1–3, and the tests ask 2 mm.

use scmflow::scenario::Scenario;
use scmflow::sim::Simulation;

/// The least move of the bulk spread that a test reads as the effect's [mm].
const MOVE_MM: f64 = 2.0;

/// The bulk spread of the small pipe of `runs.rs` [mm]: the elements' RMS distance from the
/// axis, averaged over the output samples from 0.3 to 1.2 s (the lift ends at 0.15 s, the
/// flow is well developed by 0.3 s), and over seeds 1, 2 and 3.
fn spread(sets: &[&str]) -> f64 {
    const SEEDS: [u64; 3] = [1, 2, 3];
    SEEDS
        .iter()
        .map(|&seed| bulk_spread(sets, seed))
        .sum::<f64>()
        / SEEDS.len() as f64
}

fn bulk_spread(sets: &[&str], seed: u64) -> f64 {
    let mut s = crate::runs::small_pipe();
    s.apply_set("procedure.max_time=1.2").unwrap();
    s.apply_set(&format!("procedure.seed={seed}")).unwrap();
    for kv in sets {
        s.apply_set(kv).unwrap();
    }
    let (mut sum, mut samples) = (0.0, 0);
    Simulation::new(&s)
        .unwrap()
        .run_to_end(|sim| {
            let w = sim.world();
            if w.time >= 0.3 {
                let b = w.bodies();
                let ms = b.iter().map(|b| b.pos.xy().norm_squared()).sum::<f64>() / b.len() as f64;
                sum += 1e3 * ms.sqrt();
                samples += 1;
            }
        })
        .unwrap();
    assert!(samples > 10, "{samples} samples after 0.3 s");
    sum / samples as f64
}

fn base() -> f64 {
    static B: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
    *B.get_or_init(|| spread(&[]))
}

#[test]
fn effects_off_are_the_papers_model_bit_for_bit() {
    let a = spread(&[
        "effects.rolling_resistance=0",
        "effects.plate_slip=0",
        "effects.mould_adhesion=0",
        "effects.thixotropy_buildup=0",
        "effects.surface_tension=0",
        "effects.plastic_viscosity=0",
    ]);
    assert_eq!(a.to_bits(), base().to_bits());
}

#[test]
fn rolling_resistance_narrows_the_spread() {
    let s = spread(&["effects.rolling_resistance=0.3"]);
    assert!(s < base() - MOVE_MM, "{s} vs {}", base());
}

#[test]
fn plate_slip_widens_the_spread() {
    let s = spread(&["effects.plate_slip=0.8"]);
    assert!(s > base() + MOVE_MM, "{s} vs {}", base());
}

/// The downward pull of the mortar on the mould while it is lifted, integrated over the
/// release [N·s] (the small pipe, lifted at 0.1 m/s, run to 0.6 s).
fn mould_drag(sets: &[&str]) -> f64 {
    let mut s = crate::runs::small_pipe();
    for kv in ["procedure.max_time=0.6", "procedure.lift_speed=0.1"]
        .iter()
        .chain(sets)
    {
        s.apply_set(kv).unwrap();
    }
    let mut sim = Simulation::new(&s).unwrap();
    while !sim.phase().is_final() {
        sim.advance_to(sim.time() + 0.05).unwrap();
    }
    let mould = sim.wall_names().iter().position(|n| n == "mould").unwrap();
    let releasing: Vec<_> = sim
        .samples()
        .windows(2)
        .filter(|w| w[1].phase == scmflow::sim::Phase::Releasing)
        .map(|w| -w[1].wall_loads[mould][2] * (w[1].t - w[0].t))
        .collect();
    assert!(
        releasing.len() > 10,
        "{} samples in the release",
        releasing.len()
    );
    releasing.iter().sum()
}

/// Mould adhesion holds the mortar to the mould while it is lifted: the mould drags on it
/// harder (measured ×2.2 at a = 5, the same within 2 % for three filling seeds). The final
/// spread of this 210-element pipe does not resolve the effect: it scatters by ±10 mm with the
/// filling seed, and its mean over six seeds moved by 0.4 mm at a = 5 (163.4 against
/// 163.8 mm). An earlier form of this test asked for a spread 3 mm narrower, and passed on one
/// seed's chance until a change of the loads' summation order (2026-12-24) moved it.
#[test]
fn mould_adhesion_drags_the_mortar_while_the_mould_is_lifted() {
    for seed in ["procedure.seed=1", "procedure.seed=2"] {
        let held = mould_drag(&["effects.mould_adhesion=5", seed]);
        let free = mould_drag(&[seed]);
        assert!(
            free > 0.0 && held > 1.5 * free,
            "{seed}: {held} against {free} N s"
        );
    }
}

#[test]
fn thixotropic_build_up_during_rest_narrows_the_spread() {
    let b = spread(&["procedure.rest_time=0.2"]);
    let s = spread(&["procedure.rest_time=0.2", "effects.thixotropy_buildup=10"]);
    assert!(s < b - MOVE_MM, "{s} vs {b}");
}

#[test]
fn surface_tension_narrows_the_spread() {
    let s = spread(&["effects.surface_tension=0.5"]);
    assert!(s < base() - MOVE_MM, "{s} vs {}", base());
}

#[test]
fn plastic_viscosity_narrows_the_spread() {
    let s = spread(&["effects.plastic_viscosity=10"]);
    assert!(s < base() - MOVE_MM, "{s} vs {}", base());
}

#[test]
fn a_slower_lift_narrows_the_spread() {
    let s = spread(&["procedure.lift_speed=0.05"]);
    assert!(s < base() - MOVE_MM, "{s} vs {}", base());
}

#[test]
fn effect_values_out_of_range_are_refused_with_the_field() {
    let mut s = Scenario::builtin("pipe-3").unwrap();
    let e = s
        .apply_set("effects.plastic_viscosity=-2")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("effects.plastic_viscosity") && e.contains("-2"),
        "{e}"
    );
    let e = s
        .apply_set("effects.plastic_viscosity=nan")
        .unwrap_err()
        .to_string();
    assert!(e.contains("effects.plastic_viscosity"), "{e}");
    let e = s
        .apply_set("effects.plate_slip=1.5")
        .unwrap_err()
        .to_string();
    assert!(e.contains("effects.plate_slip") && e.contains("1.5"), "{e}");
    let e = s
        .apply_set("effects.rolling_resistance=-1")
        .unwrap_err()
        .to_string();
    assert!(e.contains("effects.rolling_resistance"), "{e}");
    let e = s.apply_set("effects.viscosity=3").unwrap_err().to_string();
    assert!(e.contains("viscosity"), "{e}");
}

#[test]
fn every_effect_names_a_settable_parameter() {
    for c in scmflow::effects::EFFECTS {
        let mut s = Scenario::builtin("pipe-3").unwrap();
        s.apply_set(&format!("{}={:?}", c.path, c.range[1]))
            .unwrap_or_else(|e| panic!("{}: {e}", c.name));
        assert!(c.range[0] <= c.off && c.off <= c.range[1], "{}", c.name);
        // The hooks read the value through its key: what was set is what they see.
        if !c.key().is_empty() {
            assert_eq!(s.config().effects.value(c.key()), c.range[1], "{}", c.name);
            if c.pair.is_some() {
                // A contact term reads it from the material the world runs with.
                let m = s.config().material_params();
                assert_eq!(m.effect(c.key()), c.range[1], "{}", c.name);
            }
        } else {
            assert!(
                c.pair.is_none() && c.wall.is_none() && c.strength.is_none(),
                "{}",
                c.name
            );
        }
    }
}
