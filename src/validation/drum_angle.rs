//! The dynamic free-surface angle of a dry drum over several seeds: pour,
//! settle, spin up, and sample beta every `sample_every_s` seconds of rotation,
//! as `validation/yade/drum_surface_angle.py` does in YADE. Or, for the quick
//! form, continue one seed's rotating drum from a stored checkpoint and sample
//! from there.

use super::case::DrumAngleSpec;
use crate::config::{self, resolve};
use crate::io::checkpoint;
use crate::model::state::Phase;
use crate::observe::surface;
use crate::scenario::run::Simulation;
use std::path::Path;

/// One sample: rotations since spin-up and beta [deg].
pub type Sample = (f64, f64);

/// A rotating drum continued from `path`, after checking that the
/// checkpoint is the drum `spec` describes: `preset` with `seed` (only
/// `run.rotations`, where the run that wrote it stopped, may differ).
pub fn from_checkpoint(spec: &DrumAngleSpec, path: &Path, seed: u64) -> Result<Simulation, String> {
    let at = |e: String| format!("drum_surface_angle.checkpoint {}: {e}", path.display());
    if !spec.set.is_empty() {
        return Err(at(
            "a continued drum runs the checkpoint's own config: leave `set` empty".into(),
        ));
    }
    let ckpt = checkpoint::read(path).map_err(at)?;
    let state = checkpoint::verified_state(&ckpt).map_err(at)?;
    if state.phase != Phase::Rotating {
        return Err(at(
            "taken before spin-up; the angle needs a rotating drum".into()
        ));
    }
    let config = config::parse(&ckpt.config_toml, "checkpoint config_toml")
        .map_err(|e| at(e.to_string()))?;
    let mut expected =
        config::load_with_overrides(&spec.preset, &spec.set).map_err(|e| e.to_string())?;
    expected.seed = seed;
    expected.run.rotations = config.run.rotations;
    if config != expected {
        return Err(at(format!(
            "its config is not preset {:?} with seed {seed} (seed {}, name {:?}): regenerate it (validation/README.md)",
            spec.preset, config.seed, config.name
        )));
    }
    let params = resolve(&config).map_err(|e| at(e.to_string()))?;
    Ok(Simulation::from_state(params, state, seed))
}

/// The angle series of one seed.
pub fn run_seed(spec: &DrumAngleSpec, seed: u64) -> Result<Vec<Sample>, String> {
    let mut sim = match &spec.checkpoint {
        Some(path) => from_checkpoint(spec, Path::new(path), seed)?,
        None => {
            let mut config =
                config::load_with_overrides(&spec.preset, &spec.set).map_err(|e| e.to_string())?;
            config.seed = seed;
            let params = resolve(&config).map_err(|e| e.to_string())?;
            let mut sim = Simulation::new(params, seed).map_err(|e| e.0)?;
            sim.settle(|_| ()).map_err(|e| e.0)?;
            sim.spin_up();
            sim
        }
    };
    let prm = sim.params().clone();
    let every = (spec.sample_every_s / prm.dt).round() as u64;
    if every == 0 {
        return Err(format!(
            "drum_surface_angle.sample_every_s: value {} is below the time step {} s",
            spec.sample_every_s, prm.dt
        ));
    }
    let end = sim.rotation_step(spec.rotations);
    if end <= sim.state.step {
        return Err(format!(
            "drum_surface_angle.rotations: value {} is not after the start, rotation {:.4}",
            spec.rotations,
            sim.state.rotations(prm.steps_per_rotation)
        ));
    }
    let mut samples = Vec::new();
    while sim.state.step + every <= end {
        sim.run_steps(every).map_err(|e| e.0)?;
        let s = surface::free_surface(
            &sim.state,
            prm.drum.radius,
            prm.drum.length,
            prm.surface_bin,
        )
        .ok_or("the free surface has too few bins to fit a line")?;
        samples.push((sim.state.rotations(prm.steps_per_rotation), s.angle_deg));
    }
    Ok(samples)
}

/// Writes one seed's series (rotation, beta_deg) for inspection.
pub fn write_samples(path: &std::path::Path, samples: &[Sample]) -> Result<(), String> {
    let mut text = String::from("rotation,beta_deg\n");
    for (r, b) in samples {
        text.push_str(&format!("{r:.5},{b:.4}\n"));
    }
    crate::io::write_atomic(path, text.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))
}

/// Mean of the samples inside the rotation window.
pub fn window_mean(samples: &[Sample], window: [f64; 2]) -> Result<f64, String> {
    let inside: Vec<f64> = samples
        .iter()
        .filter(|(r, _)| *r >= window[0] && *r <= window[1])
        .map(|(_, b)| *b)
        .collect();
    if inside.is_empty() {
        return Err(format!("no sample inside rotations {window:?}"));
    }
    Ok(inside.iter().sum::<f64>() / inside.len() as f64)
}

/// Mean and sample standard deviation.
pub fn mean_and_std(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = if values.len() > 1 {
        values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        f64::NAN
    };
    (mean, var.sqrt())
}
