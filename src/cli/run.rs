//! `drum run`: fill, settle, spin up and rotate; outputs in `runs/<name>/`.

use super::{thread_pool, ConfigSource, Failure};
use crate::config::{resolve, Config, Params};
use crate::io::trajectory::TrajectoryWriter;
use crate::io::{self, checkpoint, run_dir, summary};
use crate::scenario::run::{Milestone, RunError, Simulation};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub source: ConfigSource,
    /// Drum rotations from the start of rotation (overrides run.rotations).
    #[arg(long)]
    pub rotations: Option<f64>,
    /// RNG seed (overrides `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    #[command(flatten)]
    pub output: OutputArgs,
}

/// Where and how a run (fresh or resumed) writes.
#[derive(clap::Args)]
pub struct OutputArgs {
    /// Output directory (run: runs/<name>; resume: <run>/resumed-from-<checkpoint>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Overwrite an existing output directory.
    #[arg(long)]
    pub force: bool,
    /// Write a checkpoint every `1rot`, `<N>rot` or `<N>steps` (counted from spin-up).
    #[arg(long)]
    pub checkpoint_every: Option<String>,
}

impl OutputArgs {
    /// Creates the directory (refusing an existing one without `--force`),
    /// writes `config.toml` and `resolved.toml`, and parses `--checkpoint-every`.
    pub fn prepare(
        &self,
        default_dir: PathBuf,
        config: &Config,
        params: &Params,
    ) -> Result<(PathBuf, Option<CheckpointEvery>), Failure> {
        let checkpoints = match &self.checkpoint_every {
            Some(text) => Some(CheckpointEvery::parse(text)?),
            None => None,
        };
        let dir = self.out.clone().unwrap_or(default_dir);
        let dir = run_dir::create(&dir, self.force).map_err(|e| Failure::runtime(e.0))?;
        let input = toml::to_string(config).map_err(|e| Failure::runtime(e.to_string()))?;
        io::write_atomic(&dir.join("config.toml"), input.as_bytes())
            .map_err(|e| Failure::runtime(format!("cannot write config.toml: {e}")))?;
        let resolved = super::config_cmd::render_resolved(config, params)?;
        io::write_atomic(&dir.join("resolved.toml"), resolved.as_bytes())
            .map_err(|e| Failure::runtime(format!("cannot write resolved.toml: {e}")))?;
        Ok((dir, checkpoints))
    }
}

/// The start-up report: collision time and stability ratios.
pub fn stability_report(p: &Params) -> String {
    let s = crate::physics::stability::report(p);
    let ts = &s.time_scales;
    let regime = |x: f64| {
        if x < 1.0 {
            "explicit"
        } else {
            "stiff: exact pair decay"
        }
    };
    format!(
        "time step dt = {:.4e} s; smallest-pair collision time t_c = {:.4e} s (t_c/dt = {:.2})\n\
         stability: sqrt(k_n/m_eff) dt = {:.3} (limit 2), sqrt(k_t/m_t) dt = {:.3} (limit 2), omega dt = {:.3e} rad\n\
         damping: gamma_n dt/m_eff = {:.3} ({}), gamma_t dt/m_t = {:.3} ({}), lubrication at contact c dt/m_eff = {:.3} ({}); stability sum bound {:.3} (limit 0.9) -> guard {}",
        p.dt,
        ts.collision_time_min,
        ts.collision_time_min / p.dt,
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
        if s.damping_guard { "can act" } else { "cannot act" },
    )
}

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

pub fn run(args: RunArgs) -> Result<(), Failure> {
    let mut config = args.source.load("paper")?;
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(r) = args.rotations {
        config.run.rotations = r;
    }
    let params = resolve(&config)?;
    let pool = thread_pool(args.output.threads)?;
    let (dir, checkpoints) =
        args.output
            .prepare(PathBuf::from("runs").join(&config.name), &config, &params)?;

    let say = |line: &str| {
        println!("{line}");
        run_dir::log_line(&dir, line);
    };
    say(&format!(
        "drum {} run `{}` -> {} ({} threads)",
        env!("CARGO_PKG_VERSION"),
        config.name,
        dir.display(),
        pool.current_num_threads()
    ));
    say(&describe(&params));
    say(&stability_report(&params));
    if let Some(w) = &params.wetting {
        if w.after_rotations >= params.rotations {
            say(&format!(
                "note: wetting is due at rotation {} and this run ends at rotation {}: it stays dry",
                w.after_rotations, params.rotations
            ));
        }
    }

    let result = pool.install(|| -> Result<(), RunError> {
        let mut sim = Simulation::new(params.clone(), config.seed)?;
        let bar = progress_bar();
        bar.set_message("settling");
        let settle = sim.settle(|f| bar.set_position((f.min(1.0) * 1000.0) as u64))?;
        say(&format!(
            "settled after {} steps ({:.4e} s): KE/particle = {:.3e} J, filling level s_f = {:.4} (target {:.2}), surface angle {:.2} deg, coordination {:.3}",
            settle.steps, settle.time, settle.ke_per_particle, settle.fill_level, config.drum.fill_level, settle.surface_angle_deg, settle.coordination
        ));
        sim.spin_up();
        let session = Session {
            dir: &dir,
            config: &config,
            checkpoints,
            summary_lines: Vec::new(),
            event_lines: Vec::new(),
        };
        session.rotate(&mut sim, params.rotations, &bar, &say)
    });
    result.map_err(|e| {
        run_dir::log_line(&dir, &format!("error: {e}"));
        Failure::runtime(e.0)
    })
}

/// A progress bar on a terminal, hidden otherwise (plain lines are printed).
pub fn progress_bar() -> indicatif::ProgressBar {
    let bar = if std::io::stderr().is_terminal() {
        indicatif::ProgressBar::new(1000)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg:>24} [{bar:40}] {percent:>3}% eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar
}

/// `--checkpoint-every`: `1rot`, `<N>rot` or `<N>steps`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CheckpointEvery {
    Rotations(u64),
    Steps(u64),
}

impl CheckpointEvery {
    pub fn parse(text: &str) -> Result<Self, Failure> {
        let bad = || {
            Failure {
            message: format!(
                "`--checkpoint-every`: value {text:?} is not <N>rot or <N>steps with N in [1, 2^63) (e.g. 1rot, 5rot, 100000steps)"
            ),
            code: 2,
        }
        };
        let (number, unit) = if let Some(n) = text.strip_suffix("rot") {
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
        Ok(if unit {
            CheckpointEvery::Rotations(n)
        } else {
            CheckpointEvery::Steps(n)
        })
    }
}

/// What a run writes while the drum turns, shared by `run` and `resume`.
pub struct Session<'a> {
    pub dir: &'a Path,
    pub config: &'a Config,
    pub checkpoints: Option<CheckpointEvery>,
    /// Summary rows and event rows written so far (a resumed run starts with
    /// those of the checkpoint, so its files equal the uninterrupted run's).
    pub summary_lines: Vec<String>,
    pub event_lines: Vec<String>,
}

impl Session<'_> {
    fn write_tables(&self) -> Result<(), RunError> {
        let mut text = format!("{}\n", summary::HEADER);
        for l in &self.summary_lines {
            text.push_str(l);
            text.push('\n');
        }
        io::write_atomic(&self.dir.join("summary.csv"), text.as_bytes())
            .map_err(|e| RunError(format!("cannot write summary.csv: {e}")))?;
        if self.config.wetting.is_some() {
            let mut text = format!("{}\n", summary::EVENTS_HEADER);
            for l in &self.event_lines {
                text.push_str(l);
                text.push('\n');
            }
            io::write_atomic(&self.dir.join("events.csv"), text.as_bytes())
                .map_err(|e| RunError(format!("cannot write events.csv: {e}")))?;
            io::events_mcap::write(
                &self.dir.join("events.mcap"),
                summary::HEADER,
                &self.summary_lines,
                &self.event_lines,
            )
            .map_err(RunError)?;
        }
        Ok(())
    }

    fn take_events(&mut self, sim: &mut Simulation) {
        for e in sim.events.drain(..) {
            self.event_lines.push(summary::format_event(&e));
        }
    }

    fn checkpoint(
        &mut self,
        sim: &mut Simulation,
        name: &str,
        say: &dyn Fn(&str),
    ) -> Result<(), RunError> {
        self.take_events(sim);
        let folder = self.dir.join("checkpoints");
        std::fs::create_dir_all(&folder)
            .map_err(|e| RunError(format!("cannot create {}: {e}", folder.display())))?;
        let path = folder.join(name);
        let ckpt = checkpoint::Checkpoint::new(
            &sim.state,
            sim.params(),
            self.config,
            &self.summary_lines,
            &self.event_lines,
        )
        .map_err(RunError)?;
        checkpoint::write(&path, &ckpt).map_err(RunError)?;
        self.write_tables()?;
        say(&format!(
            "checkpoint {} (step {}, state_blake3 {})",
            path.display(),
            ckpt.step,
            ckpt.state_blake3
        ));
        Ok(())
    }

    /// Rotates `sim` until `until_rotation`, writing rows, events and checkpoints.
    pub fn rotate(
        mut self,
        sim: &mut Simulation,
        until_rotation: f64,
        bar: &indicatif::ProgressBar,
        say: &dyn Fn(&str),
    ) -> Result<(), RunError> {
        let params = sim.params().clone();
        let start = sim.state.step;
        let end = sim.rotation_step(until_rotation);
        bar.set_length(end.saturating_sub(start).max(1));
        bar.set_position(0);
        bar.set_message(format!(
            "rotation {:.0}",
            sim.state.rotations(params.steps_per_rotation).floor()
        ));
        let wet_at = params.wetting.as_ref().map_or(0.0, |w| w.after_rotations);
        let step_checkpoints = match self.checkpoints {
            Some(CheckpointEvery::Steps(n)) => Some(n),
            _ => None,
        };
        let rotation_checkpoints = match self.checkpoints {
            Some(CheckpointEvery::Rotations(n)) => Some(n),
            _ => None,
        };
        let frames = params.frames_per_rotation;
        let mut trajectory = if frames > 0 {
            Some(
                TrajectoryWriter::create(self.dir, &sim.state, frames as usize)
                    .map_err(RunError)?,
            )
        } else {
            None
        };
        let result = sim.rotate_with(
            until_rotation,
            step_checkpoints,
            frames,
            &mut |sim, milestone| match milestone {
                Milestone::Frame => {
                    let time = sim.state.step as f64 * sim.params().dt;
                    match trajectory.as_mut() {
                        Some(t) => t.append(&sim.state, time).map_err(RunError),
                        None => Ok(()),
                    }
                }
                Milestone::Row(row) => {
                    if let Some(t) = trajectory.as_ref() {
                        t.flush().map_err(RunError)?;
                    }
                    self.summary_lines.push(summary::format_row(row));
                    self.take_events(sim);
                    self.write_tables()?;
                    let granule = if sim.state.wetting.is_some() {
                        format!(
                            ", N_r {:.3}: N_g {} (N+ {}, N- {}), free wet {}",
                            row.rotation_since_wetting, row.granule_size, row.accretions, row.erosions, row.free_wet
                        )
                    } else {
                        String::new()
                    };
                    let line = format!(
                        "rotation {:.3}: step {} KE {:.4e} J, <v> {:.4e} m/s, z {:.3}, beta {:.2} deg, s_f {:.3}{granule}, state_blake3 {}",
                        row.rotation, row.step, row.kinetic_energy, row.mean_speed, row.coordination,
                        row.surface_angle_deg, row.fill_level, row.state_blake3
                    );
                    bar.suspend(|| say(&line));
                    bar.set_message(format!("rotation {:.0}", row.rotation.floor()));
                    let whole = row.rotation.round();
                    if let Some(n) = rotation_checkpoints {
                        if sim.rotation_step(whole) == row.step && (whole as u64).is_multiple_of(n) {
                            let name = format!("rot_{:04}.h5", whole as u64);
                            bar.suspend(|| self.checkpoint(sim, &name, say))?;
                        }
                    }
                    Ok(())
                }
                Milestone::StepCheckpoint => {
                    let since = sim.state.step - sim.state.spin_start_step;
                    bar.suspend(|| self.checkpoint(sim, &format!("step_{since:012}.h5"), say))
                }
                Milestone::Wetted(w) => {
                    bar.suspend(|| {
                        say(&format!(
                            "wetted at rotation {:.3}: seed probe radius {:.4e} m holds {} particles, {} free wet particles; initial granule (bridge-connected) {}",
                            wet_at, w.probe_radius, w.seed, w.free_wet, w.granule_size
                        ))
                    });
                    Ok(())
                }
            },
            &mut |step| bar.set_position(step - start),
        );
        let failure = result.err();
        if failure.is_none() {
            if let Some(t) = trajectory {
                t.finish().map_err(RunError)?;
            }
        }
        bar.finish_and_clear();
        if let Some(e) = failure {
            return Err(e);
        }
        say(&format!(
            "state_blake3={}",
            crate::model::hash::state_blake3(&sim.state)
        ));
        Ok(())
    }
}
