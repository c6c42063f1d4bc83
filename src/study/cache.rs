//! The run cache: one JSON file per job, `KEY.json`, holding the scenario as run and its
//! typed outcome (or its error).

use super::StudyError;
use crate::sim::RunOutcome;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Revision of the engine's results: bumped whenever a change alters what a run computes
/// (a cached result of another revision is run again). 3: the test is free once the mould's
/// rim clears the mortar on the plate (what the mould carries rides away with it), and the
/// front's arrest is judged on its mean speed over the hold. 4: the pair pass adds each pair's
/// load into its j's load (Newton's third law), which re-associates every element's sum of
/// loads: the same model, other round-off, and a single collapse is chaotic enough that its
/// spread moves by up to ±10 mm with it. 5: the elements are ordered along y rather than z
/// where they spread wider than they stand tall (`model::neighbor`), which reorders the
/// sums again: other round-off once more. 6: the list is rebuilt when a pair or a wall may
/// touch rather than when any element has moved half the skin (`model::world::watch`): other
/// rebuild steps and another cell size, so another order of the sums.
pub const RESULTS_REVISION: u32 = 6;

/// A cached result: the outcome, or the error of a run that failed (an honest result too).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Cached {
    /// The job's key.
    pub key: String,
    /// [`RESULTS_REVISION`] of the engine that ran it.
    #[serde(default)]
    pub revision: u32,
    /// Crate version that ran it.
    #[serde(default)]
    pub version: String,
    /// The full scenario as run (every field explicit).
    pub scenario_toml: String,
    /// The outcome of a run that finished.
    pub outcome: Option<RunOutcome>,
    /// The error of a run that failed.
    pub error: Option<String>,
}

impl Cached {
    /// The outcome, or the run's error.
    pub fn outcome(&self) -> Result<&RunOutcome, StudyError> {
        self.outcome.as_ref().ok_or_else(|| StudyError::Failed {
            key: self.key.clone(),
            message: self.error.clone().unwrap_or_else(|| "no result".into()),
        })
    }

    /// Whether this result is for `toml` from this engine revision.
    fn fits(&self, toml: &str) -> bool {
        self.scenario_toml == toml && self.revision == RESULTS_REVISION
    }
}

/// A folder of cached results.
#[derive(Debug)]
pub struct Cache {
    dir: PathBuf,
    /// Scenario TOML → file, built on the first miss by key (a configuration run under
    /// another key is reused: the gap diagnosis reuses what the reproduction ran).
    by_config: Mutex<Option<HashMap<String, PathBuf>>>,
}

impl Cache {
    /// The cache in `dir` (made when the first result is written).
    pub fn new(dir: &Path) -> Cache {
        Cache {
            dir: dir.to_path_buf(),
            by_config: Mutex::new(None),
        }
    }

    /// Its folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn path_of(&self, key: &str) -> PathBuf {
        self.dir.join(format!("{key}.json"))
    }

    fn read_file(p: &Path) -> Option<Cached> {
        serde_json::from_str(&std::fs::read_to_string(p).ok()?).ok()
    }

    /// The cached result under `key`, whatever scenario it ran (for a merge of results
    /// written elsewhere).
    pub fn read(&self, key: &str) -> Option<Cached> {
        Self::read_file(&self.path_of(key))
    }

    /// The cached result of exactly this scenario: under `key`, else under any other key.
    pub fn lookup(&self, key: &str, toml: &str) -> Option<Cached> {
        if let Some(c) = self.read(key).filter(|c| c.fits(toml)) {
            return Some(c);
        }
        let mut index = self.by_config.lock().expect("not poisoned");
        let index = index.get_or_insert_with(|| self.index());
        index
            .get(toml)
            .and_then(|p| Self::read_file(p))
            .filter(|c| c.fits(toml))
    }

    fn index(&self) -> HashMap<String, PathBuf> {
        let mut files: Vec<PathBuf> = std::fs::read_dir(&self.dir)
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        // The first file in name order serves a configuration cached twice.
        files.sort();
        let mut m = HashMap::new();
        for p in files {
            if let Some(c) = Self::read_file(&p).filter(|c| c.revision == RESULTS_REVISION) {
                m.entry(c.scenario_toml).or_insert(p);
            }
        }
        m
    }

    /// Store a result under its key; when that file holds another configuration (two jobs
    /// whose keys round a value to the same digits), under `KEY~HASH.json` instead, so no
    /// result is ever overwritten by another configuration's.
    pub fn write(&self, c: &Cached) -> Result<(), StudyError> {
        let io = |error| StudyError::Io {
            path: self.dir.clone(),
            error,
        };
        std::fs::create_dir_all(&self.dir).map_err(io)?;
        let text = serde_json::to_string_pretty(c).expect("a result serialises");
        let mut p = self.path_of(&c.key);
        if self
            .read(&c.key)
            .is_some_and(|old| old.scenario_toml != c.scenario_toml)
        {
            p = self
                .dir
                .join(format!("{}~{:016x}.json", c.key, fnv1a(&c.scenario_toml)));
        }
        // Written whole, then renamed: a study stopped mid-write leaves no torn result.
        let tmp = p.with_extension("json.part");
        std::fs::write(&tmp, text).map_err(io)?;
        std::fs::rename(&tmp, &p).map_err(io)?;
        if let Some(m) = self.by_config.lock().expect("not poisoned").as_mut() {
            m.entry(c.scenario_toml.clone()).or_insert(p);
        }
        Ok(())
    }
}

/// FNV-1a, 64 bits: a stable name for a configuration.
fn fnv1a(text: &str) -> u64 {
    let mut h = crate::math::Fnv1a::default();
    h.bytes(text.as_bytes());
    h.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(key: &str, toml: &str) -> Cached {
        Cached {
            key: key.into(),
            revision: RESULTS_REVISION,
            version: String::new(),
            scenario_toml: toml.into(),
            outcome: None,
            error: Some(format!("ran {toml}")),
        }
    }

    /// Two configurations under one key (a key that rounds f_s) both stay cached, each found
    /// by its own configuration.
    /// The file-name hash keeps its values (cached `KEY~HASH.json` files stay found): the
    /// published FNV-1a 64 test vectors.
    #[test]
    fn the_name_hash_is_fnv1a() {
        assert_eq!(fnv1a(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a("a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a("foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn a_key_collision_overwrites_nothing() {
        let dir = std::env::temp_dir().join(format!("scmflow-cache-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let cache = Cache::new(&dir);
        cache.write(&result("k", "a = 1")).unwrap();
        cache.write(&result("k", "a = 2")).unwrap();
        let fresh = Cache::new(&dir);
        assert_eq!(
            fresh.lookup("k", "a = 1").unwrap().error.unwrap(),
            "ran a = 1"
        );
        assert_eq!(
            fresh.lookup("k", "a = 2").unwrap().error.unwrap(),
            "ran a = 2"
        );
        assert!(fresh.lookup("k", "a = 3").is_none());
        // The same configuration again replaces its own file.
        cache.write(&result("k", "a = 1")).unwrap();
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
