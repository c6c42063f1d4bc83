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
