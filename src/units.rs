//! Internal units: **SI throughout** — metres, kilograms, seconds, newtons, pascals.
//!
//! Conversion happens only where a scenario, the command line or a message is read or written:
//! scenario files are in SI as well; human-facing output (spreads in mm) converts with the helpers
//! below. Sign conventions used by the model:
//! - overlap δ_n > 0 is penetration, δ_n < 0 a gap (a joined contact in tension);
//! - a contact normal `n` points from element i towards element j (or towards the wall);
//! - z is up, gravity is (0, 0, −g).

use crate::math::Real;

/// Standard gravity \[m/s²\].
pub const STANDARD_GRAVITY: Real = 9.81;

/// Metres to millimetres.
#[inline]
pub fn m_to_mm(x: Real) -> Real {
    x * 1000.0
}

/// Millimetres to metres.
#[inline]
pub fn mm_to_m(x: Real) -> Real {
    x / 1000.0
}
