//! The sim-to-real gap diagnosis (issue 8): lab data ([`lab`]) and, with the effect
//! library in `crate::effects`, the calibration–residual–candidate pipeline described in
//! `docs/gap.md`.

pub mod candidates;
pub mod lab;
pub mod observe;
pub mod residuals;
