//! The FMU: a hand-written C ABI over [`crate::cosim::Component`] for FMI 3.0 and FMI 2.0
//! Co-Simulation, the `modelDescription.xml` generated from the catalogue, and the packaging.
//!
//! One shared library (this crate's `cdylib`) exports both the `fmi3*` and the `fmi2*`
//! functions; `scmflow fmu --fmi-version 3|2` packs it with the matching model description and
//! the scenario as a resource. Every exported function
//! - is checked at compile time against the signature typedefs of the official headers
//!   (`fmi3FunctionTypes.h`, `fmi2FunctionTypes.h`), transcribed in [`types`];
//! - catches panics (`catch_unwind`) and reports them as `Fatal` through the logger, so a panic
//!   never unwinds into the importer;
//! - checks its instance pointer and array arguments for null before use.
//!
//! The co-simulation semantics (state machine, ranges, early return) live in the component;
//! this layer only translates.

pub mod fmi2;
pub mod fmi3;
pub mod package;
pub mod types;
pub mod xml;

use crate::cosim::{Component, FmiError};
use crate::scenario::Scenario;
use std::ffi::{c_char, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// The resource file holding the scenario inside an FMU.
pub const SCENARIO_RESOURCE: &str = "scenario.toml";
/// Model identifier: the shared library's name inside `binaries/<platform>/`.
pub const MODEL_IDENTIFIER: &str = "scmflow";
/// Log categories declared in the model description.
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    (
        "logProgress",
        "Progress of a communication step: simulated time, phase, steps",
    ),
    ("logEvents", "Phase changes and the end of the test"),
    (
        "logStatusError",
        "Refused calls and failures, with the reason",
    ),
    ("logStatusFatal", "Panics caught at the C boundary"),
];

/// The instantiation token (FMI 3) / GUID (FMI 2): a hash of the scenario text and the
/// engine version, so an FMU whose resource was edited is refused with a clear message.
pub fn token(scenario_text: &str) -> String {
    // FNV-1a, 64 bit, twice with different offsets: stable across builds and platforms.
    let h = |offset: u64| {
        let mut x = offset;
        for b in env!("CARGO_PKG_VERSION")
            .bytes()
            .chain(scenario_text.bytes())
        {
            x ^= b as u64;
            x = x.wrapping_mul(0x100000001b3);
        }
        x
    };
    let (a, b) = (h(0xcbf29ce484222325), h(0x84222325cbf29ce4));
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

/// How an instance reports: the importer's logger, if any.
pub(crate) trait Logger {
    fn log(&self, status: i32, category: &str, message: &str);
}

/// One FMU instance (either FMI version).
pub(crate) struct Instance<L: Logger> {
    pub comp: Component,
    pub name: String,
    pub logger: L,
    pub logging_on: bool,
    /// The last error, kept for debuggers.
    pub last_error: Option<String>,
}

impl<L: Logger> Instance<L> {
    pub fn error(&mut self, e: &FmiError) {
        let m = e.to_string();
        self.logger
            .log(3, "logStatusError", &format!("{}: {m}", self.name));
        self.last_error = Some(m);
    }
    pub fn progress(&self, category: &str, message: &str) {
        if self.logging_on {
            self.logger.log(0, category, message);
        }
    }
}

/// Why an FMU's packed scenario could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ResourceError {
    /// The resource file could not be read.
    #[error("cannot read the FMU's scenario {}: {source}", path.display())]
    Read {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// It does not load as a scenario.
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
}

/// Load the scenario from an FMU's resource directory.
pub(crate) fn load_resource(dir: &std::path::Path) -> Result<(Scenario, String), ResourceError> {
    let p = dir.join(SCENARIO_RESOURCE);
    let text = std::fs::read_to_string(&p).map_err(|source| ResourceError::Read {
        path: p.clone(),
        source,
    })?;
    let sc = Scenario::from_toml(&p.display().to_string(), &text)?;
    Ok((sc, text))
}

/// A C string argument, or None for null / invalid UTF-8.
///
/// # Safety
/// `p` must be null or point to a NUL-terminated string.
pub(crate) unsafe fn c_str<'a>(p: *const c_char) -> Option<&'a str> {
    if p.is_null() {
        None
    } else {
        CStr::from_ptr(p).to_str().ok()
    }
}

/// A slice from a C array argument; an empty slice for n = 0, None for null with n > 0.
///
/// # Safety
/// `p` must point to `n` valid elements when not null.
pub(crate) unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts(p, n))
    }
}

/// A mutable slice from a C array argument.
///
/// # Safety
/// `p` must point to `n` valid, writable elements when not null.
pub(crate) unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts_mut(p, n))
    }
}

/// Run `f`, turning a panic into `fatal` (and a message on stderr, since the logger may be
/// what panicked).
pub(crate) fn guard<T>(fatal: T, f: impl FnOnce() -> T) -> T {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(v) => v,
        Err(p) => {
            let m = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            eprintln!("scmflow FMU: internal error caught at the C boundary: {m}");
            fatal
        }
    }
}

/// A C string for a log message (interior NULs replaced).
pub(crate) fn cstring(s: &str) -> CString {
    CString::new(s.replace('\0', " ")).expect("no NUL left")
}

/// Opaque pointer helpers.
pub(crate) fn into_ptr<T>(x: T) -> *mut c_void {
    Box::into_raw(Box::new(x)) as *mut c_void
}

/// What a live pointer handed to the host is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Handle {
    /// An FMU instance (`fmi3Instance`, `fmi2Component`).
    Instance,
    /// A saved FMU state.
    State,
}

/// The pointers this library has handed out and not yet freed. A host that frees an instance
/// twice, or calls into one after freeing it, gets an error instead of a crash (FMI leaves
/// such calls undefined; hosts make them by mistake).
static LIVE: std::sync::Mutex<std::collections::BTreeSet<(Handle, usize)>> =
    std::sync::Mutex::new(std::collections::BTreeSet::new());

fn live() -> std::sync::MutexGuard<'static, std::collections::BTreeSet<(Handle, usize)>> {
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

/// Box `x`, hand out its pointer and remember it as live.
pub(crate) fn register<T>(kind: Handle, x: T) -> *mut c_void {
    let p = into_ptr(x);
    live().insert((kind, p as usize));
    p
}

/// Whether `p` is a live pointer of this kind.
pub(crate) fn is_live(kind: Handle, p: *const c_void) -> bool {
    live().contains(&(kind, p as usize))
}

/// Forget `p`; true if it was live (then the caller frees it), false for a pointer freed
/// before or never handed out (then it must not be touched).
pub(crate) fn unregister(kind: Handle, p: *const c_void) -> bool {
    let was = live().remove(&(kind, p as usize));
    if !was && !p.is_null() {
        eprintln!(
            "scmflow FMU: {kind:?} {p:p} is not live (freed before, or not from this FMU): call ignored"
        );
    }
    was
}
