//! The FMI 2.0 Co-Simulation C ABI over the same component. FMI 2.0 has no arrays and no
//! 64-bit integers: `front_radii` appears as scalars `front_radii[k]` with value references
//! [`ARRAY_BASE`]` + k`, and Int64 variables as Integer.
//!
//! Each exported function has the standard's name and signature (checked against the official
//! typedefs in `types.rs`) and the standard's meaning, so it carries no doc of its own.
#![allow(
    non_snake_case,
    missing_docs,
    clippy::missing_safety_doc,
    clippy::too_many_arguments
)]

use super::types::*;
use super::{c_str, cstring, guard, load_resource, slice, slice_mut, Instance, Logger};
use crate::cosim::{Component, ComponentSnapshot, FmiError};
use scmflow_interface::catalogue::{self, VariableType};
use std::ffi::c_char;

/// First FMI 2.0 value reference of an array variable's scalars: `front_radii[k]` is
/// `ARRAY_BASE * vr + k`.
pub const ARRAY_BASE: u32 = 100;

pub(crate) struct Log2 {
    cb: fmi2CallbackLogger,
    env: fmi2ComponentEnvironment,
    name: std::ffi::CString,
}

impl Logger for Log2 {
    fn log(&self, status: i32, category: &str, message: &str) {
        if let Some(f) = self.cb {
            let (c, m) = (cstring(category), cstring(message));
            // SAFETY: the importer's variadic logger, given the message as a "%s" argument so
            // a '%' in it is never read as a format.
            unsafe {
                f(
                    self.env,
                    self.name.as_ptr(),
                    status,
                    c.as_ptr(),
                    c"%s".as_ptr(),
                    m.as_ptr(),
                )
            };
        }
    }
}

pub(crate) struct Fmu2 {
    inst: Instance<Log2>,
    /// Last do_step: the test ended (fmi2GetBooleanStatus(fmi2Terminated)).
    terminated: bool,
}

type Inst = Fmu2;

unsafe fn with(c: fmi2Component, f: impl FnOnce(&mut Inst) -> fmi2Status) -> fmi2Status {
    if c.is_null() || !super::is_live(super::Handle::Instance, c) {
        if !c.is_null() {
            eprintln!("scmflow FMU: call on component {c:p}, which is not live (freed?)");
        }
        return FMI2_ERROR;
    }
    guard(FMI2_FATAL, || f(&mut *(c as *mut Inst)))
}

fn status<T>(i: &mut Inst, r: Result<T, FmiError>) -> fmi2Status {
    match r {
        Ok(_) => FMI2_OK,
        Err(e) => {
            i.inst.error(&e);
            FMI2_ERROR
        }
    }
}

fn refuse(i: &mut Inst, what: &str) -> fmi2Status {
    let m = format!(
        "{}: {what} is not supported by this Co-Simulation FMU",
        i.inst.name
    );
    i.inst.logger.log(FMI2_ERROR, "logStatusError", &m);
    FMI2_ERROR
}

fn bad_args(i: &mut Inst, call: &str) -> fmi2Status {
    let m = format!(
        "{}: {call}: a null array was passed with a non-zero length",
        i.inst.name
    );
    i.inst.logger.log(FMI2_ERROR, "logStatusError", &m);
    FMI2_ERROR
}

/// An FMI 2.0 value reference → (catalogue reference, array index).
fn split(vr: u32) -> (u32, Option<usize>) {
    match vr / ARRAY_BASE {
        q if vr >= ARRAY_BASE * ARRAY_BASE => (q, Some((vr % ARRAY_BASE) as usize)),
        _ => (vr, None),
    }
}

fn get_reals(comp: &Component, vrs: &[u32], out: &mut [f64]) -> Result<(), FmiError> {
    for (vr, o) in vrs.iter().zip(out.iter_mut()) {
        let (base, k) = split(*vr);
        let v = catalogue::by_value_reference(base).ok_or(FmiError::UnknownValueReference(*vr))?;
        if v.kind != VariableType::Float64 {
            return Err(FmiError::WrongType {
                vr: *vr,
                name: v.name,
                kind: v.kind,
                asked: "fmi2GetReal",
            });
        }
        match (k, v.len) {
            (None, 1) => comp.get_float64(&[base], std::slice::from_mut(o))?,
            (Some(k), n) if n > 1 && k < n => {
                let mut all = vec![0.0; n];
                comp.get_float64(&[base], &mut all)?;
                *o = all[k];
            }
            _ => return Err(FmiError::UnknownValueReference(*vr)),
        }
    }
    Ok(())
}

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    logging_on: fmi2Boolean,
    _n: usize,
    _cats: *const fmi2String,
) -> fmi2Status {
    with(c, |i| {
        i.inst.logging_on = logging_on != 0;
        FMI2_OK
    })
}

/// `file:///a/b` or `file:/a/b` → `/a/b` (percent-escapes decoded).
fn uri_to_path(uri: &str) -> Option<String> {
    let rest = uri
        .strip_prefix("file://")
        .or_else(|| uri.strip_prefix("file:"))?;
    let rest = rest.strip_prefix("localhost").unwrap_or(rest);
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut k = 0;
    while k < bytes.len() {
        if bytes[k] == b'%' && k + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[k + 1..k + 3]).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            k += 3;
        } else {
            out.push(bytes[k]);
            k += 1;
        }
    }
    String::from_utf8(out).ok()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    guid: fmi2String,
    resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    guard(std::ptr::null_mut(), || {
        let name = c_str(instance_name).unwrap_or("scmflow").to_string();
        let (cb, env) = if functions.is_null() {
            (None, std::ptr::null_mut())
        } else {
            ((*functions).logger, (*functions).component_environment)
        };
        let log = Log2 {
            cb,
            env,
            name: cstring(&name),
        };
        let fail = |m: String| {
            log.log(FMI2_ERROR, "logStatusError", &m);
            std::ptr::null_mut()
        };
        if fmu_type != FMI2_COSIMULATION {
            return fail("scmflow is a Co-Simulation FMU: Model Exchange is not provided".into());
        }
        let Some(dir) = c_str(resource_location).and_then(uri_to_path) else {
            return fail(format!(
                "resource location {:?} is not a file: URI",
                c_str(resource_location)
            ));
        };
        let (sc, text) = match load_resource(std::path::Path::new(&dir)) {
            Ok(x) => x,
            Err(e) => return fail(e.to_string()),
        };
        let want = super::token(&text);
        match c_str(guid) {
            Some(t) if t == want => {}
            t => {
                return fail(format!(
                    "GUID {t:?} does not match this FMU's {want} (model description and resources come from different builds)"
                ))
            }
        }
        super::register(
            super::Handle::Instance,
            Fmu2 {
                inst: Instance {
                    comp: Component::new(&sc),
                    name,
                    logger: log,
                    logging_on: logging_on != 0,
                    last_error: None,
                },
                terminated: false,
            },
        )
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if !c.is_null() && super::unregister(super::Handle::Instance, c) {
        guard((), || drop(Box::from_raw(c as *mut Inst)));
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    _tolerance_defined: fmi2Boolean,
    _tolerance: fmi2Real,
    start_time: fmi2Real,
    stop_time_defined: fmi2Boolean,
    stop_time: fmi2Real,
) -> fmi2Status {
    with(c, |i| {
        let r = i
            .inst
            .comp
            .enter_initialization_mode(start_time, (stop_time_defined != 0).then_some(stop_time));
        status(i, r)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    // The component entered initialization mode in fmi2SetupExperiment (FMI 2.0 splits the
    // FMI 3.0 call in two).
    with(c, |i| {
        if i.inst.comp.state() == crate::cosim::ComponentState::InitializationMode {
            FMI2_OK
        } else {
            let r = i.inst.comp.enter_initialization_mode(0.0, None);
            status(i, r)
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    with(c, |i| {
        i.inst.progress("logProgress", "filling the apparatus");
        let r = i.inst.comp.exit_initialization_mode();
        status(i, r)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    with(c, |i| {
        let r = i.inst.comp.terminate();
        status(i, r)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    with(c, |i| {
        i.inst.comp.reset();
        i.terminated = false;
        FMI2_OK
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    with(c, |i| match (slice(vr, n), slice_mut(value, n)) {
        (Some(vr), Some(v)) => {
            let r = get_reals(&i.inst.comp, vr, v);
            status(i, r)
        }
        _ => bad_args(i, "fmi2GetReal"),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    with(c, |i| match (slice(vr, n), slice(value, n)) {
        (Some(vr), Some(v)) => {
            let r = i.inst.comp.set_float64(vr, v);
            status(i, r)
        }
        _ => bad_args(i, "fmi2SetReal"),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    with(c, |i| match (slice(vr, n), slice_mut(value, n)) {
        (Some(vr), Some(v)) => {
            let mut wide = vec![0i64; n];
            let r = i.inst.comp.get_int64(vr, &mut wide);
            for (o, x) in v.iter_mut().zip(wide) {
                *o = x.clamp(i32::MIN as i64, i32::MAX as i64) as i32;
            }
            status(i, r)
        }
        _ => bad_args(i, "fmi2GetInteger"),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    with(c, |i| match (slice(vr, n), slice(value, n)) {
        (Some(vr), Some(v)) => {
            let wide: Vec<i64> = v.iter().map(|x| *x as i64).collect();
            let r = i.inst.comp.set_int64(vr, &wide);
            status(i, r)
        }
        _ => bad_args(i, "fmi2SetInteger"),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    with(c, |i| match (slice(vr, n), slice_mut(value, n)) {
        (Some(vr), Some(v)) => {
            let mut b = vec![false; n];
            let r = i.inst.comp.get_boolean(vr, &mut b);
            for (o, x) in v.iter_mut().zip(b) {
                *o = x as i32;
            }
            status(i, r)
        }
        _ => bad_args(i, "fmi2GetBoolean"),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _n: usize,
    _value: *const fmi2Boolean,
) -> fmi2Status {
    with(c, |i| {
        refuse(i, "setting a Boolean (the only Boolean is an output)")
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _n: usize,
    _value: *mut fmi2String,
) -> fmi2Status {
    with(c, |i| refuse(i, "a String variable (this FMU has none)"))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _n: usize,
    _value: *const fmi2String,
) -> fmi2Status {
    with(c, |i| refuse(i, "a String variable (this FMU has none)"))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    with(c, |i| {
        if state.is_null() {
            return bad_args(i, "fmi2GetFMUstate");
        }
        match i.inst.comp.get_state() {
            Ok(s) => {
                if !(*state).is_null() && super::is_live(super::Handle::State, *state) {
                    *((*state) as *mut ComponentSnapshot) = s;
                } else {
                    *state = super::register(super::Handle::State, s);
                }
                FMI2_OK
            }
            Err(e) => status::<()>(i, Err(e)),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    with(c, |i| {
        if state.is_null() || !super::is_live(super::Handle::State, state) {
            return bad_args(i, "fmi2SetFMUstate");
        }
        let r = i.inst.comp.set_state(&*(state as *const ComponentSnapshot));
        i.terminated = i.inst.comp.phase().is_some_and(|p| p.is_final());
        status(i, r)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: fmi2Component,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    with(c, |_| {
        if !state.is_null()
            && !(*state).is_null()
            && super::unregister(super::Handle::State, *state)
        {
            drop(Box::from_raw(*state as *mut ComponentSnapshot));
            *state = std::ptr::null_mut();
        }
        FMI2_OK
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    with(c, |i| {
        if state.is_null() || size.is_null() || !super::is_live(super::Handle::State, state) {
            return bad_args(i, "fmi2SerializedFMUstateSize");
        }
        match Component::serialize_state(&*(state as *const ComponentSnapshot)) {
            Ok(b) => {
                *size = b.len();
                FMI2_OK
            }
            Err(e) => status::<()>(i, Err(e)),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    state: fmi2FMUstate,
    out: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    with(c, |i| {
        if state.is_null() || !super::is_live(super::Handle::State, state) {
            return bad_args(i, "fmi2SerializeFMUstate");
        }
        match Component::serialize_state(&*(state as *const ComponentSnapshot)) {
            Ok(b) if b.len() == size && !out.is_null() => {
                std::ptr::copy_nonoverlapping(b.as_ptr(), out as *mut u8, size);
                FMI2_OK
            }
            Ok(b) => {
                let m = format!(
                    "fmi2SerializeFMUstate: buffer of {size} bytes given, the state needs {}",
                    b.len()
                );
                i.inst.logger.log(FMI2_ERROR, "logStatusError", &m);
                FMI2_ERROR
            }
            Err(e) => status::<()>(i, Err(e)),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    bytes: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    with(c, |i| {
        let (Some(b), false) = (slice(bytes as *const u8, size), state.is_null()) else {
            return bad_args(i, "fmi2DeSerializeFMUstate");
        };
        match Component::deserialize_state(b) {
            Ok(s) => {
                if !(*state).is_null() && super::is_live(super::Handle::State, *state) {
                    *((*state) as *mut ComponentSnapshot) = s;
                } else {
                    *state = super::register(super::Handle::State, s);
                }
                FMI2_OK
            }
            Err(e) => status::<()>(i, Err(e)),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    current: fmi2Real,
    step: fmi2Real,
    _no_prior: fmi2Boolean,
) -> fmi2Status {
    with(c, |i| {
        let logging = i.inst.logging_on;
        let log = &i.inst.logger;
        let r = i.inst.comp.do_step_with(current, step, |t| {
            if logging {
                log.log(FMI2_OK, "logProgress", &format!("t = {t:.4} s"));
            }
            crate::cosim::Intermediate::Continue
        });
        match r {
            Ok(s) => {
                i.terminated = s.terminate_simulation;
                if s.terminate_simulation {
                    i.inst.progress(
                        "logEvents",
                        &format!("t = {:.4} s: the test has ended", s.last_successful_time),
                    );
                }
                // FMI 2.0 has no early return: a test that ended inside the step reports
                // Discard and fmi2Terminated = true (the master reads fmi2GetBooleanStatus).
                if s.early_return {
                    FMI2_DISCARD
                } else {
                    FMI2_OK
                }
            }
            Err(e) => status::<()>(i, Err(e)),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    with(c, |i| refuse(i, "asynchronous steps"))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    _s: fmi2StatusKind,
    _v: *mut fmi2Status,
) -> fmi2Status {
    with(c, |i| refuse(i, "asynchronous status"))
}

/// fmi2LastSuccessfulTime = 2, fmi2Terminated = 3.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    v: *mut fmi2Real,
) -> fmi2Status {
    with(c, |i| {
        if v.is_null() || s != 2 {
            return refuse(i, "this real status kind");
        }
        *v = i.inst.comp.time();
        FMI2_OK
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    _s: fmi2StatusKind,
    _v: *mut fmi2Integer,
) -> fmi2Status {
    with(c, |i| refuse(i, "integer status"))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    v: *mut fmi2Boolean,
) -> fmi2Status {
    with(c, |i| {
        if v.is_null() || s != 3 {
            return refuse(i, "this boolean status kind");
        }
        *v = i.terminated as i32;
        FMI2_OK
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    _s: fmi2StatusKind,
    _v: *mut fmi2String,
) -> fmi2Status {
    with(c, |i| refuse(i, "string status"))
}

macro_rules! unsupported {
    ($($name:ident ($($arg:ident : $t:ty),*) $what:literal;)*) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: fmi2Component, $($arg: $t),*) -> fmi2Status {
            $(let _ = $arg;)*
            with(c, |i| refuse(i, $what))
        }
    )*};
}
unsupported! {
    fmi2GetDirectionalDerivative(a: *const fmi2ValueReference, b: usize, d: *const fmi2ValueReference, e: usize, f: *const fmi2Real, g: *mut fmi2Real) "directional derivatives";
    fmi2EnterEventMode() "Model Exchange";
    fmi2NewDiscreteStates(a: *mut fmi2EventInfo) "Model Exchange";
    fmi2EnterContinuousTimeMode() "Model Exchange";
    fmi2CompletedIntegratorStep(a: fmi2Boolean, b: *mut fmi2Boolean, d: *mut fmi2Boolean) "Model Exchange";
    fmi2SetTime(a: fmi2Real) "Model Exchange";
    fmi2SetContinuousStates(a: *const fmi2Real, b: usize) "Model Exchange";
    fmi2GetDerivatives(a: *mut fmi2Real, b: usize) "Model Exchange";
    fmi2GetEventIndicators(a: *mut fmi2Real, b: usize) "Model Exchange";
    fmi2GetContinuousStates(a: *mut fmi2Real, b: usize) "Model Exchange";
    fmi2GetNominalsOfContinuousStates(a: *mut fmi2Real, b: usize) "Model Exchange";
    fmi2SetRealInputDerivatives(a: *const fmi2ValueReference, b: usize, d: *const fmi2Integer, e: *const fmi2Real) "input derivatives";
    fmi2GetRealOutputDerivatives(a: *const fmi2ValueReference, b: usize, d: *const fmi2Integer, e: *mut fmi2Real) "output derivatives";
}

const _: fmi2GetTypesPlatformTYPE = fmi2GetTypesPlatform;
const _: fmi2GetVersionTYPE = fmi2GetVersion;
const _: fmi2SetDebugLoggingTYPE = fmi2SetDebugLogging;
const _: fmi2InstantiateTYPE = fmi2Instantiate;
const _: fmi2FreeInstanceTYPE = fmi2FreeInstance;
const _: fmi2SetupExperimentTYPE = fmi2SetupExperiment;
const _: fmi2ComponentOnlyTYPE = fmi2EnterInitializationMode;
const _: fmi2ComponentOnlyTYPE = fmi2ExitInitializationMode;
const _: fmi2ComponentOnlyTYPE = fmi2Terminate;
const _: fmi2ComponentOnlyTYPE = fmi2Reset;
const _: fmi2GetRealTYPE = fmi2GetReal;
const _: fmi2SetRealTYPE = fmi2SetReal;
const _: fmi2GetIntegerTYPE = fmi2GetInteger;
const _: fmi2SetIntegerTYPE = fmi2SetInteger;
const _: fmi2GetBooleanTYPE = fmi2GetBoolean;
const _: fmi2SetBooleanTYPE = fmi2SetBoolean;
const _: fmi2GetStringTYPE = fmi2GetString;
const _: fmi2SetStringTYPE = fmi2SetString;
const _: fmi2GetFMUstateTYPE = fmi2GetFMUstate;
const _: fmi2SetFMUstateTYPE = fmi2SetFMUstate;
const _: fmi2FreeFMUstateTYPE = fmi2FreeFMUstate;
const _: fmi2SerializedFMUstateSizeTYPE = fmi2SerializedFMUstateSize;
const _: fmi2SerializeFMUstateTYPE = fmi2SerializeFMUstate;
const _: fmi2DeSerializeFMUstateTYPE = fmi2DeSerializeFMUstate;
const _: fmi2GetDirectionalDerivativeTYPE = fmi2GetDirectionalDerivative;
const _: fmi2ComponentOnlyTYPE = fmi2EnterEventMode;
const _: fmi2NewDiscreteStatesTYPE = fmi2NewDiscreteStates;
const _: fmi2ComponentOnlyTYPE = fmi2EnterContinuousTimeMode;
const _: fmi2CompletedIntegratorStepTYPE = fmi2CompletedIntegratorStep;
const _: fmi2SetTimeTYPE = fmi2SetTime;
const _: fmi2SetArrayTYPE = fmi2SetContinuousStates;
const _: fmi2GetArrayTYPE = fmi2GetDerivatives;
const _: fmi2GetArrayTYPE = fmi2GetEventIndicators;
const _: fmi2GetArrayTYPE = fmi2GetContinuousStates;
const _: fmi2GetArrayTYPE = fmi2GetNominalsOfContinuousStates;
const _: fmi2SetRealInputDerivativesTYPE = fmi2SetRealInputDerivatives;
const _: fmi2GetRealOutputDerivativesTYPE = fmi2GetRealOutputDerivatives;
const _: fmi2DoStepTYPE = fmi2DoStep;
const _: fmi2ComponentOnlyTYPE = fmi2CancelStep;
const _: fmi2GetStatusTYPE = fmi2GetStatus;
const _: fmi2GetRealStatusTYPE = fmi2GetRealStatus;
const _: fmi2GetIntegerStatusTYPE = fmi2GetIntegerStatus;
const _: fmi2GetBooleanStatusTYPE = fmi2GetBooleanStatus;
const _: fmi2GetStringStatusTYPE = fmi2GetStringStatus;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uris_become_paths() {
        assert_eq!(
            uri_to_path("file:///tmp/a%20b/").as_deref(),
            Some("/tmp/a b/")
        );
        assert_eq!(uri_to_path("file:/tmp/x").as_deref(), Some("/tmp/x"));
        assert_eq!(uri_to_path("http://x"), None);
    }

    #[test]
    fn array_references_split() {
        assert_eq!(split(114), (114, None));
        assert_eq!(split(ARRAY_BASE * 114 + 7), (114, Some(7)));
    }
}
