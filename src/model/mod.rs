//! The simulation state: everything the next step reads, and its canonical hash.

pub mod hash;
pub mod rng;
pub mod snapshot;
pub mod state;

/// 3-vector of f64 [SI units of whatever it holds].
pub type Vec3 = nalgebra::Vector3<f64>;

pub use state::{Particles, Phase, State, WallContacts};
