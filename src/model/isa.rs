//! Which instruction set the hot passes run on: the portable x86-64 baseline (SSE2, two `f64`
//! lanes per register) or, where the processor has it, AVX2 (four lanes), chosen once at run
//! time so that one binary runs on any x86-64 and uses the wider registers where they exist.
//!
//! **The same bits on either.** The passes compiled for AVX2 are the same source compiled
//! again; wider registers change how many lanes an instruction carries, never what is computed
//! in a lane (IEEE operations are exact per lane, and Rust never fuses `a·b + c`, so no FMA
//! appears). `runs::avx2_and_the_baseline_are_bit_identical` (tests/runs.rs) runs a whole
//! pipe on both and compares the states bit for bit.
//!
//! `SCMFLOW_ISA=generic` in the environment (or [`force`]) keeps the baseline, for checking
//! that claim or for timing the difference.

use std::sync::atomic::{AtomicU8, Ordering};

/// An instruction set the hot passes can be compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Isa {
    /// The x86-64 baseline (or whatever the target's baseline is).
    Generic,
    /// x86-64 with AVX2, detected at run time.
    Avx2,
}

impl Isa {
    /// Its name, as `SCMFLOW_ISA` spells it and `scmflow bench` prints it.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Generic => "generic",
            Isa::Avx2 => "avx2",
        }
    }
}

const UNSET: u8 = 0;
const GENERIC: u8 = 1;
const AVX2: u8 = 2;
static CHOSEN: AtomicU8 = AtomicU8::new(UNSET);

/// What this processor offers (ignoring `SCMFLOW_ISA` and [`force`]).
pub fn detected() -> Isa {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        return Isa::Avx2;
    }
    Isa::Generic
}

/// The instruction set in use: [`detected`], unless `SCMFLOW_ISA=generic` or [`force`] said
/// otherwise.
#[inline]
pub fn current() -> Isa {
    match CHOSEN.load(Ordering::Relaxed) {
        GENERIC => Isa::Generic,
        AVX2 => Isa::Avx2,
        _ => {
            let wanted = match std::env::var("SCMFLOW_ISA").as_deref() {
                Ok("generic") => Isa::Generic,
                _ => detected(),
            };
            store(wanted);
            wanted
        }
    }
}

/// Use `isa` from now on (for every world of the process); an instruction set the processor
/// lacks falls back to the baseline. Returns the one in use.
pub fn force(isa: Isa) -> Isa {
    let isa = if isa == Isa::Avx2 && detected() != Isa::Avx2 {
        Isa::Generic
    } else {
        isa
    };
    store(isa);
    isa
}

fn store(isa: Isa) {
    CHOSEN.store(
        match isa {
            Isa::Generic => GENERIC,
            Isa::Avx2 => AVX2,
        },
        Ordering::Relaxed,
    );
}

/// Call `$body` (an expression) compiled for the instruction set in use. The expression is
/// placed in two functions, one with AVX2 enabled: everything it inlines (the contact law,
/// nalgebra's arithmetic) is compiled for that set. Captures by reference, like a closure.
macro_rules! dispatch {
    ($body:expr) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx2")]
            unsafe fn wide<R, F: FnOnce() -> R>(f: F) -> R {
                f()
            }
            if $crate::model::isa::current() == $crate::model::isa::Isa::Avx2 {
                // The closure is always inlined into `wide`: left to LLVM, a body grown past
                // its inlining threshold stays a call, compiled without AVX2, and the pass
                // silently runs on the baseline (eight lanes did that: the hot symbol was
                // the closure, with SSE registers only; docs/performance.md, session 24).
                // SAFETY: `current` is `Avx2` only when the processor reports AVX2.
                unsafe {
                    wide(
                        #[inline(always)]
                        || $body,
                    )
                }
            } else {
                $body
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            $body
        }
    }};
}
pub(crate) use dispatch;
