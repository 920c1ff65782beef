//! The run loop: settle, spin up, rotate; health checks; per-rotation rows.

use crate::config::Params;
use crate::granule::{self, GranuleEvent};
use crate::model::hash::state_blake3;
use crate::model::{Phase, State};
use crate::observe::{self, surface};
use crate::physics::schedule::with_workers_awake;
use crate::physics::{Engine, GuardTally, StepTotals};
use crate::scenario::wetting::{self, WettingReport};

#[derive(Debug)]
pub struct RunError(pub String);

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// Steps between health checks (NaN, runaway speed, escaped particles).
pub const HEALTH_CHECK_EVERY: u64 = 500;

pub struct Simulation {
    pub engine: Engine,
    pub state: State,
    /// Granule events not yet taken by a writer.
    pub events: Vec<GranuleEvent>,
    /// The run's RNG seed (wetting draws from it).
    pub seed: u64,
    /// What the steps so far did (times per pass, rebuilds, guarded steps).
    pub totals: StepTotals,
    /// What the stability guard did since the last summary row (reported in
    /// the next row, then reset; carried by checkpoints).
    pub guard: GuardTally,
}

/// One row of `summary.csv` (columns and units: `schemas/summary.md`),
/// written and read back with serde (`io::summary`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RotationRow {
    /// Rotations since the drum started to turn.
    pub rotation: f64,
    /// Rotations since wetting, the paper's N_r (0 before).
    pub rotation_since_wetting: f64,
    pub step: u64,
    /// Simulated time since the particles were placed [s].
    #[serde(rename = "time_s")]
    pub time: f64,
    #[serde(rename = "kinetic_energy_J")]
    pub kinetic_energy: f64,
    #[serde(rename = "mean_speed_m_per_s")]
    pub mean_speed: f64,
    pub coordination: f64,
    pub surface_angle_deg: f64,
    pub fill_level: f64,
    /// Granule size N_g, cumulative accretions N+ and erosions N-.
    pub granule_size: u64,
    pub accretions: u64,
    pub erosions: u64,
    /// Wet particles outside the granule.
    pub free_wet: u64,
    /// Total particle volume of the granule [m^3].
    #[serde(rename = "granule_volume_m3")]
    pub granule_volume: f64,
    /// Radius of gyration of the granule's particle centres [m].
    #[serde(rename = "granule_gyration_radius_m")]
    pub granule_gyration_radius: f64,
    pub state_blake3: String,
    /// Live capillary bridges per particle, 2 N_bridges / N (NaN in rows
    /// read from files older than schema 3).
    #[serde(default = "unknown")]
    pub bridges_per_particle: f64,
    /// Fraction of interacting pair-steps since the last row whose
    /// coefficients the stability guard scaled (`physics::damping`).
    #[serde(default = "unknown")]
    pub guard_scaled_fraction: f64,
    /// The smallest guard scale since the last row, spring or dashpot (1:
    /// the guard did not act).
    #[serde(default = "unknown")]
    pub guard_min_scale: f64,
    /// Fraction of interacting pair-steps whose springs the guard scaled
    /// (schema 4; equal to `guard_scaled_fraction` under the `uniform` guard).
    #[serde(default = "unknown")]
    pub guard_springs_scaled_fraction: f64,
    /// The smallest spring scale since the last row (schema 4).
    #[serde(default = "unknown")]
    pub guard_min_spring_scale: f64,
    /// `io::summary::SUMMARY_SCHEMA_VERSION` of the writer.
    pub schema_version: u32,
}

/// A column that older files do not have.
fn unknown() -> f64 {
    f64::NAN
}

#[derive(Debug, Clone)]
pub struct SettleReport {
    pub steps: u64,
    pub time: f64,
    pub ke_per_particle: f64,
    pub fill_level: f64,
    pub surface_angle_deg: f64,
    pub coordination: f64,
}

impl Simulation {
    /// Places the particles and computes the initial forces.
    pub fn new(params: Params, seed: u64) -> Result<Self, RunError> {
        let mut state = crate::scenario::fill::place_particles(&params, seed)
            .map_err(|e| RunError(format!("filling failed: {}", e.0)))?;
        let mut engine = Engine::new(params, state.particles.len());
        engine.initial_forces(&mut state);
        Ok(Simulation {
            engine,
            state,
            events: Vec::new(),
            seed,
            totals: StepTotals::default(),
            guard: GuardTally::default(),
        })
    }

    /// Continues from `state` (a checkpoint's, or a copy of a running
    /// simulation's): the engine's caches are built on the first step.
    pub fn from_state(params: Params, state: State, seed: u64) -> Self {
        Simulation {
            engine: Engine::new(params, state.particles.len()),
            state,
            events: Vec::new(),
            seed,
            totals: StepTotals::default(),
            guard: GuardTally::default(),
        }
    }

    pub fn params(&self) -> &Params {
        &self.engine.params
    }

    /// Advances `n` steps, checking the state's health every
    /// [`HEALTH_CHECK_EVERY`] steps and at the end; the pool's other threads
    /// wait for each pass actively meanwhile
    /// (`physics::schedule::with_workers_awake`).
    pub fn run_steps(&mut self, n: u64) -> Result<(), RunError> {
        with_workers_awake(|keep_awake| self.run_steps_awake(n, keep_awake))
    }

    fn run_steps_awake(&mut self, n: u64, keep_awake: &dyn Fn()) -> Result<(), RunError> {
        let mut done = 0;
        while done < n {
            let chunk = (n - done).min(HEALTH_CHECK_EVERY);
            // Each step's pass 6 is done by the next step's pass 1 (the
            // same bits, one read of the particles for both), the last one's
            // before the health check. In between, only the granule's
            // membership is tracked, from the committed bridges and the ids,
            // which the pending pass does not change.
            for _ in 0..chunk {
                keep_awake();
                let report = self.engine.step_leaving_gather(&mut self.state);
                self.totals.add(&report);
                self.guard.add(&report);
                if let Some(w) = self.state.wetting {
                    // Sampled membership: at every sample step (so that a
                    // particle that brushes the granule between two samples
                    // is not counted), or, sampling every step, whenever a
                    // bridge formed or broke (the same events, cheaper).
                    let interval = self.params().granule_interval_steps;
                    let due = if interval <= 1 {
                        report.bridges_changed
                    } else {
                        (self.state.step - w.step).is_multiple_of(interval)
                    };
                    if due {
                        self.track_granule();
                    }
                }
            }
            let finish = self.engine.finish_step(&mut self.state);
            self.totals.times.gather_and_kick += finish;
            done += chunk;
            self.check_health()?;
        }
        Ok(())
    }

    fn track_granule(&mut self) {
        let spr = self.params().steps_per_rotation;
        let time = self.state.step as f64 * self.params().dt;
        let rotation = self.state.rotations(spr);
        let since = self.state.rotations_since_wetting(spr);
        let events = granule::update(&mut self.state, time, rotation, since);
        self.events.extend(events);
    }

    /// Wets the seed granule and the free wet particles now (section 2.3).
    /// The granule starts as the bridge-connected part of the seed that
    /// `granule::update` picks; N+ and N- count from there.
    pub fn wet(&mut self) -> WettingReport {
        let mut report = wetting::wet(&mut self.engine, &mut self.state, self.seed);
        let _ = granule::update(&mut self.state, 0.0, 0.0, 0.0);
        let size = granule::size(&self.state);
        if let Some(w) = self.state.wetting.as_mut() {
            w.initial_size = size;
            w.n_plus = 0;
            w.n_minus = 0;
            report.granule_size = w.initial_size;
        }
        report
    }

    /// Stops the run with a diagnostic on NaN, a runaway speed or an escaped particle.
    pub fn check_health(&self) -> Result<(), RunError> {
        let p = &self.state.particles;
        let prm = self.params();
        let v_scale =
            prm.drum.omega * prm.drum.radius + (2.0 * prm.drum.gravity * prm.drum.diameter).sqrt();
        let v_limit = 50.0 * v_scale;
        let bound_r = prm.drum.radius + prm.d_max;
        let bound_z = 0.5 * prm.drum.length + prm.d_max;
        for &k in &p.by_id() {
            let i = k as usize;
            let (x, v) = (p.position[i], p.velocity[i]);
            let speed = v.norm();
            let bad = if !(x.iter().all(|c| c.is_finite()) && speed.is_finite()) {
                Some("a non-finite position or velocity (NaN/inf)".to_string())
            } else if speed > v_limit {
                Some(format!(
                    "speed {speed:.3e} m/s, over 50 x the flow's scale {v_scale:.3e} m/s (energy blow-up)"
                ))
            } else if (x.x * x.x + x.y * x.y).sqrt() > bound_r || x.z.abs() > bound_z {
                Some("a position outside the drum (escaped through a facet)".to_string())
            } else {
                None
            };
            if let Some(what) = bad {
                return Err(RunError(format!(
                    "stopped at step {} (t = {:.6e} s): particle {} (class {}, r = {:.3e} m) has {what}; x = [{:.4e}, {:.4e}, {:.4e}] m, v = [{:.4e}, {:.4e}, {:.4e}] m/s. Check time.dt and the stability ratios printed at start.",
                    self.state.step,
                    self.state.step as f64 * prm.dt,
                    p.id[i],
                    p.class[i],
                    p.radius[i],
                    x.x, x.y, x.z, v.x, v.y, v.z
                )));
            }
        }
        Ok(())
    }

    /// Lets the poured particles settle until the mean kinetic energy per
    /// particle is below `Params::settle_ke_per_particle`, after at least
    /// `settle_min_time`; fails after `settle_max_time`.
    pub fn settle(&mut self, mut progress: impl FnMut(f64)) -> Result<SettleReport, RunError> {
        let prm = self.params().clone();
        let n = self.state.particles.len() as f64;
        let chunk =
            ((0.01 * prm.settle_min_time.max(prm.drum.period) / prm.dt).round() as u64).max(1);
        let start = self.state.step;
        loop {
            self.run_steps(chunk)?;
            let t = (self.state.step - start) as f64 * prm.dt;
            let ke = observe::kinetic_energy(&self.state) / n;
            progress(t / prm.settle_min_time.max(f64::MIN_POSITIVE));
            if t >= prm.settle_min_time && ke < prm.settle_ke_per_particle {
                let s = surface::free_surface(
                    &self.state,
                    prm.drum.radius,
                    prm.drum.length,
                    prm.surface_bin,
                );
                return Ok(SettleReport {
                    steps: self.state.step - start,
                    time: t,
                    ke_per_particle: ke,
                    fill_level: s.map_or(f64::NAN, |s| s.fill_level),
                    surface_angle_deg: s.map_or(f64::NAN, |s| s.angle_deg),
                    coordination: observe::coordination(&self.state),
                });
            }
            if t > prm.settle_max_time {
                return Err(RunError(format!(
                    "settling did not finish within run.settle_max_falls ({:.4e} s): kinetic energy per particle {ke:.3e} J is still above the threshold {:.3e} J",
                    prm.settle_max_time, prm.settle_ke_per_particle
                )));
            }
        }
    }

    /// The drum starts turning at full speed now.
    pub fn spin_up(&mut self) {
        self.state.phase = Phase::Rotating;
        self.state.spin_start_step = self.state.step;
    }

    /// The first frame step after the current step: spin-up + round(j T / (f dt)).
    fn next_frame_step(&self, frames_per_rotation: u64) -> Option<u64> {
        if frames_per_rotation == 0 {
            return None;
        }
        let per = self.params().steps_per_rotation / frames_per_rotation as f64;
        let spin = self.state.spin_start_step;
        let mut j = ((self.state.step - spin) as f64 / per).floor() as u64;
        loop {
            let at = spin + (j as f64 * per).round() as u64;
            if at > self.state.step {
                return Some(at);
            }
            j += 1;
        }
    }

    /// Step at which `rotations` rotations since spin-up are complete.
    pub fn rotation_step(&self, rotations: f64) -> u64 {
        self.state.spin_start_step + (rotations * self.params().steps_per_rotation).round() as u64
    }

    pub fn row(&self) -> RotationRow {
        let prm = self.params();
        let n_g = granule::size(&self.state);
        let w = self.state.wetting;
        let (volume, gyration) = granule::volume_and_gyration(&self.state);
        let s = surface::free_surface(
            &self.state,
            prm.drum.radius,
            prm.drum.length,
            prm.surface_bin,
        );
        RotationRow {
            rotation: self.state.rotations(prm.steps_per_rotation),
            step: self.state.step,
            time: self.state.step as f64 * prm.dt,
            kinetic_energy: observe::kinetic_energy(&self.state),
            mean_speed: observe::mean_speed(&self.state),
            coordination: observe::coordination(&self.state),
            surface_angle_deg: s.map_or(f64::NAN, |s| s.angle_deg),
            fill_level: s.map_or(f64::NAN, |s| s.fill_level),
            rotation_since_wetting: self.state.rotations_since_wetting(prm.steps_per_rotation),
            granule_size: n_g,
            accretions: w.map_or(0, |w| w.n_plus),
            erosions: w.map_or(0, |w| w.n_minus),
            free_wet: self.state.particles.wet.iter().filter(|&&x| x).count() as u64 - n_g,
            granule_volume: volume,
            granule_gyration_radius: gyration,
            state_blake3: state_blake3(&self.state),
            bridges_per_particle: 2.0
                * self
                    .state
                    .contacts
                    .history
                    .iter()
                    .filter(|h| h.bridge)
                    .count() as f64
                / self.state.particles.len() as f64,
            guard_scaled_fraction: self.guard.scaled_fraction(),
            guard_min_scale: self.guard.min_scale,
            guard_springs_scaled_fraction: self.guard.springs_scaled_fraction(),
            guard_min_spring_scale: self.guard.min_spring_scale,
            schema_version: crate::io::summary::SUMMARY_SCHEMA_VERSION,
        }
    }

    /// Rotates until `until_rotation` rotations since spin-up, wetting the
    /// particles when `wetting.after_rotations` is reached (calling `on_wet`),
    /// calling `on_row` at every whole rotation and at the end, and `progress`
    /// every health check.
    pub fn rotate(
        &mut self,
        until_rotation: f64,
        mut on_row: impl FnMut(&mut Self, &RotationRow) -> Result<(), RunError>,
        mut on_wet: impl FnMut(&WettingReport),
        mut progress: impl FnMut(u64),
    ) -> Result<(), RunError> {
        let end = self.rotation_step(until_rotation);
        self.rotate_with(end, true, None, 0, &mut |sim, milestone| {
            match milestone {
                Milestone::Row(row) => on_row(sim, row)?,
                Milestone::Wetted(w) => on_wet(w),
                Milestone::Progress => progress(sim.state.step),
                Milestone::StepCheckpoint | Milestone::Frame => {}
            }
            Ok(true)
        })
    }

    /// Rotates until step `end`, with one callback for every milestone: a
    /// `Milestone::StepCheckpoint` every `checkpoint_steps` steps since
    /// spin-up, `frames_per_rotation` evenly spaced `Milestone::Frame`s per
    /// rotation, a `Milestone::Progress` every health check. The callback
    /// returns whether to go on: `Ok(false)` stops the run after that
    /// milestone (early stop: deadline, interruption). With `wet` the
    /// particles are wetted when `wetting.after_rotations` is reached; without
    /// it the wetting is left pending, for a caller that changes dt at it
    /// first (`time.wet_dt`).
    pub fn rotate_with(
        &mut self,
        end: u64,
        wet: bool,
        checkpoint_steps: Option<u64>,
        frames_per_rotation: u64,
        on: &mut dyn FnMut(&mut Self, Milestone) -> Result<bool, RunError>,
    ) -> Result<(), RunError> {
        assert_eq!(self.state.phase, Phase::Rotating);
        let wet_step = self
            .params()
            .wetting
            .as_ref()
            .filter(|_| wet)
            .map(|w| self.rotation_step(w.after_rotations));
        let next_checkpoint =
            |step: u64, spin: u64| checkpoint_steps.map(|n| spin + ((step - spin) / n + 1) * n);
        // The next whole rotation whose boundary step lies ahead (boundaries
        // are rounded steps, so the rotation count at one can be just below k).
        let mut k = self
            .state
            .rotations(self.params().steps_per_rotation)
            .floor()
            + 1.0;
        while self.rotation_step(k) <= self.state.step {
            k += 1.0;
        }
        loop {
            // (A run that ends where the wetting is due ends dry.)
            if self.state.step >= end {
                break;
            }
            if let Some(ws) = wet_step {
                if self.state.wetting.is_none() && self.state.step >= ws {
                    let report = self.wet();
                    if !on(self, Milestone::Wetted(&report))? {
                        return Ok(());
                    }
                }
            }
            // The end of the run has a row; a stop before the wetting
            // (`wet` false) only at a whole rotation.
            let boundary = if wet {
                self.rotation_step(k).min(end)
            } else {
                self.rotation_step(k)
            };
            let mut target = boundary.min(end);
            if let Some(ws) = wet_step {
                if self.state.wetting.is_none() && ws > self.state.step {
                    target = target.min(ws);
                }
            }
            let checkpoint_at = next_checkpoint(self.state.step, self.state.spin_start_step);
            if let Some(c) = checkpoint_at {
                target = target.min(c);
            }
            let frame_at = self.next_frame_step(frames_per_rotation);
            if let Some(f) = frame_at {
                target = target.min(f);
            }
            let mut go_on = true;
            while self.state.step < target {
                let n = (target - self.state.step).min(HEALTH_CHECK_EVERY);
                self.run_steps(n)?;
                if !on(self, Milestone::Progress)? {
                    go_on = false;
                    break;
                }
            }
            if Some(self.state.step) == frame_at {
                go_on &= on(self, Milestone::Frame)?;
            }
            if self.state.step == boundary {
                let row = self.row();
                self.guard = GuardTally::default();
                go_on &= on(self, Milestone::Row(&row))?;
                k += 1.0;
            }
            if Some(self.state.step) == checkpoint_at {
                go_on &= on(self, Milestone::StepCheckpoint)?;
            }
            if !go_on {
                return Ok(());
            }
        }
        Ok(())
    }
}

/// What `Simulation::rotate_with` reports.
pub enum Milestone<'a> {
    /// A whole rotation (or the end of the run) with its summary row.
    Row(&'a RotationRow),
    /// The particles were just wetted.
    Wetted(&'a WettingReport),
    /// `checkpoint_steps` more steps since the last one.
    StepCheckpoint,
    /// A trajectory frame is due (before the row and checkpoint of the same step).
    Frame,
    /// A health check passed (every few hundred steps).
    Progress,
}
