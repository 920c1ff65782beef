//! drum: a deterministic DEM simulator of wet granulation in rotating drums,
//! after Vo et al., "Agglomeration of wet particles in dense granular flows",
//! EPJE 42:127 (2019). See README.md for the architecture.

pub mod analysis;
pub mod cli;
pub mod config;
pub mod geometry;
pub mod granule;
pub mod io;
pub mod model;
pub mod observe;
pub mod physics;
pub mod reduce;
pub mod scenario;
pub mod simulation;
pub mod sweep;
pub mod validation;
