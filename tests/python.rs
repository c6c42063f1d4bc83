//! The Python side of the integration tests: a virtual environment under `target/pyenv` with
//! the independent tools (FMPy, the `mcap` reader, `iceoryx2`), made on first use from
//! `tests/python/requirements.txt`. Where no Python 3 exists the tests that need it say so and
//! pass vacuously only if `SCMFLOW_ALLOW_NO_PYTHON=1` is set; otherwise they fail, so CI
//! cannot silently skip them.

use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The venv's python, creating and filling the venv once per test run.
pub fn python() -> Option<PathBuf> {
    static PY: OnceLock<Option<PathBuf>> = OnceLock::new();
    PY.get_or_init(|| {
        let venv = root().join("target/pyenv");
        let py = venv.join("bin/python");
        let req = root().join("tests/python/requirements.txt");
        let stamp = venv.join("requirements.stamp");
        let want = std::fs::read_to_string(&req).unwrap();
        if py.exists() && std::fs::read_to_string(&stamp).ok().as_deref() == Some(&want) {
            return Some(py);
        }
        let sys = ["python3", "python"].into_iter().find(|p| {
            Command::new(p)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        });
        let Some(sys) = sys else {
            assert!(
                std::env::var("SCMFLOW_ALLOW_NO_PYTHON").as_deref() == Ok("1"),
                "no python3 on this machine: the FMPy/mcap/iceoryx2 checks need it (set SCMFLOW_ALLOW_NO_PYTHON=1 to skip them)"
            );
            return None;
        };
        if !py.exists() {
            let ok = Command::new(sys)
                .args(["-m", "venv"])
                .arg(&venv)
                .status()
                .unwrap();
            assert!(ok.success(), "python3 -m venv {} failed", venv.display());
        }
        let out = Command::new(&py)
            .args(["-m", "pip", "install", "-q", "-r"])
            .arg(&req)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "pip install -r {} failed:\n{}",
            req.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        std::fs::write(&stamp, want).unwrap();
        Some(py)
    })
    .clone()
}

/// Run a script from `tests/python/` with the venv's python; returns stdout, panics with
/// stderr on failure.
pub fn run_script(script: &str, args: &[&str]) -> Option<String> {
    let py = python()?;
    let out = Command::new(py)
        .arg(root().join("tests/python").join(script))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{script} {args:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    Some(String::from_utf8_lossy(&out.stdout).into_owned())
}
