//! Two spheres on the x axis, driven or released: the `drum pair` runner
//! behind the two-particle validation cases (pull-off, approach, collision).
//!
//! The spheres take the size classes, contact, liquid and time step of a
//! resolved config, so a pair test exercises the very coefficients a drum run
//! uses. Gravity is off. A driven sphere has a mass and moment of inertia of
//! [`DRIVEN_MASS`], so velocity-Verlet moves it at its prescribed speed (a
//! force of 1 N changes it by 1e-307 m/s per step) while the pair's laws
//! still use the class-pair effective mass, as in the drum.

use super::custom::{facing_pair, refresh_forces};
use crate::config::error::{check_open_low, check_range};
use crate::config::{self, resolve, ConfigError, Params};
use crate::model::state::PairHistory;
use crate::model::State;
use crate::physics::Engine;
use serde::{Deserialize, Serialize};

/// How the two spheres move.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Motion {
    /// Driven apart at constant relative speed until the gap exceeds `end_gap`.
    PullOff,
    /// Driven together at constant relative speed until the gap falls below `end_gap`.
    Approach,
    /// Released towards each other; runs until, after touching, the gap exceeds `end_gap`.
    Collision,
}

/// The `[pair]` table of a pair case file (`drum pair CASE.toml`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairSpec {
    /// Preset name or config file the coefficients come from.
    pub preset: String,
    /// Overrides of that config, `"section.key" = value`.
    #[serde(default)]
    pub set: toml::Table,
    /// Size class of sphere 1 (at -x) and sphere 2 (at +x): 0 = d_min, 1 = middle, 2 = d_max.
    pub classes: [u8; 2],
    /// Both spheres carry liquid (needs a `[liquid]` section).
    #[serde(default)]
    pub wet: bool,
    /// A liquid bridge exists at the start even though the spheres do not touch.
    #[serde(default)]
    pub initial_bridge: bool,
    pub motion: Motion,
    /// Relative normal speed [m/s]: constant when driven, initial for a collision.
    pub speed: f64,
    /// Surface gap at the start [m]; negative is an overlap.
    pub start_gap: f64,
    /// Gap at which the run ends [m] (see [`Motion`]).
    pub end_gap: f64,
    /// Steps between recorded rows (the first and last step are always recorded).
    #[serde(default = "one")]
    pub record_every: u64,
}

fn one() -> u64 {
    1
}

/// One recorded row: the normal force split by law, positive repulsive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairRow {
    pub time: f64,
    /// Surface separation [m], negative in overlap.
    pub gap: f64,
    /// d(gap)/dt [m/s], positive when separating.
    pub normal_velocity: f64,
    pub contact: f64,
    pub capillary: f64,
    pub lubrication: f64,
    pub bridge: bool,
}

/// Header of the CSV that `drum pair` writes and the pair references use.
pub const CSV_HEADER: &str = "t_s,gap_m,v_n_m_s,f_contact_N,f_capillary_N,f_lubrication_N,bridge";

impl PairRow {
    /// The row in the shortest form that reads back to the same numbers.
    pub fn csv(&self) -> String {
        format!(
            "{:e},{:e},{:e},{:e},{:e},{:e},{}",
            self.time,
            self.gap,
            self.normal_velocity,
            self.contact,
            self.capillary,
            self.lubrication,
            u8::from(self.bridge)
        )
    }
}

/// A checked pair spec with its resolved coefficients.
pub struct PairRun {
    pub spec: PairSpec,
    pub params: Params,
}

/// Mass [kg] and moment of inertia [kg m^2] of a driven sphere: finite, so
/// that zero gravity times it stays zero, and large enough to be immovable.
pub const DRIVEN_MASS: f64 = 1e300;

/// Runs longer than this many steps are refused (a spec whose speed is too
/// small for its gap range, or whose collision never separates).
pub const MAX_STEPS: u64 = 50_000_000;

impl PairRun {
    pub fn new(spec: PairSpec) -> Result<Self, ConfigError> {
        // A pair has no wetting rotation and so no wet phase: it runs at
        // `time.dt` and `time.guard` throughout. The preset's `time.wet_dt`
        // and `time.wet_guard` (which a drum applies from its wetting
        // rotation on) are dropped; a spec that sets them, in whatever TOML
        // spelling, is refused.
        if let Some((key, _)) = config::override_keys(&spec.set)
            .into_iter()
            .find(|(k, _)| k == "time.wet_dt" || k == "time.wet_guard")
        {
            return Err(ConfigError::new(
                &format!("pair.set: {key}"),
                "a pair has no wetting rotation, so no wet phase; set time.dt or time.guard instead",
            ));
        }
        let mut config = config::load_with_overrides(&spec.preset, &spec.set)?;
        config.time.wet_dt = None;
        config.time.wet_guard = None;
        let params = resolve(&config)?;
        if params.guard == crate::config::schema::GuardMode::DashpotSweep {
            // The per-slot force columns come from `Engine::explain_pair`,
            // which re-evaluates the explicit update.
            return Err(ConfigError::new(
                "time.guard",
                "\"dashpot_sweep\" is not supported by a pair run (its slot columns are those of the explicit update); allowed: \"uniform\", \"dashpots_first\"",
            ));
        }
        let nc = params.n_classes();
        for (k, &c) in spec.classes.iter().enumerate() {
            if c as usize >= nc {
                return Err(ConfigError::new(
                    &format!("pair.classes[{k}]"),
                    format!("value {c} is out of the allowed range [0, {}]", nc - 1),
                ));
            }
        }
        if spec.wet && params.liquid.is_none() {
            return Err(ConfigError::new(
                "pair.wet",
                "wet spheres need a [liquid] section in the config",
            ));
        }
        if spec.initial_bridge && !spec.wet {
            return Err(ConfigError::new(
                "pair.initial_bridge",
                "a bridge needs wet spheres (pair.wet = true)",
            ));
        }
        check_open_low("pair.speed", spec.speed, 0.0, 1e3)?;
        let d = params.d_min;
        check_range("pair.start_gap", spec.start_gap, -0.1 * d, 10.0 * d)?;
        check_range("pair.end_gap", spec.end_gap, -0.1 * d, 10.0 * d)?;
        let ordered = match spec.motion {
            Motion::PullOff => spec.end_gap > spec.start_gap,
            Motion::Approach => spec.end_gap < spec.start_gap,
            Motion::Collision => spec.start_gap > 0.0 && spec.end_gap >= 0.0,
        };
        if !ordered {
            let need = match spec.motion {
                Motion::PullOff => "a pull-off needs end_gap > start_gap",
                Motion::Approach => "an approach needs end_gap < start_gap",
                Motion::Collision => "a collision needs start_gap > 0 and end_gap >= 0",
            };
            return Err(ConfigError::new(
                "pair.end_gap",
                format!(
                    "value {} with start_gap {}: {need}",
                    spec.end_gap, spec.start_gap
                ),
            ));
        }
        if spec.record_every == 0 {
            return Err(ConfigError::new(
                "pair.record_every",
                "value 0 is out of the allowed range [1, inf)",
            ));
        }
        if spec.motion != Motion::Collision {
            let steps = (spec.end_gap - spec.start_gap).abs() / spec.speed / params.dt;
            if steps > MAX_STEPS as f64 {
                return Err(ConfigError::new(
                    "pair.speed",
                    format!(
                        "value {} m/s needs {steps:.3e} steps of {} s over the gap range; at most {MAX_STEPS} are allowed",
                        spec.speed, params.dt
                    ),
                ));
            }
        }
        Ok(PairRun { spec, params })
    }

    /// Runs the pair and returns the recorded rows.
    pub fn run(&self) -> Result<Vec<PairRow>, String> {
        let (mut engine, mut state) = self.initial();
        let spec = &self.spec;
        let start = pair_index(&state).map(|k| state.contacts.history[k]);
        let mut rows = vec![self.row(&engine, &state, start)];
        let mut touched = spec.start_gap < 0.0;
        for step in 1..=MAX_STEPS {
            // The only pair's bridge flag before the step (the normal parts do
            // not read the tangential spring, whose sign a re-sort may flip).
            let before = pair_index(&state).map(|k| state.contacts.history[k]);
            engine.step(&mut state);
            let row = self.row(&engine, &state, before);
            if !row.gap.is_finite() || !row.contact.is_finite() {
                return Err(format!("non-finite gap or force at step {step}"));
            }
            touched |= row.gap < 0.0;
            let done = match spec.motion {
                Motion::PullOff => row.gap > spec.end_gap,
                Motion::Approach => row.gap < spec.end_gap,
                Motion::Collision => touched && row.gap > spec.end_gap,
            };
            if done || step % spec.record_every == 0 {
                rows.push(row);
            }
            if done {
                return Ok(rows);
            }
        }
        Err(format!(
            "the pair did not reach end_gap {} m within {MAX_STEPS} steps",
            spec.end_gap
        ))
    }

    fn initial(&self) -> (Engine, State) {
        let spec = &self.spec;
        // Sphere 1 moves towards +x (approach, collision) or -x (pull-off).
        let speed = if spec.motion == Motion::PullOff {
            -0.5 * spec.speed
        } else {
            0.5 * spec.speed
        };
        let (mut engine, mut state) =
            facing_pair(self.params.clone(), spec.classes, spec.start_gap, speed);
        let p = &mut state.particles;
        if spec.motion != Motion::Collision {
            p.mass.iter_mut().for_each(|m| *m = DRIVEN_MASS);
            p.inertia.iter_mut().for_each(|m| *m = DRIVEN_MASS);
        }
        p.wet.iter_mut().for_each(|w| *w = spec.wet);
        engine.invalidate_neighbours();
        engine.rebuild_neighbours(&mut state);
        if spec.initial_bridge {
            state
                .contacts
                .history
                .iter_mut()
                .for_each(|h| h.bridge = true);
        }
        refresh_forces(&mut engine, &mut state);
        (engine, state)
    }

    fn row(&self, engine: &Engine, state: &State, before: Option<PairHistory>) -> PairRow {
        let p = &state.particles;
        let (a, b) = if p.id[0] == 0 { (0, 1) } else { (1, 0) };
        let d = p.position[b] - p.position[a];
        let n = d / d.norm();
        let gap = d.norm() - p.radius[a] - p.radius[b];
        let normal_velocity = n.dot(&(p.velocity[b] - p.velocity[a]));
        let (parts, bridge) = match (pair_index(state), before) {
            (Some(k), Some(h)) => {
                let parts = engine.explain_pair(state, k, h);
                (parts, state.contacts.history[k].bridge)
            }
            (Some(k), None) => (Default::default(), state.contacts.history[k].bridge),
            _ => (Default::default(), false),
        };
        PairRow {
            time: state.step as f64 * self.params.dt,
            gap,
            normal_velocity,
            contact: parts.contact,
            capillary: parts.capillary,
            lubrication: parts.lubrication,
            bridge,
        }
    }
}

/// The slot of the one candidate pair, if the spheres are within reach.
fn pair_index(state: &State) -> Option<usize> {
    (!state.contacts.pairs.is_empty()).then_some(0)
}
