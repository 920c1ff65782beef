//! HDF5 checkpoints (schema: `schemas/checkpoint.md`): the complete state in
//! canonical form ([`Snapshot`]), the configuration, the program version, the
//! writers' tables so far, and `state_blake3` as a root attribute. Written to
//! a temporary name and renamed; object time tracking is off on the file, every
//! group and every dataset, so identical states give identical bytes (with the
//! same HDF5 library).

use crate::config::{Config, Params};
use crate::model::hash::state_blake3;
use crate::model::snapshot::Snapshot;
use crate::model::state::WetState;
use crate::model::State;
use hdf5_metno as hdf5;
use hdf5_metno::types::VarLenUnicode;
use std::path::Path;
use std::str::FromStr;

pub const CHECKPOINT_SCHEMA_VERSION: u32 = 1;
pub const KIND: &str = "drum-checkpoint";

/// Everything a checkpoint holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    pub snapshot: Snapshot,
    pub config_toml: String,
    pub program_version: String,
    pub state_blake3: String,
    pub step: u64,
    pub time: f64,
    pub rotation: f64,
    /// `summary.csv` rows and `events.csv` rows written so far (no header).
    pub summary_lines: Vec<String>,
    pub event_lines: Vec<String>,
}

impl Checkpoint {
    pub fn new(
        state: &State,
        params: &Params,
        config: &Config,
        summary_lines: &[String],
        event_lines: &[String],
    ) -> Result<Self, String> {
        Ok(Checkpoint {
            snapshot: Snapshot::from_state(state),
            config_toml: toml::to_string(config)
                .map_err(|e| format!("cannot encode the config: {e}"))?,
            program_version: format!("drum {}", env!("CARGO_PKG_VERSION")),
            state_blake3: state_blake3(state),
            step: state.step,
            time: state.step as f64 * params.dt,
            rotation: state.rotations(params.steps_per_rotation),
            summary_lines: summary_lines.to_vec(),
            event_lines: event_lines.to_vec(),
        })
    }
}

fn flat3(v: &[[f64; 3]]) -> Vec<f64> {
    v.iter().flat_map(|a| a.iter().copied()).collect()
}

fn unflat3(v: Vec<f64>, name: &str) -> Result<Vec<[f64; 3]>, String> {
    if !v.len().is_multiple_of(3) {
        return Err(format!("{name} does not have 3 columns"));
    }
    Ok(v.chunks(3).map(|c| [c[0], c[1], c[2]]).collect())
}

fn h5err(context: &str) -> impl Fn(hdf5::Error) -> String + '_ {
    move |e| format!("{context}: {e}")
}

fn put_scalar<T: hdf5::H5Type>(loc: &hdf5::Location, name: &str, v: T) -> Result<(), String> {
    loc.new_attr::<T>()
        .create(name)
        .and_then(|a| a.write_scalar(&v))
        .map_err(h5err(name))
}

fn put_str(loc: &hdf5::Location, name: &str, v: &str) -> Result<(), String> {
    let s = VarLenUnicode::from_str(v).map_err(|e| format!("{name}: {e}"))?;
    loc.new_attr::<VarLenUnicode>()
        .shape(())
        .create(name)
        .and_then(|a| a.write_scalar(&s))
        .map_err(h5err(name))
}

fn put_data<T: hdf5::H5Type>(
    group: &hdf5::Group,
    name: &str,
    data: &[T],
    columns: usize,
) -> Result<(), String> {
    let builder = group
        .new_dataset_builder()
        .obj_track_times(false)
        .empty::<T>();
    let ds = if columns == 1 {
        builder.shape(data.len()).create(name)
    } else {
        builder.shape((data.len() / columns, columns)).create(name)
    }
    .map_err(h5err(name))?;
    ds.write_raw(data).map_err(h5err(name))
}

fn group(file: &hdf5::File, name: &str) -> Result<hdf5::Group, String> {
    file.create_group_builder()
        .obj_track_times(false)
        .create(name)
        .map_err(h5err(name))
}

/// Writes `ckpt` to `path` (via `path.tmp` and a rename).
pub fn write(path: &Path, ckpt: &Checkpoint) -> Result<(), String> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    {
        let file = hdf5::File::with_options()
            .with_fcpl(|p| p.obj_track_times(false))
            .create(&tmp)
            .map_err(h5err(&tmp.display().to_string()))?;
        let s = &ckpt.snapshot;
        put_str(&file, "kind", KIND)?;
        put_scalar(&file, "schema_version", CHECKPOINT_SCHEMA_VERSION)?;
        put_str(&file, "program_version", &ckpt.program_version)?;
        put_str(&file, "state_blake3", &ckpt.state_blake3)?;
        put_scalar(&file, "step", ckpt.step)?;
        put_scalar(&file, "time", ckpt.time)?;
        put_scalar(&file, "rotation", ckpt.rotation)?;
        put_scalar(&file, "n_particles", s.position.len() as u64)?;
        put_str(&file, "config_toml", &ckpt.config_toml)?;

        let g = group(&file, "scenario")?;
        put_scalar(&g, "phase", s.phase)?;
        put_scalar(&g, "spin_start_step", s.spin_start_step)?;
        put_scalar(&g, "rng_fill_counter", s.rng_fill_counter)?;
        put_scalar(&g, "wetted", s.wetting.is_some() as u8)?;
        let w = s.wetting.unwrap_or(WetState {
            step: 0,
            rng_counter: 0,
            initial_size: 0,
            n_plus: 0,
            n_minus: 0,
        });
        put_scalar(&g, "wetting_step", w.step)?;
        put_scalar(&g, "rng_wetting_counter", w.rng_counter)?;
        put_scalar(&g, "granule_initial_size", w.initial_size)?;
        put_scalar(&g, "accretions", w.n_plus)?;
        put_scalar(&g, "erosions", w.n_minus)?;

        let g = group(&file, "particles")?;
        put_data(&g, "position", &flat3(&s.position), 3)?;
        put_data(&g, "velocity", &flat3(&s.velocity), 3)?;
        put_data(&g, "angular_velocity", &flat3(&s.angular_velocity), 3)?;
        put_data(&g, "force", &flat3(&s.force), 3)?;
        put_data(&g, "torque", &flat3(&s.torque), 3)?;
        put_data(&g, "radius", &s.radius, 1)?;
        put_data(&g, "mass", &s.mass, 1)?;
        put_data(&g, "inertia", &s.inertia, 1)?;
        put_data(&g, "class", &s.class, 1)?;
        put_data(&g, "wet", &s.wet, 1)?;
        put_data(&g, "granule", &s.granule, 1)?;

        let g = group(&file, "contacts")?;
        let ids: Vec<u32> = s
            .contact_ids
            .iter()
            .flat_map(|p| p.iter().copied())
            .collect();
        put_data(&g, "ids", &ids, 2)?;
        put_data(&g, "spring", &flat3(&s.contact_spring), 3)?;
        put_data(&g, "bridge", &s.contact_bridge, 1)?;

        let g = group(&file, "walls")?;
        put_data(&g, "particle", &s.wall_particle, 1)?;
        put_data(&g, "facet", &s.wall_facet, 1)?;
        put_data(&g, "spring", &flat3(&s.wall_spring), 3)?;

        let g = group(&file, "writers")?;
        let text = |lines: &[String]| -> Vec<u8> {
            let mut t = String::new();
            for l in lines {
                t.push_str(l);
                t.push('\n');
            }
            t.into_bytes()
        };
        put_data(&g, "summary_csv", &text(&ckpt.summary_lines), 1)?;
        put_data(&g, "events_csv", &text(&ckpt.event_lines), 1)?;
        file.flush().map_err(h5err("flush"))?;
    }
    std::fs::rename(&tmp, path)
        .map_err(|e| format!("cannot rename {} to {}: {e}", tmp.display(), path.display()))
}

fn get_scalar<T: hdf5::H5Type>(loc: &hdf5::Location, name: &str) -> Result<T, String> {
    loc.attr(name)
        .and_then(|a| a.read_scalar::<T>())
        .map_err(|e| format!("attribute `{name}`: {e}"))
}

fn get_str(loc: &hdf5::Location, name: &str) -> Result<String, String> {
    get_scalar::<VarLenUnicode>(loc, name).map(|s| s.as_str().to_string())
}

fn get_data<T: hdf5::H5Type>(file: &hdf5::File, name: &str) -> Result<Vec<T>, String> {
    file.dataset(name)
        .and_then(|d| d.read_raw::<T>())
        .map_err(|e| format!("dataset `{name}`: {e}"))
}

fn lines(bytes: Vec<u8>, name: &str) -> Result<Vec<String>, String> {
    let text = String::from_utf8(bytes).map_err(|_| format!("{name} is not UTF-8"))?;
    Ok(text.lines().map(str::to_string).collect())
}

/// Reads a checkpoint; any missing, truncated or malformed part is an error
/// naming it, never a panic.
pub fn read(path: &Path) -> Result<Checkpoint, String> {
    let file = hdf5::File::open(path).map_err(|e| {
        format!(
            "{} is not a readable HDF5 file (truncated or corrupted?): {e}",
            path.display()
        )
    })?;
    let kind = get_str(&file, "kind")?;
    if kind != KIND {
        return Err(format!(
            "{} is a `{kind}` file, not a `{KIND}`",
            path.display()
        ));
    }
    let version: u32 = get_scalar(&file, "schema_version")?;
    if version != CHECKPOINT_SCHEMA_VERSION {
        return Err(format!(
            "{}: checkpoint schema version {version}, this drum reads version {CHECKPOINT_SCHEMA_VERSION}",
            path.display()
        ));
    }
    let g = file
        .group("scenario")
        .map_err(|e| format!("group `scenario`: {e}"))?;
    let wetted: u8 = get_scalar(&g, "wetted")?;
    let wetting = if wetted != 0 {
        Some(WetState {
            step: get_scalar(&g, "wetting_step")?,
            rng_counter: get_scalar(&g, "rng_wetting_counter")?,
            initial_size: get_scalar(&g, "granule_initial_size")?,
            n_plus: get_scalar(&g, "accretions")?,
            n_minus: get_scalar(&g, "erosions")?,
        })
    } else {
        None
    };
    let ids: Vec<u32> = get_data(&file, "contacts/ids")?;
    if !ids.len().is_multiple_of(2) {
        return Err("contacts/ids does not have 2 columns".into());
    }
    let snapshot = Snapshot {
        step: get_scalar(&file, "step")?,
        phase: get_scalar(&g, "phase")?,
        spin_start_step: get_scalar(&g, "spin_start_step")?,
        rng_fill_counter: get_scalar(&g, "rng_fill_counter")?,
        wetting,
        position: unflat3(get_data(&file, "particles/position")?, "particles/position")?,
        velocity: unflat3(get_data(&file, "particles/velocity")?, "particles/velocity")?,
        angular_velocity: unflat3(
            get_data(&file, "particles/angular_velocity")?,
            "particles/angular_velocity",
        )?,
        force: unflat3(get_data(&file, "particles/force")?, "particles/force")?,
        torque: unflat3(get_data(&file, "particles/torque")?, "particles/torque")?,
        radius: get_data(&file, "particles/radius")?,
        mass: get_data(&file, "particles/mass")?,
        inertia: get_data(&file, "particles/inertia")?,
        class: get_data(&file, "particles/class")?,
        wet: get_data(&file, "particles/wet")?,
        granule: get_data(&file, "particles/granule")?,
        contact_ids: ids.chunks(2).map(|c| [c[0], c[1]]).collect(),
        contact_spring: unflat3(get_data(&file, "contacts/spring")?, "contacts/spring")?,
        contact_bridge: get_data(&file, "contacts/bridge")?,
        wall_particle: get_data(&file, "walls/particle")?,
        wall_facet: get_data(&file, "walls/facet")?,
        wall_spring: unflat3(get_data(&file, "walls/spring")?, "walls/spring")?,
    };
    Ok(Checkpoint {
        snapshot,
        config_toml: get_str(&file, "config_toml")?,
        program_version: get_str(&file, "program_version")?,
        state_blake3: get_str(&file, "state_blake3")?,
        step: get_scalar(&file, "step")?,
        time: get_scalar(&file, "time")?,
        rotation: get_scalar(&file, "rotation")?,
        summary_lines: lines(
            get_data(&file, "writers/summary_csv")?,
            "writers/summary_csv",
        )?,
        event_lines: lines(get_data(&file, "writers/events_csv")?, "writers/events_csv")?,
    })
}

/// The state stored in `ckpt`, after checking that its hash is the stored one.
pub fn verified_state(ckpt: &Checkpoint) -> Result<State, String> {
    let state = ckpt.snapshot.to_state()?;
    let hash = state_blake3(&state);
    if hash != ckpt.state_blake3 {
        return Err(format!(
            "state_blake3 mismatch: stored {}, recomputed {hash}: the checkpoint is corrupted",
            ckpt.state_blake3
        ));
    }
    Ok(state)
}
