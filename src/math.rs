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

/// FNV-1a over bytes or 64-bit words: a stable, cheap fingerprint (state digests, configuration
/// names). Not cryptographic.
#[derive(Clone, Copy, Debug)]
pub struct Fnv1a(pub u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    /// Mix in some bytes.
    #[inline]
    pub fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    /// Mix in the bytes of one word (little-endian).
    #[inline]
    pub fn word(&mut self, w: u64) {
        self.bytes(&w.to_le_bytes());
    }
    /// Mix in the exact bits of a vector's components.
    #[inline]
    pub fn vector(&mut self, v: &Vector) {
        for x in v.iter() {
            self.word(x.to_bits());
        }
    }
}
