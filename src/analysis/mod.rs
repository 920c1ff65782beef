//! `drum analyze`: fits of eqs. (16)-(18) to a run's `summary.csv`, `fit.json`
//! and PNG plots of N_g, N+ and N- with the fitted curves (Figs. 6 and 8).

pub mod figure;
pub mod fit;
pub mod plot;
pub mod render;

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
            Points::Events => "events.csv",
            Points::Rotations => "summary.csv",
        }
        .to_string(),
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
