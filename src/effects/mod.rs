//! The effect library: candidate unmodelled effects for the sim-to-real gap diagnosis, each a
//! model option that is off in the base model (the paper's), documented in its own file with
//! its physics, parameter, unit, expected direction and reference.
//!
//! | effect | parameter (scenario path) | unit | file |
//! |---|---|---|---|
//! | rolling resistance | `effects.rolling_resistance` | - | [`rolling`] |
//! | wall and plate slip | `effects.plate_slip` | - | [`plate_slip`] |
//! | mould adhesion while lifting | `effects.mould_adhesion` | - | [`mould_adhesion`] |
//! | surface tension at the free edge | `effects.surface_tension` | N/m | [`surface_tension`] |
//! | plastic viscosity (Bingham η_p) | `effects.plastic_viscosity` | Pa·s | [`plastic_viscosity`] |
//! | thixotropic build-up during rest, breakdown by flow | `effects.thixotropy_buildup` | 1/s | [`thixotropy`] |
//! | finite lift speed | `procedure.lift_speed` | m/s | [`lift_speed`] |
//! | element size (numerical) | `material.radius` | m | [`numerical`] |
//! | stiffness reading (numerical) | `model.stiffness` | - | [`numerical`] |
//! | symmetry (numerical) | `apparatus.symmetry` | - | [`numerical`] |
//!
//! [`EFFECTS`] lists them; the diagnosis's grids over them are `crate::gap::catalogue`. Each has a direction test in
//! `tests/effects.rs`: switched on alone, it moves the spread the way its file says.

/// How a candidate is expected to move the spread when its parameter grows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Larger parameter → larger spread.
    Wider,
    /// Larger parameter → smaller spread.
    Narrower,
    /// Either way, depending on the test (numerical effects).
    Either,
}

/// One effect of the library: its parameter and what it is expected to do.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Effect {
    /// Short name used by `--candidates`.
    pub name: &'static str,
    /// Scenario path of its parameter.
    pub path: &'static str,
    /// Unit of the parameter.
    pub unit: &'static str,
    /// Value meaning "off" (the base model).
    pub off: f64,
    /// Range the parameter may take.
    pub range: [f64; 2],
    /// Physical (true) or numerical (false).
    pub physical: bool,
    /// For a parameter that is a fraction of each test's own procedure value (the lift
    /// speed: 1 = as the lab lifts, which is then "off"): that value. The scenario gets
    /// `fraction × relative_to(test)` ([`Effect::value_for`]). None: the parameter is
    /// the scenario value itself.
    #[serde(skip)]
    pub relative_to: Option<fn(&crate::scenario::ScenarioConfig) -> f64>,
    /// Expected direction on the spread.
    pub direction: Direction,
    /// One line.
    pub summary: &'static str,
    /// Its contact sub-model, for an effect on element–element contacts: the pair pass adds
    /// it to every holding contact while the effect is on (`crate::model::law::terms`).
    #[serde(skip)]
    pub pair: Option<&'static crate::model::law::terms::PairTerm>,
    /// Its wall modifier, for an effect on the walls' strength: the apparatus applies it
    /// while the effect is on (`crate::apparatus::WallModifier`).
    #[serde(skip)]
    pub wall: Option<&'static crate::apparatus::WallModifier>,
    /// Its procedure hook, for an effect that changes the material's strength over the test:
    /// the simulation applies it at release and at every metrics sample while the effect is
    /// on ([`StrengthHook`]).
    #[serde(skip)]
    pub strength: Option<&'static StrengthHook>,
}

/// A procedure hook that scales the material's f_s over the test (thixotropy): a factor at
/// release, then how it changes as the flow front travels. Several multiply.
#[derive(Clone, Copy, Debug)]
pub struct StrengthHook {
    /// The factor on f_s at release for the effect's value `v` in scenario `cfg` (1: none).
    pub at_release: fn(v: f64, cfg: &crate::scenario::ScenarioConfig) -> f64,
    /// The factor after the front travelled `dr` \[m\] since the last sample, from `factor`.
    pub as_front_travels: fn(factor: f64, dr: f64, cfg: &crate::scenario::ScenarioConfig) -> f64,
}

impl Effect {
    /// The parameter's key under the scenario's `[effects]` table (its path without
    /// `effects.`: `thixotropy_buildup` for thixotropy); empty for an effect whose parameter
    /// lives elsewhere (the lift speed, the element size).
    pub fn key(&self) -> &'static str {
        self.path.strip_prefix("effects.").unwrap_or("")
    }

    /// The scenario value of the parameter for a test of configuration `test` at grid value
    /// `v`: `v` itself, or `v` × the test's own value for a relative candidate.
    pub fn value_for(&self, test: &crate::scenario::ScenarioConfig, v: f64) -> f64 {
        self.relative_to.map_or(v, |own| v * own(test))
    }
}

/// The registration of the effect files: `file::ENTRY` declares the module `file` and puts its
/// entry in [`EFFECTS`], in this order (physical first).
macro_rules! library {
    ($($(#[$doc:meta])* $file:ident :: $entry:ident),* $(,)?) => {
        $($(#[$doc])* pub mod $file;)*
        /// Every effect, physical first: one line each in the registration below. The gap
        /// diagnosis's grids over them are `crate::gap::catalogue::CANDIDATES`.
        pub const EFFECTS: &[&Effect] = &[$(&$file::$entry),*];
    };
}

library! {
    rolling::EFFECT,
    plate_slip::EFFECT,
    mould_adhesion::EFFECT,
    surface_tension::EFFECT,
    thixotropy::EFFECT,
    plastic_viscosity::EFFECT,
    lift_speed::EFFECT,
    numerical::ELEMENT_SIZE,
}

/// The effects that are on and bring the hook `hook` picks (`|e| e.pair`, `|e| e.wall`,
/// `|e| e.strength`), in registration order: each with its index in [`EFFECTS`], the hook and
/// its value, read by `value` from the effect's key ([`Effect::key`]). An effect whose value
/// is its off value is left out: the one test of "on" for every kind of hook.
pub fn on<H: 'static>(
    hook: fn(&Effect) -> Option<&'static H>,
    value: impl Fn(&str) -> f64,
) -> impl Iterator<Item = (usize, &'static H, f64)> {
    EFFECTS.iter().enumerate().filter_map(move |(k, e)| {
        let h = hook(e)?;
        let v = value(e.key());
        (v != e.off).then_some((k, h, v))
    })
}

/// An effect by name.
pub fn effect(name: &str) -> Option<&'static Effect> {
    EFFECTS.iter().copied().find(|c| c.name == name)
}
