//! `events.mcap` (schema: `schemas/events.md`): the granule events and one
//! summary message per rotation as JSON messages with JSON Schemas, for
//! Foxglove and Python's `mcap`. log_time = publish_time = simulated time in
//! ns. Byte-reproducible: pinned library string, single-threaded zstd, keys in
//! sorted order, times from the simulation only. Built from the same rows as
//! `events.csv` and `summary.csv`, so a resumed run writes the same bytes.

use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions};
use std::collections::BTreeMap;
use std::path::Path;

pub const EVENTS_MCAP_SCHEMA_VERSION: u32 = 1;
/// Pinned so that the bytes do not change with the mcap crate's version.
pub const LIBRARY: &str = "drum-events/1";

const EVENT_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"drum.GranuleEvent","type":"object","properties":{"step":{"type":"integer"},"time_s":{"type":"number"},"rotation":{"type":"number"},"rotation_since_wetting":{"type":"number"},"particle":{"type":"integer"},"kind":{"enum":["accretion","erosion"]},"granule_size":{"type":"integer"}},"required":["step","time_s","rotation","rotation_since_wetting","particle","kind","granule_size"]}"#;

const ROTATION_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"drum.Rotation","type":"object","properties":{"step":{"type":"integer"},"time_s":{"type":"number"},"rotation":{"type":"number"},"rotation_since_wetting":{"type":"number"},"granule_size":{"type":"integer"},"accretions":{"type":"integer"},"erosions":{"type":"integer"},"free_wet":{"type":"integer"},"surface_angle_deg":{"type":"number"},"state_blake3":{"type":"string"}},"required":["step","time_s","rotation","granule_size","accretions","erosions"]}"#;

fn num(v: &str) -> serde_json::Value {
    v.parse::<u64>()
        .map(serde_json::Value::from)
        .or_else(|_| v.parse::<f64>().map(serde_json::Value::from))
        .unwrap_or_else(|_| serde_json::Value::from(v))
}

fn ns(seconds: &str) -> u64 {
    (seconds.parse::<f64>().unwrap_or(0.0) * 1e9).round() as u64
}

/// Writes `events.mcap` from the CSV rows (without headers) of
/// `events.csv` and `summary.csv`.
pub fn write(
    path: &Path,
    summary_header: &str,
    summary_lines: &[String],
    event_lines: &[String],
) -> Result<(), String> {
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
        const EVENT_KEYS: [&str; 7] = [
            "step",
            "time_s",
            "rotation",
            "rotation_since_wetting",
            "particle",
            "kind",
            "granule_size",
        ];
        let header: Vec<&str> = summary_header.split(',').collect();
        let keep = [
            "step",
            "time_s",
            "rotation",
            "rotation_since_wetting",
            "granule_size",
            "accretions",
            "erosions",
            "free_wet",
            "surface_angle_deg",
            "state_blake3",
        ];
        // Merge both streams in time order (events before the row of the same step).
        let mut messages: Vec<(u64, u8, u32, Vec<u8>)> = Vec::new();
        for (k, line) in event_lines.iter().enumerate() {
            let f: Vec<&str> = line.split(',').collect();
            let obj: serde_json::Map<String, serde_json::Value> = EVENT_KEYS
                .iter()
                .zip(&f)
                .map(|(key, v)| (key.to_string(), num(v)))
                .collect();
            let t = ns(f.get(1).copied().unwrap_or("0"));
            messages.push((
                t,
                0,
                k as u32,
                serde_json::to_vec(&obj).map_err(|e| e.to_string())?,
            ));
        }
        for (k, line) in summary_lines.iter().enumerate() {
            let f: Vec<&str> = line.split(',').collect();
            let obj: serde_json::Map<String, serde_json::Value> = header
                .iter()
                .zip(&f)
                .filter(|(h, _)| keep.contains(h))
                .map(|(h, v)| {
                    (
                        h.to_string(),
                        if *h == "state_blake3" {
                            serde_json::Value::from(*v)
                        } else {
                            num(v)
                        },
                    )
                })
                .collect();
            let t = obj
                .get("time_s")
                .and_then(|v| v.as_f64())
                .map_or(0, |s| (s * 1e9).round() as u64);
            messages.push((
                t,
                1,
                k as u32,
                serde_json::to_vec(&obj).map_err(|e| e.to_string())?,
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
