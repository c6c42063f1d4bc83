//! Plans: a batch of runs written for a cluster instead of run here.
//!
//! When a [`Runner`] with `plan` set meets jobs that are not in its cache, it
//! writes, in the plan folder:
//!
//! - `jobs/KEY.toml`: each job's full scenario as it would run (every field explicit);
//! - `manifest.tsv`: one line per run, `INDEX<TAB>KEY<TAB>SCENARIO.toml<TAB>CACHE_DIR`;
//! - `study.slurm`: a Slurm job array, one task per line, each `scmflow job manifest.tsv
//!   --index $SLURM_ARRAY_TASK_ID`,
//!
//! and the study stops with [`StudyError::Planned`]. Each task runs its job into the cache
//! (a shared folder); the study, run again with the same arguments, finds those runs there and
//! goes on, to its end or to its next stage's plan (a calibration's next rung, the gap's
//! candidate grids). Adaptive studies therefore take a few submissions; each is the same
//! two commands. The paths in the manifest are absolute, so tasks may start anywhere.

use super::{Cached, Job, Runner, StudyError};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Runs this process has planned instead of run (so that a front end can tell a study that
/// stopped to wait for its cluster from one that failed, whatever error type carried it).
static PLANNED: AtomicUsize = AtomicUsize::new(0);

/// Runs planned by this process so far.
pub fn planned_runs() -> usize {
    PLANNED.load(Ordering::SeqCst)
}

/// One line of a manifest.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Its index (the array task id).
    pub index: usize,
    /// The job's key.
    pub key: String,
    /// The scenario file.
    pub scenario: PathBuf,
    /// The cache folder the run writes to.
    pub cache: PathBuf,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> StudyError + '_ {
    move |error| StudyError::Io {
        path: path.to_path_buf(),
        error,
    }
}

fn absolute(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

/// Write the plan of `jobs` (key and full scenario TOML each) for results cached in `cache`.
pub fn write(dir: &Path, cache: &Path, jobs: &[(String, String)]) -> Result<(), StudyError> {
    let jobs_dir = dir.join("jobs");
    std::fs::create_dir_all(&jobs_dir).map_err(io(&jobs_dir))?;
    std::fs::create_dir_all(cache).map_err(io(cache))?;
    let (cache, jobs_dir) = (absolute(cache), absolute(&jobs_dir));
    let mut manifest = String::new();
    for (k, (key, toml)) in jobs.iter().enumerate() {
        let file = jobs_dir.join(format!("{key}.toml"));
        std::fs::write(&file, toml).map_err(io(&file))?;
        let _ = writeln!(
            manifest,
            "{k}\t{key}\t{}\t{}",
            file.display(),
            cache.display()
        );
    }
    let path = dir.join("manifest.tsv");
    std::fs::write(&path, manifest).map_err(io(&path))?;
    let slurm = format!(
        "#!/bin/bash\n\
         # {n} scmflow run(s), one per array task; each writes its result into\n\
         # {cache}/ (a folder every node sees). When all have ended, run the study's command\n\
         # again: it reads them from the cache and goes on.\n\
         #SBATCH --job-name=scmflow-study\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --time=04:00:00\n\
         scmflow job {manifest} --index $SLURM_ARRAY_TASK_ID\n",
        n = jobs.len(),
        cache = cache.display(),
        last = jobs.len().saturating_sub(1),
        manifest = absolute(&path).display(),
    );
    let script = dir.join("study.slurm");
    std::fs::write(&script, slurm).map_err(io(&script))?;
    PLANNED.fetch_add(jobs.len(), Ordering::SeqCst);
    Ok(())
}

/// Read line `index` of a manifest.
pub fn entry(manifest: &Path, index: usize) -> Result<Entry, StudyError> {
    let text = std::fs::read_to_string(manifest).map_err(io(manifest))?;
    let bad = |message: String| StudyError::Manifest {
        path: manifest.to_path_buf(),
        message,
    };
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let line = lines.get(index).ok_or_else(|| {
        bad(format!(
            "--index {index} is beyond its {} line(s)",
            lines.len()
        ))
    })?;
    let f: Vec<&str> = line.split('\t').collect();
    if f.len() != 4 || f[0].parse::<usize>().ok() != Some(index) {
        return Err(bad(format!(
            "line {} is not `{index}<TAB>KEY<TAB>SCENARIO<TAB>CACHE`: {line:?}",
            index + 1
        )));
    }
    Ok(Entry {
        index,
        key: f[1].to_string(),
        scenario: PathBuf::from(f[2]),
        cache: PathBuf::from(f[3]),
    })
}

/// Run line `index` of a manifest into its cache with `threads` threads (an array task).
pub fn run_entry(
    manifest: &Path,
    index: usize,
    threads: usize,
    progress: &dyn super::Progress,
) -> Result<(Entry, Cached), StudyError> {
    let e = entry(manifest, index)?;
    let job = Job::new(e.key.clone(), e.scenario.display().to_string());
    let runner = Runner::new(&e.cache, 1, progress).with_threads(threads);
    let mut r = runner.run(&[job])?;
    Ok((e, r.remove(0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A planned job, run from its manifest line, lands in the cache under its key with the
    /// scenario the study asked for: the study's own lookup finds it.
    #[test]
    fn a_planned_run_is_found_by_the_study() {
        let root = std::env::temp_dir().join(format!("scmflow-plan-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let (plan, cache) = (root.join("plan"), root.join("runs"));
        let mut sc = crate::scenario::Scenario::load("block-collapse").unwrap();
        sc.apply_set("apparatus.counts=[3, 3, 3]").unwrap();
        sc.apply_set("procedure.max_time=0.002").unwrap();
        let toml = sc.to_toml();
        write(&plan, &cache, &[("cone-tiny".into(), toml.clone())]).unwrap();
        let e = entry(&plan.join("manifest.tsv"), 0).unwrap();
        assert_eq!(e.key, "cone-tiny");
        assert!(entry(&plan.join("manifest.tsv"), 1).is_err());
        let (_, c) = run_entry(&plan.join("manifest.tsv"), 0, 1, &super::super::Quiet).unwrap();
        assert_eq!(c.scenario_toml, toml);
        let found = super::super::Cache::new(&cache).lookup("cone-tiny", &toml);
        assert!(found.is_some());
        let script = std::fs::read_to_string(plan.join("study.slurm")).unwrap();
        assert!(script.contains("#SBATCH --array=0-0"), "{script}");
        let _ = std::fs::remove_dir_all(&root);
    }
}
