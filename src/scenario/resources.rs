//! What a scenario will cost before anything is allocated: elements, contacts, memory, steps
//! and metric samples, estimated from the configuration alone and checked against limits.
//!
//! A scenario that asks for 6·10⁸ elements (a 2 m pipe of 0.1 mm elements) is refused here with
//! the estimate in the message, instead of dying in the allocator; one whose time step would
//! take 10¹³ steps is refused instead of running for years. The element limit defaults to what
//! a quarter of this machine's memory holds ([`default_max_elements`]); `numerics.max_elements`
//! and `numerics.max_steps` raise or lower the limits.

use super::{ApparatusConfig, ConfigError, ScenarioConfig, Symmetry};
use crate::math::Real;

/// Memory of one element including its contacts, as estimated for the limit \[bytes\].
/// `scmflow bench` measures 460 bytes an element with its contacts and neighbour list on the
/// peer problem (case A); 1 KiB keeps the estimate on the safe side for denser packings.
pub const BYTES_PER_ELEMENT: u64 = 1024;

/// Contacts per element assumed by the estimate (a dense packing has 6–8, the Verlet list
/// reserves 8 rows per element).
pub const CONTACTS_PER_ELEMENT: u64 = 8;

/// Default limit of DEM steps of one run (`numerics.max_steps`): 10⁹ steps are days of wall
/// time even for a small model; a time step that needs more is almost certainly a typo.
pub const DEFAULT_MAX_STEPS: u64 = 1_000_000_000;

/// Default limit of the number of metric samples one run keeps (memory of the history).
pub const MAX_SAMPLES: u64 = 10_000_000;

/// Largest `metrics.bins` accepted (a bin every 0.1°).
pub const MAX_BINS: usize = 3600;

/// The estimate of one run.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Resources {
    /// Elements of the fill before levelling (the model as run: a quarter model's quarter).
    pub elements: u64,
    /// Contacts (pairs) kept at once.
    pub contacts: u64,
    /// Memory of the elements and contacts \[bytes\].
    pub bytes: u64,
    /// DEM steps to `procedure.max_time`.
    pub steps: u64,
    /// Metric samples to `procedure.max_time`.
    pub samples: u64,
    /// Memory of the metric history \[bytes\].
    pub sample_bytes: u64,
    /// The time step \[s\].
    pub dt: Real,
}

/// Physical memory of this machine \[bytes\] (Linux `/proc/meminfo`; 8 GiB where unknown).
pub fn machine_memory() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("MemTotal:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<u64>().ok())
        })
        .map(|kb| kb * 1024)
        .unwrap_or(8 << 30)
}

/// Default `numerics.max_elements`: the elements a quarter of this machine's memory holds at
/// [`BYTES_PER_ELEMENT`] (6.3 M on a 24 GiB machine).
pub fn default_max_elements() -> u64 {
    machine_memory() / 4 / BYTES_PER_ELEMENT
}

/// Nominal volume of the whole apparatus's fill \[m³\] (the mould, the funnel, or the block).
pub fn nominal_volume(cfg: &ScenarioConfig) -> Real {
    match &cfg.apparatus {
        ApparatusConfig::Cone(c) => {
            let (r0, r1) = (c.bottom_diameter / 2.0, c.top_diameter / 2.0);
            std::f64::consts::PI * c.height / 3.0 * (r0 * r0 + r0 * r1 + r1 * r1)
        }
        ApparatusConfig::Funnel(f) => {
            let (wo, wt, d) = (f.outlet_width / 2.0, f.top_width / 2.0, f.depth / 2.0);
            (2.0 * wo * f.outlet_length + (wo + wt) * f.taper_height) * 2.0 * d
        }
        ApparatusConfig::Block(b) => {
            b.counts.iter().map(|&n| n as Real).product::<Real>() * b.spacing.powi(3)
        }
    }
}

/// Volume of the fill before levelling \[m³\]: the apparatus extended by `extra` above its rim.
fn overfilled_volume(cfg: &ScenarioConfig, extra: Real) -> Real {
    match &cfg.apparatus {
        ApparatusConfig::Cone(c) => {
            let (r0, r1) = (c.bottom_diameter / 2.0, c.top_diameter / 2.0);
            let h = c.height + extra;
            let r1 = r1 + (r1 - r0) * extra / c.height;
            std::f64::consts::PI * h / 3.0 * (r0 * r0 + r0 * r1 + r1 * r1)
        }
        ApparatusConfig::Funnel(f) => nominal_volume(cfg) + f.top_width * f.depth * extra,
        ApparatusConfig::Block(_) => nominal_volume(cfg),
    }
}

impl ScenarioConfig {
    /// The time step the run will use \[s\]: `numerics.dt`, or `dt_safety · √(m_m/k_n)`.
    pub fn time_step(&self) -> Real {
        let m = self.material_params();
        self.numerics
            .dt
            .unwrap_or_else(|| crate::model::auto_dt(&m, self.numerics.dt_safety))
    }

    /// Largest stable time step \[s\]: 0.5 √(m_m/k_n), the bound `dt_safety` ≤ 0.5 also keeps.
    pub fn stable_time_step(&self) -> Real {
        let m = self.material_params();
        0.5 * (m.mass() / m.k_n()).sqrt()
    }

    /// Estimate what the run will need, from the configuration alone (no allocation).
    pub fn estimate(&self) -> Resources {
        let r = self.material.radius;
        let v_el = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let solid = 1.0 - self.material.void_ratio;
        let quarter = self.symmetry() == Symmetry::Quarter;
        let elements = match &self.apparatus {
            ApparatusConfig::Block(b) => b.counts.iter().map(|&n| n as Real).product::<Real>(),
            // The fill overfills by two lattice layers (≤ 10 r) above the rim before
            // levelling; 10 % more covers the denser interior of the mass-targeted fill.
            _ => {
                let whole = overfilled_volume(self, 10.0 * r) * solid / v_el * 1.1;
                if quarter {
                    whole / 4.0
                } else {
                    whole
                }
            }
        };
        let elements = saturating(elements);
        let dt = self.time_step();
        let p = &self.procedure;
        let steps = saturating((p.max_time / dt).ceil());
        let samples = saturating((p.max_time / p.output_interval).ceil() + 1.0);
        // A sample holds the bins, three numbers per wall (≤ 12 walls) and ≈ 20 scalars.
        let per_sample = 8 * (self.metrics.bins as u64 + 3 * 12 + 20);
        Resources {
            elements,
            contacts: elements.saturating_mul(CONTACTS_PER_ELEMENT),
            bytes: elements.saturating_mul(BYTES_PER_ELEMENT),
            steps,
            samples,
            sample_bytes: samples.saturating_mul(per_sample),
            dt,
        }
    }

    /// Check the estimate against the limits; the error states the estimate and the limit.
    pub fn check_resources(&self) -> Result<Resources, ConfigError> {
        let e = self.estimate();
        let max_elements = self
            .numerics
            .max_elements
            .unwrap_or_else(default_max_elements);
        if e.elements > max_elements {
            return Err(ConfigError::Relation(format!(
                "the model would hold ≈ {} elements (≈ {} of memory with their contacts), above \
                 numerics.max_elements = {max_elements}{}; use larger elements (material.radius = {} m) \
                 or a smaller apparatus, or raise numerics.max_elements",
                e.elements,
                human_bytes(e.bytes),
                if self.numerics.max_elements.is_none() {
                    " (the default: a quarter of this machine's memory)"
                } else {
                    ""
                },
                self.material.radius
            )));
        }
        let max_steps = self.numerics.max_steps.unwrap_or(DEFAULT_MAX_STEPS);
        if e.steps > max_steps {
            return Err(ConfigError::Relation(format!(
                "procedure.max_time = {} s at a time step of {:e} s is ≈ {:e} steps, above \
                 numerics.max_steps = {max_steps}; shorten the run or raise numerics.max_steps",
                self.procedure.max_time, e.dt, e.steps as Real
            )));
        }
        if e.samples > MAX_SAMPLES {
            return Err(ConfigError::Relation(format!(
                "procedure.output_interval = {} s over procedure.max_time = {} s is ≈ {:e} metric \
                 samples (≈ {}), above {MAX_SAMPLES}; sample less often",
                self.procedure.output_interval,
                self.procedure.max_time,
                e.samples as Real,
                human_bytes(e.sample_bytes)
            )));
        }
        Ok(e)
    }
}

fn saturating(x: Real) -> u64 {
    if x.is_finite() && x >= 0.0 {
        if x >= u64::MAX as Real {
            u64::MAX
        } else {
            x as u64
        }
    } else {
        u64::MAX
    }
}

/// Bytes as a person reads them ("6.4 GB").
pub fn human_bytes(b: u64) -> String {
    let b = b as Real;
    if b >= 1e12 {
        format!("{:.1} TB", b / 1e12)
    } else if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.1} MB", b / 1e6)
    } else if b >= 1e3 {
        format!("{:.1} kB", b / 1e3)
    } else {
        format!("{b:.0} B")
    }
}

/// Why a bounded read failed.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file cannot be opened or read.
    #[error("cannot read {what} `{path}`: {source}")]
    Io {
        /// What the file is ("scenario file").
        what: String,
        /// The path.
        path: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file is larger than the limit (or endless, as `/dev/zero`).
    #[error("{what} `{path}` is larger than {} (is it the right file?)", human_bytes(*.limit))]
    TooLarge {
        /// What the file is.
        what: String,
        /// The path.
        path: String,
        /// The limit \[bytes\].
        limit: u64,
    },
    /// The file is not UTF-8 text.
    #[error("{what} `{path}` is not UTF-8 text: {source}")]
    NotText {
        /// What the file is.
        what: String,
        /// The path.
        path: String,
        /// Where the decoding failed.
        #[source]
        source: std::string::FromUtf8Error,
    },
}

/// Read a text file of at most `limit` bytes; a larger one (or `/dev/zero`) is refused without
/// reading past the limit. `what` names the file in the message ("scenario file").
pub fn read_bounded(path: &std::path::Path, limit: u64, what: &str) -> Result<String, ReadError> {
    use std::io::Read;
    let shown = || (what.to_string(), path.display().to_string());
    let io = |source| {
        let (what, path) = shown();
        ReadError::Io { what, path, source }
    };
    let f = std::fs::File::open(path).map_err(io)?;
    let mut buf = Vec::new();
    f.take(limit + 1).read_to_end(&mut buf).map_err(io)?;
    if buf.len() as u64 > limit {
        let (what, path) = shown();
        return Err(ReadError::TooLarge { what, path, limit });
    }
    String::from_utf8(buf).map_err(|source| {
        let (what, path) = shown();
        ReadError::NotText { what, path, source }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    /// The estimate is above the elements the built-ins really hold, and within 1.75× of them.
    #[test]
    fn estimate_brackets_the_builtins() {
        for name in ["mortar-cone", "pipe-3", "mortar-funnel"] {
            let sc = Scenario::builtin(name).unwrap();
            let e = sc.config().estimate();
            let app = crate::apparatus::build(sc.config()).unwrap();
            let n = app.world.len() as Real;
            let ratio = e.elements as Real / n;
            assert!(
                (1.0..1.75).contains(&ratio),
                "{name}: {} vs {n}",
                e.elements
            );
        }
    }

    #[test]
    fn huge_models_are_refused_with_the_estimate() {
        let mut sc = Scenario::builtin("pipe-2").unwrap();
        let e = sc
            .apply_set("material.radius=0.0001")
            .and_then(|_| sc.apply_set("symmetry=full"))
            .and_then(|_| sc.apply_set("numerics.max_elements=1000000"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("elements") && e.contains("max_elements"), "{e}");
    }

    #[test]
    fn bounded_read_refuses_dev_zero() {
        let e = read_bounded(std::path::Path::new("/dev/zero"), 1000, "scenario file");
        assert!(matches!(e, Err(ReadError::TooLarge { limit: 1000, .. })));
    }
}
