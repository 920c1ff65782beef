//! Parameter studies (the paper's Figs. 6-15): a sweep file, its points, and
//! the state of each point on disk.
//!
//! A sweep file (TOML, `runs/sweeps/*.toml`) names a base configuration (a
//! preset or a config file), fixed overrides, axes over any config key,
//! combined as a grid or zipped, and seeds. It expands into points, numbered
//! from 0 in a fixed order (axes as listed, the first varying slowest, seeds
//! innermost); every point is one ordinary run in its own directory
//! `<root>/<id>/`, so a point's result is bitwise what `drum run
//! <root>/<id>/point.toml` gives alone.
//!
//! ```toml
//! name = "sweep-alpha"               # outputs in runs/sweep-alpha/ unless --out
//! base = "paper-protocol"            # a preset, or a config file relative to this file
//! seeds = [1, 2, 3]
//! combine = "grid"                   # or "zip": the axes' i-th values together
//! checkpoint_every = "1rot"
//! [set]                              # applied to every point before the axes
//! "liquid.viscosity" = 0.001
//! [[axis]]
//! key = "particles.size_ratio"
//! values = [1.0, 2.0, 3.0, 4.0, 5.0]
//! ```
//!
//! Layers: this module and [`point`] use the run API (`crate::simulation`);
//! [`collect`] reads the points' files; [`slurm`] writes job scripts. The
//! command line (`cli::sweep`) only parses arguments and spawns processes.

pub mod collect;
pub mod point;
pub mod slurm;

use crate::config::{self, Config, ConfigError};
use crate::simulation::checkpoint::CheckpointEvery;
use crate::simulation::Cost;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The sweep file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    pub name: String,
    /// A preset name or a config file path (relative to the sweep file).
    pub base: String,
    #[serde(default = "default_seeds")]
    pub seeds: Vec<u64>,
    #[serde(default)]
    pub combine: Combine,
    /// Overrides `run.rotations` of every point.
    pub rotations: Option<f64>,
    #[serde(default = "default_cadence")]
    pub checkpoint_every: String,
    /// `"section.key" = value` applied to every point.
    #[serde(default)]
    pub set: toml::Table,
    #[serde(default)]
    pub axis: Vec<Axis>,
    #[serde(default)]
    pub collect: CollectOptions,
}

fn default_seeds() -> Vec<u64> {
    vec![1]
}

fn default_cadence() -> String {
    "1rot".into()
}

#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Combine {
    /// Every combination of the axes' values.
    #[default]
    Grid,
    /// The i-th values of all axes together (all axes the same length).
    Zip,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// A config key, `section.key`.
    pub key: String,
    pub values: Vec<toml::Value>,
}

/// How `drum sweep collect` judges and fits the points.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollectOptions {
    /// A granule survives when its final N_g >= this fraction of N_g0.
    #[serde(default = "default_survival")]
    pub survival_fraction: f64,
    /// Fit eq. (17) only over rotations since wetting in [A, B].
    pub erosion_window: Option<[f64; 2]>,
}

fn default_survival() -> f64 {
    1.0
}

impl Default for CollectOptions {
    fn default() -> Self {
        CollectOptions {
            survival_fraction: default_survival(),
            erosion_window: None,
        }
    }
}

/// One point of a study: a configuration and where it runs.
#[derive(Debug, Clone)]
pub struct Point {
    pub index: usize,
    /// Directory name under the sweep's root, e.g. `0003-size_ratio4.0-seed2`.
    pub id: String,
    /// The axes' values of this point, `(key, value)` in axis order.
    pub values: Vec<(String, toml::Value)>,
    pub seed: u64,
    pub config: Config,
    /// Particle-steps of the whole run (settling included).
    pub particle_steps: f64,
    pub steps_per_rotation: f64,
}

/// A planned study: every point checked, before anything runs.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub file: SweepFile,
    /// The sweep file's path (Slurm scripts call drum with it).
    pub path: PathBuf,
    /// Where the points' directories are.
    pub root: PathBuf,
    pub checkpoint_every: CheckpointEvery,
    pub points: Vec<Point>,
}

/// Most points a sweep may have (a typo in an axis should not plan 10^6 runs).
pub const MAX_POINTS: usize = 100_000;

/// Text of a TOML value for ids and tables: `4`, `0.001`, `mean`.
pub fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(x) => crate::io::toml_text::float_text(*x),
        other => other.to_string(),
    }
}

/// A value as a number, for axes of the figures (strings have none).
pub fn value_number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

fn id_part(key: &str, v: &toml::Value) -> String {
    let short = key.rsplit('.').next().unwrap_or(key);
    let text: String = value_text(v)
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-._".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("{short}{text}")
}

impl Sweep {
    /// Reads and plans `path`: every point resolved (unknown keys, values out
    /// of range and unrunnable time steps refused, naming the point), its
    /// cost computed. `root` defaults to `runs/<name>`.
    pub fn load(path: &Path, root: Option<&Path>) -> Result<Sweep, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            ConfigError::new(
                "",
                format!("cannot read sweep file {}: {e}", path.display()),
            )
        })?;
        let file: SweepFile = toml::from_str(&text).map_err(|e| {
            ConfigError::new(
                "",
                format!("{}: {}", path.display(), e.to_string().trim_end()),
            )
        })?;
        Sweep::plan(file, path, root)
    }

    pub fn plan(file: SweepFile, path: &Path, root: Option<&Path>) -> Result<Sweep, ConfigError> {
        let checkpoint_every = CheckpointEvery::parse(&file.checkpoint_every)
            .map_err(|e| ConfigError::new("checkpoint_every", e))?;
        if file.seeds.is_empty() {
            return Err(ConfigError::new(
                "seeds",
                "value [] must list at least one seed",
            ));
        }
        if !(file.collect.survival_fraction > 0.0 && file.collect.survival_fraction <= 10.0) {
            return Err(ConfigError::new(
                "collect.survival_fraction",
                format!(
                    "value {:?} is out of the allowed range (0, 10]",
                    file.collect.survival_fraction
                ),
            ));
        }
        for (k, a) in file.axis.iter().enumerate() {
            if a.values.is_empty() {
                return Err(ConfigError::new(
                    &format!("axis[{k}].values"),
                    format!("axis `{}` lists no values", a.key),
                ));
            }
        }
        let combos = combinations(&file)?;
        let n = combos.len() * file.seeds.len();
        if n > MAX_POINTS {
            return Err(ConfigError::new(
                "axis",
                format!("{n} points is out of the allowed range [1, {MAX_POINTS}]"),
            ));
        }
        // A base config file is relative to the sweep file.
        let base = if config::preset_names().contains(&file.base.as_str()) {
            file.base.clone()
        } else {
            let p = Path::new(&file.base);
            if p.is_absolute() {
                file.base.clone()
            } else {
                path.parent()
                    .unwrap_or(Path::new("."))
                    .join(p)
                    .to_string_lossy()
                    .into_owned()
            }
        };
        let mut points = Vec::with_capacity(n);
        for values in combos {
            for &seed in &file.seeds {
                let index = points.len();
                let mut overrides = file.set.clone();
                for (k, v) in &values {
                    overrides.insert(k.clone(), v.clone());
                }
                let describe = || {
                    let vals: Vec<String> = values
                        .iter()
                        .map(|(k, v)| format!("{k} = {}", value_text(v)))
                        .collect();
                    format!("point {index} ({}, seed {seed})", vals.join(", "))
                };
                let with_point = |e: ConfigError| {
                    ConfigError::new(&e.key, format!("{}: {}", describe(), e.message))
                };
                let mut cfg = config::load_with_overrides(&base, &overrides).map_err(with_point)?;
                cfg.seed = seed;
                if let Some(r) = file.rotations {
                    cfg.run.rotations = r;
                }
                let mut id_parts: Vec<String> = values.iter().map(|(k, v)| id_part(k, v)).collect();
                id_parts.push(format!("seed{seed}"));
                let id = format!("{index:04}-{}", id_parts.join("-"));
                cfg.name = format!("{}-{id}", file.name);
                let params = config::resolve(&cfg).map_err(with_point)?;
                let cost = Cost::of(&params, None, params.rotations);
                points.push(Point {
                    index,
                    id,
                    values: values.clone(),
                    seed,
                    config: cfg,
                    particle_steps: cost.particle_steps,
                    steps_per_rotation: cost.steps_per_rotation,
                });
            }
        }
        let root = root
            .map(Path::to_path_buf)
            .unwrap_or_else(|| Path::new("runs").join(&file.name));
        Ok(Sweep {
            file,
            path: path.to_path_buf(),
            root,
            checkpoint_every,
            points,
        })
    }

    pub fn point_dir(&self, p: &Point) -> PathBuf {
        self.root.join(&p.id)
    }

    /// The axis keys, in order.
    pub fn axis_keys(&self) -> Vec<String> {
        self.file.axis.iter().map(|a| a.key.clone()).collect()
    }

    /// `points.csv`: the index-to-parameters mapping (index, id, axes, seed, particle-steps).
    pub fn points_csv(&self) -> String {
        let mut out = String::from("index,id");
        for k in self.axis_keys() {
            out.push(',');
            out.push_str(&k);
        }
        out.push_str(",seed,particle_steps\n");
        for p in &self.points {
            out.push_str(&format!("{},{}", p.index, p.id));
            for (_, v) in &p.values {
                out.push(',');
                out.push_str(&value_text(v));
            }
            out.push_str(&format!(",{},{:e}\n", p.seed, p.particle_steps));
        }
        out
    }
}

/// The axes' value combinations, in the sweep's order.
fn combinations(file: &SweepFile) -> Result<Vec<Vec<(String, toml::Value)>>, ConfigError> {
    let axes = &file.axis;
    match file.combine {
        Combine::Zip => {
            let len = axes.first().map_or(1, |a| a.values.len());
            if let Some(a) = axes.iter().find(|a| a.values.len() != len) {
                return Err(ConfigError::new(
                    "combine",
                    format!(
                        "value \"zip\" needs axes of one length: `{}` has {} values, `{}` has {len}",
                        a.key,
                        a.values.len(),
                        axes[0].key
                    ),
                ));
            }
            Ok((0..len)
                .map(|i| {
                    axes.iter()
                        .map(|a| (a.key.clone(), a.values[i].clone()))
                        .collect()
                })
                .collect())
        }
        Combine::Grid => {
            let mut combos: Vec<Vec<(String, toml::Value)>> = vec![Vec::new()];
            for a in axes {
                if combos.len().saturating_mul(a.values.len()) > MAX_POINTS {
                    return Err(ConfigError::new(
                        "axis",
                        format!("the grid has more than {MAX_POINTS} points"),
                    ));
                }
                combos = combos
                    .into_iter()
                    .flat_map(|c| {
                        a.values.iter().map(move |v| {
                            let mut c = c.clone();
                            c.push((a.key.clone(), v.clone()));
                            c
                        })
                    })
                    .collect();
            }
            Ok(combos)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(text: &str) -> SweepFile {
        toml::from_str(text).unwrap()
    }

    const BASE: &str = r#"
name = "t"
base = "quick"
seeds = [1, 2]
[[axis]]
key = "particles.size_ratio"
values = [1.0, 2.0, 3.0]
[[axis]]
key = "contact.friction"
values = [0.1, 0.5]
"#;

    #[test]
    fn grid_orders_axes_first_slowest_and_seeds_innermost() {
        let s = Sweep::plan(file(BASE), Path::new("t.toml"), None).unwrap();
        assert_eq!(s.points.len(), 12);
        assert_eq!(s.points[0].id, "0000-size_ratio1.0-friction0.1-seed1");
        assert_eq!(s.points[1].id, "0001-size_ratio1.0-friction0.1-seed2");
        assert_eq!(s.points[2].id, "0002-size_ratio1.0-friction0.5-seed1");
        assert_eq!(s.points[11].id, "0011-size_ratio3.0-friction0.5-seed2");
        assert_eq!(s.points[11].config.particles.size_ratio, 3.0);
        assert_eq!(s.points[11].config.contact.friction, 0.5);
        assert_eq!(s.points[11].config.seed, 2);
        assert_eq!(s.root, Path::new("runs/t"));
    }

    #[test]
    fn zip_pairs_values_and_refuses_unequal_lengths() {
        let text = BASE.replace("name = \"t\"", "name = \"t\"\ncombine = \"zip\"");
        let e = Sweep::plan(file(&text), Path::new("t.toml"), None).unwrap_err();
        assert!(e.to_string().contains("combine"), "{e}");
        let text = text.replace("values = [0.1, 0.5]", "values = [0.1, 0.5, 0.9]");
        let s = Sweep::plan(file(&text), Path::new("t.toml"), None).unwrap();
        assert_eq!(s.points.len(), 6);
        assert_eq!(s.points[4].config.contact.friction, 0.9);
        assert_eq!(s.points[4].config.particles.size_ratio, 3.0);
    }

    #[test]
    fn a_bad_value_names_point_key_value_and_range() {
        let text = BASE.replace("values = [0.1, 0.5]", "values = [0.1, -0.5]");
        let e = Sweep::plan(file(&text), Path::new("t.toml"), None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("point 2 (particles.size_ratio = 1.0, contact.friction = -0.5, seed 1)"),
            "{e}"
        );
        assert!(e.contains("contact.friction") && e.contains("-0.5"), "{e}");
        let text = BASE.replace("contact.friction", "contact.fricton");
        let e = Sweep::plan(file(&text), Path::new("t.toml"), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("point 0") && e.contains("fricton"), "{e}");
    }
}
