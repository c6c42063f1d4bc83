//! The functions of interface types scmflow does not provide (Model Exchange, Scheduled
//! Execution, clocks, derivatives): each answers `fmi3Error` with a logged reason.
#![allow(
    non_snake_case,
    missing_docs,
    clippy::missing_safety_doc,
    clippy::too_many_arguments
)]

use super::*;

macro_rules! unsupported {
    ($($name:ident ($($arg:ident : $t:ty),*) $what:literal;)*) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $name(instance: fmi3Instance, $($arg: $t),*) -> fmi3Status {
            $(let _ = $arg;)*
            with(instance, |i| refuse(i, $what))
        }
    )*};
}
unsupported! {
    fmi3GetDirectionalDerivative(a: *const fmi3ValueReference, b: usize, c: *const fmi3ValueReference, d: usize, e: *const fmi3Float64, f: usize, g: *mut fmi3Float64, h: usize) "directional derivatives";
    fmi3GetAdjointDerivative(a: *const fmi3ValueReference, b: usize, c: *const fmi3ValueReference, d: usize, e: *const fmi3Float64, f: usize, g: *mut fmi3Float64, h: usize) "adjoint derivatives";
    fmi3EnterConfigurationMode() "configuration mode";
    fmi3ExitConfigurationMode() "configuration mode";
    fmi3GetIntervalDecimal(a: *const fmi3ValueReference, b: usize, c: *mut fmi3Float64, d: *mut fmi3IntervalQualifier) "clocks";
    fmi3GetIntervalFraction(a: *const fmi3ValueReference, b: usize, c: *mut fmi3UInt64, d: *mut fmi3UInt64, e: *mut fmi3IntervalQualifier) "clocks";
    fmi3GetShiftDecimal(a: *const fmi3ValueReference, b: usize, c: *mut fmi3Float64) "clocks";
    fmi3GetShiftFraction(a: *const fmi3ValueReference, b: usize, c: *mut fmi3UInt64, d: *mut fmi3UInt64) "clocks";
    fmi3SetIntervalDecimal(a: *const fmi3ValueReference, b: usize, c: *const fmi3Float64) "clocks";
    fmi3SetIntervalFraction(a: *const fmi3ValueReference, b: usize, c: *const fmi3UInt64, d: *const fmi3UInt64) "clocks";
    fmi3SetShiftDecimal(a: *const fmi3ValueReference, b: usize, c: *const fmi3Float64) "clocks";
    fmi3SetShiftFraction(a: *const fmi3ValueReference, b: usize, c: *const fmi3UInt64, d: *const fmi3UInt64) "clocks";
    fmi3EvaluateDiscreteStates() "event mode";
    fmi3UpdateDiscreteStates(a: *mut fmi3Boolean, b: *mut fmi3Boolean, c: *mut fmi3Boolean, d: *mut fmi3Boolean, e: *mut fmi3Boolean, f: *mut fmi3Float64) "event mode";
    fmi3EnterContinuousTimeMode() "Model Exchange";
    fmi3CompletedIntegratorStep(a: fmi3Boolean, b: *mut fmi3Boolean, c: *mut fmi3Boolean) "Model Exchange";
    fmi3SetTime(a: fmi3Float64) "Model Exchange";
    fmi3SetContinuousStates(a: *const fmi3Float64, b: usize) "Model Exchange";
    fmi3GetContinuousStateDerivatives(a: *mut fmi3Float64, b: usize) "Model Exchange";
    fmi3GetEventIndicators(a: *mut fmi3Float64, b: usize) "Model Exchange";
    fmi3GetContinuousStates(a: *mut fmi3Float64, b: usize) "Model Exchange";
    fmi3GetNominalsOfContinuousStates(a: *mut fmi3Float64, b: usize) "Model Exchange";
    fmi3GetNumberOfEventIndicators(a: *mut usize) "Model Exchange";
    fmi3GetNumberOfContinuousStates(a: *mut usize) "Model Exchange";
    fmi3EnterStepMode() "event mode (the FMU enters step mode from initialization directly)";
    fmi3GetOutputDerivatives(a: *const fmi3ValueReference, b: usize, c: *const fmi3Int32, d: *mut fmi3Float64, e: usize) "output derivatives";
    fmi3ActivateModelPartition(a: fmi3ValueReference, b: fmi3Float64) "Scheduled Execution";
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    _name: fmi3String,
    _token: fmi3String,
    _resources: fmi3String,
    _visible: fmi3Boolean,
    _logging_on: fmi3Boolean,
    env: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
) -> fmi3Instance {
    Log3 {
        cb: log_message,
        env,
    }
    .log(
        FMI3_ERROR,
        "logStatusError",
        "scmflow is a Co-Simulation FMU: Model Exchange is not provided",
    );
    std::ptr::null_mut()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _name: fmi3String,
    _token: fmi3String,
    _resources: fmi3String,
    _visible: fmi3Boolean,
    _logging_on: fmi3Boolean,
    env: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
    _clock_update: fmi3ClockUpdateCallback,
    _lock: fmi3LockPreemptionCallback,
    _unlock: fmi3UnlockPreemptionCallback,
) -> fmi3Instance {
    Log3 {
        cb: log_message,
        env,
    }
    .log(
        FMI3_ERROR,
        "logStatusError",
        "scmflow is a Co-Simulation FMU: Scheduled Execution is not provided",
    );
    std::ptr::null_mut()
}
