//! The run API: one entry point for `drum run`, `drum resume`, the replay
//! validation, the tests and sweeps.
//!
//! A [`Plan`] says where a run starts (a configuration's pour, or a
//! checkpoint), where it stops (a rotation or a step count, or earlier at a
//! wall-clock deadline or on an interruption flag) and how often it
//! checkpoints. [`Run::prepare`] resolves it (nothing written yet),
//! [`Run::execute`] runs it, reporting to [`Observer`]s, and returns a
//! [`RunOutcome`] with the hashes and tables. Nothing here parses arguments or
//! touches a file: the run-directory writer is an observer (`io::run_writer`).

pub mod checkpoint;
pub mod observer;

pub use checkpoint::{Checkpoint, CheckpointEvery};
pub use observer::{CheckpointReason, Observer, Progress, Recorder, Tables};

use crate::config::resolve::WetPhase;
use crate::config::schema::GuardMode;
use crate::config::{self, resolve, Config, ConfigError, Params};
use crate::model::hash::state_blake3;
use crate::model::Phase;
use crate::physics::{Engine, StepTotals};
use crate::scenario::run::{Milestone, RunError, Simulation};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Where a run starts.
pub enum Start {
    /// Pour, settle and spin up the drum of this configuration.
    Pour(Box<Config>),
    /// Continue from a checkpoint, bit for bit (its state is verified first).
    Resume(Box<Checkpoint>),
}

/// Where a run ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stop {
    /// The configuration's `run.rotations`.
    ConfigRotations,
    /// This rotation, counted from spin-up.
    AtRotation(f64),
    /// This many rotations beyond the start (a resume's checkpoint).
    MoreRotations(f64),
}

pub struct Plan {
    pub start: Start,
    pub stop: Stop,
    /// Checkpoint cadence; `None` on a resume inherits the checkpoint's.
    pub checkpoint_every: Option<CheckpointEvery>,
    /// Stop, with a checkpoint, once the wall clock passes this instant.
    pub deadline: Option<Instant>,
    /// Stop, with a checkpoint, once this flag is set (signals).
    pub interrupt: Option<Arc<AtomicBool>>,
    /// A resume continues at this time step [s] instead of the checkpoint's
    /// (the convergence studies); nothing else of the physics changes.
    pub new_dt: Option<f64>,
    /// A resume continues with this stability guard (`time.guard`) instead
    /// of the checkpoint's: like dt, a numerical treatment, not the model.
    pub new_guard: Option<GuardMode>,
}

impl Plan {
    /// A fresh run of `config` to its `run.rotations`, no checkpoints.
    pub fn pour(config: Config) -> Self {
        Plan {
            start: Start::Pour(Box::new(config)),
            stop: Stop::ConfigRotations,
            checkpoint_every: None,
            deadline: None,
            interrupt: None,
            new_dt: None,
            new_guard: None,
        }
    }

    /// A resume of `ckpt` to the configuration's `run.rotations`, inheriting its cadence.
    pub fn resume(ckpt: Checkpoint) -> Self {
        Plan {
            start: Start::Resume(Box::new(ckpt)),
            stop: Stop::ConfigRotations,
            checkpoint_every: None,
            deadline: None,
            interrupt: None,
            new_dt: None,
            new_guard: None,
        }
    }
}

/// Why a run failed: a configuration it cannot run (exit code 2 at the
/// command line) or a failure while running (exit code 1).
#[derive(Debug, Clone, PartialEq)]
pub enum RunFailure {
    Config(ConfigError),
    Run(String),
}

impl std::fmt::Display for RunFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunFailure::Config(e) => write!(f, "{e}"),
            RunFailure::Run(e) => f.write_str(e),
        }
    }
}

impl From<ConfigError> for RunFailure {
    fn from(e: ConfigError) -> Self {
        RunFailure::Config(e)
    }
}

impl From<RunError> for RunFailure {
    fn from(e: RunError) -> Self {
        RunFailure::Run(e.0)
    }
}

/// Why [`Run::execute`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// The planned rotation was reached.
    Completed,
    /// The wall-clock deadline passed; a checkpoint was written.
    Deadline,
    /// The interrupt flag was set; a checkpoint was written.
    Interrupted,
}

/// What a finished run carries back.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    pub stopped: StopReason,
    /// `state_blake3` of the final state.
    pub final_hash: String,
    pub step: u64,
    /// Rotations since spin-up at the end.
    pub rotation: f64,
    pub tables: Tables,
    pub totals: StepTotals,
}

/// Where a resumed run came from.
#[derive(Debug, Clone)]
pub struct ResumedFrom {
    pub step: u64,
    pub rotation: f64,
    pub state_blake3: String,
    pub program_version: String,
}

/// A prepared run: configuration resolved, state poured or restored.
pub struct Run {
    pub config: Config,
    pub params: Params,
    pub sim: Simulation,
    pub tables: Tables,
    /// The rotation (since spin-up) the run ends at.
    pub until_rotation: f64,
    pub checkpoint_every: Option<CheckpointEvery>,
    pub resumed_from: Option<ResumedFrom>,
    /// `(old dt, new dt)` when a resume changed the time step.
    pub dt_change: Option<(f64, f64)>,
    /// `(old, new)` when a resume changed the stability guard.
    pub guard_change: Option<(GuardMode, GuardMode)>,
    /// The wet-phase keys a resume's `--dt` or `--guard` replaced.
    pub replaced_wet_keys: Vec<&'static str>,
    deadline: Option<Instant>,
    interrupt: Option<Arc<AtomicBool>>,
}

impl Run {
    /// Resolves the plan: the configuration (the checkpoint's, for a
    /// resume), the initial state, and where the run ends. Writes nothing.
    pub fn prepare(plan: Plan) -> Result<Run, RunFailure> {
        let mut change = TimeChange::default();
        let mut replaced_wet_keys = Vec::new();
        let (config, sim, tables, resumed_from, inherited) = match plan.start {
            Start::Pour(config) => {
                let config = *config;
                let params = resolve(&config)?;
                let sim = Simulation::new(params, config.seed)?;
                (config, sim, Tables::default(), None, None)
            }
            Start::Resume(ckpt) => {
                let state =
                    crate::io::checkpoint::verified_state(&ckpt).map_err(RunFailure::Run)?;
                if state.phase != Phase::Rotating {
                    return Err(RunFailure::Run(
                        "the checkpoint was taken before spin-up; resume needs a rotating drum"
                            .into(),
                    ));
                }
                let mut config = config::parse(&ckpt.config_toml, "checkpoint config_toml")?;
                let mut state = state;
                let old_dt = resolve(&config)?.dt;
                // A resume's dt and guard hold for the rest of the run: they
                // replace a wet phase's too (`time.wet_dt`, `time.wet_guard`).
                let wet_pending = state.wetting.is_none() && config.wetting.is_some();
                if plan.new_dt.is_some() && config.time.wet_dt.take().is_some() && wet_pending {
                    replaced_wet_keys.push("time.wet_dt");
                }
                if plan.new_guard.is_some() && config.time.wet_guard.take().is_some() && wet_pending
                {
                    replaced_wet_keys.push("time.wet_guard");
                }
                change = change_time_step(&mut config, old_dt, plan.new_dt, plan.new_guard);
                change.rescale(&mut state);
                let params = resolve(&config)?;
                let seed = config.seed;
                let from = ResumedFrom {
                    step: ckpt.step,
                    rotation: ckpt.rotation,
                    state_blake3: ckpt.state_blake3.clone(),
                    program_version: ckpt.program_version.clone(),
                };
                let tables = Tables {
                    rows: ckpt.summary,
                    events: ckpt.events,
                };
                let mut sim = Simulation::from_state(params, state, seed);
                sim.guard = ckpt.guard;
                if change.dt.is_some() || change.guard.is_some() {
                    // The carried forces used the old dt's (or guard's) coefficients.
                    sim.engine.initial_forces(&mut sim.state);
                }
                (config, sim, tables, Some(from), ckpt.checkpoint_every)
            }
        };
        let params = sim.params().clone();
        if let Some(phase) = params.wet_phase {
            // Refused now rather than at the wetting.
            let mut wet = config.clone();
            change_time_step(&mut wet, params.dt, Some(phase.dt), Some(phase.guard));
            resolve(&wet)?;
        }
        let start_rotation = resumed_from.as_ref().map_or(0.0, |r| r.rotation);
        let until_rotation = match plan.stop {
            Stop::ConfigRotations => params.rotations,
            Stop::AtRotation(r) => r,
            Stop::MoreRotations(r) => start_rotation + r,
        };
        if !(until_rotation.is_finite() && until_rotation > start_rotation) {
            return Err(RunFailure::Config(ConfigError::new(
                "--until-rotation",
                format!(
                    "the run would end at rotation {until_rotation}, not after its start at rotation {start_rotation:.6}"
                ),
            )));
        }
        Ok(Run {
            config,
            params,
            sim,
            tables,
            until_rotation,
            checkpoint_every: plan.checkpoint_every.or(inherited),
            resumed_from,
            dt_change: change.dt,
            guard_change: change.guard,
            replaced_wet_keys,
            deadline: plan.deadline,
            interrupt: plan.interrupt,
        })
    }

    /// Runs to the planned end, reporting to every observer in order.
    pub fn execute(
        mut self,
        observers: &mut [&mut dyn Observer],
    ) -> Result<RunOutcome, RunFailure> {
        let result = self.execute_inner(observers);
        if let Err(e) = &result {
            for o in observers.iter_mut() {
                o.failed(&e.to_string());
            }
        }
        result
    }

    fn execute_inner(
        &mut self,
        observers: &mut [&mut dyn Observer],
    ) -> Result<RunOutcome, RunFailure> {
        let say = |observers: &mut [&mut dyn Observer], line: &str| {
            for o in observers.iter_mut() {
                o.message(line);
            }
        };
        let p = self.params.clone();
        say(observers, &describe(&p));
        say(observers, &stability_text(&p));
        if let Some(w) = &p.wetting {
            if w.after_rotations >= self.until_rotation && self.sim.state.wetting.is_none() {
                say(
                    observers,
                    &format!(
                        "note: wetting is due at rotation {} and this run ends at rotation {}: it stays dry",
                        w.after_rotations, self.until_rotation
                    ),
                );
            }
        }
        if let Some((old, new)) = self.dt_change {
            say(
                observers,
                &format!(
                    "time step changed on resume: dt {old:.6e} s -> {new:.6e} s (ratio {:.6}); step counters rescaled to the new dt (step {}), forces recomputed; every other parameter is the checkpoint's",
                    old / new,
                    self.sim.state.step
                ),
            );
        }
        if let Some((old, new)) = self.guard_change {
            say(
                observers,
                &format!(
                    "stability guard changed on resume: time.guard {} -> {}; forces recomputed; every other parameter is the checkpoint's",
                    old.name(),
                    new.name()
                ),
            );
        }
        if !self.replaced_wet_keys.is_empty() {
            say(
                observers,
                &format!(
                    "note: the resume's --dt/--guard hold for the rest of the run and replace the checkpoint's {}",
                    self.replaced_wet_keys.join(" and ")
                ),
            );
        }
        if let Some(from) = &self.resumed_from {
            if from.program_version != checkpoint::program_version() {
                say(
                    observers,
                    &format!(
                        "note: the checkpoint was written by {}; bitwise continuation is promised for the same program version",
                        from.program_version
                    ),
                );
            }
        }
        if self.sim.state.phase == Phase::Settling {
            let settle = {
                let obs = &mut *observers;
                self.sim.settle(|f| {
                    let pr = Progress {
                        phase: "settling",
                        step: 0,
                        steps_run: 0,
                        fraction: f.min(1.0),
                    };
                    for o in obs.iter_mut() {
                        o.progress(&pr);
                    }
                })?
            };
            say(
                observers,
                &format!(
                    "settled after {} steps ({:.4e} s): KE/particle = {:.3e} J, filling level s_f = {:.4} (target {:.2}), surface angle {:.2} deg, coordination {:.3}",
                    settle.steps, settle.time, settle.ke_per_particle, settle.fill_level, self.config.drum.fill_level, settle.surface_angle_deg, settle.coordination
                ),
            );
            for o in observers.iter_mut() {
                o.settled(&settle);
            }
            self.sim.spin_up();
        }
        for o in observers.iter_mut() {
            o.rotating(&self.sim.state, p.frames_per_rotation)?;
        }
        let stopped = self.rotate(observers)?;
        let outcome = RunOutcome {
            stopped,
            final_hash: state_blake3(&self.sim.state),
            step: self.sim.state.step,
            rotation: self.sim.state.rotations(self.params.steps_per_rotation),
            tables: self.tables.clone(),
            totals: self.sim.totals,
        };
        match stopped {
            StopReason::Completed => {}
            StopReason::Deadline => say(
                observers,
                &format!(
                    "stopped at the wall-clock deadline at step {} (rotation {:.6}) with a checkpoint",
                    outcome.step, outcome.rotation
                ),
            ),
            StopReason::Interrupted => say(
                observers,
                &format!(
                    "interrupted at step {} (rotation {:.6}); checkpoint written",
                    outcome.step, outcome.rotation
                ),
            ),
        }
        say(observers, &format!("state_blake3={}", outcome.final_hash));
        for o in observers.iter_mut() {
            o.finished(&outcome)?;
        }
        Ok(outcome)
    }

    /// Rotates to `until_rotation`: rows at whole rotations, checkpoints at
    /// the cadence, frames, wetting; early stop at the deadline or interrupt.
    /// With a wet phase (`time.wet_dt`, `time.wet_guard`) still ahead, first
    /// up to the wetting, then the change of dt and guard, then the rest.
    fn rotate(&mut self, observers: &mut [&mut dyn Observer]) -> Result<StopReason, RunFailure> {
        let start_rotation = self.sim.state.rotations(self.params.steps_per_rotation);
        let planned = Planned {
            steps_run_before: self.sim.totals.steps,
            steps: Cost::of(&self.params, Some(start_rotation), self.until_rotation)
                .rotation_steps
                .max(1.0),
        };
        if let (Some(phase), Some(w)) = (self.params.wet_phase, &self.params.wetting) {
            if self.sim.state.wetting.is_none() && w.after_rotations < self.until_rotation {
                let wet_end = self.sim.rotation_step(w.after_rotations);
                if let Some(reason) = self.rotate_to(wet_end, false, planned, observers)? {
                    return self.stop_early(reason, observers);
                }
                self.enter_wet_phase(phase, observers)?;
            }
        }
        let end = self.sim.rotation_step(self.until_rotation);
        match self.rotate_to(end, true, planned, observers)? {
            Some(reason) => self.stop_early(reason, observers),
            None => Ok(StopReason::Completed),
        }
    }

    /// The change to the wet phase's dt and guard at the wetting: the very
    /// change `drum resume --dt --guard` makes from the wetting checkpoint
    /// (step counters rescaled, a fresh engine, forces recomputed before the
    /// wetting), so that a run of the protocol is bit for bit a study branch.
    fn enter_wet_phase(
        &mut self,
        phase: WetPhase,
        observers: &mut [&mut dyn Observer],
    ) -> Result<(), RunFailure> {
        let (old_dt, old_guard) = (self.params.dt, self.params.guard);
        change_time_step(&mut self.config, old_dt, Some(phase.dt), Some(phase.guard))
            .rescale(&mut self.sim.state);
        let params = resolve(&self.config)?;
        self.sim.engine = Engine::new(params.clone(), self.sim.state.particles.len());
        self.sim.engine.initial_forces(&mut self.sim.state);
        self.params = params;
        let line = format!(
            "wet phase (time.wet_dt, time.wet_guard): dt {old_dt:.6e} s -> {:.6e} s (ratio {:.6}), time.guard {} -> {}; step counters rescaled (step {}), forces recomputed",
            phase.dt,
            old_dt / phase.dt,
            old_guard.name(),
            phase.guard.name(),
            self.sim.state.step
        );
        let stability = stability_text(&self.params);
        for o in observers.iter_mut() {
            o.time_step_changed(phase.dt);
            o.message(&line);
            o.message(&stability);
        }
        Ok(())
    }

    /// An early stop: a checkpoint of the current state, and the reason.
    fn stop_early(
        &mut self,
        reason: StopReason,
        observers: &mut [&mut dyn Observer],
    ) -> Result<StopReason, RunFailure> {
        let Run {
            config,
            params,
            sim,
            tables,
            checkpoint_every,
            ..
        } = self;
        let why = CheckpointReason::Stop;
        checkpoint(
            sim,
            params,
            config,
            tables,
            *checkpoint_every,
            observers,
            why,
        )?;
        Ok(reason)
    }

    /// Rotates to step `end` (`wet`: applying the wetting when it is due and
    /// ending with a row; otherwise stopping before the wetting, for the
    /// change of dt); `Some` reason on an early stop, whose checkpoint the
    /// caller writes. Progress is the fraction of the `planned` steps run.
    fn rotate_to(
        &mut self,
        end: u64,
        wet: bool,
        planned: Planned,
        observers: &mut [&mut dyn Observer],
    ) -> Result<Option<StopReason>, RunFailure> {
        let Run {
            config,
            params: p,
            sim,
            tables,
            checkpoint_every,
            deadline,
            interrupt,
            ..
        } = self;
        let cadence = *checkpoint_every;
        let wet_at = p.wetting.as_ref().map_or(0.0, |w| w.after_rotations);
        let (step_cadence, rotation_cadence) = match cadence {
            Some(CheckpointEvery::Steps(n)) => (Some(n), None),
            Some(CheckpointEvery::Rotations(n)) => (None, Some(n)),
            None => (None, None),
        };
        let mut stop_early: Option<StopReason> = None;
        // The milestone callback's own error type is the loop's; the full
        // failure is kept here.
        let mut failure: Option<RunFailure> = None;
        let mut on = |sim: &mut Simulation, milestone: Milestone| -> Result<bool, RunFailure> {
            match milestone {
                Milestone::Progress => {
                    let pr = Progress {
                        phase: "rotating",
                        step: sim.state.step,
                        steps_run: sim.totals.steps,
                        fraction: (sim.totals.steps - planned.steps_run_before) as f64
                            / planned.steps,
                    };
                    for o in observers.iter_mut() {
                        o.progress(&pr);
                    }
                    if interrupt.as_ref().is_some_and(|f| f.load(Ordering::SeqCst)) {
                        stop_early = Some(StopReason::Interrupted);
                    } else if deadline.is_some_and(|d| Instant::now() >= d) {
                        stop_early = Some(StopReason::Deadline);
                    }
                    return Ok(stop_early.is_none());
                }
                Milestone::Frame => {
                    let time = sim.state.step as f64 * p.dt;
                    for o in observers.iter_mut() {
                        o.frame(&sim.state, time)?;
                    }
                }
                Milestone::Row(row) => {
                    tables.rows.push(row.clone());
                    tables.events.append(&mut sim.events);
                    let line = row_line(row, sim.state.wetting.is_some());
                    for o in observers.iter_mut() {
                        o.message(&line);
                        o.row(row, tables)?;
                    }
                    let whole = row.rotation.round();
                    if let Some(n) = rotation_cadence {
                        if sim.rotation_step(whole) == row.step && (whole as u64).is_multiple_of(n)
                        {
                            let why = CheckpointReason::Rotation(whole as u64);
                            checkpoint(sim, p, config, tables, cadence, observers, why)?;
                        }
                    }
                }
                Milestone::StepCheckpoint => {
                    let why = CheckpointReason::Steps(sim.state.step - sim.state.spin_start_step);
                    checkpoint(sim, p, config, tables, cadence, observers, why)?;
                }
                Milestone::Wetted(w) => {
                    let line = format!(
                        "wetted at rotation {:.3}: seed probe radius {:.4e} m holds {} particles, {} free wet particles; initial granule (bridge-connected) {}",
                        wet_at, w.probe_radius, w.seed, w.free_wet, w.granule_size
                    );
                    for o in observers.iter_mut() {
                        o.message(&line);
                        o.wetted(w);
                    }
                }
            }
            Ok(true)
        };
        let result = sim.rotate_with(
            end,
            wet,
            step_cadence,
            p.frames_per_rotation,
            &mut |sim, milestone| {
                on(sim, milestone).map_err(|e| {
                    let text = e.to_string();
                    failure = Some(e);
                    RunError(text)
                })
            },
        );
        if let Some(f) = failure {
            return Err(f);
        }
        result?;
        Ok(stop_early)
    }
}

/// What a change of time step and guard changed, (old, new) of each.
#[derive(Debug, Clone, Copy, Default)]
struct TimeChange {
    dt: Option<(f64, f64)>,
    guard: Option<(GuardMode, GuardMode)>,
}

impl TimeChange {
    /// Rescales the step counters of `state` to the new dt, so that time is
    /// continuous (nothing when dt is unchanged).
    fn rescale(&self, state: &mut crate::model::State) {
        if let Some((old, new)) = self.dt {
            rescale_steps(state, old / new);
        }
    }
}

/// The one change of time step and guard a rotating run can make, shared by
/// a resume's `--dt`/`--guard` and the wet phase (`time.wet_dt`,
/// `time.wet_guard`) so that the two are the same operations: `time.dt` and
/// `time.guard` of `config` set where they differ from the current `dt`
/// (resolved) and guard (a wet phase's checkpoints then resume without a
/// second change). The caller rescales the state ([`TimeChange::rescale`]),
/// builds a fresh engine and recomputes the forces.
fn change_time_step(
    config: &mut Config,
    dt: f64,
    new_dt: Option<f64>,
    new_guard: Option<GuardMode>,
) -> TimeChange {
    let mut change = TimeChange::default();
    if let Some(new_dt) = new_dt.filter(|&d| d != dt) {
        config.time.dt = Some(new_dt);
        change.dt = Some((dt, new_dt));
    }
    let guard = config.time.guard;
    if let Some(new_guard) = new_guard.filter(|&g| g != guard) {
        config.time.guard = new_guard;
        change.guard = Some((guard, new_guard));
    }
    change
}

/// What a run's progress is measured against: the steps it plans while
/// rotating (`Cost::of`, a finer wet phase counted at its dt) and the step
/// total it started from.
#[derive(Debug, Clone, Copy)]
struct Planned {
    steps_run_before: u64,
    steps: f64,
}

/// Takes the simulation's pending events into the tables and hands a
/// checkpoint of the current state to every observer.
fn checkpoint(
    sim: &mut Simulation,
    params: &Params,
    config: &Config,
    tables: &mut Tables,
    cadence: Option<CheckpointEvery>,
    observers: &mut [&mut dyn Observer],
    why: CheckpointReason,
) -> Result<(), RunFailure> {
    tables.events.append(&mut sim.events);
    let ckpt = Checkpoint::new(
        &sim.state,
        params,
        config,
        &tables.rows,
        &tables.events,
        cadence,
        sim.guard,
    )
    .map_err(RunFailure::Run)?;
    for o in observers.iter_mut() {
        o.checkpoint(&ckpt, why)?;
    }
    Ok(())
}

/// The log line of one summary row.
fn row_line(row: &crate::scenario::run::RotationRow, wet: bool) -> String {
    let granule = if wet {
        format!(
            ", N_r {:.3}: N_g {} (N+ {}, N- {}), free wet {}",
            row.rotation_since_wetting,
            row.granule_size,
            row.accretions,
            row.erosions,
            row.free_wet
        )
    } else {
        String::new()
    };
    format!(
        "rotation {:.3}: step {} KE {:.4e} J, <v> {:.4e} m/s, z {:.3}, beta {:.2} deg, s_f {:.3}{granule}, state_blake3 {}",
        row.rotation, row.step, row.kinetic_energy, row.mean_speed, row.coordination,
        row.surface_angle_deg, row.fill_level, row.state_blake3
    )
}

/// Rescales the step counters of `state` by `ratio` = old dt / new dt, so
/// that times (drum angle, rotations, time since wetting) are continuous at
/// the new dt: exact for integer ratios, within half a new step otherwise.
fn rescale_steps(state: &mut crate::model::State, ratio: f64) {
    let scale = |s: u64| (s as f64 * ratio).round() as u64;
    state.step = scale(state.step);
    state.spin_start_step = scale(state.spin_start_step);
    if let Some(w) = state.wetting.as_mut() {
        w.step = scale(w.step);
    }
}

/// What a run will cost in steps: settling (at its shortest, as the run
/// cannot know when its bed comes to rest) and rotating.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cost {
    pub steps_per_rotation: f64,
    pub settle_steps: f64,
    pub rotation_steps: f64,
    pub particle_steps: f64,
    /// t_c / dt of the smallest pair.
    pub steps_per_collision: f64,
    /// Steps per rotation after the wetting, when `time.wet_dt` changes dt there.
    pub wet_steps_per_rotation: Option<f64>,
}

impl Cost {
    /// A run from `from_rotation` (0 for a fresh run, which also settles) to `until_rotation`.
    pub fn of(params: &Params, from_rotation: Option<f64>, until_rotation: f64) -> Cost {
        let spr = params.steps_per_rotation;
        let settle_steps = match from_rotation {
            None => params.settle_min_time / params.dt,
            Some(_) => 0.0,
        };
        let from = from_rotation.unwrap_or(0.0);
        // With a wet phase ahead, the rotations after the wetting at its dt.
        let wet = match (&params.wetting, params.wet_phase) {
            (Some(w), Some(phase)) => Some((w.after_rotations, spr * params.dt / phase.dt)),
            _ => None,
        };
        let rotation_steps = match wet {
            Some((wet_at, wet_spr)) => {
                let dry_end = wet_at.clamp(from, until_rotation.max(from));
                (dry_end - from) * spr + (until_rotation - dry_end).max(0.0) * wet_spr
            }
            None => (until_rotation - from).max(0.0) * spr,
        };
        Cost {
            steps_per_rotation: spr,
            settle_steps,
            rotation_steps,
            particle_steps: (settle_steps + rotation_steps) * params.n_particles() as f64,
            steps_per_collision: params.time_scales.collision_time_min / params.dt,
            wet_steps_per_rotation: wet
                .filter(|&(wet_at, _)| until_rotation > wet_at)
                .map(|(_, wet_spr)| wet_spr),
        }
    }
}

/// The set-up report: particles and drum.
pub fn describe(p: &Params) -> String {
    let counts: Vec<String> = p
        .classes
        .iter()
        .map(|c| format!("{} x {:.3e} m", c.count, c.diameter))
        .collect();
    format!(
        "particles: {} ({}), <d> = {:.4e} m\ndrum: d_c = {:.4e} m, L = {:.4e} m, {} sides, omega = {:.4} rad/s, period {:.5e} s = {:.0} steps",
        p.n_particles(),
        counts.join(", "),
        p.d_mean,
        p.drum.diameter,
        p.drum.length,
        p.drum.sides,
        p.drum.omega,
        p.drum.period,
        p.steps_per_rotation
    )
}

/// The start-up report: collision time and stability ratios.
pub fn stability_text(p: &Params) -> String {
    let s = crate::physics::stability::report(p);
    let ts = &s.time_scales;
    let swept = p.guard == crate::config::schema::GuardMode::DashpotSweep;
    let regime = |x: f64| {
        if swept {
            "dashpot sweep, exact pair decay"
        } else if x < 1.0 {
            "explicit"
        } else {
            "stiff: exact pair decay"
        }
    };
    format!(
        "time step dt = {:.4e} s; smallest-pair collision time t_c = {:.4e} s (t_c/dt = {:.2}){}\n\
         stability: sqrt(k_n/m_eff) dt = {:.3} (limit 2), sqrt(k_t/m_t) dt = {:.3} (limit 2), omega dt = {:.3e} rad\n\
         damping: gamma_n dt/m_eff = {:.3} ({}), gamma_t dt/m_t = {:.3} ({}), lubrication at contact c dt/m_eff = {:.3} ({}); stability sum bound {:.3}{} (limit 0.9) -> guard {}",
        p.dt,
        ts.collision_time_min,
        ts.collision_time_min / p.dt,
        match p.wet_phase {
            Some(w) => format!(
                "; from the wetting on dt = {:.4e} s (t_c/dt = {:.2}), guard {}",
                w.dt,
                ts.collision_time_min / w.dt,
                w.guard.name()
            ),
            None => String::new(),
        },
        ts.normal_spring_ratio,
        ts.tangential_spring_ratio,
        ts.omega_dt,
        s.normal_damping_ratio,
        regime(s.normal_damping_ratio),
        s.tangential_damping_ratio,
        regime(s.tangential_damping_ratio),
        s.lubrication_damping_ratio,
        regime(s.lubrication_damping_ratio),
        s.damping_guard_bound,
        if swept { " (springs alone)" } else { "" },
        if s.damping_guard { "can act" } else { "cannot act" },
    )
}
