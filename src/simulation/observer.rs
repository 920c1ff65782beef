//! Observers: what a run reports as it goes, passed into [`super::Run::execute`]
//! as trait objects (rapier's event handlers). The run-directory writer
//! (`io::run_writer::RunDirWriter`) is one, the in-memory [`Recorder`] another;
//! the command line adds a progress display.

use super::checkpoint::Checkpoint;
use crate::granule::GranuleEvent;
use crate::model::State;
use crate::scenario::run::{RotationRow, RunError, SettleReport};
use crate::scenario::wetting::WettingReport;

/// The tables of a run so far: every summary row and granule event, from
/// the start of the run (a resumed run starts with the checkpoint's).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tables {
    pub rows: Vec<RotationRow>,
    pub events: Vec<GranuleEvent>,
}

/// Why a checkpoint is written (the run writer names its file from it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CheckpointReason {
    /// A whole rotation of the `<N>rot` cadence.
    Rotation(u64),
    /// `<N>steps` more steps since spin-up; the value is the steps since spin-up.
    Steps(u64),
    /// The run stops early (deadline or interruption) and saves its state.
    Stop,
}

/// Where a run stands, for progress displays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    pub phase: &'static str,
    pub step: u64,
    /// Steps this process has run while rotating: unlike `step`, not
    /// rescaled when the run changes dt (`time.wet_dt`), so a speed can be
    /// taken from it (0 while settling).
    pub steps_run: u64,
    /// Fraction of the current phase done, 0 to 1 (while rotating, of the
    /// planned steps, those of a finer wet phase counted as such).
    pub fraction: f64,
}

/// Everything is optional: an observer implements what it needs. A method
/// that returns an error stops the run (after the last good checkpoint).
pub trait Observer {
    /// A line of the run's report (set-up, settling, wetting, rotation rows).
    fn message(&mut self, _line: &str) {}
    /// Every health check (a few hundred steps).
    fn progress(&mut self, _p: &Progress) {}
    fn settled(&mut self, _r: &SettleReport) {}
    /// The drum turns from now on (or the resumed run starts rotating).
    fn rotating(&mut self, _state: &State, _frames_per_rotation: u64) -> Result<(), RunError> {
        Ok(())
    }
    fn wetted(&mut self, _w: &WettingReport) {}
    /// The run changed its time step to `dt` [s] (the wet phase of
    /// `time.wet_dt`): step counters from now on count steps of `dt`.
    fn time_step_changed(&mut self, _dt: f64) {}
    /// A trajectory frame is due at this state.
    fn frame(&mut self, _state: &State, _time: f64) -> Result<(), RunError> {
        Ok(())
    }
    /// A summary row; `tables` holds it and everything before it.
    fn row(&mut self, _row: &RotationRow, _tables: &Tables) -> Result<(), RunError> {
        Ok(())
    }
    fn checkpoint(&mut self, _ckpt: &Checkpoint, _why: CheckpointReason) -> Result<(), RunError> {
        Ok(())
    }
    /// The run ended (normally or early); called once, not on failure.
    fn finished(&mut self, _outcome: &super::RunOutcome) -> Result<(), RunError> {
        Ok(())
    }
    /// The run failed; the observer may record the error.
    fn failed(&mut self, _error: &str) {}
}

/// Keeps everything in memory: rows, events, checkpoints and messages.
/// Validation and tests use it instead of re-reading files.
#[derive(Debug, Default)]
pub struct Recorder {
    pub messages: Vec<String>,
    pub rows: Vec<RotationRow>,
    pub checkpoints: Vec<Checkpoint>,
    pub frames: usize,
    pub wetted: Option<WettingReport>,
    pub settled: Option<SettleReport>,
}

impl Observer for Recorder {
    fn message(&mut self, line: &str) {
        self.messages.push(line.to_string());
    }
    fn settled(&mut self, r: &SettleReport) {
        self.settled = Some(r.clone());
    }
    fn wetted(&mut self, w: &WettingReport) {
        self.wetted = Some(w.clone());
    }
    fn frame(&mut self, _state: &State, _time: f64) -> Result<(), RunError> {
        self.frames += 1;
        Ok(())
    }
    fn row(&mut self, row: &RotationRow, _tables: &Tables) -> Result<(), RunError> {
        self.rows.push(row.clone());
        Ok(())
    }
    fn checkpoint(&mut self, ckpt: &Checkpoint, _why: CheckpointReason) -> Result<(), RunError> {
        self.checkpoints.push(ckpt.clone());
        Ok(())
    }
}
