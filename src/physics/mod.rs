//! Dynamics: interaction laws, stiff-damping treatment, neighbour search and the time step.

pub mod damping;
pub mod laws;
pub mod neighbours;
pub mod step;

pub use step::{DampingTreatment, Engine, NormalParts, PhaseTimes};
