//! `trajectory.h5` in H5MD 1.1 layout (schema: `schemas/trajectory.md`) with an
//! XDMF sidecar `trajectory.xdmf` that ParaView opens. Frames are appended at
//! `run.frames_per_rotation` evenly spaced steps of every rotation; the frame
//! datasets are chunked so that one chunk holds one rotation's frames, and
//! deflate-compressed. While the run goes on the file is
//! `trajectory.h5.partial`; it is renamed to `trajectory.h5` at the end (a run
//! that fails leaves the `.partial` file, complete up to its last frame).

use crate::model::State;
use hdf5_metno as hdf5;
use hdf5_metno::types::VarLenUnicode;
use ndarray::{s, Array2, Array3};
use std::path::{Path, PathBuf};
use std::str::FromStr;

pub const TRAJECTORY_SCHEMA_VERSION: u32 = 1;

pub struct TrajectoryWriter {
    file: hdf5::File,
    partial: PathBuf,
    path: PathBuf,
    n: usize,
    frames: usize,
    series: Vec<(hdf5::Dataset, hdf5::Dataset, hdf5::Dataset)>,
    times: Vec<f64>,
}

fn e(context: &str) -> impl Fn(hdf5::Error) -> String + '_ {
    move |err| format!("trajectory {context}: {err}")
}

fn str_attr(loc: &hdf5::Location, name: &str, v: &str) -> Result<(), String> {
    let s = VarLenUnicode::from_str(v).map_err(|x| x.to_string())?;
    loc.new_attr::<VarLenUnicode>()
        .shape(())
        .create(name)
        .and_then(|a| a.write_scalar(&s))
        .map_err(e(name))
}

fn group(parent: &hdf5::Group, name: &str) -> Result<hdf5::Group, String> {
    parent
        .create_group_builder()
        .obj_track_times(false)
        .create(name)
        .map_err(e(name))
}

/// The H5MD elements with one value per particle and frame: (name, components, unit).
const ELEMENTS: [(&str, usize, &str); 4] = [
    ("position", 3, "m"),
    ("velocity", 3, "m s-1"),
    ("wet", 1, ""),
    ("granule", 1, ""),
];

impl TrajectoryWriter {
    pub fn create(dir: &Path, state: &State, frames_per_rotation: usize) -> Result<Self, String> {
        let path = dir.join("trajectory.h5");
        let partial = dir.join("trajectory.h5.partial");
        let file = hdf5::File::with_options()
            .with_fcpl(|p| p.obj_track_times(false))
            .create(&partial)
            .map_err(e("create"))?;
        let p = &state.particles;
        let n = p.len();
        let h5md = group(&file, "h5md")?;
        h5md.new_attr::<i32>()
            .shape(2)
            .create("version")
            .and_then(|a| a.write_raw(&[1i32, 1]))
            .map_err(e("h5md version"))?;
        let author = group(&h5md, "author")?;
        str_attr(&author, "name", "drum")?;
        let creator = group(&h5md, "creator")?;
        str_attr(&creator, "name", "drum")?;
        str_attr(&creator, "version", env!("CARGO_PKG_VERSION"))?;
        str_attr(&creator, "units", "SI: m, s, m/s")?;
        h5md.new_attr::<u32>()
            .create("drum_trajectory_schema_version")
            .and_then(|a| a.write_scalar(&TRAJECTORY_SCHEMA_VERSION))
            .map_err(e("schema version"))?;
        let particles = group(&file, "particles")?;
        let all = group(&particles, "all")?;
        let bx = group(&all, "box")?;
        bx.new_attr::<i32>()
            .create("dimension")
            .and_then(|a| a.write_scalar(&3))
            .map_err(e("box"))?;
        let none = VarLenUnicode::from_str("none").map_err(|x| x.to_string())?;
        bx.new_attr::<VarLenUnicode>()
            .shape(3)
            .create("boundary")
            .and_then(|a| a.write_raw(&[none.clone(), none.clone(), none]))
            .map_err(e("box boundary"))?;
        // Time-independent per-particle data, in id order.
        let by_id = p.by_id();
        let species: Vec<i32> = by_id.iter().map(|&k| p.class[k as usize] as i32).collect();
        let radius: Vec<f64> = by_id.iter().map(|&k| p.radius[k as usize]).collect();
        all.new_dataset_builder()
            .obj_track_times(false)
            .with_data(&species[..])
            .create("species")
            .map_err(e("species"))?;
        let r = all
            .new_dataset_builder()
            .obj_track_times(false)
            .with_data(&radius[..])
            .create("radius")
            .map_err(e("radius"))?;
        str_attr(&r, "si_unit", "m")?;
        let chunk = frames_per_rotation.max(1);
        let mut series = Vec::new();
        for (name, comps, unit) in ELEMENTS {
            let g = group(&all, name)?;
            let value = if comps == 3 {
                g.new_dataset::<f64>()
                    .obj_track_times(false)
                    .shape((0.., n, 3))
                    .chunk((chunk, n, 3))
                    .deflate(4)
                    .create("value")
            } else {
                g.new_dataset::<u8>()
                    .obj_track_times(false)
                    .shape((0.., n))
                    .chunk((chunk, n))
                    .deflate(4)
                    .create("value")
            }
            .map_err(e(name))?;
            if !unit.is_empty() {
                // Not `unit`: MDAnalysis' H5MD reader refuses SI length units
                // ("m"), and the file stays SI; see schemas/trajectory.md.
                str_attr(&value, "si_unit", unit)?;
            }
            let step = g
                .new_dataset::<i64>()
                .obj_track_times(false)
                .shape(0..)
                .chunk(chunk)
                .create("step")
                .map_err(e(name))?;
            let time = g
                .new_dataset::<f64>()
                .obj_track_times(false)
                .shape(0..)
                .chunk(chunk)
                .create("time")
                .map_err(e(name))?;
            str_attr(&time, "si_unit", "s")?;
            series.push((value, step, time));
        }
        Ok(TrajectoryWriter {
            file,
            partial,
            path,
            n,
            frames: 0,
            series,
            times: Vec::new(),
        })
    }

    /// Appends the current state as one frame.
    pub fn append(&mut self, state: &State, time: f64) -> Result<(), String> {
        let p = &state.particles;
        let by_id = p.by_id();
        let f = self.frames;
        let n = self.n;
        for (k, (name, comps, _)) in ELEMENTS.iter().enumerate() {
            let (value, step, t) = &self.series[k];
            if *comps == 3 {
                let src = if *name == "position" {
                    &p.position
                } else {
                    &p.velocity
                };
                let frame = Array3::from_shape_fn((1, n, 3), |(_, i, c)| src[by_id[i] as usize][c]);
                value.resize((f + 1, n, 3)).map_err(e(name))?;
                value
                    .write_slice(&frame, s![f..f + 1, .., ..])
                    .map_err(e(name))?;
            } else {
                let src = if *name == "wet" { &p.wet } else { &p.granule };
                let frame = Array2::from_shape_fn((1, n), |(_, i)| src[by_id[i] as usize] as u8);
                value.resize((f + 1, n)).map_err(e(name))?;
                value
                    .write_slice(&frame, s![f..f + 1, ..])
                    .map_err(e(name))?;
            }
            step.resize(f + 1).map_err(e(name))?;
            step.write_slice(&[state.step as i64], s![f..f + 1])
                .map_err(e(name))?;
            t.resize(f + 1).map_err(e(name))?;
            t.write_slice(&[time], s![f..f + 1]).map_err(e(name))?;
        }
        self.frames += 1;
        self.times.push(time);
        Ok(())
    }

    pub fn flush(&self) -> Result<(), String> {
        self.file.flush().map_err(e("flush"))
    }

    /// Closes the file under its final name and writes the XDMF sidecar.
    pub fn finish(self) -> Result<(), String> {
        let TrajectoryWriter {
            file,
            partial,
            path,
            n,
            frames,
            series,
            times,
        } = self;
        drop(series);
        file.close().map_err(e("close"))?;
        std::fs::rename(&partial, &path)
            .map_err(|x| format!("cannot rename {}: {x}", partial.display()))?;
        let xdmf = xdmf(n, frames, &times);
        crate::io::write_atomic(&path.with_extension("xdmf"), xdmf.as_bytes())
            .map_err(|x| format!("cannot write trajectory.xdmf: {x}"))
    }
}

/// XDMF 3 temporal collection of point clouds reading `trajectory.h5`.
fn xdmf(n: usize, frames: usize, times: &[f64]) -> String {
    let mut s = String::from("<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n<Domain>\n<Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n");
    for (f, t) in times.iter().enumerate().take(frames) {
        let slab = |path: &str, comps: usize, number: &str, precision: usize| {
            let dims = if comps == 3 {
                format!("{n} 3")
            } else {
                format!("{n}")
            };
            let full = if comps == 3 {
                format!("{frames} {n} 3")
            } else {
                format!("{frames} {n}")
            };
            let (start, stride, count) = if comps == 3 {
                (format!("{f} 0 0"), "1 1 1".to_string(), format!("1 {n} 3"))
            } else {
                (format!("{f} 0"), "1 1".to_string(), format!("1 {n}"))
            };
            let rank = if comps == 3 { 3 } else { 2 };
            format!(
                "<DataItem ItemType=\"HyperSlab\" Dimensions=\"{dims}\">\n<DataItem Dimensions=\"3 {rank}\" Format=\"XML\">{start} {stride} {count}</DataItem>\n<DataItem Dimensions=\"{full}\" NumberType=\"{number}\" Precision=\"{precision}\" Format=\"HDF\">trajectory.h5:{path}</DataItem>\n</DataItem>\n"
            )
        };
        s.push_str(&format!(
            "<Grid Name=\"frame{f}\" GridType=\"Uniform\">\n<Time Value=\"{t:.9e}\"/>\n<Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{n}\"/>\n<Geometry GeometryType=\"XYZ\">\n{}</Geometry>\n<Attribute Name=\"velocity\" AttributeType=\"Vector\" Center=\"Node\">\n{}</Attribute>\n<Attribute Name=\"wet\" AttributeType=\"Scalar\" Center=\"Node\">\n{}</Attribute>\n<Attribute Name=\"granule\" AttributeType=\"Scalar\" Center=\"Node\">\n{}</Attribute>\n<Attribute Name=\"radius\" AttributeType=\"Scalar\" Center=\"Node\">\n<DataItem Dimensions=\"{n}\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">trajectory.h5:/particles/all/radius</DataItem>\n</Attribute>\n</Grid>\n",
            slab("/particles/all/position/value", 3, "Float", 8),
            slab("/particles/all/velocity/value", 3, "Float", 8),
            slab("/particles/all/wet/value", 1, "UChar", 1),
            slab("/particles/all/granule/value", 1, "UChar", 1),
        ));
    }
    s.push_str("</Grid>\n</Domain>\n</Xdmf>\n");
    s
}

/// A description of `path` if it is a drum H5MD trajectory, else `None`.
pub fn describe(path: &Path) -> Option<String> {
    let file = hdf5::File::open(path).ok()?;
    let h5md = file.group("h5md").ok()?;
    let version: u32 = h5md
        .attr("drum_trajectory_schema_version")
        .ok()?
        .read_scalar()
        .ok()?;
    let pos = file.dataset("particles/all/position/value").ok()?;
    let shape = pos.shape();
    let steps: Vec<i64> = file
        .dataset("particles/all/position/step")
        .ok()?
        .read_raw()
        .ok()?;
    let times: Vec<f64> = file
        .dataset("particles/all/position/time")
        .ok()?
        .read_raw()
        .ok()?;
    Some(format!(
        "file: {}\nkind: H5MD 1.1 trajectory (drum trajectory schema version {version})\nframes: {}  particles: {}\nsteps: {} .. {}  time: {:.6e} .. {:.6e} s",
        path.display(),
        shape.first().copied().unwrap_or(0),
        shape.get(1).copied().unwrap_or(0),
        steps.first().copied().unwrap_or(0),
        steps.last().copied().unwrap_or(0),
        times.first().copied().unwrap_or(0.0),
        times.last().copied().unwrap_or(0.0),
    ))
}
