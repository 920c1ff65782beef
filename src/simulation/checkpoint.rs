//! What a checkpoint holds (plain data; `io::checkpoint` writes and reads it
//! as HDF5), and the checkpoint cadence.

use crate::config::{Config, Params};
use crate::granule::GranuleEvent;
use crate::model::hash::state_blake3;
use crate::model::snapshot::Snapshot;
use crate::model::State;
use crate::physics::GuardTally;
use crate::scenario::run::RotationRow;

/// The complete state of a run at one step: the canonical state, the
/// configuration that produced it, the tables written so far and the
/// cadence, so that a resume continues the run bit for bit and keeps
/// checkpointing as the run did.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    pub snapshot: Snapshot,
    pub config_toml: String,
    /// blake3 of `config_toml` (`None` when read from a file of schema
    /// version 1, which did not store it).
    pub config_blake3: Option<String>,
    pub program_version: String,
    pub state_blake3: String,
    pub step: u64,
    /// Simulated time [s].
    pub time: f64,
    /// Rotations since spin-up.
    pub rotation: f64,
    /// Summary rows and granule events so far (a resumed run starts with them).
    pub summary: Vec<RotationRow>,
    pub events: Vec<GranuleEvent>,
    /// The cadence the run checkpointed at; a resume inherits it.
    pub checkpoint_every: Option<CheckpointEvery>,
    /// The stability guard's tally since the last summary row (a writer
    /// cursor, not physics: the next row reports it).
    pub guard: GuardTally,
}

/// The program name and version written into checkpoints.
pub fn program_version() -> String {
    format!("drum {}", env!("CARGO_PKG_VERSION"))
}

impl Checkpoint {
    pub fn new(
        state: &State,
        params: &Params,
        config: &Config,
        summary: &[RotationRow],
        events: &[GranuleEvent],
        checkpoint_every: Option<CheckpointEvery>,
        guard: GuardTally,
    ) -> Result<Self, String> {
        let config_toml =
            toml::to_string(config).map_err(|e| format!("cannot encode the config: {e}"))?;
        Ok(Checkpoint {
            snapshot: Snapshot::from_state(state),
            config_blake3: Some(blake3::hash(config_toml.as_bytes()).to_hex().to_string()),
            config_toml,
            program_version: program_version(),
            state_blake3: state_blake3(state),
            step: state.step,
            time: state.step as f64 * params.dt,
            rotation: state.rotations(params.steps_per_rotation),
            summary: summary.to_vec(),
            events: events.to_vec(),
            checkpoint_every,
            guard,
        })
    }
}

/// `--checkpoint-every`: `1rot`, `<N>rot` or `<N>steps` (counted from spin-up).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CheckpointEvery {
    Rotations(u64),
    Steps(u64),
}

impl CheckpointEvery {
    /// Parses `<N>rot` or `<N>steps`; the error names the value and the form.
    pub fn parse(text: &str) -> Result<Self, String> {
        let bad = || {
            format!(
                "value {text:?} is not <N>rot or <N>steps with N in [1, 2^63) (e.g. 1rot, 5rot, 100000steps)"
            )
        };
        let (number, rotations) = if let Some(n) = text.strip_suffix("rot") {
            (n, true)
        } else if let Some(n) = text.strip_suffix("steps") {
            (n, false)
        } else {
            return Err(bad());
        };
        let n: u64 = number.parse().map_err(|_| bad())?;
        if n == 0 || n >= 1 << 63 {
            return Err(bad());
        }
        Ok(if rotations {
            CheckpointEvery::Rotations(n)
        } else {
            CheckpointEvery::Steps(n)
        })
    }
}

impl std::fmt::Display for CheckpointEvery {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CheckpointEvery::Rotations(n) => write!(f, "{n}rot"),
            CheckpointEvery::Steps(n) => write!(f, "{n}steps"),
        }
    }
}
