//! The engine's control state and its handling of one command (answered at a step boundary).

use super::*;

/// The engine's control state.
pub(super) struct Control {
    pub(super) paused: bool,
    /// Stop stepping at this step (a STEP or STEP_TO command), then pause.
    pub(super) until_step: Option<u64>,
    pub(super) until_time: Option<f64>,
    pub(super) shutdown: bool,
}

pub(super) fn answer(
    c: &Component,
    run_id: u64,
    cmd: &Command,
    code_: u32,
    reason: &str,
    paused: bool,
) -> Answer {
    let mut a = Answer {
        seq: cmd.seq,
        run_id,
        step: c.simulation().map_or(0, |s| s.world().steps),
        time: c.simulation().map_or(0.0, |s| s.time()),
        code: code_,
        paused: paused as u32,
        ..Default::default()
    };
    a.set_reason(reason);
    a
}

pub(super) fn fmi_code(e: &FmiError) -> u32 {
    match e {
        FmiError::UnknownValueReference(_) => code::UNKNOWN_REFERENCE,
        FmiError::NotFinite { .. } => code::NOT_FINITE,
        FmiError::OutOfRange { .. } => code::OUT_OF_RANGE,
        FmiError::NotSettable { .. } | FmiError::WrongType { .. } => code::NOT_SETTABLE,
        FmiError::WrongState { .. } => code::WRONG_STATE,
        _ => code::OUT_OF_RANGE,
    }
}

/// Handle one command: answer it, and change the run when accepted.
pub(super) fn handle(
    c: &mut Component,
    ctl: &mut Control,
    cmd: &Command,
    run_id: u64,
    pace: Pace,
) -> Answer {
    let ended = c.phase().is_none_or(|p| p.is_final());
    let rej = |c: &Component, code_: u32, why: &str, ctl: &Control| {
        answer(c, run_id, cmd, code_, why, ctl.paused)
    };
    match cmd.kind {
        command::SET => {
            let v = match by_value_reference(cmd.vr) {
                Some(v) if v.kind != catalogue::VariableType::Float64 => {
                    return rej(
                        c,
                        code::NOT_SETTABLE,
                        &format!("{} is not a Float64 variable", v.name),
                        ctl,
                    )
                }
                _ => c.validate_set(cmd.vr, cmd.value),
            };
            match v {
                Err(e) => rej(c, fmi_code(&e), &e.to_string(), ctl),
                Ok(_) if ended => rej(c, code::WRONG_STATE, "the test has ended", ctl),
                Ok(v) => match c.set_float64(&[cmd.vr], &[cmd.value]) {
                    Ok(()) => answer(
                        c,
                        run_id,
                        cmd,
                        code::ACCEPTED,
                        &format!("{} = {} from the next step", v.name, cmd.value),
                        ctl.paused,
                    ),
                    Err(e) => rej(c, fmi_code(&e), &e.to_string(), ctl),
                },
            }
        }
        command::PAUSE => {
            ctl.paused = true;
            answer(c, run_id, cmd, code::ACCEPTED, "paused", true)
        }
        command::RESUME | command::STEP | command::STEP_TO if pace == Pace::Lockstep => rej(
            c,
            code::WRONG_STATE,
            "lockstep pace: the external master steps the engine",
            ctl,
        ),
        command::RESUME | command::STEP | command::STEP_TO if ended => {
            rej(c, code::WRONG_STATE, "the test has ended", ctl)
        }
        command::RESUME => {
            ctl.paused = false;
            ctl.until_step = None;
            ctl.until_time = None;
            answer(c, run_id, cmd, code::ACCEPTED, "running", false)
        }
        command::STEP => {
            if cmd.count == 0 || cmd.count > 100_000_000 {
                return rej(
                    c,
                    code::OUT_OF_RANGE,
                    &format!("step count must be in [1, 1e8], got {}", cmd.count),
                    ctl,
                );
            }
            let now = c.simulation().map_or(0, |s| s.world().steps);
            ctl.paused = false;
            ctl.until_step = Some(now + cmd.count);
            ctl.until_time = None;
            answer(
                c,
                run_id,
                cmd,
                code::ACCEPTED,
                &format!("stepping {} steps", cmd.count),
                false,
            )
        }
        command::STEP_TO => {
            let now = c.time();
            if !cmd.value.is_finite() {
                return rej(
                    c,
                    code::NOT_FINITE,
                    &format!("step-to time must be finite, got {}", cmd.value),
                    ctl,
                );
            }
            if cmd.value <= now || cmd.value > 1e5 {
                return rej(
                    c,
                    code::OUT_OF_RANGE,
                    &format!("step-to time must be in ({now}, 1e5] s, got {}", cmd.value),
                    ctl,
                );
            }
            ctl.paused = false;
            ctl.until_step = None;
            ctl.until_time = Some(cmd.value);
            answer(
                c,
                run_id,
                cmd,
                code::ACCEPTED,
                &format!("stepping to t = {} s", cmd.value),
                false,
            )
        }
        command::STOP => {
            if ended {
                return rej(c, code::WRONG_STATE, "the test has already ended", ctl);
            }
            if let Some(s) = c.simulation_mut() {
                s.stop();
            }
            answer(c, run_id, cmd, code::ACCEPTED, "stopped", ctl.paused)
        }
        command::STATUS => answer(
            c,
            run_id,
            cmd,
            code::ACCEPTED,
            &format!(
                "phase {}{}",
                Phase::name_of(c.phase()),
                if ctl.paused { ", paused" } else { "" }
            ),
            ctl.paused,
        ),
        command::SHUTDOWN => {
            ctl.shutdown = true;
            answer(c, run_id, cmd, code::ACCEPTED, "shutting down", ctl.paused)
        }
        k => rej(
            c,
            code::UNKNOWN_COMMAND,
            &format!("unknown command kind {k}"),
            ctl,
        ),
    }
}
