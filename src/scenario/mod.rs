//! Scenario files: TOML, SI units, every field documented with its unit.
//!
//! A scenario is read into `*Config` structs (serde, unknown keys rejected), then checked once
//! by [`ScenarioConfig::validate`], which names the field and the value of anything out of
//! range. Print any built-in with `scmflow scenario NAME` to see every field with its default.

use std::path::Path;

mod config;
mod resources;
pub use config::*;
pub use resources::*;

/// Largest scenario file read \[bytes\] (the built-ins are ≈ 2 kB).
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;

/// Errors reading or checking a scenario.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// Not valid TOML, or a key or type does not fit the schema.
    #[error("scenario `{origin}`: {message}")]
    Parse {
        /// File name or built-in name.
        origin: String,
        /// The parser's message (names the key and line).
        message: String,
    },
    /// A value is out of range, or values do not fit together.
    #[error("scenario `{origin}`: {error}")]
    Invalid {
        /// File name or built-in name.
        origin: String,
        /// The field and its value (in the message, so not also a `source()`).
        error: ConfigError,
    },
    /// An unknown built-in name.
    #[error("{0}")]
    NotFound(String),
    /// A scenario file that cannot be read (or is too large to be one).
    #[error(transparent)]
    Read(#[from] ReadError),
    /// A malformed `--set KEY=VALUE`.
    #[error("--set {0}")]
    BadSet(String),
}

/// Built-in scenarios: name and TOML text.
pub const BUILTINS: &[(&str, &str)] = &[
    (
        "mortar-cone",
        include_str!("../apparatus/scenarios/mortar-cone.toml"),
    ),
    (
        "mortar-cone-paper",
        include_str!("../apparatus/scenarios/mortar-cone-paper.toml"),
    ),
    (
        "mortar-funnel",
        include_str!("../apparatus/scenarios/mortar-funnel.toml"),
    ),
    ("pipe-1", include_str!("../apparatus/scenarios/pipe-1.toml")),
    ("pipe-2", include_str!("../apparatus/scenarios/pipe-2.toml")),
    ("pipe-3", include_str!("../apparatus/scenarios/pipe-3.toml")),
    ("pipe-4", include_str!("../apparatus/scenarios/pipe-4.toml")),
    (
        "block-collapse",
        include_str!("../apparatus/scenarios/block-collapse.toml"),
    ),
];

/// The TOML text of a built-in scenario (with its comments), or an error listing the built-ins.
pub fn builtin_text(name: &str) -> Result<&'static str, ScenarioError> {
    BUILTINS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .ok_or_else(|| {
            ScenarioError::NotFound(format!(
                "no built-in scenario `{name}`; built-ins: {}",
                BUILTINS
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })
}

/// A scenario: its TOML table (for `--set` and printing) and the parsed, validated config.
#[derive(Clone, Debug)]
pub struct Scenario {
    origin: String,
    table: toml::Table,
    config: ScenarioConfig,
}

impl Scenario {
    /// Parse and validate TOML text; `origin` names it in messages.
    pub fn from_toml(origin: &str, text: &str) -> Result<Self, ScenarioError> {
        let table: toml::Table =
            text.parse()
                .map_err(|e: toml::de::Error| ScenarioError::Parse {
                    origin: origin.to_string(),
                    message: one_line(&e.to_string()),
                })?;
        let mut s = Self {
            origin: origin.to_string(),
            table,
            config: placeholder(),
        };
        s.reparse(Some(text))?;
        Ok(s)
    }

    /// A scenario from a validated configuration (re-validated on the way).
    pub fn from_config(cfg: ScenarioConfig) -> Self {
        let text = toml::to_string(&cfg).expect("a configuration serialises");
        Self::from_toml(&cfg.name, &text).expect("a validated configuration stays valid")
    }

    /// A built-in scenario by name.
    pub fn builtin(name: &str) -> Result<Self, ScenarioError> {
        Self::from_toml(name, builtin_text(name)?)
    }

    /// A built-in name or a path to a TOML file.
    pub fn load(name_or_path: &str) -> Result<Self, ScenarioError> {
        if BUILTINS.iter().any(|(n, _)| *n == name_or_path) {
            return Self::builtin(name_or_path);
        }
        let p = Path::new(name_or_path);
        if p.exists() {
            let text = read_bounded(p, MAX_SCENARIO_BYTES, "scenario file")?;
            return Self::from_toml(name_or_path, &text);
        }
        Self::builtin(name_or_path).map_err(|_| {
            ScenarioError::NotFound(format!(
                "`{name_or_path}` is neither a built-in scenario ({}) nor a file",
                BUILTINS
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })
    }

    fn reparse(&mut self, text: Option<&str>) -> Result<(), ScenarioError> {
        let text = match text {
            Some(t) => t.to_string(),
            None => toml::to_string(&self.table).expect("a table serialises"),
        };
        let config: ScenarioConfig = toml::from_str(&text).map_err(|e| ScenarioError::Parse {
            origin: self.origin.clone(),
            message: one_line(&e.to_string()),
        })?;
        config.validate().map_err(|error| ScenarioError::Invalid {
            origin: self.origin.clone(),
            error,
        })?;
        self.config = config;
        Ok(())
    }

    /// Apply `KEY=VALUE`: KEY is a dotted scenario path (`material.f_s`) or a catalogue name
    /// (`f_s`, `h`, `lift_speed`, `symmetry`, …); VALUE is a TOML value (a bare word is a string).
    pub fn apply_set(&mut self, assignment: &str) -> Result<(), ScenarioError> {
        let (key, value) = parse_assignment(assignment)?;
        self.set(&key, value)
    }

    /// Set one value by dotted scenario path or catalogue name, and re-validate (the typed form
    /// of [`Scenario::apply_set`]; a study's overrides use it). On error the scenario is left
    /// as it was.
    pub fn set(&mut self, key: &str, value: toml::Value) -> Result<(), ScenarioError> {
        let shown = display_value(&value);
        let path = resolve_key(key).ok_or_else(|| {
            ScenarioError::BadSet(format!(
                "`{key}`: unknown name; use a dotted scenario path or one of: {}",
                short_names().join(", ")
            ))
        })?;
        if let toml::Value::Float(f) = value {
            if !f.is_finite() {
                return Err(ScenarioError::BadSet(format!(
                    "{key}={shown}: the value must be finite"
                )));
            }
        }
        let parts: Vec<&str> = path.split('.').collect();
        let mut t = &mut self.table;
        for p in &parts[..parts.len() - 1] {
            let entry = t
                .entry(p.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            t = entry
                .as_table_mut()
                .ok_or_else(|| ScenarioError::BadSet(format!("`{key}`: `{p}` is not a table")))?;
        }
        // Integers where floats are expected are fine; serde converts.
        let last = parts[parts.len() - 1];
        let old = t.insert(last.to_string(), value);
        if let Err(e) = self.reparse(None) {
            // Restore, so the scenario stays usable.
            match old {
                Some(v) => t_insert(&mut self.table, &parts, v),
                None => t_remove(&mut self.table, &parts),
            }
            let _ = self.reparse(None);
            return Err(ScenarioError::BadSet(format!("{key}={shown}: {e}")));
        }
        Ok(())
    }

    /// The parsed, validated configuration.
    pub fn config(&self) -> &ScenarioConfig {
        &self.config
    }

    /// The scenario name.
    pub fn name(&self) -> &str {
        &self.config.name
    }

    /// The full scenario as TOML (after `--set`), every field explicit.
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.config).expect("a config serialises")
    }
}

/// Split `KEY=VALUE` into the key and its TOML value (a bare word is a string). User text
/// (`--set`, a lab file's `set` list) is read once, here.
pub fn parse_assignment(assignment: &str) -> Result<(String, toml::Value), ScenarioError> {
    let (key, value) = assignment
        .split_once('=')
        .ok_or_else(|| ScenarioError::BadSet(format!("`{assignment}`: expected KEY=VALUE")))?;
    let value = value.trim();
    let parsed: toml::Value = match format!("v = {value}").parse::<toml::Table>() {
        Ok(t) => t["v"].clone(),
        Err(_) => toml::Value::String(value.to_string()),
    };
    Ok((key.trim().to_string(), parsed))
}

/// A value as a user would type it after `KEY=` (a plain word bare), for messages and
/// manifests; [`parse_assignment`] reads it back.
pub(crate) fn display_value(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s)
            if !s.is_empty()
                && s.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c))
                && format!("v = {s}").parse::<toml::Table>().is_err() =>
        {
            s.clone()
        }
        // Exponent form for the very large and small (`1e300`, not 301 digits); the rest as
        // TOML writes them (manifests and reports keep their text).
        toml::Value::Float(f) if f.is_finite() && *f != 0.0 && !(1e-5..1e16).contains(&f.abs()) => {
            format!("{f:e}")
        }
        other => other.to_string(),
    }
}

fn t_insert(t: &mut toml::Table, parts: &[&str], v: toml::Value) {
    let mut t = t;
    for p in &parts[..parts.len() - 1] {
        t = t
            .get_mut(*p)
            .and_then(|x| x.as_table_mut())
            .expect("path exists");
    }
    t.insert(parts[parts.len() - 1].to_string(), v);
}

fn t_remove(t: &mut toml::Table, parts: &[&str]) {
    let mut t = t;
    for p in &parts[..parts.len() - 1] {
        match t.get_mut(*p).and_then(|x| x.as_table_mut()) {
            Some(x) => t = x,
            None => return,
        }
    }
    t.remove(parts[parts.len() - 1]);
}

fn one_line(s: &str) -> String {
    s.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && *l != "|")
        .collect::<Vec<_>>()
        .join(" ")
}

fn short_names() -> Vec<&'static str> {
    let mut v: Vec<&str> = scmflow_interface::CATALOGUE
        .iter()
        .filter(|v| !v.scenario_path.is_empty())
        .map(|v| v.name)
        .collect();
    v.extend(EXTRA_ALIASES.iter().map(|(n, _)| *n));
    v
}

/// Short names that are scenario options rather than co-simulation variables.
const EXTRA_ALIASES: &[(&str, &str)] = &[
    ("symmetry", "apparatus.symmetry"),
    ("stiffness", "model.stiffness"),
    ("shear_dashpot", "model.shear_dashpot"),
    ("tensile_dashpot", "model.tensile_dashpot"),
    ("dt", "numerics.dt"),
    ("dt_safety", "numerics.dt_safety"),
    ("radius", "material.radius"),
    ("settle_time", "procedure.settle_time"),
];

fn resolve_key(key: &str) -> Option<String> {
    if key.contains('.') {
        return Some(key.to_string());
    }
    if let Some(v) = scmflow_interface::catalogue::by_name(key) {
        if !v.scenario_path.is_empty() {
            return Some(v.scenario_path.to_string());
        }
    }
    EXTRA_ALIASES
        .iter()
        .find(|(n, _)| *n == key)
        .map(|(_, p)| p.to_string())
}

fn placeholder() -> ScenarioConfig {
    ScenarioConfig {
        name: String::new(),
        description: String::new(),
        material: MaterialConfig::default(),
        model: ModelConfig::default(),
        numerics: NumericsConfig::default(),
        apparatus: ApparatusConfig::Block(BlockConfig {
            counts: [1, 1, 1],
            spacing: 0.01,
            jitter: 0.0,
            base_height: 0.01,
            plate_size: 1.0,
        }),
        procedure: ProcedureConfig::default(),
        metrics: MetricsConfig::default(),
        effects: EffectsConfig::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_parse_and_validate() {
        for (name, _) in BUILTINS {
            let s = Scenario::builtin(name).unwrap();
            assert_eq!(s.name(), *name);
        }
    }

    #[test]
    fn unknown_key_is_named() {
        let text = BUILTINS[0]
            .1
            .replace("[material]", "[material]\nbogus_key = 3");
        let e = Scenario::from_toml("t", &text).unwrap_err().to_string();
        assert!(e.contains("bogus_key"), "{e}");
    }

    #[test]
    fn set_by_short_name_and_path() {
        let mut s = Scenario::builtin("mortar-cone").unwrap();
        s.apply_set("f_s=12.5").unwrap();
        assert_eq!(s.config().material.f_s, 12.5);
        s.apply_set("material.h=0.3").unwrap();
        assert_eq!(s.config().material.h, 0.3);
        s.apply_set("symmetry=full").unwrap();
        assert_eq!(s.config().symmetry(), Symmetry::Full);
        let e = s.apply_set("h=1.3").unwrap_err().to_string();
        assert!(e.contains("material.h") && e.contains("1.3"), "{e}");
        // The failed set left the scenario as it was.
        assert_eq!(s.config().material.h, 0.3);
        let e = s.apply_set("f_s=-2").unwrap_err().to_string();
        assert!(e.contains("f_s") && e.contains("-2"), "{e}");
        assert!(s.apply_set("nonsense=1").is_err());
        assert!(s.apply_set("f_s=nan").is_err());
    }
}
