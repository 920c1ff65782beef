//! `summary.csv`: one row per drum rotation (schema: `schemas/summary.md`),
//! and `events.csv`: one row per granule event (schema: `schemas/events.md`).

use crate::granule::GranuleEvent;
use crate::scenario::run::RotationRow;

pub const SUMMARY_SCHEMA_VERSION: u32 = 2;

pub const HEADER: &str = "rotation,rotation_since_wetting,step,time_s,kinetic_energy_J,mean_speed_m_per_s,coordination,surface_angle_deg,fill_level,granule_size,accretions,erosions,free_wet,granule_volume_m3,granule_gyration_radius_m,state_blake3,schema_version";

pub fn format_row(r: &RotationRow) -> String {
    format!(
        "{:.6},{:.6},{},{:.9e},{:.9e},{:.9e},{:.6},{:.4},{:.5},{},{},{},{},{:.9e},{:.9e},{},{SUMMARY_SCHEMA_VERSION}",
        r.rotation,
        r.rotation_since_wetting,
        r.step,
        r.time,
        r.kinetic_energy,
        r.mean_speed,
        r.coordination,
        r.surface_angle_deg,
        r.fill_level,
        r.granule_size,
        r.accretions,
        r.erosions,
        r.free_wet,
        r.granule_volume,
        r.granule_gyration_radius,
        r.state_blake3
    )
}

pub const EVENTS_SCHEMA_VERSION: u32 = 1;

pub const EVENTS_HEADER: &str =
    "step,time_s,rotation,rotation_since_wetting,particle,kind,granule_size,schema_version";

/// One line of `events.csv`.
pub fn format_event(e: &GranuleEvent) -> String {
    format!(
        "{},{:.9e},{:.6},{:.6},{},{},{},{EVENTS_SCHEMA_VERSION}",
        e.step,
        e.time,
        e.rotation,
        e.rotation_since_wetting,
        e.particle,
        e.kind.name(),
        e.granule_size
    )
}
