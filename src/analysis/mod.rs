//! `drum analyze`: fits of eqs. (16)-(18) to a run's `summary.csv`, `fit.json`
//! and PNG plots of N_g, N+ and N- with the fitted curves (Figs. 6 and 8).

pub mod figure;
pub mod fit;
pub mod plot;
pub mod render;
pub mod sampling;

use crate::granule::{EventKind, GranuleEvent};
use crate::scenario::run::RotationRow;
use fit::{FitResult, Model};
use serde::Serialize;
use std::path::Path;

/// The granule series of a run: one point per rotation after wetting, plus N_r = 0.
#[derive(Debug, Clone, Default)]
pub struct Series {
    pub n_r: Vec<f64>,
    pub n_g: Vec<f64>,
    pub n_plus: Vec<f64>,
    pub n_minus: Vec<f64>,
}

#[derive(Debug, Serialize)]
pub struct Analysis {
    pub schema_version: u32,
    pub model: Model,
    /// First and last N_r of the fitted series.
    pub rotations_since_wetting: Vec<f64>,
    /// How the three numbers below were obtained.
    pub procedure: String,
    /// Eq. (16) on N_g, k+ and k- free (the third estimate).
    pub growth_eq16: FitResult,
    /// Eq. (17) on N- (within `erosion_window` when given).
    pub erosion_eq17: FitResult,
    /// Eq. (18) on N+ for k+, with k- fixed at eq. (17)'s (the paper's procedure).
    pub accretion_eq18: FitResult,
    /// Eq. (18) with k+ and k- both free (for comparison).
    pub accretion_eq18_free: FitResult,
    /// The N_r window of the erosion fit, if any.
    pub erosion_window: Option<(f64, f64)>,
    /// Asymptotic granule size N_w (1 - k-/k+) from the eq. (16) fit.
    pub asymptotic_granule_size: f64,
    /// `summary.csv` (one point per rotation, the paper's, default) or
    /// `events.csv` (a point after every event).
    pub data: String,
}

/// Version 2: the paper's procedure (k- from eq. 17, then k+ from eq. 18
/// with k- fixed), per-rotation points by default, the free eq. (18) fit
/// beside it.
pub const FIT_SCHEMA_VERSION: u32 = 2;

/// Which points the fits use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Points {
    /// One per rotation (summary.csv), as the paper's figures.
    Rotations,
    /// One after every accretion or erosion (events.csv).
    Events,
    /// One per rotation, with membership rebuilt from events.csv as if sampled
    /// this many times per rotation (`sampling`; the run must have counted
    /// raw, `run.granule_samples_per_rotation = 0`).
    Resampled(u64),
}

/// Reads the granule columns of `summary.csv` (typed rows, `io::summary`).
pub fn read_summary(path: &Path) -> Result<(Model, Series), String> {
    let rows: Vec<RotationRow> = crate::io::summary::read_csv(path)?;
    let mut series = Series::default();
    let mut model = None;
    for r in &rows {
        let n_r = r.rotation_since_wetting;
        if n_r <= 0.0 {
            continue;
        }
        let (n_g, n_plus, n_minus, free) = (
            r.granule_size as f64,
            r.accretions as f64,
            r.erosions as f64,
            r.free_wet as f64,
        );
        if model.is_none() {
            let m = Model {
                n_wet: n_g + free,
                n_g0: n_g - n_plus + n_minus,
            };
            series.n_r.push(0.0);
            series.n_g.push(m.n_g0);
            series.n_plus.push(0.0);
            series.n_minus.push(0.0);
            model = Some(m);
        }
        series.n_r.push(n_r);
        series.n_g.push(n_g);
        series.n_plus.push(n_plus);
        series.n_minus.push(n_minus);
    }
    let model = model.ok_or_else(|| {
        format!(
            "{}: no rows after wetting; run more rotations past wetting.after_rotations",
            path.display()
        )
    })?;
    if series.n_r.len() < 3 {
        return Err(format!(
            "{}: {} rotation(s) after wetting; the fits need at least 2",
            path.display(),
            series.n_r.len() - 1
        ));
    }
    Ok((model, series))
}

/// The granule series from `events.csv`: a point after every event, so the
/// fits see the whole history rather than one point per rotation. The per-
/// rotation points of the summary are kept where no event falls.
pub fn read_events(path: &Path, model: &Model, summary: &Series) -> Result<Series, String> {
    let events: Vec<GranuleEvent> = crate::io::summary::read_csv(path)?;
    let mut series = Series {
        n_r: vec![0.0],
        n_g: vec![model.n_g0],
        n_plus: vec![0.0],
        n_minus: vec![0.0],
    };
    let (mut plus, mut minus) = (0.0, 0.0);
    for e in &events {
        match e.kind {
            EventKind::Accretion => plus += 1.0,
            EventKind::Erosion => minus += 1.0,
        }
        series.n_r.push(e.rotation_since_wetting);
        series.n_g.push(e.granule_size as f64);
        series.n_plus.push(plus);
        series.n_minus.push(minus);
    }
    // The last summary row extends the series to the end of the run.
    if let (Some(&last), Some(&end)) = (series.n_r.last(), summary.n_r.last()) {
        if end > last {
            let k = summary.n_r.len() - 1;
            series.n_r.push(end);
            series.n_g.push(summary.n_g[k]);
            series.n_plus.push(summary.n_plus[k]);
            series.n_minus.push(summary.n_minus[k]);
        }
    }
    Ok(series)
}

/// A run's clock, for rebuilding sampled membership: steps per rotation (from
/// its `config.toml`), the wetting step, the whole rotations after wetting in
/// its summary, and the sampling it counted with.
pub struct RunClock {
    pub steps_per_rotation: f64,
    pub wet_step: u64,
    pub rotations: u64,
    pub samples_per_rotation: u64,
}

pub fn run_clock(run_dir: &Path) -> Result<RunClock, String> {
    let config =
        crate::config::load_file(&run_dir.join("config.toml")).map_err(|e| e.to_string())?;
    let params = crate::config::resolve(&config).map_err(|e| e.to_string())?;
    let spr = params.steps_per_rotation;
    let path = run_dir.join("summary.csv");
    let rows: Vec<RotationRow> = crate::io::summary::read_csv(&path)?;
    let wet = rows
        .iter()
        .find(|r| r.rotation_since_wetting > 0.0)
        .ok_or_else(|| format!("{}: no rows after wetting", path.display()))?;
    let last = rows.last().map_or(0.0, |r| r.rotation_since_wetting);
    Ok(RunClock {
        steps_per_rotation: spr,
        wet_step: wet.step - (wet.rotation_since_wetting * spr).round() as u64,
        rotations: (last + 1e-3).floor() as u64,
        samples_per_rotation: config.run.granule_samples_per_rotation,
    })
}

/// A raw run's clock and event log, the inputs of every resampling.
pub struct RawEvents {
    pub clock: RunClock,
    pub events: Vec<GranuleEvent>,
}

/// Reads a run's clock and `events.csv`, refusing a run that counted sampled
/// membership (only the raw count can be resampled).
pub fn read_raw_events(run_dir: &Path) -> Result<RawEvents, String> {
    let clock = run_clock(run_dir)?;
    if clock.samples_per_rotation != 0 {
        return Err(format!(
            "{}: counted with run.granule_samples_per_rotation = {}; rebuilding another sampling needs the raw count (0)",
            run_dir.display(),
            clock.samples_per_rotation
        ));
    }
    let events = crate::io::summary::read_csv(&run_dir.join("events.csv"))?;
    Ok(RawEvents { clock, events })
}

impl RawEvents {
    /// N+ and N- per whole rotation with membership sampled
    /// `samples_per_rotation` times per rotation (`sampling`).
    pub fn resample(&self, samples_per_rotation: u64) -> sampling::Resampled {
        let c = &self.clock;
        let interval = crate::config::resolve::granule_interval_steps(
            samples_per_rotation,
            c.steps_per_rotation,
        );
        sampling::resample(
            &self.events,
            c.wet_step,
            c.steps_per_rotation,
            interval,
            c.rotations,
        )
    }
}

/// The per-rotation series of a resampling: N_r = 0, 1, 2, ... with
/// N_g = N_g0 + N+ - N-.
fn resampled_series(model: &Model, r: &sampling::Resampled) -> Series {
    let mut s = Series {
        n_r: vec![0.0],
        n_g: vec![model.n_g0],
        n_plus: vec![0.0],
        n_minus: vec![0.0],
    };
    for (k, (&plus, &minus)) in r.n_plus.iter().zip(&r.n_minus).enumerate() {
        s.n_r.push((k + 1) as f64);
        s.n_g.push(model.n_g0 + plus as f64 - minus as f64);
        s.n_plus.push(plus as f64);
        s.n_minus.push(minus as f64);
    }
    s
}

/// One row of `sampling.csv` (`drum analyze --sampling-scan`): the counts and
/// the paper's fits with membership sampled this often.
#[derive(Debug, Serialize)]
pub struct SamplingRow {
    /// 0: every step (the raw count).
    pub samples_per_rotation: u64,
    pub interval_steps: u64,
    pub n_plus: u64,
    pub n_minus: u64,
    pub k_plus: f64,
    pub k_plus_std_error: f64,
    pub k_minus: f64,
    pub k_minus_std_error: f64,
}

/// Column names of `sampling.csv`, in order.
const SAMPLING_COLUMNS: [&str; 8] = [
    "samples_per_rotation",
    "interval_steps",
    "n_plus",
    "n_minus",
    "k_plus",
    "k_plus_std_error",
    "k_minus",
    "k_minus_std_error",
];

/// N+, N-, k+ and k- at every sampling of the ladder
/// `sampling::SCAN_SAMPLES_PER_ROTATION` that fits in a rotation, written to
/// `sampling.csv`.
pub fn sampling_scan(
    run_dir: &Path,
    erosion_window: Option<(f64, f64)>,
) -> Result<Vec<SamplingRow>, String> {
    let (model, _) = read_summary(&run_dir.join("summary.csv"))?;
    let raw = read_raw_events(run_dir)?;
    let mut rows = Vec::new();
    for &samples in &sampling::SCAN_SAMPLES_PER_ROTATION {
        if samples as f64 > raw.clock.steps_per_rotation {
            continue;
        }
        let r = raw.resample(samples);
        let s = resampled_series(&model, &r);
        let [_, erosion, accretion] = fit::fit_paper(
            &model,
            &s.n_r,
            &s.n_g,
            &s.n_plus,
            &s.n_minus,
            erosion_window,
        );
        rows.push(SamplingRow {
            samples_per_rotation: samples,
            interval_steps: r.interval_steps,
            n_plus: r.n_plus.last().copied().unwrap_or(0),
            n_minus: r.n_minus.last().copied().unwrap_or(0),
            k_plus: accretion.k_plus.unwrap_or(f64::NAN),
            k_plus_std_error: accretion.k_plus_std_error.unwrap_or(f64::NAN),
            k_minus: erosion.k_minus,
            k_minus_std_error: erosion.k_minus_std_error,
        });
    }
    let text = crate::io::summary::to_csv(&rows, &SAMPLING_COLUMNS)?;
    crate::io::write_atomic(&run_dir.join("sampling.csv"), text.as_bytes())
        .map_err(|e| format!("cannot write sampling.csv: {e}"))?;
    Ok(rows)
}

pub fn analyze(
    run_dir: &Path,
    points: Points,
    erosion_window: Option<(f64, f64)>,
) -> Result<Analysis, String> {
    let (model, summary) = read_summary(&run_dir.join("summary.csv"))?;
    let events = run_dir.join("events.csv");
    let s = match points {
        Points::Events => read_events(&events, &model, &summary)?,
        Points::Rotations => summary,
        Points::Resampled(samples) => {
            resampled_series(&model, &read_raw_events(run_dir)?.resample(samples))
        }
    };
    let [growth, erosion, accretion] = fit::fit_paper(
        &model,
        &s.n_r,
        &s.n_g,
        &s.n_plus,
        &s.n_minus,
        erosion_window,
    )
    .map(FitResult::trimmed);
    let [_, _, accretion_free] =
        fit::fit_all(&model, &s.n_r, &s.n_g, &s.n_plus, &s.n_minus).map(FitResult::trimmed);
    let asymptote = growth
        .k_plus
        .map_or(f64::NAN, |kp| model.n_wet * (1.0 - growth.k_minus / kp));
    let analysis = Analysis {
        schema_version: FIT_SCHEMA_VERSION,
        model,
        rotations_since_wetting: summary_rotations(&s),
        procedure: "paper (section 3): k- from eq. (17) by least squares through the origin on N-; k+ from eq. (18) on N+ with that k- fixed (Gauss-Newton); eq. (16) on N_g with k+ and k- free (Levenberg-Marquardt) as a third estimate; errors: one standard error from the fit's covariance".into(),
        growth_eq16: growth,
        erosion_eq17: erosion,
        accretion_eq18: accretion,
        accretion_eq18_free: accretion_free,
        erosion_window,
        asymptotic_granule_size: asymptote,
        data: match points {
            Points::Events => "events.csv".to_string(),
            Points::Rotations => "summary.csv".to_string(),
            Points::Resampled(0) => "events.csv, one point per rotation, membership every step (raw)".to_string(),
            Points::Resampled(n) => {
                format!("events.csv, one point per rotation, membership rebuilt as sampled {n} times per rotation")
            }
        },
    };
    let json = serde_json::to_string_pretty(&analysis).map_err(|e| e.to_string())?;
    crate::io::write_atomic(&run_dir.join("fit.json"), json.as_bytes())
        .map_err(|e| format!("cannot write fit.json: {e}"))?;
    plot::plots(run_dir, &analysis, &s)?;
    Ok(analysis)
}

/// The distinct N_r values covered, first and last (the series can be long).
fn summary_rotations(s: &Series) -> Vec<f64> {
    match (s.n_r.first(), s.n_r.last()) {
        (Some(&a), Some(&b)) => vec![a, b],
        _ => Vec::new(),
    }
}
