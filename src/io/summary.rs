//! `summary.csv`: one row per drum rotation (schema: `schemas/summary.md`),
//! and `events.csv`: one row per granule event (schema: `schemas/events.md`).
//! Both are the serde form of their row structs ([`RotationRow`],
//! [`GranuleEvent`]) through the `csv` crate, written and read back the same
//! way by the run writer, checkpoints, validation, MCAP and analysis. Floats
//! are written in their shortest round-trip form, so a table read back and
//! written again is byte-identical (what resumed runs rely on).

use crate::granule::GranuleEvent;
use crate::scenario::run::RotationRow;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::Path;

/// Version 3: full-precision floats (shortest round-trip), written by serde.
pub const SUMMARY_SCHEMA_VERSION: u32 = 4;
/// Version 2: full-precision floats (shortest round-trip), written by serde.
pub const EVENTS_SCHEMA_VERSION: u32 = 2;

/// The CSV text of `rows`, header first (the header also when empty).
pub fn to_csv<T: Serialize>(rows: &[T], header: &[&str]) -> Result<String, String> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    w.write_record(header).map_err(|e| e.to_string())?;
    for r in rows {
        w.serialize(r).map_err(|e| e.to_string())?;
    }
    let bytes = w.into_inner().map_err(|e| e.to_string())?;
    String::from_utf8(bytes).map_err(|e| e.to_string())
}

/// Rows of a CSV text with a header line; `origin` names it in errors.
pub fn from_csv<T: DeserializeOwned>(text: &str, origin: &str) -> Result<Vec<T>, String> {
    let mut r = csv::ReaderBuilder::new().from_reader(text.as_bytes());
    r.deserialize()
        .enumerate()
        .map(|(k, row)| row.map_err(|e| format!("{origin}: row {}: {e}", k + 1)))
        .collect()
}

/// Reads a CSV file of rows.
pub fn read_csv<T: DeserializeOwned>(path: &Path) -> Result<Vec<T>, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    from_csv(&text, &path.display().to_string())
}

/// Column names of `summary.csv`, in order.
pub const SUMMARY_COLUMNS: [&str; 22] = [
    "rotation",
    "rotation_since_wetting",
    "step",
    "time_s",
    "kinetic_energy_J",
    "mean_speed_m_per_s",
    "coordination",
    "surface_angle_deg",
    "fill_level",
    "granule_size",
    "accretions",
    "erosions",
    "free_wet",
    "granule_volume_m3",
    "granule_gyration_radius_m",
    "state_blake3",
    "bridges_per_particle",
    "guard_scaled_fraction",
    "guard_min_scale",
    "guard_springs_scaled_fraction",
    "guard_min_spring_scale",
    "schema_version",
];

/// Columns added in summary schema version 3.
pub const SUMMARY_COLUMNS_NEW_IN_V3: [&str; 3] = [
    "bridges_per_particle",
    "guard_scaled_fraction",
    "guard_min_scale",
];

/// Columns added in summary schema version 4.
pub const SUMMARY_COLUMNS_NEW_IN_V4: [&str; 2] =
    ["guard_springs_scaled_fraction", "guard_min_spring_scale"];

/// The columns of summary schema version 2 (checkpoint schema 1): version
/// 4's without the guard and bridge columns.
pub fn summary_columns_v2() -> Vec<&'static str> {
    SUMMARY_COLUMNS
        .iter()
        .copied()
        .filter(|c| {
            !SUMMARY_COLUMNS_NEW_IN_V3.contains(c) && !SUMMARY_COLUMNS_NEW_IN_V4.contains(c)
        })
        .collect()
}

/// Column names of `events.csv`, in order.
pub const EVENT_COLUMNS: [&str; 8] = [
    "step",
    "time_s",
    "rotation",
    "rotation_since_wetting",
    "particle",
    "kind",
    "granule_size",
    "schema_version",
];

pub fn summary_csv(rows: &[RotationRow]) -> Result<String, String> {
    to_csv(rows, &SUMMARY_COLUMNS)
}

pub fn events_csv(events: &[GranuleEvent]) -> Result<String, String> {
    to_csv(events, &EVENT_COLUMNS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::granule::EventKind;

    #[test]
    fn rows_round_trip_through_csv_byte_for_byte() {
        let row = RotationRow {
            rotation: 1.0000000000000002,
            rotation_since_wetting: 0.1,
            step: 7,
            time: 1e-7 * 3.0,
            kinetic_energy: f64::NAN,
            mean_speed: 3.3e-3,
            coordination: 4.2,
            surface_angle_deg: -0.0,
            fill_level: 0.56,
            granule_size: 100,
            accretions: 3,
            erosions: 2,
            free_wet: 200,
            granule_volume: 1e-12,
            granule_gyration_radius: 2e-5,
            state_blake3: "ab".repeat(32),
            bridges_per_particle: 1.25,
            guard_scaled_fraction: 0.5,
            guard_min_scale: 0.125,
            guard_springs_scaled_fraction: 0.25,
            guard_min_spring_scale: 0.5,
            schema_version: SUMMARY_SCHEMA_VERSION,
        };
        let text = summary_csv(std::slice::from_ref(&row)).unwrap();
        assert!(text.starts_with(&SUMMARY_COLUMNS.join(",")));
        let back: Vec<RotationRow> = from_csv(&text, "test").unwrap();
        assert_eq!(back[0].rotation, row.rotation);
        assert!(back[0].kinetic_energy.is_nan());
        assert_eq!(summary_csv(&back).unwrap(), text);
        let ev = GranuleEvent {
            step: 5,
            time: 5e-7,
            rotation: 0.5,
            rotation_since_wetting: 0.25,
            particle: 42,
            kind: EventKind::Erosion,
            granule_size: 99,
            schema_version: EVENTS_SCHEMA_VERSION,
        };
        let text = events_csv(std::slice::from_ref(&ev)).unwrap();
        assert!(text.contains(",erosion,"), "{text}");
        let back: Vec<GranuleEvent> = from_csv(&text, "test").unwrap();
        assert_eq!(back, vec![ev]);
    }
}
