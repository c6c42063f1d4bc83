//! Integration tests (one binary, as ripgrep does). Each physics test states the closed form it
//! checks and its tolerance.

mod cli;
mod cosim;
mod effects;
mod fmu;
mod gap;
mod lab;
mod live;
mod physics;
mod python;
mod reliability;
mod rheometer;
pub mod runs;
