//! Lab data for the sim-to-real gap diagnosis: tests with their apparatus, geometry and
//! procedure, measured values with 1σ uncertainties, optional time series, and which tests
//! may be used for calibration. TOML, documented in `docs/gap.md`, example in
//! `examples/lab/paper-table2.toml`.
//!
//! ```toml
//! name = "my mortar, 2026-11"
//! [[test]]
//! id = "pipe_1"
//! scenario = "pipe-1"                    # built-in name, or a TOML file next to this one
//! set = ["procedure.lift_speed=0.1"]    # overrides: geometry, procedure (as `run --set`)
//! calibration = false                   # may the diagnosis calibrate on it? (default true)
//! [test.measured]
//! spread_mm = { value = 563.0, sigma = 28.2 }
//! [[test.series]]                       # optional
//! quantity = "spread_mm"                # spread_mm | discharged_mass_kg
//! t_s = [0.5, 1.0, 2.0]
//! value = [300.0, 420.0, 540.0]
//! sigma = 15.0                          # or one per value: [15.0, 21.0, 27.0]
//! ```

use crate::scenario::{ApparatusConfig, Scenario};
use crate::study::Override;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Largest lab file read \[bytes\].
pub const MAX_LAB_BYTES: u64 = 4 << 20;

/// Smallest accepted σ relative to its value: below it a z-score is beyond any meaning (and
/// 1e300 ± 1e-300 would make it infinite).
pub const MIN_RELATIVE_SIGMA: f64 = 1e-6;

/// The physical range of a measured quantity: (exclusive low, high, unit).
fn range_of(q: &str) -> (f64, f64, &'static str) {
    match q {
        "spread_mm" | "d1_mm" | "d2_mm" => (0.0, 10_000.0, "mm"),
        "funnel_time_s" => (0.0, 3600.0, "s"),
        "r_m" => (0.0, 1000.0, "1/s"),
        "discharged_mass_kg" => (0.0, 10_000.0, "kg"),
        _ => (f64::NEG_INFINITY, f64::INFINITY, ""),
    }
}

/// A measured value with its 1σ uncertainty.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Measured {
    /// Value.
    pub value: f64,
    /// 1σ uncertainty, > 0.
    pub sigma: f64,
}

/// A measured time series.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Series {
    /// What it is: `spread_mm` or `discharged_mass_kg`.
    pub quantity: String,
    /// Times \[s\] after release.
    pub t_s: Vec<f64>,
    /// Values.
    pub value: Vec<f64>,
    /// 1σ: one for every value, or one per value.
    pub sigma: SeriesSigma,
}

/// The 1σ of a series: one number for all its values, or a list with one per value.
#[derive(Clone, Debug, PartialEq, Deserialize, serde::Serialize)]
#[serde(untagged)]
pub enum SeriesSigma {
    /// The same σ for every value.
    One(f64),
    /// One σ per value.
    Each(Vec<f64>),
}

impl SeriesSigma {
    /// σ of value `k`.
    pub fn at(&self, k: usize) -> f64 {
        match self {
            SeriesSigma::One(s) => *s,
            SeriesSigma::Each(v) => v.get(k).copied().unwrap_or(f64::NAN),
        }
    }

    fn all(&self) -> &[f64] {
        match self {
            SeriesSigma::One(s) => std::slice::from_ref(s),
            SeriesSigma::Each(v) => v,
        }
    }
}

/// One test as written in the file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTest {
    id: String,
    scenario: String,
    #[serde(default)]
    set: Vec<String>,
    #[serde(default = "yes")]
    calibration: bool,
    #[serde(default)]
    measured: BTreeMap<String, Measured>,
    #[serde(default)]
    series: Vec<Series>,
}

fn yes() -> bool {
    true
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLab {
    #[serde(default)]
    name: String,
    #[serde(default)]
    description: String,
    #[serde(rename = "test", default)]
    tests: Vec<RawTest>,
}

/// Metrics a test may report.
pub const QUANTITIES: &[&str] = &["spread_mm", "d1_mm", "d2_mm", "funnel_time_s", "r_m"];
/// Quantities a series may hold.
pub const SERIES: &[&str] = &["spread_mm", "discharged_mass_kg"];

/// Descriptors of a test, for correlating residuals with them.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Descriptors {
    /// Mould height \[m\].
    pub height_m: f64,
    /// Bottom diameter \[m\].
    pub diameter_m: f64,
    /// H / D \[-\].
    pub aspect: f64,
    /// Nominal volume \[m³\].
    pub volume_m3: f64,
    /// Element diameter \[m\].
    pub element_diameter_m: f64,
}

/// One validated test.
#[derive(Clone, Debug)]
pub struct LabTest {
    /// Identifier.
    pub id: String,
    /// The scenario with its overrides applied.
    pub scenario: Scenario,
    /// The scenario as named (a built-in name or a file path).
    pub source: String,
    /// The file's `set` list, read once into typed overrides (applied in order to `source`).
    pub overrides: Vec<Override>,
    /// May be used for calibration.
    pub calibration: bool,
    /// Measured values by quantity.
    pub measured: BTreeMap<String, Measured>,
    /// Time series.
    pub series: Vec<Series>,
    /// Descriptors.
    pub descriptors: Descriptors,
}

/// A validated lab-data file.
#[derive(Clone, Debug)]
pub struct LabData {
    /// Name.
    pub name: String,
    /// Description.
    pub description: String,
    /// Tests.
    pub tests: Vec<LabTest>,
    /// Where it was read from.
    pub origin: PathBuf,
}

/// Why a lab-data file was refused: the message names the test and the field.
#[derive(Debug, thiserror::Error)]
#[error("{origin}: {what}")]
pub struct LabError {
    origin: String,
    what: String,
}

fn descriptors(sc: &Scenario) -> Descriptors {
    let c = sc.config();
    let d_el = 2.0 * c.material.radius;
    match &c.apparatus {
        ApparatusConfig::Cone(k) => {
            let (r0, r1, h) = (k.bottom_diameter / 2.0, k.top_diameter / 2.0, k.height);
            Descriptors {
                height_m: h,
                diameter_m: k.bottom_diameter,
                aspect: h / k.bottom_diameter,
                volume_m3: std::f64::consts::PI * h * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0,
                element_diameter_m: d_el,
            }
        }
        ApparatusConfig::Funnel(f) => {
            let h = f.taper_height + f.outlet_length;
            Descriptors {
                height_m: h,
                diameter_m: f.top_width,
                aspect: h / f.top_width,
                volume_m3: f.depth
                    * (0.5 * (f.top_width + f.outlet_width) * f.taper_height
                        + f.outlet_width * f.outlet_length),
                element_diameter_m: d_el,
            }
        }
        ApparatusConfig::Block(b) => Descriptors {
            height_m: b.counts[2] as f64 * b.spacing,
            diameter_m: b.counts[0] as f64 * b.spacing,
            aspect: b.counts[2] as f64 / b.counts[0] as f64,
            volume_m3: (b.counts[0] * b.counts[1] * b.counts[2]) as f64 * b.spacing.powi(3),
            element_diameter_m: d_el,
        },
    }
}

impl LabData {
    /// Read and validate `path`.
    pub fn load(path: &Path) -> Result<Self, LabError> {
        let origin = path.display().to_string();
        let text = crate::scenario::read_bounded(path, MAX_LAB_BYTES, "lab file").map_err(|e| {
            LabError {
                origin: origin.clone(),
                what: e.to_string(),
            }
        })?;
        Self::parse(path, &text)
    }

    /// Parse and validate `text` (scenario files are looked up next to `path`).
    pub fn parse(path: &Path, text: &str) -> Result<Self, LabError> {
        let origin = path.display().to_string();
        let err = |what: String| LabError {
            origin: origin.clone(),
            what,
        };
        let raw: RawLab = toml::from_str(text).map_err(|e| {
            err(e
                .to_string()
                .lines()
                .map(str::trim)
                .filter(|l| !l.is_empty() && *l != "|")
                .collect::<Vec<_>>()
                .join(" "))
        })?;
        if raw.tests.is_empty() {
            return Err(err("no [[test]] entries".into()));
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        let mut tests = Vec::new();
        for t in raw.tests {
            let id = &t.id;
            if id.is_empty() {
                return Err(err("a test has an empty id".into()));
            }
            if tests.iter().any(|x: &LabTest| &x.id == id) {
                return Err(err(format!("test id `{id}` appears twice")));
            }
            let file = dir.join(&t.scenario);
            let name = if file.exists() {
                file.display().to_string()
            } else {
                t.scenario.clone()
            };
            let mut sc =
                Scenario::load(&name).map_err(|e| err(format!("test `{id}`: scenario: {e}")))?;
            let mut overrides = Vec::with_capacity(t.set.len());
            for s in &t.set {
                let o = Override::parse(s)
                    .and_then(|o| o.apply(&mut sc).map(|()| o))
                    .map_err(|e| err(format!("test `{id}`: set `{s}`: {e}")))?;
                overrides.push(o);
            }
            if t.measured.is_empty() && t.series.is_empty() {
                return Err(err(format!(
                    "test `{id}` has no [test.measured] values and no series (one of {} is needed)",
                    QUANTITIES.join(", ")
                )));
            }
            for (q, m) in &t.measured {
                if !QUANTITIES.contains(&q.as_str()) {
                    return Err(err(format!(
                        "test `{id}`: unknown measured quantity `{q}` (use {})",
                        QUANTITIES.join(", ")
                    )));
                }
                if !m.value.is_finite() {
                    return Err(err(format!(
                        "test `{id}`: measured.{q}.value must be finite, got {}",
                        m.value
                    )));
                }
                let (lo, hi, unit) = range_of(q);
                if !(m.value > lo && m.value <= hi) {
                    return Err(err(format!(
                        "test `{id}`: measured.{q}.value must be in ({lo}, {hi}] {unit}, got {}",
                        crate::math::short_number(m.value)
                    )));
                }
                if !(m.sigma.is_finite() && m.sigma >= MIN_RELATIVE_SIGMA * m.value.abs()) {
                    return Err(err(format!(
                        "test `{id}`: measured.{q}.sigma must be > 0 and at least {MIN_RELATIVE_SIGMA:e} of the value (a finite z-score), got {}",
                        crate::math::short_number(m.sigma)
                    )));
                }
            }
            let is_funnel = matches!(sc.config().apparatus, ApparatusConfig::Funnel(_));
            for q in t.measured.keys() {
                let funnel_q = matches!(q.as_str(), "funnel_time_s" | "r_m");
                if funnel_q != is_funnel {
                    return Err(err(format!(
                        "test `{id}`: {q} cannot be measured on a {} test",
                        if is_funnel { "funnel" } else { "spread" }
                    )));
                }
            }
            for (k, s) in t.series.iter().enumerate() {
                if !SERIES.contains(&s.quantity.as_str()) {
                    return Err(err(format!(
                        "test `{id}`: series {k}: unknown quantity `{}` (use {})",
                        s.quantity,
                        SERIES.join(", ")
                    )));
                }
                if s.t_s.len() != s.value.len() || s.t_s.is_empty() {
                    return Err(err(format!(
                        "test `{id}`: series {k}: {} times and {} values",
                        s.t_s.len(),
                        s.value.len()
                    )));
                }
                if let SeriesSigma::Each(v) = &s.sigma {
                    if v.len() != s.value.len() {
                        return Err(err(format!(
                            "test `{id}`: series {k}: {} sigmas for {} values (give one sigma, or one per value)",
                            v.len(),
                            s.value.len()
                        )));
                    }
                }
                let (lo, hi, unit) = range_of(&s.quantity);
                if let Some(bad) = s.value.iter().find(|v| !(**v >= lo && **v <= hi)) {
                    return Err(err(format!(
                        "test `{id}`: series {k}: values must be in [{lo}, {hi}] {unit}, got {}",
                        crate::math::short_number(*bad)
                    )));
                }
                let floor = MIN_RELATIVE_SIGMA * s.value.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                if let Some(bad) = s
                    .sigma
                    .all()
                    .iter()
                    .find(|x| !(x.is_finite() && **x > 0.0 && **x >= floor))
                {
                    return Err(err(format!(
                        "test `{id}`: series {k}: sigma must be > 0, got {bad}"
                    )));
                }
                if s.t_s
                    .windows(2)
                    .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
                    || s.t_s.iter().chain(&s.value).any(|x| !x.is_finite())
                {
                    return Err(err(format!(
                        "test `{id}`: series {k}: times must increase and all values be finite"
                    )));
                }
            }
            let descriptors = descriptors(&sc);
            tests.push(LabTest {
                id: t.id,
                scenario: sc,
                source: name,
                overrides,
                calibration: t.calibration,
                measured: t.measured,
                series: t.series,
                descriptors,
            });
        }
        if !tests.iter().any(|t| t.calibration) {
            return Err(err(
                "no test may be used for calibration (set calibration = true on at least one)"
                    .into(),
            ));
        }
        Ok(Self {
            name: raw.name,
            description: raw.description,
            tests,
            origin: path.to_path_buf(),
        })
    }

    /// Build every test's apparatus once (filling included), so a test the engine cannot build
    /// is reported before any long work starts.
    pub fn check_buildable(&self) -> Result<(), LabError> {
        for t in &self.tests {
            crate::apparatus::build(t.scenario.config()).map_err(|e| LabError {
                origin: self.origin.display().to_string(),
                what: format!("test `{}` cannot be built: {e}", t.id),
            })?;
        }
        Ok(())
    }
}
