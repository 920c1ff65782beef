//! `events.mcap` (schema: `schemas/events.md`): the granule events and one
//! summary message per rotation as JSON messages with JSON Schemas, for
//! Foxglove and Python's `mcap`. log_time = publish_time = simulated time in
//! ns. Byte-reproducible: pinned library string, single-threaded zstd, keys in
//! the row structs' order, times from the simulation only. Built from the same rows as
//! `events.csv` and `summary.csv`, so a resumed run writes the same bytes.

use crate::granule::GranuleEvent;
use crate::scenario::run::RotationRow;
use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions};
use std::collections::BTreeMap;
use std::path::Path;

pub const EVENTS_MCAP_SCHEMA_VERSION: u32 = 2;
/// Pinned so that the bytes do not change with the mcap crate's version.
pub const LIBRARY: &str = "drum-events/1";

const EVENT_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"drum.GranuleEvent","type":"object","properties":{"step":{"type":"integer"},"time_s":{"type":"number"},"rotation":{"type":"number"},"rotation_since_wetting":{"type":"number"},"particle":{"type":"integer"},"kind":{"enum":["accretion","erosion"]},"granule_size":{"type":"integer"}},"required":["step","time_s","rotation","rotation_since_wetting","particle","kind","granule_size"]}"#;

const ROTATION_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"drum.Rotation","type":"object","properties":{"step":{"type":"integer"},"time_s":{"type":"number"},"rotation":{"type":"number"},"rotation_since_wetting":{"type":"number"},"granule_size":{"type":"integer"},"accretions":{"type":"integer"},"erosions":{"type":"integer"},"free_wet":{"type":"integer"},"surface_angle_deg":{"type":"number"},"state_blake3":{"type":"string"}},"required":["step","time_s","rotation","granule_size","accretions","erosions"]}"#;

/// The rotation message: the granule columns of a summary row.
#[derive(serde::Serialize)]
struct RotationMessage<'a> {
    step: u64,
    time_s: f64,
    rotation: f64,
    rotation_since_wetting: f64,
    granule_size: u64,
    accretions: u64,
    erosions: u64,
    free_wet: u64,
    surface_angle_deg: f64,
    state_blake3: &'a str,
}

/// Log time of a message: simulated time in integer nanoseconds.
fn ns(seconds: f64) -> u64 {
    (seconds * 1e9).round() as u64
}

/// Writes `events.mcap` from the run's tables (rebuilt whole each time, so a
/// resumed run reproduces the uninterrupted run's bytes).
pub fn write(path: &Path, rows: &[RotationRow], events: &[GranuleEvent]) -> Result<(), String> {
    let err = |e: mcap::McapError| format!("{}: {e}", path.display());
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    {
        let file = std::fs::File::create(&tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;
        let mut w = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .compression_level(3)
            .compression_threads(0)
            .profile("")
            .library(LIBRARY)
            .create(std::io::BufWriter::new(file))
            .map_err(err)?;
        let mut meta = BTreeMap::new();
        meta.insert(
            "schema_version".to_string(),
            EVENTS_MCAP_SCHEMA_VERSION.to_string(),
        );
        let s_event = w
            .add_schema("drum.GranuleEvent", "jsonschema", EVENT_SCHEMA.as_bytes())
            .map_err(err)?;
        let c_event = w
            .add_channel(s_event, "/granule/events", "json", &meta)
            .map_err(err)?;
        let s_rot = w
            .add_schema("drum.Rotation", "jsonschema", ROTATION_SCHEMA.as_bytes())
            .map_err(err)?;
        let c_rot = w
            .add_channel(s_rot, "/granule/rotation", "json", &meta)
            .map_err(err)?;
        let json = |e: serde_json::Error| e.to_string();
        let mut messages: Vec<(u64, u8, u32, Vec<u8>)> = Vec::new();
        for (k, e) in events.iter().enumerate() {
            messages.push((
                ns(e.time),
                0,
                k as u32,
                serde_json::to_vec(e).map_err(json)?,
            ));
        }
        for (k, r) in rows.iter().enumerate() {
            let m = RotationMessage {
                step: r.step,
                time_s: r.time,
                rotation: r.rotation,
                rotation_since_wetting: r.rotation_since_wetting,
                granule_size: r.granule_size,
                accretions: r.accretions,
                erosions: r.erosions,
                free_wet: r.free_wet,
                surface_angle_deg: r.surface_angle_deg,
                state_blake3: &r.state_blake3,
            };
            messages.push((
                ns(r.time),
                1,
                k as u32,
                serde_json::to_vec(&m).map_err(json)?,
            ));
        }
        messages.sort_by_key(|(t, kind, seq, _)| (*t, *kind, *seq));
        for (t, kind, seq, data) in messages {
            let channel_id = if kind == 0 { c_event } else { c_rot };
            w.write_to_known_channel(
                &MessageHeader {
                    channel_id,
                    sequence: seq,
                    log_time: t,
                    publish_time: t,
                },
                &data,
            )
            .map_err(err)?;
        }
        w.finish().map_err(err)?;
    }
    std::fs::rename(&tmp, path).map_err(|e| format!("cannot rename {}: {e}", tmp.display()))
}
