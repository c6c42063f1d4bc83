//! The scenario's `*Config` structs (what serde reads; every field with its unit) and their
//! validation: ranges ([`ParamError`]) and relations between values ([`ConfigError`]).

use crate::math::Real;
use crate::model::params::ParamError;
use crate::model::{MaterialParams, ShearDashpot, StiffnessReading};
use serde::{Deserialize, Serialize};

/// Material of the elements (paper eqs. 1–9).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaterialConfig {
    /// Element radius r_m \[m\] (paper: 2.5 mm).
    pub radius: Real,
    /// Element density \[kg/m³\] (paper: 3670, so that the packed bulk matches mortar).
    pub density: Real,
    /// Elastic modulus E_m \[Pa\] (paper: 10 kPa).
    pub elastic_modulus: Real,
    /// Poisson's ratio ν_m \[-\] (paper: 0.5).
    pub poisson_ratio: Real,
    /// Shear strength f_s \[Pa\] (paper: 10 Pa).
    pub f_s: Real,
    /// Damping coefficient h \[-\] in [0, 1) (paper: 0.5).
    pub h: Real,
    /// Porosity of the packed elements \[-\] (paper's "void ratio" 0.3424).
    pub void_ratio: Real,
}

impl Default for MaterialConfig {
    fn default() -> Self {
        let p = MaterialParams::paper();
        Self {
            radius: p.radius,
            density: p.density,
            elastic_modulus: p.elastic_modulus,
            poisson_ratio: p.poisson_ratio,
            f_s: p.f_s,
            h: p.h,
            void_ratio: 0.3424,
        }
    }
}

/// Readings of the paper's ambiguities (DESIGN §3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ModelConfig {
    /// Reading of eq. (1): `literal` | `mm` | `bar` | `area` (default `mm`).
    pub stiffness: StiffnessReading,
    /// Shear dashpot `inside_cap` (default) or `parallel` to the slider.
    pub shear_dashpot: ShearDashpot,
    /// Whether the normal dashpot counts in the tensile test (default false: eq. 6 tests the spring).
    pub tensile_dashpot: bool,
}

/// Numerical settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NumericsConfig {
    /// Time step \[s\]; absent = automatic, `dt_safety · √(m_m/k_n)`.
    pub dt: Option<Real>,
    /// Safety factor of the automatic time step \[-\] (default 0.1).
    pub dt_safety: Real,
    /// Verlet skin as a fraction of the element radius \[-\] (default 0.3, i.e. 0.75 mm).
    pub skin_ratio: Real,
    /// The watched shell beyond the skin, as a fraction of the element radius \[-\] (default
    /// 0.4, i.e. 1 mm): the pairs that far apart at a rebuild are watched, and the list is
    /// rebuilt when one of them or an element and a wall may touch, rather than as soon as
    /// any element has moved half the skin (fewer rebuilds, no contact missed). 0 keeps the
    /// half-skin rule; a periodic world (the rheometer's shear cell) always keeps it.
    pub watch_ratio: Real,
    /// A run stops when an overlap exceeds this fraction of r \[-\] (default 0.5).
    pub max_overlap_ratio: Real,
    /// A run stops when an element exceeds this speed \[m/s\] (default 20).
    pub max_speed: Real,
    /// Gravitational acceleration \[m/s²\] (default 9.81).
    pub gravity: Real,
    /// Largest model accepted, in elements; absent = what a quarter of this machine's memory
    /// holds (`crate::scenario::default_max_elements`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_elements: Option<u64>,
    /// Largest number of DEM steps of one run; absent = 10⁹.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<u64>,
}

impl Default for NumericsConfig {
    fn default() -> Self {
        Self {
            dt: None,
            dt_safety: 0.1,
            skin_ratio: 0.3,
            watch_ratio: 0.4,
            max_overlap_ratio: 0.5,
            max_speed: 20.0,
            gravity: crate::units::STANDARD_GRAVITY,
            max_elements: None,
            max_steps: None,
        }
    }
}

/// Full or quarter-symmetry model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Symmetry {
    /// The whole apparatus.
    Full,
    /// One quarter with two symmetry planes x = 0 and y = 0 (the paper's choice).
    #[default]
    Quarter,
}

/// The test set-up.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ApparatusConfig {
    /// A mould on a plate, filled and lifted: the JIS mortar flow cone, or a pipe cone when both
    /// diameters are equal.
    Cone(ConeConfig),
    /// The Okamura mortar V-funnel with a bottom gate.
    Funnel(FunnelConfig),
    /// A free block of elements on a plate (the peer benchmark's column collapse).
    Block(BlockConfig),
}

/// A frustum (or cylinder) mould on a plate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConeConfig {
    /// Inner diameter at the bottom \[m\] (JIS flow cone: 0.100).
    pub bottom_diameter: Real,
    /// Inner diameter at the top \[m\] (JIS flow cone: 0.070; a pipe: equal to the bottom).
    pub top_diameter: Real,
    /// Height \[m\] (JIS flow cone: 0.060).
    pub height: Real,
    /// `full` or `quarter` (default quarter, the paper's choice).
    #[serde(default)]
    pub symmetry: Symmetry,
    /// Side of the square base plate \[m\] (default 1.2).
    #[serde(default = "default_plate")]
    pub plate_size: Real,
    /// Shear strength against the plate \[Pa\]; absent = the material's f_s.
    #[serde(default)]
    pub plate_f_s: Option<Real>,
    /// Damping coefficient against the plate \[-\]; absent = the material's h.
    #[serde(default)]
    pub plate_h: Option<Real>,
    /// Shear strength against the mould \[Pa\]; absent = the material's f_s.
    #[serde(default)]
    pub mould_f_s: Option<Real>,
    /// Damping coefficient against the mould \[-\]; absent = the material's h.
    #[serde(default)]
    pub mould_h: Option<Real>,
}

fn default_plate() -> Real {
    1.2
}

/// The mortar V-funnel (x across the width, y through the depth, z up; gate at z = 0).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FunnelConfig {
    /// Inner width at the top \[m\] (0.270).
    pub top_width: Real,
    /// Inner width of the outlet \[m\] (0.030).
    pub outlet_width: Real,
    /// Inner depth, constant \[m\] (0.030).
    pub depth: Real,
    /// Height of the tapered part \[m\] (0.240).
    pub taper_height: Real,
    /// Length of the straight outlet below the taper \[m\] (0.030).
    pub outlet_length: Real,
    /// `full` or `quarter`.
    #[serde(default)]
    pub symmetry: Symmetry,
    /// Speed at which the gate slides open \[m/s\] (default 0.3).
    #[serde(default = "default_gate_speed")]
    pub gate_speed: Real,
    /// Shear strength against the funnel walls \[Pa\]; absent = the material's f_s.
    #[serde(default)]
    pub wall_f_s: Option<Real>,
    /// Damping coefficient against the funnel walls \[-\]; absent = the material's h.
    #[serde(default)]
    pub wall_h: Option<Real>,
}

fn default_gate_speed() -> Real {
    0.3
}

/// A lattice block of elements on a plate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlockConfig {
    /// Sites along x, y, z.
    pub counts: [u32; 3],
    /// Lattice spacing \[m\].
    pub spacing: Real,
    /// Uniform jitter of each site, ± this \[m\].
    pub jitter: Real,
    /// Height of the lowest centres \[m\].
    pub base_height: Real,
    /// Side of the square plate, used as the domain \[m\].
    #[serde(default = "default_plate")]
    pub plate_size: Real,
}

/// The test procedure.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProcedureConfig {
    /// Seed of the filling jitter (same seed, same run).
    pub seed: u64,
    /// Settling under gravity in the closed mould before levelling \[s\].
    pub settle_time: Real,
    /// Rest between levelling and release \[s\].
    pub rest_time: Real,
    /// Mould lift speed \[m/s\]. Default 0.15 m/s: EN 12350-8 asks for lifting the cone in 1–3 s
    /// in one movement (0.3 m in ≈2 s), ASTM C1611 for 230 ± 75 mm in 3 ± 1 s (≈0.08 m/s).
    pub lift_speed: Real,
    /// Target gate opening, fraction of the outlet width \[-\] (default 1).
    pub gate_opening: Real,
    /// The run stops at this simulated time at the latest \[s\].
    pub max_time: Real,
    /// Interval between metric samples \[s\].
    pub output_interval: Real,
}

impl Default for ProcedureConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            settle_time: 0.15,
            rest_time: 0.0,
            lift_speed: 0.15,
            gate_opening: 1.0,
            max_time: 20.0,
            output_interval: 0.01,
        }
    }
}

/// Metric settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsConfig {
    /// Angular bins of the flow front over the full circle (a quarter model uses a quarter).
    pub bins: usize,
    /// Outermost elements ignored in each bin as strays.
    pub stray_elements: usize,
    /// Reference diameter d0 of Γm \[m\] (bottom of the flow cone, 0.100).
    pub d0: Real,
    /// The front counts as arrested when its mean speed over `arrest_time` is below this: its
    /// radius stayed within `arrest_speed · arrest_time` \[m/s\] (`crate::metrics::Arrest`).
    pub arrest_speed: Real,
    /// … over this window \[s\].
    pub arrest_time: Real,
    /// The funnel counts as empty when this fraction of the fill is left above the gate \[-\].
    pub empty_fraction: Real,
    /// The funnel counts as jammed when nothing is discharged for this long \[s\].
    pub jam_time: Real,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        Self {
            bins: 36,
            stray_elements: 0,
            d0: 0.1,
            arrest_speed: 0.005,
            arrest_time: 0.3,
            empty_fraction: 0.01,
            jam_time: 2.0,
        }
    }
}

/// A whole scenario as read from TOML.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioConfig {
    /// Scenario name.
    pub name: String,
    /// What it is.
    #[serde(default)]
    pub description: String,
    /// Element material.
    #[serde(default)]
    pub material: MaterialConfig,
    /// Readings of the paper's ambiguities.
    #[serde(default)]
    pub model: ModelConfig,
    /// Numerical settings.
    #[serde(default)]
    pub numerics: NumericsConfig,
    /// The test set-up.
    pub apparatus: ApparatusConfig,
    /// The procedure.
    #[serde(default)]
    pub procedure: ProcedureConfig,
    /// Metric settings.
    #[serde(default)]
    pub metrics: MetricsConfig,
    /// Unmodelled effects (all off by default; `crate::effects` documents each).
    #[serde(default, skip_serializing_if = "EffectsConfig::is_off")]
    pub effects: EffectsConfig,
}

/// Candidate unmodelled effects, as model options (all off by default: the paper's model).
/// Each is documented in `src/effects/` with its physics, unit and reference.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct EffectsConfig {
    /// Rolling-resistance coefficient μ_r \[-\] (element–element contacts).
    #[serde(default)]
    pub rolling_resistance: Real,
    /// Slip at the base plate: the plate's shear strength is (1 − s) f_s \[-\], s in [0, 1).
    #[serde(default)]
    pub plate_slip: Real,
    /// Adhesion of the mould while lifting: the mould's shear strength is (1 + a) f_s \[-\].
    #[serde(default)]
    pub mould_adhesion: Real,
    /// Thixotropic build-up rate during rest \[1/s\]: f_s grows by the factor 1 + A t_rest.
    #[serde(default)]
    pub thixotropy_buildup: Real,
    /// Flow distance of the front over which the built-up structure breaks down (e-folding)
    /// \[m\]; 0 = the default 0.02 m.
    #[serde(default)]
    pub thixotropy_breakdown_length: Real,
    /// Surface tension γ at the free surface \[N/m\] (element–element contacts short of
    /// neighbours).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub surface_tension: Real,
    /// Plastic viscosity η_p \[Pa·s\]: a viscous shear term parallel to the slider,
    /// c_v = η_p ℓ_v (`crate::effects::plastic_viscosity`).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub plastic_viscosity: Real,
    /// The parameters of the library's other effects, by name (an effect file added after the
    /// typed ones above needs no field of its own); a name that is no effect of the library is
    /// refused by [`EffectsConfig::validate`], which stands in for `deny_unknown_fields`.
    #[serde(flatten)]
    pub more: std::collections::BTreeMap<String, Real>,
}

fn is_zero(v: &Real) -> bool {
    *v == 0.0
}

impl EffectsConfig {
    /// No effect is on.
    pub fn is_off(&self) -> bool {
        *self == Self::default()
    }

    /// The value under `[effects]` of the parameter `key` (`crate::effects::Effect::key`): a
    /// typed field or one of [`EffectsConfig::more`]; 0 (off) when unset.
    pub fn value(&self, key: &str) -> Real {
        match key {
            "rolling_resistance" => self.rolling_resistance,
            "plate_slip" => self.plate_slip,
            "mould_adhesion" => self.mould_adhesion,
            "thixotropy_buildup" => self.thixotropy_buildup,
            "surface_tension" => self.surface_tension,
            "plastic_viscosity" => self.plastic_viscosity,
            other => self.more.get(other).copied().unwrap_or(0.0),
        }
    }

    /// Check the ranges; the error names the field and the value.
    pub fn validate(&self) -> Result<(), ParamError> {
        let e = self;
        let range = |f: &str, v: Real, lo: Real, hi: Real| {
            ParamError::within(&format!("effects.{f}"), v, lo, hi)
        };
        range("rolling_resistance", e.rolling_resistance, 0.0, 2.0)?;
        range("plate_slip", e.plate_slip, 0.0, 0.99)?;
        range("mould_adhesion", e.mould_adhesion, 0.0, 100.0)?;
        range("thixotropy_buildup", e.thixotropy_buildup, 0.0, 100.0)?;
        range("surface_tension", e.surface_tension, 0.0, 10.0)?;
        range("plastic_viscosity", e.plastic_viscosity, 0.0, 1000.0)?;
        range(
            "thixotropy_breakdown_length",
            e.thixotropy_breakdown_length,
            0.0,
            10.0,
        )?;
        Ok(())
    }

    /// Breakdown length in force \[m\].
    pub fn breakdown_length(&self) -> Real {
        if self.thixotropy_breakdown_length > 0.0 {
            self.thixotropy_breakdown_length
        } else {
            0.02
        }
    }
}

fn positive(field: &str, v: Real) -> Result<(), ParamError> {
    ParamError::positive(field, v)
}

fn non_negative(field: &str, v: Real) -> Result<(), ParamError> {
    ParamError::non_negative(field, v)
}

/// Largest apparatus dimension accepted \[m\].
pub const MAX_LENGTH: Real = 100.0;

/// A length: finite, > 0 and at most [`MAX_LENGTH`] \[m\].
fn length(field: &str, v: Real) -> Result<(), ParamError> {
    if v.is_finite() && v > 0.0 && v <= MAX_LENGTH {
        Ok(())
    } else {
        Err(ParamError::new(field, v, "in (0, 100] m"))
    }
}

/// Why a scenario's values were refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// One value out of its range.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// Values that do not fit together (an interval shorter than the step, a funnel whose
    /// outlet is wider than its top, …); the message names them and their values.
    #[error("{0}")]
    Relation(String),
}

impl ScenarioConfig {
    /// Validated material parameters.
    pub fn material_params(&self) -> MaterialParams {
        let m = &self.material;
        MaterialParams {
            radius: m.radius,
            density: m.density,
            elastic_modulus: m.elastic_modulus,
            poisson_ratio: m.poisson_ratio,
            f_s: m.f_s,
            h: m.h,
            stiffness: self.model.stiffness,
            shear_dashpot: self.model.shear_dashpot,
            tensile_dashpot: self.model.tensile_dashpot,
            rolling_resistance: self.effects.rolling_resistance,
            surface_tension: self.effects.surface_tension,
            plastic_viscosity: self.effects.plastic_viscosity,
            more: self.effects.more.clone(),
        }
    }

    /// Check every range and relation; the error names the field and the value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.material_params().validate()?;
        self.effects.validate()?;
        let m = &self.material;
        if !(m.void_ratio.is_finite() && m.void_ratio > 0.0 && m.void_ratio < 0.9) {
            return Err(ParamError::new("material.void_ratio", m.void_ratio, "in (0, 0.9)").into());
        }
        let n = &self.numerics;
        if let Some(dt) = n.dt {
            positive("numerics.dt", dt)?;
        }
        positive("numerics.dt_safety", n.dt_safety)?;
        if n.dt_safety > 0.5 {
            return Err(
                ParamError::new("numerics.dt_safety", n.dt_safety, "<= 0.5 (stability)").into(),
            );
        }
        positive("numerics.skin_ratio", n.skin_ratio)?;
        if n.skin_ratio > 10.0 {
            return Err(ParamError::new("numerics.skin_ratio", n.skin_ratio, "in (0, 10]").into());
        }
        ParamError::within("numerics.watch_ratio", n.watch_ratio, 0.0, 10.0)?;
        positive("numerics.max_overlap_ratio", n.max_overlap_ratio)?;
        positive("numerics.max_speed", n.max_speed)?;
        ParamError::within("numerics.gravity", n.gravity, 0.0, 1000.0)?;
        if n.max_elements == Some(0) || n.max_steps == Some(0) {
            return Err(ConfigError::Relation(
                "numerics.max_elements and numerics.max_steps must be at least 1".into(),
            ));
        }
        // The time step against the stability bound (the same bound dt_safety <= 0.5 keeps).
        if let Some(dt) = n.dt {
            let bound = self.stable_time_step();
            if dt > bound {
                return Err(ConfigError::Relation(format!(
                    "numerics.dt = {dt} s is above the stability bound 0.5 √(m/k_n) = {bound:.4e} s \
                     of this material; leave numerics.dt out for the automatic step"
                )));
            }
        }
        match &self.apparatus {
            ApparatusConfig::Cone(c) => {
                length("apparatus.bottom_diameter", c.bottom_diameter)?;
                length("apparatus.top_diameter", c.top_diameter)?;
                length("apparatus.height", c.height)?;
                length("apparatus.plate_size", c.plate_size)?;
                if c.plate_size < 2.0 * c.bottom_diameter {
                    return Err(ConfigError::Relation(format!(
                        "apparatus.plate_size ({}) must be at least twice apparatus.bottom_diameter ({})",
                        c.plate_size, c.bottom_diameter
                    )));
                }
                for (f, v) in [
                    ("apparatus.plate_f_s", c.plate_f_s),
                    ("apparatus.mould_f_s", c.mould_f_s),
                ] {
                    if let Some(v) = v {
                        crate::model::params::check_f_s(f, v)?;
                    }
                }
                for (f, v) in [
                    ("apparatus.plate_h", c.plate_h),
                    ("apparatus.mould_h", c.mould_h),
                ] {
                    if let Some(v) = v {
                        crate::model::params::check_h(f, v)?;
                    }
                }
                let min = 4.0 * m.radius;
                if c.bottom_diameter.min(c.top_diameter) < min || c.height < min {
                    return Err(ConfigError::Relation(format!(
                        "apparatus: the mould ({} x {} m) must be at least two element diameters ({min} m) across and high",
                        c.bottom_diameter.min(c.top_diameter),
                        c.height
                    )));
                }
            }
            ApparatusConfig::Funnel(f) => {
                length("apparatus.top_width", f.top_width)?;
                length("apparatus.outlet_width", f.outlet_width)?;
                length("apparatus.depth", f.depth)?;
                length("apparatus.taper_height", f.taper_height)?;
                non_negative("apparatus.outlet_length", f.outlet_length)?;
                length(
                    "apparatus.outlet_length",
                    f.outlet_length.max(f64::MIN_POSITIVE),
                )?;
                positive("apparatus.gate_speed", f.gate_speed)?;
                if f.gate_speed > 10.0 {
                    return Err(ParamError::new(
                        "apparatus.gate_speed",
                        f.gate_speed,
                        "in (0, 10] m/s",
                    )
                    .into());
                }
                if f.outlet_width >= f.top_width {
                    return Err(ConfigError::Relation(format!(
                        "apparatus.outlet_width ({}) must be smaller than apparatus.top_width ({})",
                        f.outlet_width, f.top_width
                    )));
                }
                if f.outlet_width < 2.0 * m.radius || f.depth < 2.0 * m.radius {
                    return Err(ConfigError::Relation(format!(
                        "apparatus: outlet width {} m and depth {} m must exceed one element diameter {} m",
                        f.outlet_width,
                        f.depth,
                        2.0 * m.radius
                    )));
                }
                if let Some(v) = f.wall_f_s {
                    crate::model::params::check_f_s("apparatus.wall_f_s", v)?;
                }
                if let Some(v) = f.wall_h {
                    crate::model::params::check_h("apparatus.wall_h", v)?;
                }
            }
            ApparatusConfig::Block(b) => {
                if b.counts.contains(&0) {
                    return Err(ConfigError::Relation(format!(
                        "apparatus.counts must all be >= 1, got {:?}",
                        b.counts
                    )));
                }
                length("apparatus.spacing", b.spacing)?;
                non_negative("apparatus.jitter", b.jitter)?;
                if b.jitter > b.spacing {
                    return Err(ConfigError::Relation(format!(
                        "apparatus.jitter ({}) must not exceed apparatus.spacing ({})",
                        b.jitter, b.spacing
                    )));
                }
                length("apparatus.base_height", b.base_height)?;
                length("apparatus.plate_size", b.plate_size)?;
            }
        }
        let p = &self.procedure;
        non_negative("procedure.settle_time", p.settle_time)?;
        non_negative("procedure.rest_time", p.rest_time)?;
        if !(p.lift_speed.is_finite() && (0.0..=5.0).contains(&p.lift_speed)) {
            return Err(
                ParamError::new("procedure.lift_speed", p.lift_speed, "in [0, 5] m/s").into(),
            );
        }
        if !(p.gate_opening.is_finite() && (0.0..=1.0).contains(&p.gate_opening)) {
            return Err(ConfigError::Relation(format!(
                "procedure.gate_opening must be in [0, 1], got {}",
                p.gate_opening
            )));
        }
        if p.gate_opening != 1.0 && !matches!(self.apparatus, ApparatusConfig::Funnel(_)) {
            return Err(ConfigError::Relation(format!(
                "procedure.gate_opening = {} applies to the V-funnel's gate; a cone or block has none \
                 (leave it at 1)",
                p.gate_opening
            )));
        }
        positive("procedure.max_time", p.max_time)?;
        if p.max_time > 1.0e6 {
            return Err(ParamError::new("procedure.max_time", p.max_time, "in (0, 1e6] s").into());
        }
        positive("procedure.output_interval", p.output_interval)?;
        let dt = self.time_step();
        if p.output_interval < dt {
            return Err(ConfigError::Relation(format!(
                "procedure.output_interval = {} s is shorter than the time step {dt:.4e} s \
                 (numerics.dt or its automatic value); sample at most once a step",
                crate::math::short_number(p.output_interval)
            )));
        }
        for (f, v) in [
            ("procedure.settle_time", p.settle_time),
            ("procedure.rest_time", p.rest_time),
        ] {
            if v > p.max_time.max(1e3) {
                return Err(ParamError::new(f, v, "at most 1000 s or procedure.max_time").into());
            }
        }
        let q = &self.metrics;
        if q.bins < 4 || q.bins % 4 != 0 || q.bins > super::MAX_BINS {
            return Err(ConfigError::Relation(format!(
                "metrics.bins must be a multiple of 4 in [4, {}], got {}",
                super::MAX_BINS,
                q.bins
            )));
        }
        positive("metrics.d0", q.d0)?;
        positive("metrics.arrest_speed", q.arrest_speed)?;
        positive("metrics.arrest_time", q.arrest_time)?;
        if !(q.empty_fraction.is_finite() && q.empty_fraction > 0.0 && q.empty_fraction < 1.0) {
            return Err(ConfigError::Relation(format!(
                "metrics.empty_fraction must be in (0, 1), got {}",
                q.empty_fraction
            )));
        }
        positive("metrics.jam_time", q.jam_time)?;
        self.check_resources()?;
        Ok(())
    }

    /// The symmetry of the apparatus.
    pub fn symmetry(&self) -> Symmetry {
        match &self.apparatus {
            ApparatusConfig::Cone(c) => c.symmetry,
            ApparatusConfig::Funnel(f) => f.symmetry,
            ApparatusConfig::Block(_) => Symmetry::Full,
        }
    }
}
