//! Dynamics: interaction laws, the contact model composed of them, the
//! stiff-damping treatment, neighbour search and the time step.

pub mod contact;
pub mod damping;
pub mod laws;
pub mod neighbours;
pub mod pair_lanes;
pub mod prefetch;
pub mod schedule;
pub mod stability;
pub mod step;
pub mod sweep;

pub use contact::{ContactModel, NormalParts};
pub use damping::DampingTreatment;
pub use step::{Engine, GuardTally, PhaseTimes, StepReport, StepTotals};
