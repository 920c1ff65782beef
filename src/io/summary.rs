//! `summary.csv`: one row per drum rotation (schema: `schemas/summary.md`).

use crate::scenario::run::RotationRow;

pub const SUMMARY_SCHEMA_VERSION: u32 = 1;

pub const HEADER: &str = "rotation,step,time_s,kinetic_energy_J,mean_speed_m_per_s,coordination,surface_angle_deg,fill_level,state_blake3";

pub fn format_row(r: &RotationRow) -> String {
    format!(
        "{:.6},{},{:.9e},{:.9e},{:.9e},{:.6},{:.4},{:.5},{}",
        r.rotation,
        r.step,
        r.time,
        r.kinetic_energy,
        r.mean_speed,
        r.coordination,
        r.surface_angle_deg,
        r.fill_level,
        r.state_blake3
    )
}

/// The whole file for `rows`: the header line, then one line per row.
pub fn render(rows: &[RotationRow]) -> String {
    let mut s = format!("{HEADER}\n");
    for r in rows {
        s.push_str(&format_row(r));
        s.push('\n');
    }
    s
}
