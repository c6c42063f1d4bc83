//! Flow-front and funnel metrics, computed from element positions between steps.
//!
//! - [`front`]: flow-front radius in angular bins, robust to a few stray elements; d1, d2, Γm.
//! - [`Discharge`]: funnel discharge, funnel time and jamming.
//! - [`Arrest`]: the end of a spread test.
//!
//! Wall loads come straight from the world ([`crate::model::World::wall_loads`]).

mod arrest;
mod front;
mod funnel;

pub use arrest::Arrest;
pub use front::{front, front_dropping, gamma_m, main_body, Front};
pub use funnel::{Discharge, DischargeState};
