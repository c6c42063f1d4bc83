//! # scmflow-interface
//!
//! The contract between scmflow and everything outside it: the variable catalogue (value
//! references, names, units, causality), shared by `scmflow run --set`, the co-simulation
//! component, the FMU's `modelDescription.xml` and the live service. It depends on no engine
//! code, so a client can build against it alone.

#![warn(missing_docs)]

pub mod catalogue;
pub mod ipc;
pub mod record;

pub use catalogue::{Causality, Variability, Variable, VariableType, CATALOGUE, FRONT_BINS};
