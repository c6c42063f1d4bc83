//! Rolling resistance between elements.
//!
//! **Physics.** The paper's elements roll freely: a contact transmits no moment, so a pile of
//! spheres can flow by rolling with little resistance, which real mortar (angular sand in a
//! paste) does not. The standard DEM remedy is a rolling-resistance moment. This is the
//! directional constant-torque model ("model A" of Ai, Chen, Rotter & Ooi 2011): a moment of
//! magnitude `μ_r R* |F_n|` opposing the relative rolling angular velocity `ω_r` (the part of
//! `ω_i − ω_j` perpendicular to the contact normal), on i, and the opposite on j. To keep the
//! constant torque from making the rotation chatter around zero, it is capped at the moment
//! that would stop `ω_r` in a few steps.
//!
//! **Parameter.** `effects.rolling_resistance = μ_r` \[-\], 0 = off (the paper's model);
//! typical 0.01–0.3 for sands. R* = r/2 for two equal spheres.
//!
//! **Expected direction.** Larger μ_r → less rolling → a smaller spread.
//!
//! Reference: J. Ai, J.-F. Chen, J. M. Rotter, J. Y. Ooi, "Assessment of rolling resistance
//! models in discrete element simulations", Powder Technology 206 (2011) 269–282.

use crate::math::{Real, Vector};
use crate::model::law::lanes::{self, Lanes, LANES};

/// The rolling-resistance torque on i for a contact with lever `mu_r_r = μ_r R*` \[m\], normal
/// force magnitude `f_n` \[N\], relative angular velocity `w_rel = ω_i − ω_j` \[rad/s\] and
/// unit normal `n`.
#[inline]
pub fn torque(
    mu_r_r: Real,
    f_n: Real,
    w_rel: &Vector,
    n: &Vector,
    inertia: Real,
    dt: Real,
) -> Vector {
    let w_r = w_rel - n * w_rel.dot(n);
    let w = w_r.norm();
    if w <= 0.0 {
        return Vector::zeros();
    }
    // At most the moment that stops the relative rolling over 24 steps (an element has about
    // a dozen contacts, each pulling both ways).
    let m = (mu_r_r * f_n).min(inertia * w / (24.0 * dt));
    -w_r * (m / w)
}

/// [`torque`] on [`LANES`] contacts, bit for bit per lane (the same operations in the same
/// order; a lane without rolling gets +0, as the scalar form's early return).
#[inline(always)]
#[allow(clippy::needless_range_loop)] // a lane indexes several arrays at once
pub fn torque_lanes(
    mu_r_r: Real,
    f_n: &[Real; LANES],
    w_rel: &Lanes<LANES>,
    n: &Lanes<LANES>,
    inertia: Real,
    dt: Real,
) -> Lanes<LANES> {
    let w_r = lanes::sub(w_rel, &lanes::scale(n, &lanes::dot(w_rel, n)));
    let w = lanes::norm_squared(&w_r).map(Real::sqrt);
    let mut s = [0.0; LANES];
    for l in 0..LANES {
        let m = (mu_r_r * f_n[l]).min(inertia * w[l] / (24.0 * dt));
        s[l] = m / w[l];
    }
    let t = lanes::scale(&lanes::neg(&w_r), &s);
    lanes::select(&w.map(|w| w <= 0.0), &Lanes::default(), &t)
}

/// The effect's contact sub-model: a lever μ_r R* = μ_r r / 2 (two equal spheres), the torque
/// on i and its opposite on j, from the law's normal force.
pub const TERM: crate::model::law::terms::PairTerm = crate::model::law::terms::PairTerm {
    coefficient: |mu_r, r| mu_r * 0.5 * r,
    apply: |lever, cx, out| {
        let roll = torque(
            lever,
            cx.force.dot(cx.n).abs(),
            cx.w_rel,
            cx.n,
            cx.inertia,
            cx.dt,
        );
        out.add_torques(roll, -roll);
    },
    lanes: Some(|lever, cx, out| {
        let f_n = lanes::dot(cx.force, cx.n).map(Real::abs);
        let roll = torque_lanes(lever, &f_n, cx.w_rel, cx.n, cx.inertia, cx.dt);
        out.add_torques(&roll, &lanes::neg(&roll));
    }),
    coordination: false,
    torques: true,
};

/// The effect's entry in the library (its grid for the diagnosis is in `crate::gap::catalogue`).
pub const EFFECT: super::Effect = super::Effect {
    name: "rolling_resistance",
    path: "effects.rolling_resistance",
    unit: "1",
    off: 0.0,
    range: [0.0, 0.5],
    physical: true,
    relative_to: None,
    direction: super::Direction::Narrower,
    summary: "rolling-resistance moment mu_r R* |F_n| between elements (Ai et al. 2011, model A)",
    pair: Some(&TERM),
    wall: None,
    strength: None,
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opposes_rolling_and_ignores_twist() {
        let n = Vector::z();
        let t = torque(1e-3, 2.0, &Vector::new(3.0, 0.0, 5.0), &n, 1.0, 1e-5);
        assert!(t.x < 0.0 && t.y == 0.0 && t.z == 0.0);
        assert!((t.norm() - 2e-3).abs() < 1e-15);
        assert_eq!(
            torque(1e-3, 2.0, &Vector::new(0.0, 0.0, 5.0), &n, 1.0, 1e-5),
            Vector::zeros()
        );
        // The cap: a tiny rotation is not reversed.
        let t = torque(1.0, 1e6, &Vector::new(1e-3, 0.0, 0.0), &n, 1e-9, 1e-5);
        assert!(t.norm() <= 1e-9 * 1e-3 / (24.0 * 1e-5) * (1.0 + 1e-12));
    }
}
