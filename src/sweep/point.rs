//! One point of a sweep, run idempotently in its own directory.
//!
//! `<root>/<id>/` holds:
//! - `point.toml`: the point's configuration (`drum run point.toml` runs it alone);
//! - `run-1/`, `run-2/`, ...: attempts, each an ordinary run directory; an
//!   attempt after the first resumes from the newest checkpoint of the
//!   earlier ones, so its `summary.csv` and `events.csv` are the whole run's;
//! - `done.json` once an attempt completed (its name and final `state_blake3`);
//! - `failed.json` when an attempt failed (its name and the message);
//! - `lock`: held (`flock`) by the process running the point, so that two
//!   workers never run one point; the kernel drops it when that process dies,
//!   even by SIGKILL.
//!
//! Running a point again is always safe: done points return at once,
//! interrupted ones resume bitwise (checkpoint resume is bitwise), new ones
//! start. Nothing here deletes a file.

use super::{Point, Sweep};
use crate::io::run_writer::RunDirWriter;
use crate::simulation::{Plan, Run, StopReason};
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// `done.json`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Done {
    pub index: usize,
    pub id: String,
    /// The attempt directory (under the point's) that completed the run.
    pub attempt: String,
    pub state_blake3: String,
    pub step: u64,
    pub rotation: f64,
}

/// `failed.json`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Failed {
    pub attempt: String,
    pub message: String,
}

/// What a point's directory says about it.
#[derive(Debug, Clone, PartialEq)]
pub enum PointState {
    NotStarted,
    /// A process holds the point's lock.
    Running {
        rotation: Option<f64>,
    },
    /// Stopped before its end (signal, deadline, kill) with a checkpoint to resume.
    Stopped {
        rotation: Option<f64>,
        checkpoint: Option<PathBuf>,
    },
    /// The newest attempt failed.
    Failed {
        rotation: Option<f64>,
        message: String,
    },
    Done(Done),
}

impl PointState {
    pub fn label(&self) -> &'static str {
        match self {
            PointState::NotStarted => "not started",
            PointState::Running { .. } => "running",
            PointState::Stopped { .. } => "stopped",
            PointState::Failed { .. } => "failed",
            PointState::Done(_) => "done",
        }
    }
}

/// The result of [`run`].
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    Done(Done),
    /// Stopped by the interrupt flag, with a checkpoint.
    Interrupted {
        checkpoint: Option<PathBuf>,
    },
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Option<T> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), String> {
    let text = serde_json::to_string_pretty(value).map_err(|e| e.to_string())?;
    crate::io::write_atomic(path, text.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// The attempts `run-K` under `dir`, ascending K.
pub fn attempts(dir: &Path) -> Vec<(u32, PathBuf)> {
    let mut found: Vec<(u32, PathBuf)> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let k: u32 = name.strip_prefix("run-")?.parse().ok()?;
            Some((k, e.path()))
        })
        .collect();
    found.sort();
    found
}

/// The newest checkpoint of the newest attempt that has any: the highest
/// `rot_NNNN.h5` or a later `stop_step_*.h5`, compared by step.
pub fn newest_checkpoint(dir: &Path) -> Result<Option<PathBuf>, String> {
    for (_, attempt) in attempts(dir).into_iter().rev() {
        let mut names: Vec<String> = std::fs::read_dir(attempt.join("checkpoints"))
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| {
                n.ends_with(".h5") && (n.starts_with("rot_") || n.starts_with("stop_step_"))
            })
            .collect();
        names.sort();
        let highest_rot = names
            .iter()
            .filter(|n| n.starts_with("rot_"))
            .max()
            .cloned();
        let candidates: Vec<&String> = names
            .iter()
            .filter(|n| n.starts_with("stop_step_") || Some(*n) == highest_rot.as_ref())
            .collect();
        let mut best: Option<(u64, PathBuf)> = None;
        for name in candidates {
            let path = attempt.join("checkpoints").join(name);
            let step = crate::io::checkpoint::read(&path)?.step;
            if best.as_ref().is_none_or(|(s, _)| step > *s) {
                best = Some((step, path));
            }
        }
        if let Some((_, path)) = best {
            return Ok(Some(path));
        }
    }
    Ok(None)
}

/// The last `rotation` in the newest attempt's summary.csv.
pub fn rotation_reached(dir: &Path) -> Option<f64> {
    let (_, attempt) = attempts(dir).pop()?;
    let text = std::fs::read_to_string(attempt.join("summary.csv")).ok()?;
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .last()?
        .split(',')
        .next()?
        .parse()
        .ok()
}

/// An exclusive `flock` on `<dir>/lock`, held while the returned file lives.
pub fn try_lock(dir: &Path) -> Result<Option<File>, String> {
    use std::os::fd::AsRawFd;
    let path = dir.join("lock");
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| format!("cannot open {}: {e}", path.display()))?;
    // SAFETY: flock on a file descriptor we own.
    let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if rc == 0 {
        Ok(Some(file))
    } else {
        let err = std::io::Error::last_os_error();
        if err.raw_os_error() == Some(libc::EWOULDBLOCK) {
            Ok(None)
        } else {
            Err(format!("cannot lock {}: {err}", path.display()))
        }
    }
}

/// What the point's directory says (status; never writes except the lock probe).
pub fn state(sweep: &Sweep, point: &Point) -> PointState {
    let dir = sweep.point_dir(point);
    if !dir.exists() {
        return PointState::NotStarted;
    }
    if let Some(done) = read_json::<Done>(&dir.join("done.json")) {
        return PointState::Done(done);
    }
    let rotation = rotation_reached(&dir);
    if dir.join("lock").exists() && matches!(try_lock(&dir), Ok(None)) {
        return PointState::Running { rotation };
    }
    let newest = attempts(&dir).pop();
    if let (Some(f), Some((_, newest))) = (read_json::<Failed>(&dir.join("failed.json")), &newest) {
        if newest
            .file_name()
            .is_some_and(|n| n.to_string_lossy() == f.attempt)
        {
            return PointState::Failed {
                rotation,
                message: f.message,
            };
        }
    }
    if newest.is_none() {
        return PointState::NotStarted;
    }
    PointState::Stopped {
        rotation,
        checkpoint: newest_checkpoint(&dir).ok().flatten(),
    }
}

/// Runs (or resumes, or skips) one point on the current rayon pool. `echo`
/// receives the run's log lines. Refuses a point whose lock another process holds.
pub fn run(
    sweep: &Sweep,
    point: &Point,
    interrupt: Option<Arc<AtomicBool>>,
    echo: Option<crate::io::run_writer::Echo>,
) -> Result<Outcome, String> {
    let dir = sweep.point_dir(point);
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let _lock = try_lock(&dir)?.ok_or_else(|| {
        format!(
            "point {} ({}) is being run by another process (its lock {} is held)",
            point.index,
            point.id,
            dir.join("lock").display()
        )
    })?;
    if let Some(done) = read_json::<Done>(&dir.join("done.json")) {
        return Ok(Outcome::Done(done));
    }
    let config_text = toml::to_string(&point.config).map_err(|e| e.to_string())?;
    crate::io::write_atomic(&dir.join("point.toml"), config_text.as_bytes())
        .map_err(|e| format!("cannot write point.toml: {e}"))?;

    let next = attempts(&dir).last().map_or(1, |(k, _)| k + 1);
    let attempt_name = format!("run-{next}");
    let attempt = dir.join(&attempt_name);
    let plan = match newest_checkpoint(&dir)? {
        Some(path) => {
            let ckpt = crate::io::checkpoint::read(&path)?;
            let theirs: crate::config::Config =
                crate::config::parse(&ckpt.config_toml, "checkpoint").map_err(|e| e.to_string())?;
            if theirs != point.config {
                return Err(format!(
                    "point {} ({}): checkpoint {} was made with another configuration (was the sweep file changed?); move {} away to run this point afresh",
                    point.index,
                    point.id,
                    path.display(),
                    dir.display()
                ));
            }
            Plan {
                interrupt: interrupt.clone(),
                ..Plan::resume(ckpt)
            }
        }
        None => Plan {
            checkpoint_every: Some(sweep.checkpoint_every),
            interrupt: interrupt.clone(),
            ..Plan::pour(point.config.clone())
        },
    };
    let fail = |message: String| {
        let _ = write_json(
            &dir.join("failed.json"),
            &Failed {
                attempt: attempt_name.clone(),
                message: message.clone(),
            },
        );
        message
    };
    let run = Run::prepare(plan).map_err(|e| fail(e.to_string()))?;
    let mut writer = RunDirWriter::create(&attempt, false, &run.config, &run.params)
        .map_err(|e| fail(e.to_string()))?;
    if let Some(echo) = echo {
        writer.set_echo(echo);
    }
    writer.log(&format!(
        "sweep {} point {} ({}), attempt {attempt_name}{}",
        sweep.file.name,
        point.index,
        point.id,
        match &run.resumed_from {
            Some(r) => format!(
                ", resumed from step {} (rotation {:.6})",
                r.step, r.rotation
            ),
            None => String::new(),
        }
    ));
    match run.execute(&mut [&mut writer]) {
        Ok(outcome) if outcome.stopped == StopReason::Completed => {
            let done = Done {
                index: point.index,
                id: point.id.clone(),
                attempt: attempt_name.clone(),
                state_blake3: outcome.final_hash,
                step: outcome.step,
                rotation: outcome.rotation,
            };
            write_json(&dir.join("done.json"), &done)?;
            Ok(Outcome::Done(done))
        }
        Ok(_) => Ok(Outcome::Interrupted {
            checkpoint: writer.last_checkpoint.clone(),
        }),
        Err(e) => {
            let last = writer
                .last_checkpoint
                .as_ref()
                .map_or("none".to_string(), |p| p.display().to_string());
            Err(fail(format!("{e}; last good checkpoint: {last}")))
        }
    }
}
