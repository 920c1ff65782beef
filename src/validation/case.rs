//! The case file: one TOML file per validation case under
//! `validation/cases/<tier>/`, holding the scenario, its parameters, the
//! reference files and every check's tolerance with the reason for it.
//! The layout is written down in `validation/README.md`.

use crate::scenario::pair::PairSpec;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Tier {
    /// Against a closed form.
    Analytic,
    /// Against another code's output (YADE).
    CrossCode,
    /// Against this code itself: resumed and re-threaded runs.
    Replay,
    /// Against this code at finer time steps (committed branch summaries).
    Convergence,
}

impl Tier {
    pub fn name(self) -> &'static str {
        match self {
            Tier::Analytic => "analytic",
            Tier::CrossCode => "cross-code",
            Tier::Replay => "replay",
            Tier::Convergence => "convergence",
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    pub tier: Tier,
    pub description: String,
    /// Runs in seconds: part of `drum validate --quick`.
    pub quick: bool,
    pub pair: Option<PairSpec>,
    pub growth_fit: Option<GrowthFitSpec>,
    pub drum_surface_angle: Option<DrumAngleSpec>,
    pub replay: Option<ReplaySpec>,
    pub dt_convergence: Option<super::convergence::DtConvergenceSpec>,
    #[serde(rename = "check")]
    pub checks: Vec<Check>,
}

/// Fits of eqs. (16)-(18) to a synthetic granule series.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GrowthFitSpec {
    /// CSV with columns n_r, n_g, n_plus, n_minus.
    pub data: String,
    /// N_w, wet particles.
    pub n_w: f64,
    /// N_g0, granule size at N_r = 0.
    pub n_g0: f64,
}

/// The dynamic free-surface angle of a dry drum, over several seeds.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrumAngleSpec {
    pub preset: String,
    #[serde(default)]
    pub set: toml::Table,
    pub seeds: Vec<u64>,
    /// Continue from this checkpoint (relative to the repository root; a
    /// rotating drum of `preset`, its config and seed the checkpoint's own)
    /// instead of pouring, settling and spinning up: then `seeds` is that
    /// one seed, `set` must be empty, and the run goes on to `rotations`.
    pub checkpoint: Option<String>,
    /// Rotations after spin-up (the run ends there).
    pub rotations: f64,
    /// Rotations [from, to] over which angles are averaged (the steady flow).
    pub window: [f64; 2],
    /// Time between samples of the angle [s].
    pub sample_every_s: f64,
}

/// A run with checkpoints, resumed from each, and the same run on other thread counts.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplaySpec {
    pub preset: String,
    #[serde(default)]
    pub set: toml::Table,
    /// As `drum run --checkpoint-every`.
    pub checkpoint_every: String,
    /// Thread counts; the first writes the checkpoints, every resume uses the last.
    pub threads: Vec<usize>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Compare {
    /// A scalar: ours against the reference's (looked up or measured the same way).
    Scalar,
    /// A force curve f(gap): the largest deviation relative to the reference's scale.
    Curve,
    /// Means over seeds, within `tolerance` standard errors of their difference.
    SeedMeans,
    /// A convergence case: the dt `reference_value` and every finer one
    /// within `tolerance` standard errors of the finest dt's seed mean.
    DtConverged,
}

/// How a scalar check's `tolerance` bounds ours - reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ToleranceKind {
    /// |ours - reference| <= tolerance.
    Absolute,
    /// |ours - reference| <= tolerance |reference|.
    Relative,
    /// One-sided: reference - tolerance <= ours <= reference (e.g. the last
    /// gap sampled before a rupture distance, on a grid of step `tolerance`).
    Below,
    /// One-sided: reference <= ours <= reference + tolerance.
    Above,
}

impl ToleranceKind {
    /// The allowed range (lower, upper) of ours - reference, in the
    /// quantity's units.
    pub fn bounds(self, tolerance: f64, reference: f64) -> (f64, f64) {
        match self {
            ToleranceKind::Absolute => (-tolerance, tolerance),
            ToleranceKind::Relative => {
                let t = tolerance * reference.abs();
                (-t, t)
            }
            ToleranceKind::Below => (-tolerance, 0.0),
            ToleranceKind::Above => (0.0, tolerance),
        }
    }

    /// Whether the kind bounds one side only.
    pub fn one_sided(self) -> bool {
        matches!(self, ToleranceKind::Below | ToleranceKind::Above)
    }

    pub fn name(self) -> &'static str {
        match self {
            ToleranceKind::Absolute => "abs",
            ToleranceKind::Relative => "rel",
            ToleranceKind::Below => "below",
            ToleranceKind::Above => "above",
        }
    }
}

/// A check passes when ours is finite and ours - reference lies in
/// `bounds` = (lower, upper), both ends included.
pub fn within(ours: f64, reference: f64, bounds: (f64, f64)) -> bool {
    let d = ours - reference;
    ours.is_finite() && d >= bounds.0 && d <= bounds.1
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Check {
    /// What is measured on our side (a series quantity, a column, a fit result).
    pub quantity: String,
    #[serde(default = "scalar")]
    pub compare: Compare,
    /// Reference file(s), relative to the repository root; or `reference_value`.
    #[serde(default)]
    pub reference: Vec<String>,
    pub reference_value: Option<f64>,
    /// The reference's name for the quantity, when it differs.
    pub reference_quantity: Option<String>,
    pub tolerance: f64,
    #[serde(default = "absolute")]
    pub tolerance_kind: ToleranceKind,
    /// Why this tolerance: what limits the agreement.
    pub why: String,
    /// Curve comparisons: the gap window [m] (default: the reference's range).
    pub gap_min: Option<f64>,
    pub gap_max: Option<f64>,
    /// Curve comparisons: only rows where the bridge exists (default true).
    pub bridged_only: Option<bool>,
    /// Curve comparisons: undo eq. (9)'s regularisation before comparing.
    #[serde(default)]
    pub remove_asperity: bool,
    /// A discrepancy this code is known to have (the open issue or the
    /// document that says why): the comparison is expected to fail. The
    /// check then passes while the comparison fails (reported `known FAIL`
    /// with this reason) and fails when it passes (`FAIL (unexpected pass)`:
    /// the cause was fixed, so the marker must go), as a strict xfail.
    pub known_failure: Option<String>,
}

fn scalar() -> Compare {
    Compare::Scalar
}

fn absolute() -> ToleranceKind {
    ToleranceKind::Absolute
}

impl Case {
    pub fn read(path: &Path) -> Result<Case, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read case {}: {e}", path.display()))?;
        let case: Case = toml::from_str(&text)
            .map_err(|e| format!("{}: {}", path.display(), e.to_string().trim_end()))?;
        let scenarios = [
            case.pair.is_some(),
            case.growth_fit.is_some(),
            case.drum_surface_angle.is_some(),
            case.replay.is_some(),
            case.dt_convergence.is_some(),
        ];
        if scenarios.iter().filter(|&&s| s).count() != 1 {
            return Err(format!(
                "{}: a case has exactly one of [pair], [growth_fit], [drum_surface_angle], [replay], [dt_convergence]",
                path.display()
            ));
        }
        if case.checks.is_empty() {
            return Err(format!(
                "{}: a case needs at least one [[check]]",
                path.display()
            ));
        }
        for c in &case.checks {
            if c.reference.is_empty() == c.reference_value.is_none() {
                return Err(format!(
                    "{}: check {:?} needs exactly one of `reference` and `reference_value`",
                    path.display(),
                    c.quantity
                ));
            }
            if c.tolerance_kind.one_sided() && c.compare != Compare::Scalar {
                return Err(format!(
                    "{}: check {:?}: tolerance_kind = {:?} applies to compare = \"scalar\" only",
                    path.display(),
                    c.quantity,
                    c.tolerance_kind.name()
                ));
            }
            if !(c.tolerance.is_finite() && c.tolerance >= 0.0) {
                return Err(format!(
                    "{}: check {:?}: `tolerance` value {} is out of the allowed range [0, inf)",
                    path.display(),
                    c.quantity,
                    c.tolerance
                ));
            }
        }
        Ok(case)
    }
}

/// Every `*.toml` under `dir`, recursively, in sorted path order.
pub fn discover(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries =
            std::fs::read_dir(&d).map_err(|e| format!("cannot list {}: {e}", d.display()))?;
        for e in entries {
            let path = e.map_err(|e| e.to_string())?.path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|x| x == "toml") {
                found.push(path);
            }
        }
    }
    found.sort();
    Ok(found)
}
