//! The physics: elements, contact law, walls, neighbour search and the time step.
//!
//! Nothing here does I/O or knows about the command line, shared memory or recordings.
//! Extend it by adding a wall [`walls::Shape`] (geometry only) or a sub-model in [`law`]
//! (force only); the step in [`world`] composes them.

pub mod isa;
pub mod law;
pub mod neighbor;
pub mod params;
pub mod walls;
pub mod world;

pub use law::{evaluate, ContactOutcome};
pub use params::{ContactParams, MaterialParams, ShearDashpot, StiffnessReading};
pub use walls::{Shape, ShapeError, Wall, WallGeom};
pub use world::{
    auto_dt, Aabb, Body, Load, ModelError, StabilityLimits, StageTimes, World, WorldParams,
    MAX_WALLS,
};
