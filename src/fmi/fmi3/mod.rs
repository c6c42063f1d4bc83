//! The FMI 3.0 Co-Simulation C ABI. All 75 `fmi3*` functions of `fmi3Functions.h` are
//! exported (importers such as FMPy resolve every one); the Model Exchange, Scheduled
//! Execution, clock and derivative ones answer `fmi3Error` with a logged reason.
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
use crate::cosim::{Component, ComponentSnapshot, Intermediate};
use std::ffi::{c_char, c_void};

mod state;
mod unsupported;
mod variables;

pub use state::*;
pub use unsupported::*;
pub use variables::*;

pub(crate) struct Log3 {
    cb: fmi3LogMessageCallback,
    env: fmi3InstanceEnvironment,
}

impl Logger for Log3 {
    fn log(&self, status: i32, category: &str, message: &str) {
        if let Some(f) = self.cb {
            let (c, m) = (cstring(category), cstring(message));
            // SAFETY: the importer's callback with its own environment and valid C strings.
            unsafe { f(self.env, status, c.as_ptr(), m.as_ptr()) };
        }
    }
}

pub(crate) struct Fmu3 {
    inst: Instance<Log3>,
    intermediate: fmi3IntermediateUpdateCallback,
    early_return_allowed: bool,
}

type Inst = Fmu3;

/// Run `f` on the instance; null instance → Error, panic → Fatal.
unsafe fn with(instance: fmi3Instance, f: impl FnOnce(&mut Inst) -> fmi3Status) -> fmi3Status {
    if instance.is_null() || !super::is_live(super::Handle::Instance, instance) {
        if !instance.is_null() {
            eprintln!("scmflow FMU: call on instance {instance:p}, which is not live (freed?)");
        }
        return FMI3_ERROR;
    }
    guard(FMI3_FATAL, || f(&mut *(instance as *mut Inst)))
}

fn status<T>(i: &mut Inst, r: Result<T, crate::cosim::FmiError>) -> fmi3Status {
    match r {
        Ok(_) => FMI3_OK,
        Err(e) => {
            i.inst.error(&e);
            FMI3_ERROR
        }
    }
}

fn refuse(i: &mut Inst, what: &str) -> fmi3Status {
    let m = format!(
        "{}: {what} is not supported by this Co-Simulation FMU",
        i.inst.name
    );
    i.inst.logger.log(FMI3_ERROR, "logStatusError", &m);
    i.inst.last_error = Some(m);
    FMI3_ERROR
}

fn bad_args(i: &mut Inst, call: &str) -> fmi3Status {
    let m = format!(
        "{}: {call}: a null array was passed with a non-zero length",
        i.inst.name
    );
    i.inst.logger.log(FMI3_ERROR, "logStatusError", &m);
    FMI3_ERROR
}

#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: fmi3Instance,
    logging_on: fmi3Boolean,
    _n: usize,
    _categories: *const fmi3String,
) -> fmi3Status {
    with(instance, |i| {
        i.inst.logging_on = logging_on;
        FMI3_OK
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: fmi3String,
    instantiation_token: fmi3String,
    resource_path: fmi3String,
    _visible: fmi3Boolean,
    logging_on: fmi3Boolean,
    event_mode_used: fmi3Boolean,
    early_return_allowed: fmi3Boolean,
    _required_intermediate: *const fmi3ValueReference,
    _n_required: usize,
    instance_environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
    intermediate_update: fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    let log = Log3 {
        cb: log_message,
        env: instance_environment,
    };
    guard(std::ptr::null_mut(), || {
        let name = c_str(instance_name).unwrap_or("scmflow").to_string();
        let fail = |m: String| {
            log.log(FMI3_ERROR, "logStatusError", &format!("{name}: {m}"));
            std::ptr::null_mut()
        };
        if event_mode_used {
            return fail("event mode is not supported (hasEventMode = false)".into());
        }
        let Some(dir) = c_str(resource_path) else {
            return fail("no resource path given".into());
        };
        let (sc, text) = match load_resource(std::path::Path::new(dir)) {
            Ok(x) => x,
            Err(e) => return fail(e.to_string()),
        };
        let want = super::token(&text);
        match c_str(instantiation_token) {
            Some(t) if t == want => {}
            t => {
                return fail(format!(
                    "instantiation token {t:?} does not match this FMU's {want} (model description and resources come from different builds)"
                ))
            }
        }
        super::register(
            super::Handle::Instance,
            Fmu3 {
                inst: Instance {
                    comp: Component::new(&sc),
                    name,
                    logger: log,
                    logging_on,
                    last_error: None,
                },
                intermediate: intermediate_update,
                early_return_allowed,
            },
        )
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(instance: fmi3Instance) {
    if !instance.is_null() && super::unregister(super::Handle::Instance, instance) {
        guard((), || drop(Box::from_raw(instance as *mut Inst)));
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: fmi3Instance,
    _tolerance_defined: fmi3Boolean,
    _tolerance: fmi3Float64,
    start_time: fmi3Float64,
    stop_time_defined: fmi3Boolean,
    stop_time: fmi3Float64,
) -> fmi3Status {
    with(instance, |i| {
        let r = i
            .inst
            .comp
            .enter_initialization_mode(start_time, stop_time_defined.then_some(stop_time));
        status(i, r)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: fmi3Instance) -> fmi3Status {
    with(instance, |i| {
        i.inst.progress("logProgress", "filling the apparatus");
        let r = i.inst.comp.exit_initialization_mode();
        if r.is_ok() {
            let n = i.inst.comp.get("elements").unwrap_or(0.0);
            i.inst
                .progress("logProgress", &format!("filled with {n} elements"));
        }
        status(i, r)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterEventMode(instance: fmi3Instance) -> fmi3Status {
    with(instance, |i| refuse(i, "event mode"))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Terminate(instance: fmi3Instance) -> fmi3Status {
    with(instance, |i| {
        let r = i.inst.comp.terminate();
        status(i, r)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Reset(instance: fmi3Instance) -> fmi3Status {
    with(instance, |i| {
        i.inst.comp.reset();
        FMI3_OK
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    instance: fmi3Instance,
    current: fmi3Float64,
    step: fmi3Float64,
    _no_set_state_prior: fmi3Boolean,
    event_handling_needed: *mut fmi3Boolean,
    terminate_simulation: *mut fmi3Boolean,
    early_return: *mut fmi3Boolean,
    last_successful_time: *mut fmi3Float64,
) -> fmi3Status {
    with(instance, |i| {
        let Fmu3 {
            inst,
            intermediate,
            early_return_allowed,
        } = i;
        let env = inst.logger.env;
        let logging = inst.logging_on;
        let log = &inst.logger;
        let cb = *intermediate;
        let can_early = *early_return_allowed;
        let r = inst.comp.do_step_with(current, step, |t| {
            if logging {
                log.log(FMI3_OK, "logProgress", &format!("t = {t:.4} s"));
            }
            let mut requested = false;
            let mut when = t;
            if let Some(f) = cb {
                f(
                    env,
                    t,
                    false,
                    true,
                    false,
                    can_early,
                    &mut requested,
                    &mut when,
                );
            }
            if requested && can_early {
                Intermediate::ReturnEarly
            } else {
                Intermediate::Continue
            }
        });
        match r {
            Ok(s) => {
                let out = |p: *mut bool, v: bool| {
                    if !p.is_null() {
                        *p = v;
                    }
                };
                out(event_handling_needed, false);
                out(terminate_simulation, s.terminate_simulation);
                out(early_return, s.early_return);
                if !last_successful_time.is_null() {
                    *last_successful_time = s.last_successful_time;
                }
                if s.event_encountered || s.terminate_simulation {
                    let phase = inst
                        .comp
                        .phase()
                        .map(|p| format!("{p:?}"))
                        .unwrap_or_default();
                    inst.progress(
                        "logEvents",
                        &format!(
                            "t = {:.4} s: phase {phase}{}",
                            s.last_successful_time,
                            if s.terminate_simulation {
                                " — the test has ended (terminateSimulation)"
                            } else {
                                ""
                            }
                        ),
                    );
                }
                FMI3_OK
            }
            Err(e) => {
                inst.error(&e);
                if !last_successful_time.is_null() {
                    *last_successful_time = inst.comp.time();
                }
                FMI3_ERROR
            }
        }
    })
}

// Compile-time checks against the official typedefs.
const _: fmi3GetVersionTYPE = fmi3GetVersion;
const _: fmi3SetDebugLoggingTYPE = fmi3SetDebugLogging;
const _: fmi3InstantiateModelExchangeTYPE = fmi3InstantiateModelExchange;
const _: fmi3InstantiateCoSimulationTYPE = fmi3InstantiateCoSimulation;
const _: fmi3InstantiateScheduledExecutionTYPE = fmi3InstantiateScheduledExecution;
const _: fmi3FreeInstanceTYPE = fmi3FreeInstance;
const _: fmi3EnterInitializationModeTYPE = fmi3EnterInitializationMode;
const _: fmi3InstanceOnlyTYPE = fmi3ExitInitializationMode;
const _: fmi3InstanceOnlyTYPE = fmi3EnterEventMode;
const _: fmi3InstanceOnlyTYPE = fmi3Terminate;
const _: fmi3InstanceOnlyTYPE = fmi3Reset;
const _: fmi3GetFloat32TYPE = fmi3GetFloat32;
const _: fmi3SetFloat32TYPE = fmi3SetFloat32;
const _: fmi3GetFloat64TYPE = fmi3GetFloat64;
const _: fmi3SetFloat64TYPE = fmi3SetFloat64;
const _: fmi3GetInt8TYPE = fmi3GetInt8;
const _: fmi3SetInt8TYPE = fmi3SetInt8;
const _: fmi3GetUInt8TYPE = fmi3GetUInt8;
const _: fmi3SetUInt8TYPE = fmi3SetUInt8;
const _: fmi3GetInt16TYPE = fmi3GetInt16;
const _: fmi3SetInt16TYPE = fmi3SetInt16;
const _: fmi3GetUInt16TYPE = fmi3GetUInt16;
const _: fmi3SetUInt16TYPE = fmi3SetUInt16;
const _: fmi3GetInt32TYPE = fmi3GetInt32;
const _: fmi3SetInt32TYPE = fmi3SetInt32;
const _: fmi3GetUInt32TYPE = fmi3GetUInt32;
const _: fmi3SetUInt32TYPE = fmi3SetUInt32;
const _: fmi3GetInt64TYPE = fmi3GetInt64;
const _: fmi3SetInt64TYPE = fmi3SetInt64;
const _: fmi3GetUInt64TYPE = fmi3GetUInt64;
const _: fmi3SetUInt64TYPE = fmi3SetUInt64;
const _: fmi3GetBooleanTYPE = fmi3GetBoolean;
const _: fmi3SetBooleanTYPE = fmi3SetBoolean;
const _: fmi3GetStringTYPE = fmi3GetString;
const _: fmi3SetStringTYPE = fmi3SetString;
const _: fmi3GetBinaryTYPE = fmi3GetBinary;
const _: fmi3SetBinaryTYPE = fmi3SetBinary;
const _: fmi3GetClockTYPE = fmi3GetClock;
const _: fmi3SetClockTYPE = fmi3SetClock;
const _: fmi3GetNumberOfVariableDependenciesTYPE = fmi3GetNumberOfVariableDependencies;
const _: fmi3GetVariableDependenciesTYPE = fmi3GetVariableDependencies;
const _: fmi3GetFMUStateTYPE = fmi3GetFMUState;
const _: fmi3SetFMUStateTYPE = fmi3SetFMUState;
const _: fmi3FreeFMUStateTYPE = fmi3FreeFMUState;
const _: fmi3SerializedFMUStateSizeTYPE = fmi3SerializedFMUStateSize;
const _: fmi3SerializeFMUStateTYPE = fmi3SerializeFMUState;
const _: fmi3DeserializeFMUStateTYPE = fmi3DeserializeFMUState;
const _: fmi3GetDerivativeTYPE = fmi3GetDirectionalDerivative;
const _: fmi3GetDerivativeTYPE = fmi3GetAdjointDerivative;
const _: fmi3InstanceOnlyTYPE = fmi3EnterConfigurationMode;
const _: fmi3InstanceOnlyTYPE = fmi3ExitConfigurationMode;
const _: fmi3GetIntervalDecimalTYPE = fmi3GetIntervalDecimal;
const _: fmi3GetIntervalFractionTYPE = fmi3GetIntervalFraction;
const _: fmi3GetShiftDecimalTYPE = fmi3GetShiftDecimal;
const _: fmi3GetShiftFractionTYPE = fmi3GetShiftFraction;
const _: fmi3SetIntervalDecimalTYPE = fmi3SetIntervalDecimal;
const _: fmi3SetIntervalFractionTYPE = fmi3SetIntervalFraction;
const _: fmi3SetShiftDecimalTYPE = fmi3SetShiftDecimal;
const _: fmi3SetShiftFractionTYPE = fmi3SetShiftFraction;
const _: fmi3InstanceOnlyTYPE = fmi3EvaluateDiscreteStates;
const _: fmi3UpdateDiscreteStatesTYPE = fmi3UpdateDiscreteStates;
const _: fmi3InstanceOnlyTYPE = fmi3EnterContinuousTimeMode;
const _: fmi3CompletedIntegratorStepTYPE = fmi3CompletedIntegratorStep;
const _: fmi3SetTimeTYPE = fmi3SetTime;
const _: fmi3SetContinuousStatesTYPE = fmi3SetContinuousStates;
const _: fmi3GetArrayTYPE = fmi3GetContinuousStateDerivatives;
const _: fmi3GetArrayTYPE = fmi3GetEventIndicators;
const _: fmi3GetArrayTYPE = fmi3GetContinuousStates;
const _: fmi3GetArrayTYPE = fmi3GetNominalsOfContinuousStates;
const _: fmi3GetCountTYPE = fmi3GetNumberOfEventIndicators;
const _: fmi3GetCountTYPE = fmi3GetNumberOfContinuousStates;
const _: fmi3InstanceOnlyTYPE = fmi3EnterStepMode;
const _: fmi3GetOutputDerivativesTYPE = fmi3GetOutputDerivatives;
const _: fmi3DoStepTYPE = fmi3DoStep;
const _: fmi3ActivateModelPartitionTYPE = fmi3ActivateModelPartition;

/// Keep the symbol table honest: the names every importer resolves.
pub const EXPORTED: usize = 75;

#[allow(dead_code)]
fn _assert_void(_: *mut c_void) {}
