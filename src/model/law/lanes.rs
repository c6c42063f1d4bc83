//! The contact law of [`super::evaluate`] on [`LANES`] contacts at once, without data-dependent
//! branches inside a group of lanes, bit for bit the scalar law.
//!
//! Why: the scalar law is a chain of long-latency operations (a square root and a division for
//! the normal, a division and a root to rotate the history, a root and a division for the
//! slider), and its data-dependent branches (sticking or sliding, new or old contact) defeat
//! the processor's overlap of one contact's chain with the next. Here every stage is a loop
//! over lanes of plain `[Real; L]` arrays: both sides of a branch are computed and the lane's
//! side is selected, so the compiler packs the lanes into vector registers (two lanes with
//! SSE2, four with AVX2) and the chains of four contacts run side by side.
//!
//! **The same bits.** Each lane performs exactly the IEEE operations of the scalar law, in the
//! same order (nalgebra's `dot` is `(a₀b₀ + a₁b₁) + a₂b₂`, its `norm_squared` is `0 + dot`,
//! its `cross` the textbook one; Rust never contracts `a·b + c` into a fused multiply-add).
//! Computing the side a lane does not take is harmless: its value (possibly NaN, from a
//! division by zero) is discarded by the select. One branch is taken for the whole group:
//! when no lane slides, the slider's divisions are skipped, since every select would discard
//! them (law alone on bench A's holding contacts, `bench --kernel`: 14.4 → 11.6 ns a contact).
//! `lanes_equal_the_scalar_law_bit_for_bit`
//! checks every variant of [`ContactParams`] on random contacts against
//! [`super::evaluate`].

// A lane indexes several arrays at once: `for l in 0..L` is the clearest way to say so.
#![allow(clippy::needless_range_loop)]

use crate::math::{Real, Vector};
use crate::model::params::ContactParams;

/// Contacts evaluated together: four `f64` fill one AVX2 register (two SSE2 registers).
pub const LANES: usize = 4;

/// One vector per lane, stored by component.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lanes<const L: usize> {
    /// x components \[lane\].
    pub x: [Real; L],
    /// y components.
    pub y: [Real; L],
    /// z components.
    pub z: [Real; L],
}

impl<const L: usize> Default for Lanes<L> {
    fn default() -> Self {
        Self {
            x: [0.0; L],
            y: [0.0; L],
            z: [0.0; L],
        }
    }
}

impl<const L: usize> Lanes<L> {
    /// Lane `l` as a vector.
    #[inline(always)]
    pub fn get(&self, l: usize) -> Vector {
        Vector::new(self.x[l], self.y[l], self.z[l])
    }

    /// Set lane `l`.
    #[inline(always)]
    pub fn set(&mut self, l: usize, v: &Vector) {
        self.x[l] = v.x;
        self.y[l] = v.y;
        self.z[l] = v.z;
    }

    #[inline(always)]
    fn map(f: impl Fn(usize) -> [Real; 3]) -> Self {
        let mut out = Self::default();
        for l in 0..L {
            let [x, y, z] = f(l);
            out.x[l] = x;
            out.y[l] = y;
            out.z[l] = z;
        }
        out
    }

    #[inline(always)]
    fn at(&self, l: usize) -> [Real; 3] {
        [self.x[l], self.y[l], self.z[l]]
    }
}

/// `a + b` per component (nalgebra's vector sum).
#[inline(always)]
pub fn add<const L: usize>(a: &Lanes<L>, b: &Lanes<L>) -> Lanes<L> {
    Lanes::map(|l| {
        let (a, b) = (a.at(l), b.at(l));
        [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
    })
}

/// `a − b` per component.
#[inline(always)]
pub fn sub<const L: usize>(a: &Lanes<L>, b: &Lanes<L>) -> Lanes<L> {
    Lanes::map(|l| {
        let (a, b) = (a.at(l), b.at(l));
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    })
}

/// `−a` per component (nalgebra's negation: exact, signed zeros flipped).
#[inline(always)]
pub fn neg<const L: usize>(a: &Lanes<L>) -> Lanes<L> {
    Lanes::map(|l| {
        let a = a.at(l);
        [-a[0], -a[1], -a[2]]
    })
}

/// `a * s` per component, one scalar per lane.
#[inline(always)]
pub fn scale<const L: usize>(a: &Lanes<L>, s: &[Real; L]) -> Lanes<L> {
    Lanes::map(|l| {
        let a = a.at(l);
        [a[0] * s[l], a[1] * s[l], a[2] * s[l]]
    })
}

/// `a * s` per component, one scalar for every lane.
#[inline(always)]
pub fn scale_all<const L: usize>(a: &Lanes<L>, s: Real) -> Lanes<L> {
    Lanes::map(|l| {
        let a = a.at(l);
        [a[0] * s, a[1] * s, a[2] * s]
    })
}

/// nalgebra's `a.dot(b)` for 3-vectors: `(a₀b₀ + a₁b₁) + a₂b₂`.
#[inline(always)]
pub fn dot<const L: usize>(a: &Lanes<L>, b: &Lanes<L>) -> [Real; L] {
    std::array::from_fn(|l| a.x[l] * b.x[l] + a.y[l] * b.y[l] + a.z[l] * b.z[l])
}

/// nalgebra's `a.norm_squared()`: `0 + a.dot(a)`.
#[inline(always)]
pub fn norm_squared<const L: usize>(a: &Lanes<L>) -> [Real; L] {
    let d = dot(a, a);
    std::array::from_fn(|l| 0.0 + d[l])
}

/// nalgebra's `a.cross(b)`.
#[inline(always)]
pub fn cross<const L: usize>(a: &Lanes<L>, b: &Lanes<L>) -> Lanes<L> {
    Lanes::map(|l| {
        let (a, b) = (a.at(l), b.at(l));
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    })
}

/// Per lane, `a` where `take`, else `b`.
#[inline(always)]
pub fn select<const L: usize>(take: &[bool; L], a: &Lanes<L>, b: &Lanes<L>) -> Lanes<L> {
    Lanes::map(|l| if take[l] { a.at(l) } else { b.at(l) })
}

/// What [`evaluate_lanes`] gives a lane.
#[derive(Clone, Copy, Debug)]
pub struct LaneOutcome<const L: usize> {
    /// The lane's contact parted ([`super::ContactOutcome::Parted`]); its force, tangential
    /// force and history are then meaningless (the caller clears them).
    pub parted: [bool; L],
    /// Total force on i \[N\] ([`super::ContactOutcome::Holds`]' `force`).
    pub force: Lanes<L>,
    /// Its tangential part \[N\].
    pub tangential: Lanes<L>,
}

/// [`super::evaluate`] on `L` contacts: the same arguments, one per lane, and the same
/// parameters for all. `shear` is updated in place in the lanes that hold.
#[inline(always)]
pub fn evaluate_lanes<const L: usize>(
    p: &ContactParams,
    n: &Lanes<L>,
    overlap: &[Real; L],
    v_rel: &Lanes<L>,
    v_centre: &Lanes<L>,
    shear: &mut Lanes<L>,
    dt: Real,
) -> LaneOutcome<L> {
    // Normal (`normal::normal_force`).
    let v_n = dot(v_rel, n);
    let spring: [Real; L] = std::array::from_fn(|l| p.k_n * overlap[l]);
    let total: [Real; L] = std::array::from_fn(|l| spring[l] + p.c_n * v_n[l]);
    let (parted, f_n): ([bool; L], [Real; L]) = if !p.cohesion {
        (
            std::array::from_fn(|l| overlap[l] <= 0.0),
            std::array::from_fn(|l| total[l].max(0.0)),
        )
    } else if p.tensile_dashpot {
        (std::array::from_fn(|l| total[l] < -p.tensile_cap), total)
    } else {
        (std::array::from_fn(|l| spring[l] < -p.tensile_cap), total)
    };
    // Tangential relative velocity and the slider's cap (`super::evaluate`).
    let v_t = sub(v_rel, &scale(n, &v_n));
    let cap: [Real; L] = if p.coulomb > 0.0 {
        std::array::from_fn(|l| p.coulomb * f_n[l].abs())
    } else {
        [p.shear_cap; L]
    };
    // Shear (`shear::shear_force`, with `v_t_damp = v_t`).
    let tangential = if !p.friction {
        *shear = Lanes::default();
        Lanes::default()
    } else {
        let old2 = norm_squared(shear);
        let proj = sub(shear, &scale(n, &dot(n, shear)));
        let new2 = norm_squared(&proj);
        let kept: [Real; L] = std::array::from_fn(|l| (old2[l] / new2[l]).sqrt());
        let rotated = select(
            &std::array::from_fn(|l| new2[l] > 0.0),
            &scale(&proj, &kept),
            &proj,
        );
        let s = select(&std::array::from_fn(|l| old2[l] > 0.0), &rotated, shear);
        let s = add(&s, &scale_all(&v_t, dt));
        let damp = scale_all(&v_t, p.c_s);
        if p.dashpot_inside_cap {
            let trial = sub(&scale_all(&s, -p.k_s), &damp);
            let mag: [Real; L] = norm_squared(&trial).map(Real::sqrt);
            let sliding: [bool; L] = std::array::from_fn(|l| mag[l] > cap[l]);
            if !sliding.contains(&true) {
                // All lanes stick (the common case in a mortar at rest): the slider's four
                // divisions would all be discarded by the selects below.
                *shear = s;
                return outcome(p, n, v_centre, parted, &f_n, trial);
            }
            let f = scale(&trial, &std::array::from_fn(|l| cap[l] / mag[l]));
            let back = Lanes::map(|l| {
                let (f, d) = (f.at(l), damp.at(l));
                [
                    -(f[0] + d[0]) / p.k_s,
                    -(f[1] + d[1]) / p.k_s,
                    -(f[2] + d[2]) / p.k_s,
                ]
            });
            *shear = select(&sliding, &back, &s);
            select(&sliding, &f, &trial)
        } else {
            let s2 = norm_squared(&s);
            let sliding: [bool; L] =
                std::array::from_fn(|l| p.k_s * p.k_s * s2[l] > cap[l] * cap[l]);
            *shear = if sliding.contains(&true) {
                let shrunk = scale(
                    &s,
                    &std::array::from_fn(|l| cap[l] / (p.k_s * s2[l].sqrt())),
                );
                select(&sliding, &shrunk, &s)
            } else {
                s
            };
            sub(&scale_all(shear, -p.k_s), &damp)
        }
    };
    outcome(p, n, v_centre, parted, &f_n, tangential)
}

/// The viscous term (`viscosity::viscous_force`) and the total force, from the normal and
/// tangential parts.
#[inline(always)]
fn outcome<const L: usize>(
    p: &ContactParams,
    n: &Lanes<L>,
    v_centre: &Lanes<L>,
    parted: [bool; L],
    f_n: &[Real; L],
    tangential: Lanes<L>,
) -> LaneOutcome<L> {
    // Zeros when off, added all the same (as the scalar law adds its zero vector, which
    // turns a −0 sum into +0).
    let viscous = if p.c_v == 0.0 {
        Lanes::default()
    } else {
        let t = sub(v_centre, &scale(n, &dot(n, v_centre)));
        Lanes::map(|l| {
            let t = t.at(l);
            [-t[0] * p.c_v, -t[1] * p.c_v, -t[2] * p.c_v]
        })
    };
    let neg_f_n: [Real; L] = f_n.map(|f| -f);
    let force = add(&add(&scale(n, &neg_f_n), &tangential), &viscous);
    LaneOutcome {
        parted,
        force,
        tangential,
    }
}

/// What the bit-for-bit tests of lanes against scalar forms share (here and in
/// `super::terms`).
#[cfg(test)]
pub(crate) mod testing {
    use crate::math::{Real, Vector};

    /// A small deterministic generator (xorshift), so the tests need no seed file.
    pub(crate) struct Rng(pub u64);
    impl Rng {
        /// Uniform in [−1, 1).
        pub(crate) fn next(&mut self) -> Real {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as Real / (1u64 << 53) as Real * 2.0 - 1.0
        }
        /// A vector of components uniform in [−scale, scale).
        pub(crate) fn vector(&mut self, scale: Real) -> Vector {
            Vector::new(self.next(), self.next(), self.next()) * scale
        }
    }

    /// A vector's bits, to compare without tolerance (signed zeros included).
    pub(crate) fn bits(v: &Vector) -> [u64; 3] {
        [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
    }
}

#[cfg(test)]
mod tests {
    use super::super::{evaluate, ContactOutcome};
    use super::*;
    use crate::model::params::MaterialParams;

    use super::testing::{bits, Rng};

    /// Every variant of the law (all 64 combinations of its six switches), on contacts that
    /// stick, slide, part, have no history, or a history along the normal (whose projection
    /// vanishes): each lane gives the scalar law's outcome and history bit for bit. A new
    /// switch of `ContactParams` must be added here and to `evaluate_lanes` alike.
    #[test]
    fn lanes_equal_the_scalar_law_bit_for_bit() {
        let base = MaterialParams::paper().contact(40.0, 0.5);
        let variants: Vec<ContactParams> = (0..64u32)
            .map(|k| {
                let bit = |b: u32| k & (1 << b) != 0;
                let mut p = base;
                p.dashpot_inside_cap = bit(0);
                p.tensile_dashpot = bit(1);
                p.friction = bit(2);
                p.cohesion = bit(3);
                p.c_v = if bit(4) { 0.03 } else { 0.0 };
                p.coulomb = if bit(5) { 0.5 } else { 0.0 };
                p
            })
            .collect();
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
        let mut compared = [0usize; 2];
        for p in &variants {
            for trial in 0..100 {
                let mut n = Lanes::<LANES>::default();
                let mut v_rel = n;
                let mut v_c = n;
                let mut shear = n;
                let mut overlap = [0.0; LANES];
                let mut scalar_in = Vec::new();
                for l in 0..LANES {
                    let nv = rng.vector(1.0).normalize();
                    // Overlaps from deep to beyond the joint's reach, speeds from creeping
                    // to fast, histories absent, small, large, or along the normal.
                    let ov = rng.next() * 2e-4 * (1.0 + (trial % 3) as Real);
                    let v = rng.vector(if trial % 2 == 0 { 0.01 } else { 1.0 });
                    let vc = rng.vector(0.1);
                    let s = match (trial + l) % 5 {
                        0 => Vector::zeros(),
                        1 => nv * 1e-5,
                        2 => rng.vector(1e-7),
                        3 => -Vector::zeros(),
                        _ => rng.vector(1e-3),
                    };
                    n.set(l, &nv);
                    v_rel.set(l, &v);
                    v_c.set(l, &vc);
                    shear.set(l, &s);
                    overlap[l] = ov;
                    scalar_in.push((nv, ov, v, vc, s));
                }
                let out = evaluate_lanes(p, &n, &overlap, &v_rel, &v_c, &mut shear, 2e-5);
                for (l, (nv, ov, v, vc, mut s)) in scalar_in.into_iter().enumerate() {
                    match evaluate(p, &nv, ov, &v, &vc, &mut s, 2e-5) {
                        ContactOutcome::Parted => {
                            assert!(out.parted[l], "{p:?} lane {l}: should part");
                            compared[0] += 1;
                        }
                        ContactOutcome::Holds { force, tangential } => {
                            assert!(!out.parted[l], "{p:?} lane {l}: should hold");
                            assert_eq!(bits(&out.force.get(l)), bits(&force), "{p:?} force");
                            assert_eq!(
                                bits(&out.tangential.get(l)),
                                bits(&tangential),
                                "{p:?} tangential"
                            );
                            assert_eq!(bits(&shear.get(l)), bits(&s), "{p:?} history");
                            compared[1] += 1;
                        }
                    }
                }
            }
        }
        // Both outcomes were exercised, in numbers.
        assert!(compared[0] > 2000 && compared[1] > 2000, "{compared:?}");
    }
}
