//! Numeric aliases used everywhere (the rapier/parry habit: one place to change precision).

/// Floating-point type of every physical quantity.
pub type Real = f64;
/// A 3-vector of [`Real`].
pub type Vector = nalgebra::Vector3<Real>;

/// The zero vector.
#[inline(always)]
pub fn zero() -> Vector {
    Vector::zeros()
}

/// A number as a person types it: Rust's shortest round-trip form (`1.3`, `-2`, `0.0001`),
/// switching to exponent notation outside 1e-5 ≤ |x| < 1e16 (`1e300`, not 301 digits).
pub fn short_number(x: Real) -> String {
    let a = x.abs();
    if x.is_finite() && a != 0.0 && !(1e-5..1e16).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}
