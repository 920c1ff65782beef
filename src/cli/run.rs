//! `drum run`: fill, settle, spin up and rotate; outputs in `runs/<name>/`.

use super::{thread_pool, ConfigSource, Failure};
use crate::config::{resolve, Params};
use crate::granule::GranuleEvent;
use crate::io::{self, run_dir, summary};
use crate::scenario::run::{RotationRow, RunError, Simulation};
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub source: ConfigSource,
    /// Output directory (default runs/<name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Drum rotations from the start of rotation (overrides run.rotations).
    #[arg(long)]
    pub rotations: Option<f64>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// RNG seed (overrides `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Overwrite an existing run directory.
    #[arg(long)]
    pub force: bool,
}

/// The start-up report: collision time and stability ratios.
pub fn stability_report(p: &Params) -> String {
    let s = &p.stability;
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
        s.collision_time_min,
        s.collision_time_min / p.dt,
        s.normal_spring_ratio,
        s.tangential_spring_ratio,
        s.omega_dt,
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
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(&config.name));
    let pool = thread_pool(args.threads)?;
    let dir = run_dir::create(&dir, args.force).map_err(|e| Failure::runtime(e.0))?;
    let input = toml::to_string(&config).map_err(|e| Failure::runtime(e.to_string()))?;
    io::write_atomic(&dir.join("config.toml"), input.as_bytes())
        .map_err(|e| Failure::runtime(format!("cannot write config.toml: {e}")))?;
    let resolved = super::config_cmd::render_resolved(&config, &params)?;
    io::write_atomic(&dir.join("resolved.toml"), resolved.as_bytes())
        .map_err(|e| Failure::runtime(format!("cannot write resolved.toml: {e}")))?;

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
        let interactive = std::io::stderr().is_terminal();
        let bar = if interactive {
            indicatif::ProgressBar::new(1000)
        } else {
            indicatif::ProgressBar::hidden()
        };
        bar.set_style(
            indicatif::ProgressStyle::with_template("{msg:>24} [{bar:40}] {percent:>3}% eta {eta}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        bar.set_message("settling");
        let settle = sim.settle(|f| bar.set_position((f.min(1.0) * 1000.0) as u64))?;
        say(&format!(
            "settled after {} steps ({:.4e} s): KE/particle = {:.3e} J, filling level s_f = {:.4} (target {:.2}), surface angle {:.2} deg, coordination {:.3}",
            settle.steps, settle.time, settle.ke_per_particle, settle.fill_level, config.drum.fill_level, settle.surface_angle_deg, settle.coordination
        ));
        sim.spin_up();
        let start = sim.state.step;
        let end = sim.rotation_step(params.rotations);
        bar.set_length(end - start);
        bar.set_position(0);
        bar.set_message("rotation 0");
        let mut rows: Vec<RotationRow> = Vec::new();
        let mut events: Vec<GranuleEvent> = Vec::new();
        let wetted = config.wetting.is_some();
        let wet_at = params.wetting.as_ref().map_or(0.0, |w| w.after_rotations);
        sim.rotate(
            params.rotations,
            |sim, row| {
                rows.push(row.clone());
                io::write_atomic(&dir.join("summary.csv"), summary::render(&rows).as_bytes())
                    .map_err(|e| RunError(format!("cannot write summary.csv: {e}")))?;
                if wetted {
                    events.append(&mut sim.events);
                    io::write_atomic(&dir.join("events.csv"), summary::render_events(&events).as_bytes())
                        .map_err(|e| RunError(format!("cannot write events.csv: {e}")))?;
                }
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
                Ok(())
            },
            |w| {
                bar.suspend(|| {
                    say(&format!(
                        "wetted at rotation {:.3}: seed probe radius {:.4e} m holds {} particles, {} free wet particles; initial granule (bridge-connected) {}",
                        wet_at, w.probe_radius, w.seed, w.free_wet, w.granule_size
                    ))
                })
            },
            |step| bar.set_position(step - start),
        )?;
        bar.finish_and_clear();
        say(&format!("state_blake3={}", crate::model::hash::state_blake3(&sim.state)));
        Ok(())
    });
    result.map_err(|e| {
        run_dir::log_line(&dir, &format!("error: {e}"));
        Failure::runtime(e.0)
    })
}
