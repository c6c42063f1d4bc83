//! `fmi3Get*` and `fmi3Set*` of every type, and the variable dependencies.
#![allow(
    non_snake_case,
    missing_docs,
    clippy::missing_safety_doc,
    clippy::too_many_arguments
)]

use super::*;

macro_rules! unsupported_get_set {
    ($($get:ident $set:ident $t:ty, $what:literal;)*) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $get(instance: fmi3Instance, _vr: *const fmi3ValueReference, _nvr: usize, _v: *mut $t, _n: usize) -> fmi3Status {
            with(instance, |i| refuse(i, concat!("a ", $what, " variable (this FMU has none)")))
        }
        #[no_mangle]
        pub unsafe extern "C" fn $set(instance: fmi3Instance, _vr: *const fmi3ValueReference, _nvr: usize, _v: *const $t, _n: usize) -> fmi3Status {
            with(instance, |i| refuse(i, concat!("a ", $what, " variable (this FMU has none)")))
        }
    )*};
}
unsupported_get_set! {
    fmi3GetFloat32 fmi3SetFloat32 fmi3Float32, "Float32";
    fmi3GetInt8 fmi3SetInt8 fmi3Int8, "Int8";
    fmi3GetUInt8 fmi3SetUInt8 fmi3UInt8, "UInt8";
    fmi3GetInt16 fmi3SetInt16 fmi3Int16, "Int16";
    fmi3GetUInt16 fmi3SetUInt16 fmi3UInt16, "UInt16";
    fmi3GetInt32 fmi3SetInt32 fmi3Int32, "Int32";
    fmi3GetUInt32 fmi3SetUInt32 fmi3UInt32, "UInt32";
    fmi3GetUInt64 fmi3SetUInt64 fmi3UInt64, "UInt64";
    fmi3GetString fmi3SetString fmi3String, "String";
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(
    instance: fmi3Instance,
    vrs: *const fmi3ValueReference,
    nvr: usize,
    values: *mut fmi3Float64,
    n: usize,
) -> fmi3Status {
    with(instance, |i| {
        match (slice(vrs, nvr), slice_mut(values, n)) {
            (Some(vr), Some(v)) => {
                let r = i.inst.comp.get_float64(vr, v);
                status(i, r)
            }
            _ => bad_args(i, "fmi3GetFloat64"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(
    instance: fmi3Instance,
    vrs: *const fmi3ValueReference,
    nvr: usize,
    values: *const fmi3Float64,
    n: usize,
) -> fmi3Status {
    with(instance, |i| match (slice(vrs, nvr), slice(values, n)) {
        (Some(vr), Some(v)) => {
            let r = i.inst.comp.set_float64(vr, v);
            status(i, r)
        }
        _ => bad_args(i, "fmi3SetFloat64"),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetInt64(
    instance: fmi3Instance,
    vrs: *const fmi3ValueReference,
    nvr: usize,
    values: *mut fmi3Int64,
    n: usize,
) -> fmi3Status {
    with(instance, |i| {
        match (slice(vrs, nvr), slice_mut(values, n)) {
            (Some(vr), Some(v)) => {
                let r = i.inst.comp.get_int64(vr, v);
                status(i, r)
            }
            _ => bad_args(i, "fmi3GetInt64"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetInt64(
    instance: fmi3Instance,
    vrs: *const fmi3ValueReference,
    nvr: usize,
    values: *const fmi3Int64,
    n: usize,
) -> fmi3Status {
    with(instance, |i| match (slice(vrs, nvr), slice(values, n)) {
        (Some(vr), Some(v)) => {
            let r = i.inst.comp.set_int64(vr, v);
            status(i, r)
        }
        _ => bad_args(i, "fmi3SetInt64"),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetBoolean(
    instance: fmi3Instance,
    vrs: *const fmi3ValueReference,
    nvr: usize,
    values: *mut fmi3Boolean,
    n: usize,
) -> fmi3Status {
    with(instance, |i| {
        match (slice(vrs, nvr), slice_mut(values, n)) {
            (Some(vr), Some(v)) => {
                let r = i.inst.comp.get_boolean(vr, v);
                status(i, r)
            }
            _ => bad_args(i, "fmi3GetBoolean"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetBoolean(
    instance: fmi3Instance,
    vrs: *const fmi3ValueReference,
    _nvr: usize,
    _values: *const fmi3Boolean,
    _n: usize,
) -> fmi3Status {
    with(instance, |i| {
        let vr = slice(vrs, 1).and_then(|v| v.first().copied()).unwrap_or(0);
        let r = i.inst.comp.validate_set(vr, 0.0).map(|_| ());
        if r.is_err() {
            return status(i, r);
        }
        refuse(i, "setting a Boolean")
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetBinary(
    instance: fmi3Instance,
    _vr: *const fmi3ValueReference,
    _nvr: usize,
    _sizes: *mut usize,
    _v: *mut fmi3Binary,
    _n: usize,
) -> fmi3Status {
    with(instance, |i| {
        refuse(i, "a Binary variable (this FMU has none)")
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetBinary(
    instance: fmi3Instance,
    _vr: *const fmi3ValueReference,
    _nvr: usize,
    _sizes: *const usize,
    _v: *const fmi3Binary,
    _n: usize,
) -> fmi3Status {
    with(instance, |i| {
        refuse(i, "a Binary variable (this FMU has none)")
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetClock(
    instance: fmi3Instance,
    _vr: *const fmi3ValueReference,
    _nvr: usize,
    _v: *mut fmi3Clock,
) -> fmi3Status {
    with(instance, |i| refuse(i, "clocks"))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetClock(
    instance: fmi3Instance,
    _vr: *const fmi3ValueReference,
    _nvr: usize,
    _v: *const fmi3Clock,
) -> fmi3Status {
    with(instance, |i| refuse(i, "clocks"))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
    instance: fmi3Instance,
    _vr: fmi3ValueReference,
    _n: *mut usize,
) -> fmi3Status {
    with(instance, |i| refuse(i, "variable dependencies"))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetVariableDependencies(
    instance: fmi3Instance,
    _dependent: fmi3ValueReference,
    _a: *mut usize,
    _b: *mut fmi3ValueReference,
    _c: *mut usize,
    _d: *mut fmi3DependencyKind,
    _n: usize,
) -> fmi3Status {
    with(instance, |i| refuse(i, "variable dependencies"))
}
