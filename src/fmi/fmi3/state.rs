//! FMU state: `fmi3GetFMUState`, `fmi3SetFMUState`, `fmi3FreeFMUState` and their serialisation.
#![allow(
    non_snake_case,
    missing_docs,
    clippy::missing_safety_doc,
    clippy::too_many_arguments
)]

use super::*;

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFMUState(
    instance: fmi3Instance,
    state: *mut fmi3FMUState,
) -> fmi3Status {
    with(instance, |i| {
        if state.is_null() {
            return bad_args(i, "fmi3GetFMUState");
        }
        match i.inst.comp.get_state() {
            Ok(s) => {
                if !(*state).is_null() && crate::fmi::is_live(crate::fmi::Handle::State, *state) {
                    // FMI: a non-null state is overwritten in place.
                    *((*state) as *mut ComponentSnapshot) = s;
                } else {
                    *state = crate::fmi::register(crate::fmi::Handle::State, s);
                }
                FMI3_OK
            }
            Err(e) => status::<()>(i, Err(e)),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFMUState(
    instance: fmi3Instance,
    state: fmi3FMUState,
) -> fmi3Status {
    with(instance, |i| {
        if state.is_null() || !crate::fmi::is_live(crate::fmi::Handle::State, state) {
            return bad_args(i, "fmi3SetFMUState");
        }
        let s = &*(state as *const ComponentSnapshot);
        let r = i.inst.comp.set_state(s);
        status(i, r)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeFMUState(
    instance: fmi3Instance,
    state: *mut fmi3FMUState,
) -> fmi3Status {
    with(instance, |_| {
        if !state.is_null()
            && !(*state).is_null()
            && crate::fmi::unregister(crate::fmi::Handle::State, *state)
        {
            drop(Box::from_raw(*state as *mut ComponentSnapshot));
            *state = std::ptr::null_mut();
        }
        FMI3_OK
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    instance: fmi3Instance,
    state: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    with(instance, |i| {
        if state.is_null()
            || size.is_null()
            || !crate::fmi::is_live(crate::fmi::Handle::State, state)
        {
            return bad_args(i, "fmi3SerializedFMUStateSize");
        }
        match Component::serialize_state(&*(state as *const ComponentSnapshot)) {
            Ok(b) => {
                *size = b.len();
                FMI3_OK
            }
            Err(e) => status::<()>(i, Err(e)),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    instance: fmi3Instance,
    state: fmi3FMUState,
    out: *mut fmi3Byte,
    size: usize,
) -> fmi3Status {
    with(instance, |i| {
        if state.is_null() || !crate::fmi::is_live(crate::fmi::Handle::State, state) {
            return bad_args(i, "fmi3SerializeFMUState");
        }
        match Component::serialize_state(&*(state as *const ComponentSnapshot)) {
            Ok(b) if b.len() == size && !out.is_null() => {
                std::ptr::copy_nonoverlapping(b.as_ptr(), out, size);
                FMI3_OK
            }
            Ok(b) => {
                let m = format!("fmi3SerializeFMUState: buffer of {size} bytes given, the state needs {} (ask fmi3SerializedFMUStateSize)", b.len());
                i.inst.logger.log(FMI3_ERROR, "logStatusError", &m);
                FMI3_ERROR
            }
            Err(e) => status::<()>(i, Err(e)),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    instance: fmi3Instance,
    bytes: *const fmi3Byte,
    size: usize,
    state: *mut fmi3FMUState,
) -> fmi3Status {
    with(instance, |i| {
        let (Some(b), false) = (slice(bytes, size), state.is_null()) else {
            return bad_args(i, "fmi3DeserializeFMUState");
        };
        match Component::deserialize_state(b) {
            Ok(s) => {
                if !(*state).is_null() && crate::fmi::is_live(crate::fmi::Handle::State, *state) {
                    *((*state) as *mut ComponentSnapshot) = s;
                } else {
                    *state = crate::fmi::register(crate::fmi::Handle::State, s);
                }
                FMI3_OK
            }
            Err(e) => status::<()>(i, Err(e)),
        }
    })
}
