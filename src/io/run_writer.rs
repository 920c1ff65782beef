//! The run-directory writer: an [`Observer`] that turns a run into the files
//! of `runs/<name>/` (README "Output files"): `config.toml`, `resolved.toml`,
//! `log.txt`, `summary.csv`, `events.csv` + `events.mcap`, `trajectory.h5` +
//! `.xdmf`, `checkpoints/*.h5`. Every table is rewritten whole and atomically
//! at each row, so a run stopped at any moment leaves consistent files.

use super::trajectory::{DrumFrames, TrajectoryWriter};
use super::{checkpoint, events_mcap, run_dir, summary, write_atomic};
use crate::config::{Config, Params};
use crate::model::State;
use crate::scenario::run::{RotationRow, RunError};
use crate::simulation::{Checkpoint, CheckpointReason, Observer, RunOutcome, Tables};
use std::path::{Path, PathBuf};

/// The configuration as TOML followed by a `[derived]` table of every value
/// computed from it (SI units) and the `[stability]` report.
pub fn render_resolved(config: &Config, params: &Params) -> Result<String, String> {
    #[derive(serde::Serialize)]
    struct Derived<'a> {
        derived: &'a Params,
        /// What the integrator can hold at this dt (`physics::stability`).
        stability: crate::physics::stability::StabilityReport,
    }
    let input = toml::to_string(config).map_err(|e| format!("cannot render config: {e}"))?;
    let derived = toml::to_string(&Derived {
        derived: params,
        stability: crate::physics::stability::report(params),
    })
    .map_err(|e| format!("cannot render derived values: {e}"))?;
    let um = |d: f64| format!("{} um", (d * 1e9).round() / 1e3);
    let class = |a: usize| format!("class {a} ({})", um(params.classes[a].diameter));
    let nc = params.classes.len();
    let labels = [
        ("[[derived.classes]]", (0..nc).map(class).collect()),
        (
            "[[derived.pairs]]",
            (0..nc * nc)
                .map(|k| format!("pair {} - {}", class(k / nc), class(k % nc)))
                .collect(),
        ),
        (
            "[[derived.walls]]",
            (0..nc).map(|a| format!("wall - {}", class(a))).collect(),
        ),
    ];
    Ok(format!(
        "{}\n# ---- derived values (SI), recomputed from the keys above; not read back ----\n# lengths are the *_um keys times 1e-6 in f64, so 10 um prints 9.999999999999999e-6 m (one unit in the last place below 1e-5, kept: dividing by 1e6 would change every result bitwise)\n{}",
        super::toml_text::readable(&input, &[]),
        super::toml_text::readable(&derived, &labels)
    ))
}

/// A console echo of log lines.
pub type Echo = Box<dyn FnMut(&str) + Send>;

pub struct RunDirWriter {
    dir: PathBuf,
    /// Whether the run has a liquid, so events files are written.
    wet: bool,
    trajectory: Option<TrajectoryWriter>,
    /// The drum the trajectory shows turning with the particles.
    drum: DrumFrames,
    /// Prints each log line to the console too (the command line's echo).
    echo: Option<Echo>,
    /// The newest checkpoint written.
    pub last_checkpoint: Option<PathBuf>,
}

fn io_error(what: &Path) -> impl Fn(std::io::Error) -> RunError + '_ {
    move |e| RunError(format!("cannot write {}: {e}", what.display()))
}

impl RunDirWriter {
    /// Creates `dir` (refusing an existing, non-empty one unless `force`) and
    /// writes `config.toml` and `resolved.toml`.
    pub fn create(
        dir: &Path,
        force: bool,
        config: &Config,
        params: &Params,
    ) -> Result<Self, String> {
        let dir = run_dir::create(dir, force).map_err(|e| e.0)?;
        let input = toml::to_string(config).map_err(|e| e.to_string())?;
        write_atomic(&dir.join("config.toml"), input.as_bytes())
            .map_err(|e| format!("cannot write config.toml: {e}"))?;
        let resolved = render_resolved(config, params)?;
        write_atomic(&dir.join("resolved.toml"), resolved.as_bytes())
            .map_err(|e| format!("cannot write resolved.toml: {e}"))?;
        let d = &params.drum;
        Ok(RunDirWriter {
            dir,
            wet: config.wetting.is_some(),
            trajectory: None,
            drum: DrumFrames {
                mesh: crate::geometry::drum_mesh::DrumMesh::new(d.radius, d.length, d.sides),
                omega: d.omega,
                dt: params.dt,
            },
            echo: None,
            last_checkpoint: None,
        })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Sets the console echo of log lines.
    pub fn set_echo(&mut self, echo: Echo) {
        self.echo = Some(echo);
    }

    /// Appends `line` to `log.txt` and echoes it.
    pub fn log(&mut self, line: &str) {
        run_dir::log_line(&self.dir, line);
        if let Some(echo) = self.echo.as_mut() {
            echo(line);
        }
    }

    fn write_tables(
        &self,
        rows: &[RotationRow],
        events: &[crate::granule::GranuleEvent],
    ) -> Result<(), RunError> {
        let path = self.dir.join("summary.csv");
        let text = summary::summary_csv(rows).map_err(RunError)?;
        write_atomic(&path, text.as_bytes()).map_err(io_error(&path))?;
        if self.wet {
            let path = self.dir.join("events.csv");
            let text = summary::events_csv(events).map_err(RunError)?;
            write_atomic(&path, text.as_bytes()).map_err(io_error(&path))?;
            events_mcap::write(&self.dir.join("events.mcap"), rows, events).map_err(RunError)?;
        }
        Ok(())
    }
}

impl Observer for RunDirWriter {
    fn message(&mut self, line: &str) {
        self.log(line);
    }

    fn rotating(&mut self, state: &State, frames_per_rotation: u64) -> Result<(), RunError> {
        if frames_per_rotation > 0 {
            self.trajectory = Some(
                TrajectoryWriter::create(
                    &self.dir,
                    state,
                    frames_per_rotation as usize,
                    &self.drum,
                )
                .map_err(RunError)?,
            );
        }
        Ok(())
    }

    fn time_step_changed(&mut self, dt: f64) {
        self.drum.dt = dt;
        if let Some(t) = self.trajectory.as_mut() {
            t.set_dt(dt);
        }
    }

    fn frame(&mut self, state: &State, time: f64) -> Result<(), RunError> {
        match self.trajectory.as_mut() {
            Some(t) => t.append(state, time).map_err(RunError),
            None => Ok(()),
        }
    }

    fn row(&mut self, _row: &RotationRow, tables: &Tables) -> Result<(), RunError> {
        if let Some(t) = self.trajectory.as_ref() {
            t.flush().map_err(RunError)?;
        }
        self.write_tables(&tables.rows, &tables.events)
    }

    fn checkpoint(&mut self, ckpt: &Checkpoint, why: CheckpointReason) -> Result<(), RunError> {
        let folder = self.dir.join("checkpoints");
        std::fs::create_dir_all(&folder)
            .map_err(|e| RunError(format!("cannot create {}: {e}", folder.display())))?;
        let name = match why {
            CheckpointReason::Rotation(k) => format!("rot_{k:04}.h5"),
            CheckpointReason::Steps(since) => format!("step_{since:012}.h5"),
            CheckpointReason::Stop => format!("stop_step_{:012}.h5", ckpt.step),
        };
        let path = folder.join(name);
        checkpoint::write(&path, ckpt).map_err(RunError)?;
        self.write_tables(&ckpt.summary, &ckpt.events)?;
        self.log(&format!(
            "checkpoint {} (step {}, state_blake3 {})",
            path.display(),
            ckpt.step,
            ckpt.state_blake3
        ));
        self.last_checkpoint = Some(path);
        Ok(())
    }

    fn finished(&mut self, _outcome: &RunOutcome) -> Result<(), RunError> {
        if let Some(t) = self.trajectory.take() {
            t.finish().map_err(RunError)?;
        }
        Ok(())
    }

    fn failed(&mut self, error: &str) {
        run_dir::log_line(&self.dir, &format!("error: {error}"));
    }
}
