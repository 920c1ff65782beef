//! The dynamic free-surface angle of a dry drum over several seeds: pour,
//! settle, spin up, and sample beta every `sample_every_s` seconds of rotation,
//! as `validation/yade/drum_surface_angle.py` does in YADE.

use super::case::DrumAngleSpec;
use crate::config::{self, resolve};
use crate::observe::surface;
use crate::scenario::run::Simulation;

/// One sample: rotations since spin-up and beta [deg].
pub type Sample = (f64, f64);

/// The angle series of one seed.
pub fn run_seed(spec: &DrumAngleSpec, seed: u64) -> Result<Vec<Sample>, String> {
    let mut config =
        config::load_with_overrides(&spec.preset, &spec.set).map_err(|e| e.to_string())?;
    config.seed = seed;
    let params = resolve(&config).map_err(|e| e.to_string())?;
    let mut sim = Simulation::new(params, seed).map_err(|e| e.0)?;
    sim.settle(|_| ()).map_err(|e| e.0)?;
    sim.spin_up();
    let prm = sim.params().clone();
    let every = (spec.sample_every_s / prm.dt).round() as u64;
    if every == 0 {
        return Err(format!(
            "drum_surface_angle.sample_every_s: value {} is below the time step {} s",
            spec.sample_every_s, prm.dt
        ));
    }
    let end = sim.rotation_step(spec.rotations);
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
