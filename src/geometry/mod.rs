//! Geometry: the drum's facet mesh and its rigid rotation.

pub mod drum_mesh;

pub use drum_mesh::{DrumMesh, Facet, FacetHit, Feature, MAX_WALL_HITS};
