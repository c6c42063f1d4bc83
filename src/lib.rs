//! # scmflow
//!
//! A discrete element (DEM) engine for fresh self-compacting mortar, implementing the model of
//! Huang, An, Obara and Ouchi ("Numerical Modeling of Self-Compacting Mortar Flow Using Discrete
//! Element Method"): 5 mm mortar elements joined by spring–dashpot–slider contacts with a tensile
//! joint, governed by the shear strength f_s and the damping coefficient h.
//!
//! Layout (see `docs/ARCHITECTURE.md`): [`model`] is the physics and does no I/O;
//! [`scenario`] reads and validates TOML scenarios; [`apparatus`] builds the test set-ups and
//! fills them; [`metrics`] measures the flow; [`sim`] drives a run step by step.
//!
//! ```
//! use scmflow::scenario::Scenario;
//! let mut sc = Scenario::builtin("mortar-cone").unwrap();
//! sc.apply_set("procedure.max_time=0.002").unwrap();
//! sc.apply_set("apparatus.height=0.02").unwrap();
//! let out = scmflow::sim::Simulation::new(&sc).unwrap().run_to_end(|_| {}).unwrap();
//! assert!(out.elements > 0);
//! ```

#![warn(missing_docs)]

pub mod apparatus;
pub mod bench;
pub mod calibrate;
pub mod cosim;
pub mod effects;
pub mod fmi;
pub mod gap;
pub mod hugepages;
pub mod math;
pub mod metrics;
pub mod model;
pub mod output;
#[cfg(feature = "record")]
pub mod record;
pub mod report;
pub mod reproduce;
pub mod rheometer;
pub mod scenario;
#[cfg(feature = "live")]
pub mod service;
pub mod signals;
pub mod sim;
pub mod study;
pub mod units;
