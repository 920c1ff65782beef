//! `trajectory.h5` in H5MD 1.1 layout (schema: `schemas/trajectory.md`) with an
//! XDMF sidecar `trajectory.xdmf` that ParaView opens. Frames are appended at
//! `run.frames_per_rotation` evenly spaced steps of every rotation; the frame
//! datasets are chunked so that one chunk holds one rotation's frames, and
//! deflate-compressed. While the run goes on the file is
//! `trajectory.h5.partial`; it is renamed to `trajectory.h5` at the end (a run
//! that fails leaves the `.partial` file, complete up to its last frame).

use crate::geometry::drum_mesh::DrumMesh;
use crate::model::{State, Vec3};
use hdf5_metno as hdf5;
use hdf5_metno::types::VarLenUnicode;
use ndarray::{s, Array2, Array3};
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// Version 2 adds the drum's facet mesh, turning with the frames (`/drum`).
pub const TRAJECTORY_SCHEMA_VERSION: u32 = 2;

/// The drum as the trajectory shows it: its facets (drum frame) and how to
/// turn them to a frame's state (the angle is `State::drum_angle`, the one
/// the contacts use).
#[derive(Debug, Clone)]
pub struct DrumFrames {
    pub mesh: DrumMesh,
    /// [rad/s]
    pub omega: f64,
    /// [s]
    pub dt: f64,
}

struct DrumTrack {
    frames: DrumFrames,
    /// Three vertices per facet, drum frame [m].
    vertices: Vec<Vec3>,
    position: hdf5::Dataset,
    angle: hdf5::Dataset,
}

pub struct TrajectoryWriter {
    file: hdf5::File,
    partial: PathBuf,
    path: PathBuf,
    n: usize,
    frames: usize,
    series: Vec<(hdf5::Dataset, hdf5::Dataset, hdf5::Dataset)>,
    times: Vec<f64>,
    drum: DrumTrack,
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

/// An extendable (frames, n, 3) f64 dataset, one rotation of frames per
/// deflated chunk, with its SI unit (`si_unit`, not `unit`: MDAnalysis' H5MD
/// reader refuses SI length units ("m"); see schemas/trajectory.md).
fn vectors_per_frame(
    g: &hdf5::Group,
    name: &str,
    n: usize,
    chunk: usize,
    unit: &str,
) -> Result<hdf5::Dataset, String> {
    let d = g
        .new_dataset::<f64>()
        .obj_track_times(false)
        .shape((0.., n, 3))
        .chunk((chunk, n, 3))
        .deflate(4)
        .create(name)
        .map_err(e(name))?;
    if !unit.is_empty() {
        str_attr(&d, "si_unit", unit)?;
    }
    Ok(d)
}

/// An extendable 1-D dataset with one value per frame, and its SI unit if any.
fn one_per_frame<T: hdf5::H5Type>(
    g: &hdf5::Group,
    name: &str,
    chunk: usize,
    unit: &str,
) -> Result<hdf5::Dataset, String> {
    let d = g
        .new_dataset::<T>()
        .obj_track_times(false)
        .shape(0..)
        .chunk(chunk)
        .create(name)
        .map_err(e(name))?;
    if !unit.is_empty() {
        str_attr(&d, "si_unit", unit)?;
    }
    Ok(d)
}

/// The H5MD elements with one value per particle and frame: (name, components, unit).
const ELEMENTS: [(&str, usize, &str); 4] = [
    ("position", 3, "m"),
    ("velocity", 3, "m s-1"),
    ("wet", 1, ""),
    ("granule", 1, ""),
];

impl TrajectoryWriter {
    pub fn create(
        dir: &Path,
        state: &State,
        frames_per_rotation: usize,
        drum: &DrumFrames,
    ) -> Result<Self, String> {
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
                vectors_per_frame(&g, "value", n, chunk, unit)?
            } else {
                g.new_dataset::<u8>()
                    .obj_track_times(false)
                    .shape((0.., n))
                    .chunk((chunk, n))
                    .deflate(4)
                    .create("value")
                    .map_err(e(name))?
            };
            let step = one_per_frame::<i64>(&g, "step", chunk, "")?;
            let time = one_per_frame::<f64>(&g, "time", chunk, "s")?;
            series.push((value, step, time));
        }
        // The drum: triangles over three vertices per facet, and per frame
        // the vertices turned to the frame's drum angle (lab frame).
        let vertices: Vec<Vec3> = drum
            .mesh
            .facets
            .iter()
            .flat_map(|f| [f.a, f.b, f.c])
            .collect();
        let nv = vertices.len();
        let g = group(&file, "drum")?;
        let connectivity: Vec<i32> = (0..nv as i32).collect();
        let conn = Array2::from_shape_vec((nv / 3, 3), connectivity).map_err(|x| x.to_string())?;
        g.new_dataset_builder()
            .obj_track_times(false)
            .with_data(&conn)
            .create("connectivity")
            .map_err(e("drum connectivity"))?;
        let position = vectors_per_frame(&group(&g, "position")?, "value", nv, chunk, "m")?;
        let angle = one_per_frame::<f64>(&group(&g, "angle")?, "value", chunk, "rad")?;
        Ok(TrajectoryWriter {
            file,
            partial,
            path,
            n,
            frames: 0,
            series,
            times: Vec::new(),
            drum: DrumTrack {
                frames: drum.clone(),
                vertices,
                position,
                angle,
            },
        })
    }

    /// Frames from now on are of steps of `dt` [s] (the run changed its
    /// time step): the drum angle is taken with it.
    pub fn set_dt(&mut self, dt: f64) {
        self.drum.frames.dt = dt;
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
        let d = &self.drum;
        let a = state.drum_angle(d.frames.omega, d.frames.dt);
        let turn = nalgebra::Rotation3::from_axis_angle(&Vec3::z_axis(), a);
        let nv = d.vertices.len();
        let frame = Array3::from_shape_fn((1, nv, 3), |(_, i, c)| (turn * d.vertices[i])[c]);
        d.position.resize((f + 1, nv, 3)).map_err(e("drum"))?;
        d.position
            .write_slice(&frame, s![f..f + 1, .., ..])
            .map_err(e("drum"))?;
        d.angle.resize(f + 1).map_err(e("drum"))?;
        d.angle.write_slice(&[a], s![f..f + 1]).map_err(e("drum"))?;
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
            drum,
        } = self;
        let facets = drum.vertices.len() / 3;
        drop(series);
        drop(drum);
        file.close().map_err(e("close"))?;
        std::fs::rename(&partial, &path)
            .map_err(|x| format!("cannot rename {}: {x}", partial.display()))?;
        let xdmf = xdmf(n, facets, frames, &times);
        crate::io::write_atomic(&path.with_extension("xdmf"), xdmf.as_bytes())
            .map_err(|x| format!("cannot write trajectory.xdmf: {x}"))
    }
}

/// XDMF 3 temporal collection reading `trajectory.h5`: per frame a spatial
/// collection of the particles (a point cloud) and the drum (its triangles).
fn xdmf(n: usize, facets: usize, frames: usize, times: &[f64]) -> String {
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
        let nv = 3 * facets;
        s.push_str(&format!(
            "<Grid Name=\"frame{f}\" GridType=\"Collection\" CollectionType=\"Spatial\">\n<Time Value=\"{t:.9e}\"/>\n\
             <Grid Name=\"drum\" GridType=\"Uniform\">\n<Topology TopologyType=\"Triangle\" NumberOfElements=\"{facets}\">\n\
             <DataItem Dimensions=\"{facets} 3\" NumberType=\"Int\" Precision=\"4\" Format=\"HDF\">trajectory.h5:/drum/connectivity</DataItem>\n</Topology>\n\
             <Geometry GeometryType=\"XYZ\">\n<DataItem ItemType=\"HyperSlab\" Dimensions=\"{nv} 3\">\n<DataItem Dimensions=\"3 3\" Format=\"XML\">{f} 0 0 1 1 1 1 {nv} 3</DataItem>\n\
             <DataItem Dimensions=\"{frames} {nv} 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">trajectory.h5:/drum/position/value</DataItem>\n</DataItem>\n</Geometry>\n</Grid>\n"
        ));
        s.push_str(&format!(
            "<Grid Name=\"particles\" GridType=\"Uniform\">\n<Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{n}\"/>\n<Geometry GeometryType=\"XYZ\">\n{}</Geometry>\n<Attribute Name=\"velocity\" AttributeType=\"Vector\" Center=\"Node\">\n{}</Attribute>\n<Attribute Name=\"wet\" AttributeType=\"Scalar\" Center=\"Node\">\n{}</Attribute>\n<Attribute Name=\"granule\" AttributeType=\"Scalar\" Center=\"Node\">\n{}</Attribute>\n<Attribute Name=\"radius\" AttributeType=\"Scalar\" Center=\"Node\">\n<DataItem Dimensions=\"{n}\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">trajectory.h5:/particles/all/radius</DataItem>\n</Attribute>\n</Grid>\n</Grid>\n",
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

/// One frame read back from `trajectory.h5` (particles in id order).
#[derive(Debug, Clone)]
pub struct Frame {
    pub step: i64,
    /// [s]
    pub time: f64,
    /// [m], lab frame.
    pub position: Vec<[f64; 3]>,
    pub wet: Vec<u8>,
    pub granule: Vec<u8>,
    /// The drum's facet vertices [m], lab frame (schema 2; empty in 1).
    pub drum: Vec<[f64; 3]>,
    /// Drum angle [rad] (schema 2; NaN in 1).
    pub drum_angle: f64,
}

/// Reads frames of a drum trajectory one at a time.
pub struct TrajectoryReader {
    file: hdf5::File,
    pub frames: usize,
    /// [m], id order.
    pub radius: Vec<f64>,
    pub steps: Vec<i64>,
    pub times: Vec<f64>,
}

impl TrajectoryReader {
    pub fn open(path: &Path) -> Result<Self, String> {
        if !path.exists() {
            return Err(format!("no trajectory file {}", path.display()));
        }
        let file = hdf5::File::open(path)
            .map_err(|x| format!("{} is not a readable HDF5 file: {x}", path.display()))?;
        let read = |name: &str| {
            file.dataset(name)
                .map_err(|x| format!("{}: no `{name}`: {x}", path.display()))
        };
        let radius: Vec<f64> = read("particles/all/radius")?
            .read_raw()
            .map_err(e("radius"))?;
        let steps: Vec<i64> = read("particles/all/position/step")?
            .read_raw()
            .map_err(e("step"))?;
        let times: Vec<f64> = read("particles/all/position/time")?
            .read_raw()
            .map_err(e("time"))?;
        let frames = read("particles/all/position/value")?.shape()[0];
        if steps.len() != frames || times.len() != frames {
            return Err(format!("{}: frame counts disagree", path.display()));
        }
        Ok(TrajectoryReader {
            file,
            frames,
            radius,
            steps,
            times,
        })
    }

    pub fn frame(&self, k: usize) -> Result<Frame, String> {
        if k >= self.frames {
            return Err(format!("frame {k} of {} frames", self.frames));
        }
        let n = self.radius.len();
        let ds = |name: &str| self.file.dataset(name).map_err(e("frame"));
        let pos: Array2<f64> = ds("particles/all/position/value")?
            .read_slice(s![k, .., ..])
            .map_err(e("position"))?;
        let flags = |name: &str| -> Result<Vec<u8>, String> {
            let a: ndarray::Array1<u8> = ds(name)?.read_slice(s![k, ..]).map_err(e(name))?;
            Ok(a.to_vec())
        };
        let (drum, drum_angle) = match self.file.dataset("drum/position/value") {
            Ok(d) => {
                let v: Array2<f64> = d.read_slice(s![k, .., ..]).map_err(e("drum"))?;
                let a: ndarray::Array1<f64> = ds("drum/angle/value")?
                    .read_slice(s![k..k + 1])
                    .map_err(e("drum angle"))?;
                (
                    v.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect(),
                    a[0],
                )
            }
            Err(_) => (Vec::new(), f64::NAN),
        };
        Ok(Frame {
            step: self.steps[k],
            time: self.times[k],
            position: (0..n)
                .map(|i| [pos[[i, 0]], pos[[i, 1]], pos[[i, 2]]])
                .collect(),
            wet: flags("particles/all/wet/value")?,
            granule: flags("particles/all/granule/value")?,
            drum,
            drum_angle,
        })
    }
}
