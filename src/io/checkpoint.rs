//! HDF5 checkpoints (schema: `schemas/checkpoint.md`): the complete state in
//! canonical form ([`Snapshot`]), the configuration, the program version, the
//! writers' tables so far, and `state_blake3` as a root attribute. Written to
//! a temporary name and renamed; object time tracking is off on the file, every
//! group and every dataset, so identical states give identical bytes (with the
//! same HDF5 library).

use super::summary;
use crate::model::hash::{state_blake3, state_blake3_v1};
use crate::model::snapshot::Snapshot;
use crate::model::state::{
    FieldVisitor, FieldVisitorMut, Flat, ParticleValue, Particles, Scalar, WetState,
};
use crate::model::State;
use crate::model::Vec3;
use crate::physics::GuardTally;
pub use crate::simulation::checkpoint::Checkpoint;
use crate::simulation::CheckpointEvery;
use hdf5_metno as hdf5;
use hdf5_metno::types::VarLenUnicode;
use std::path::Path;
use std::str::FromStr;

/// Version 2: tables in shortest round-trip form, the checkpoint cadence
/// (`checkpoint_every`). Version 1 files are read too.
pub const CHECKPOINT_SCHEMA_VERSION: u32 = 2;
pub const KIND: &str = "drum-checkpoint";

/// Everything a checkpoint holds.
/// Writes one per-particle field (or any [`ParticleValue`] column) as a dataset.
fn put_values<T: ParticleValue>(
    group: &hdf5::Group,
    name: &str,
    values: &[T],
) -> Result<(), String> {
    match T::flatten(values) {
        Flat::F64(v) => put_data(group, name, &v, T::COLUMNS),
        Flat::U8(v) => put_data(group, name, &v, T::COLUMNS),
    }
}

/// Reads a dataset written by [`put_values`].
fn get_values<T: ParticleValue>(file: &hdf5::File, name: &str) -> Result<Vec<T>, String> {
    let flat = match T::SCALAR {
        Scalar::F64 => Flat::F64(get_data(file, name)?),
        Scalar::U8 => Flat::U8(get_data(file, name)?),
    };
    T::unflatten(flat).ok_or_else(|| {
        format!(
            "dataset `{name}` does not hold {} column(s) of valid values",
            T::COLUMNS
        )
    })
}

/// Writes every per-particle field into `particles/`.
struct FieldWriter<'a> {
    group: &'a hdf5::Group,
    result: Result<(), String>,
}

impl FieldVisitor for FieldWriter<'_> {
    fn field<T: ParticleValue>(&mut self, name: &'static str, values: &[T]) {
        if self.result.is_ok() {
            self.result = put_values(self.group, name, values);
        }
    }
}

/// Reads every per-particle field from `particles/`.
struct FieldReader<'a> {
    file: &'a hdf5::File,
    result: Result<(), String>,
}

impl FieldVisitorMut for FieldReader<'_> {
    fn field<T: ParticleValue>(&mut self, name: &'static str, values: &mut Vec<T>) {
        if self.result.is_ok() {
            match get_values(self.file, &format!("particles/{name}")) {
                Ok(v) => *values = v,
                Err(e) => self.result = Err(e),
            }
        }
    }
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
            .with_fcpl(|p| p.obj_track_times(false).userblock(SEAL_LEN as u64))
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
        put_scalar(&file, "n_particles", s.particles.len() as u64)?;
        put_str(&file, "config_toml", &ckpt.config_toml)?;
        put_str(&file, "config_blake3", &config_blake3(&ckpt.config_toml))?;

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
        let mut fields = FieldWriter {
            group: &g,
            result: Ok(()),
        };
        s.particles.visit(&mut fields);
        fields.result?;

        let g = group(&file, "contacts")?;
        let ids: Vec<u32> = s
            .contact_ids
            .iter()
            .flat_map(|p| p.iter().copied())
            .collect();
        put_data(&g, "ids", &ids, 2)?;
        put_values(&g, "spring", &s.contact_spring)?;
        put_values(&g, "bridge", &s.contact_bridge)?;

        let g = group(&file, "walls")?;
        put_data(&g, "particle", &s.wall_particle, 1)?;
        put_data(&g, "facet", &s.wall_facet, 1)?;
        put_values(&g, "spring", &s.wall_spring)?;

        let g = group(&file, "writers")?;
        let summary = summary::summary_csv(&ckpt.summary)?;
        let events = summary::events_csv(&ckpt.events)?;
        put_data(&g, "summary_csv", summary.as_bytes(), 1)?;
        put_data(&g, "events_csv", events.as_bytes(), 1)?;
        if let Some(every) = ckpt.checkpoint_every {
            put_str(&g, "checkpoint_every", &every.to_string())?;
        }
        put_scalar(&g, "guard_contact_steps", ckpt.guard.contact_steps)?;
        put_scalar(&g, "guard_scaled_steps", ckpt.guard.scaled_steps)?;
        put_scalar(&g, "guard_min_scale", ckpt.guard.min_scale)?;
        put_scalar(
            &g,
            "guard_springs_scaled_steps",
            ckpt.guard.springs_scaled_steps,
        )?;
        put_scalar(&g, "guard_min_spring_scale", ckpt.guard.min_spring_scale)?;
        file.flush().map_err(h5err("flush"))?;
    }
    seal(&tmp)?;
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

/// Reads a dataset whole. Checkpoint datasets are stored uncompressed, so a
/// dataset cannot hold more bytes than the file: a damaged header claiming
/// more is refused before anything is allocated for it.
fn get_data<T: hdf5::H5Type>(file: &hdf5::File, name: &str) -> Result<Vec<T>, String> {
    let err = |e: hdf5::Error| format!("dataset `{name}`: {e}");
    let ds = file.dataset(name).map_err(err)?;
    let claimed = (ds.size() as u64).saturating_mul(std::mem::size_of::<T>() as u64);
    if claimed > file.size() {
        return Err(format!(
            "dataset `{name}` claims {} elements ({claimed} bytes), more than the file's {} bytes: the checkpoint is corrupted",
            ds.size(),
            file.size()
        ));
    }
    ds.read_raw::<T>().map_err(err)
}

/// A table stored as CSV text. Version 1 stored the rows without the
/// header line; the current header is put in front of them.
fn table<T: serde::de::DeserializeOwned>(
    file: &hdf5::File,
    name: &str,
    version: u32,
) -> Result<Vec<T>, String> {
    let bytes: Vec<u8> = get_data(file, name)?;
    let text = String::from_utf8(bytes).map_err(|_| format!("dataset `{name}` is not UTF-8"))?;
    let text = if version == 1 {
        let header = if name.ends_with("summary_csv") {
            summary::summary_columns_v2().join(",")
        } else {
            summary::EVENT_COLUMNS.join(",")
        };
        format!("{header}\n{text}")
    } else {
        text
    };
    summary::from_csv(&text, &format!("dataset `{name}`"))
}

/// Reads a checkpoint; any missing, truncated or malformed part is an error
/// naming it, never a panic.
/// Length of the HDF5 user block that holds the file seal.
pub const SEAL_LEN: usize = 512;
/// First bytes of a sealed checkpoint.
const SEAL_MAGIC: &[u8; 12] = b"drum-ckpt-1\n";

/// Writes the seal into the user block of a finished checkpoint file: a
/// magic string, the blake3 of every byte after the user block and the file
/// length. A reader
/// checks it before the HDF5 library parses anything, so a bit flip or a
/// truncation is refused with a message instead of reaching the C library
/// (which can crash on damaged metadata).
pub fn seal(path: &Path) -> Result<(), String> {
    use std::io::{Seek, SeekFrom, Write};
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    if bytes.len() < SEAL_LEN || bytes[..SEAL_LEN].iter().any(|&b| b != 0) {
        return Err(format!("{}: no empty user block to seal", path.display()));
    }
    let hash = blake3::hash(&bytes[SEAL_LEN..]);
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    f.seek(SeekFrom::Start(0))
        .and_then(|_| f.write_all(SEAL_MAGIC))
        .and_then(|_| f.write_all(hash.to_hex().as_bytes()))
        .and_then(|_| f.write_all(format!(" {}\n", bytes.len()).as_bytes()))
        .and_then(|_| f.sync_all())
        .map_err(|e| format!("cannot seal {}: {e}", path.display()))
}

/// Checks the seal of `path`; a file without one (written before seals) is
/// passed to the HDF5 library as it is.
fn check_seal(path: &Path) -> Result<(), String> {
    let bytes = std::fs::read(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            format!("{}: no such checkpoint file", path.display())
        } else {
            format!("cannot read {}: {e}", path.display())
        }
    })?;
    const HDF5_SIGNATURE: &[u8; 8] = b"\x89HDF\r\n\x1a\n";
    if !bytes.starts_with(SEAL_MAGIC) {
        // A file without a user block was written before seals; one with a
        // user block (HDF5's superblock at 512) had a seal that is damaged.
        let has_user_block = bytes.len() >= SEAL_LEN + 8
            && &bytes[SEAL_LEN..SEAL_LEN + 8] == HDF5_SIGNATURE
            && !bytes.starts_with(HDF5_SIGNATURE);
        if has_user_block || bytes.starts_with(b"drum-ckpt") {
            return Err(format!(
                "{}: the checkpoint's seal is damaged or of an unknown version",
                path.display()
            ));
        }
        return Ok(());
    }
    let seal_end = (SEAL_MAGIC.len() + 96).min(bytes.len());
    let seal_text = String::from_utf8_lossy(&bytes[SEAL_MAGIC.len()..seal_end]);
    let mut fields = seal_text.split_whitespace();
    let stored = fields.next().unwrap_or("").as_bytes().to_vec();
    let length: Option<usize> = fields.next().and_then(|l| l.parse().ok());
    if let Some(length) = length {
        if bytes.len() < length {
            return Err(format!(
                "{}: truncated: {} of its {length} bytes are there",
                path.display(),
                bytes.len()
            ));
        }
    }
    if bytes.len() <= SEAL_LEN {
        return Err(format!(
            "{}: truncated ({} bytes, the seal alone is {SEAL_LEN})",
            path.display(),
            bytes.len()
        ));
    }
    let hash = blake3::hash(&bytes[SEAL_LEN..]);
    if stored != hash.to_hex().as_bytes() {
        return Err(format!(
            "{}: the file's bytes do not match its seal (blake3 of the content): the checkpoint is damaged",
            path.display()
        ));
    }
    Ok(())
}

pub fn read(path: &Path) -> Result<Checkpoint, String> {
    check_seal(path)?;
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
    if !(1..=CHECKPOINT_SCHEMA_VERSION).contains(&version) {
        return Err(format!(
            "{}: checkpoint schema version {version}, this drum reads versions 1 to {CHECKPOINT_SCHEMA_VERSION}",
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
    let mut particles = Particles::default();
    let mut fields = FieldReader {
        file: &file,
        result: Ok(()),
    };
    particles.visit_mut(&mut fields);
    fields.result?;
    particles.id = (0..particles.len() as u32).collect();
    let snapshot = Snapshot {
        step: get_scalar(&file, "step")?,
        phase: get_scalar(&g, "phase")?,
        spin_start_step: get_scalar(&g, "spin_start_step")?,
        rng_fill_counter: get_scalar(&g, "rng_fill_counter")?,
        wetting,
        particles,
        contact_ids: ids.chunks(2).map(|c| [c[0], c[1]]).collect(),
        contact_spring: get_values::<Vec3>(&file, "contacts/spring")?,
        contact_bridge: get_values::<bool>(&file, "contacts/bridge")?,
        wall_particle: get_data(&file, "walls/particle")?,
        wall_facet: get_data(&file, "walls/facet")?,
        wall_spring: get_values::<Vec3>(&file, "walls/spring")?,
    };
    Ok(Checkpoint {
        snapshot,
        config_toml: get_str(&file, "config_toml")?,
        config_blake3: if file.attr("config_blake3").is_ok() {
            Some(get_str(&file, "config_blake3")?)
        } else if version >= 2 {
            return Err(format!(
                "{}: attribute `config_blake3` is missing (schema version {version} writes it)",
                path.display()
            ));
        } else {
            None
        },
        program_version: get_str(&file, "program_version")?,
        state_blake3: get_str(&file, "state_blake3")?,
        step: get_scalar(&file, "step")?,
        time: get_scalar(&file, "time")?,
        rotation: get_scalar(&file, "rotation")?,
        summary: table(&file, "writers/summary_csv", version)?,
        events: table(&file, "writers/events_csv", version)?,
        guard: match file.group("writers") {
            Ok(g) if g.attr("guard_contact_steps").is_ok() => {
                let scaled_steps = get_scalar(&g, "guard_scaled_steps")?;
                let min_scale = get_scalar(&g, "guard_min_scale")?;
                // Checkpoints written before the spring counts had only the
                // `uniform` guard, which scales springs wherever it acts.
                let springs = g.attr("guard_springs_scaled_steps").is_ok();
                GuardTally {
                    contact_steps: get_scalar(&g, "guard_contact_steps")?,
                    scaled_steps,
                    springs_scaled_steps: if springs {
                        get_scalar(&g, "guard_springs_scaled_steps")?
                    } else {
                        scaled_steps
                    },
                    min_scale,
                    min_spring_scale: if springs {
                        get_scalar(&g, "guard_min_spring_scale")?
                    } else {
                        min_scale
                    },
                }
            }
            _ => GuardTally::default(),
        },
        checkpoint_every: match file
            .group("writers")
            .and_then(|g| g.attr("checkpoint_every"))
        {
            Ok(_) => {
                let g = file.group("writers").map_err(h5err("writers"))?;
                let text = get_str(&g, "checkpoint_every")?;
                Some(
                    CheckpointEvery::parse(&text)
                        .map_err(|e| format!("attribute `writers/checkpoint_every`: {e}"))?,
                )
            }
            Err(_) => None,
        },
    })
}

/// The state stored in `ckpt`, after checking that its hash is the stored one.
pub fn verified_state(ckpt: &Checkpoint) -> Result<State, String> {
    let state = ckpt.snapshot.to_state()?;
    let hash = state_blake3(&state);
    if hash != ckpt.state_blake3 && state_blake3_v1(&state) != ckpt.state_blake3 {
        return Err(format!(
            "state_blake3 mismatch: stored {}, recomputed {hash}: the checkpoint is corrupted",
            ckpt.state_blake3
        ));
    }
    if let Some(stored) = &ckpt.config_blake3 {
        let recomputed = config_blake3(&ckpt.config_toml);
        if &recomputed != stored {
            return Err(format!(
                "config_blake3 mismatch: stored {stored}, recomputed {recomputed} over the stored config_toml: the checkpoint's parameters were changed or damaged"
            ));
        }
    }
    Ok(state)
}

/// blake3 over the configuration text a checkpoint carries: every parameter
/// the next steps read is resolved from it, so verifying it covers them.
pub fn config_blake3(config_toml: &str) -> String {
    blake3::hash(config_toml.as_bytes()).to_hex().to_string()
}
