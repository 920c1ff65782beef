//! The scenario: fill -> settle -> spin-up -> rotate, and the run loop that
//! drives the engine and calls the observers at rotation boundaries.

pub mod custom;
pub mod fill;
pub mod pair;
pub mod run;
pub mod wetting;
