//! One run of a study: a scenario and typed overrides.

use crate::scenario::{display_value, parse_assignment, Scenario, ScenarioError};

/// A change to a scenario, applied in order after loading it.
#[derive(Clone, Debug, PartialEq)]
pub enum Override {
    /// Shear strength f_s \[Pa\] (`material.f_s`).
    Fs(f64),
    /// Damping coefficient h \[-\] (`material.h`).
    H(f64),
    /// Seed of the fill's jitter (`procedure.seed`): another fill of the same test.
    Seed(u64),
    /// Any scenario value by dotted path or catalogue name (an effect's parameter, a
    /// geometry, a reading): what a lab file's `set` list or a `--set` says, read once.
    Value {
        /// Dotted scenario path or catalogue name.
        key: String,
        /// The value.
        value: toml::Value,
    },
}

impl Override {
    /// A numeric scenario value (an effect's parameter: `effects.plate_slip`, 0.4).
    pub fn number(key: &str, value: f64) -> Override {
        Override::Value {
            key: key.to_string(),
            value: toml::Value::Float(value),
        }
    }

    /// Read `KEY=VALUE` user text (`--set`, a lab file's `set` list).
    pub fn parse(assignment: &str) -> Result<Override, ScenarioError> {
        let (key, value) = parse_assignment(assignment)?;
        Ok(Override::Value { key, value })
    }

    /// Read a list of `KEY=VALUE`s.
    pub fn parse_all(assignments: &[String]) -> Result<Vec<Override>, ScenarioError> {
        assignments.iter().map(|s| Override::parse(s)).collect()
    }

    /// Apply it to a scenario (re-validated).
    pub fn apply(&self, sc: &mut Scenario) -> Result<(), ScenarioError> {
        match self {
            Override::Fs(v) => sc.set("material.f_s", toml::Value::Float(*v)),
            Override::H(v) => sc.set("material.h", toml::Value::Float(*v)),
            Override::Seed(s) => sc.set(
                "procedure.seed",
                toml::Value::Integer(i64::try_from(*s).map_err(|_| {
                    ScenarioError::BadSet(format!("procedure.seed={s}: beyond 2^63"))
                })?),
            ),
            Override::Value { key, value } => sc.set(key, value.clone()),
        }
    }
}

/// As `--set` text: `f_s=96.1`, `procedure.seed=2`, `effects.plate_slip=0.4` (what a
/// manifest or a report shows; [`Override::parse`] reads it back).
impl std::fmt::Display for Override {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Override::Fs(v) => write!(f, "f_s={v}"),
            Override::H(v) => write!(f, "h={v}"),
            Override::Seed(s) => write!(f, "procedure.seed={s}"),
            Override::Value { key, value } => write!(f, "{key}={}", display_value(value)),
        }
    }
}

/// One run: a key (its cache file's name), a scenario (built-in name or TOML file) and the
/// overrides applied to it in order.
#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    /// Unique within a study; names the cached result (`KEY.json`).
    pub key: String,
    /// Built-in scenario name or TOML file.
    pub scenario: String,
    /// Applied in order.
    pub overrides: Vec<Override>,
}

impl Job {
    /// A job with no overrides yet.
    pub fn new(key: impl Into<String>, scenario: impl Into<String>) -> Job {
        Job {
            key: key.into(),
            scenario: scenario.into(),
            overrides: Vec::new(),
        }
    }

    /// The job with one more override.
    pub fn with(mut self, o: Override) -> Job {
        self.overrides.push(o);
        self
    }

    /// The job with more overrides.
    pub fn with_all(mut self, o: impl IntoIterator<Item = Override>) -> Job {
        self.overrides.extend(o);
        self
    }

    /// The scenario as this job runs it.
    pub fn scenario(&self) -> Result<Scenario, ScenarioError> {
        let mut sc = Scenario::load(&self.scenario)?;
        for o in &self.overrides {
            o.apply(&mut sc)?;
        }
        Ok(sc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A typed override gives the same scenario as the `--set` text it replaces (so results
    /// cached by text-driven studies are found again).
    #[test]
    fn typed_overrides_equal_their_text() {
        let typed = Job::new("k", "pipe-3")
            .with(Override::Fs(96.1))
            .with(Override::H(0.5))
            .with(Override::Seed(3))
            .with(Override::number("effects.plate_slip", 0.4))
            .with(Override::parse("apparatus.height=0.2").unwrap())
            .scenario()
            .unwrap();
        let mut text = Scenario::load("pipe-3").unwrap();
        for s in [
            "f_s=96.1",
            "h=0.5",
            "procedure.seed=3",
            "effects.plate_slip=0.4",
            "apparatus.height=0.2",
        ] {
            text.apply_set(s).unwrap();
        }
        assert_eq!(typed.to_toml(), text.to_toml());
        // An integral f_s written as text is a TOML integer; the typed float gives the same.
        let a = Job::new("k", "pipe-3")
            .with(Override::Fs(100.0))
            .scenario()
            .unwrap();
        let mut b = Scenario::load("pipe-3").unwrap();
        b.apply_set("f_s=100").unwrap();
        assert_eq!(a.to_toml(), b.to_toml());
    }

    /// The text form reads back as the same override.
    #[test]
    fn text_round_trips() {
        for o in [
            Override::Fs(96.1),
            Override::H(0.5),
            Override::Seed(7),
            Override::number("effects.plate_slip", 0.4),
            Override::parse("symmetry=full").unwrap(),
        ] {
            let back = Override::parse(&o.to_string()).unwrap();
            let mut a = Scenario::load("pipe-3").unwrap();
            let mut b = a.clone();
            o.apply(&mut a).unwrap();
            back.apply(&mut b).unwrap();
            assert_eq!(a.to_toml(), b.to_toml(), "{o}");
        }
    }

    #[test]
    fn a_bad_override_names_its_field() {
        let e = Job::new("k", "pipe-3")
            .with(Override::H(1.3))
            .scenario()
            .unwrap_err()
            .to_string();
        assert!(e.contains("material.h") && e.contains("1.3"), "{e}");
        let e = Override::parse("no-equals").unwrap_err().to_string();
        assert!(e.contains("KEY=VALUE"), "{e}");
    }
}
