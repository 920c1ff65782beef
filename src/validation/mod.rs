//! `drum validate`: runs validation cases (data files under
//! `validation/cases/`) and compares each measured quantity with its
//! reference (analytic closed forms, YADE outputs, or this code's own
//! uninterrupted run) within the tolerance the case states.

pub mod case;
pub mod convergence;
pub mod drum_angle;
pub mod measure;
pub mod reference;
pub mod replay;
pub mod report;

use crate::analysis::fit::{self, Model};
use crate::scenario::pair::{PairRun, CSV_HEADER};
use case::{Case, Check, Compare};
use measure::CurveWindow;
use reference::Table;
use std::path::{Path, PathBuf};

/// One row of the validation table.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CheckResult {
    pub case: String,
    pub tier: String,
    pub quantity: String,
    pub ours: f64,
    pub reference: f64,
    /// The tolerance in the quantity's units: the allowed |ours - reference|,
    /// or for a one-sided kind the width of the allowed range.
    pub tolerance: f64,
    /// The allowed range of ours - reference [lower, upper], in the quantity's units.
    pub lower: f64,
    pub upper: f64,
    /// How the tolerance was stated in the case (e.g. "1e-6 relative").
    pub tolerance_text: String,
    /// ours - reference lies in [lower, upper].
    pub within: bool,
    /// The check's `known_failure`, if any.
    pub known_failure: Option<String>,
    /// The check's verdict: `within`, or for a known failure its negation
    /// (and a finite `ours`).
    pub pass: bool,
    /// Reference file(s), the reason for the tolerance, and what was compared.
    pub detail: String,
    pub why: String,
}

/// What one case produced: check rows, or an error that fails the case.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CaseOutcome {
    pub case: String,
    pub tier: String,
    pub seconds: f64,
    pub checks: Vec<CheckResult>,
    pub error: Option<String>,
}

impl CaseOutcome {
    pub fn pass(&self) -> bool {
        self.error.is_none() && self.checks.iter().all(|c| c.pass)
    }
}

/// What a scenario measured, handed to the checks.
enum Measured {
    /// A pair time series (as a table, so the same measures apply to references).
    Series(Table),
    /// Named scalars.
    Scalars(Vec<(String, f64)>),
    /// Per-seed values of each quantity.
    Seeds(Vec<(String, Vec<f64>)>),
    /// A time-step convergence study.
    Study(convergence::Study),
}

/// Runs one case file. `root` is the repository root (reference paths are
/// relative to it); `work` a scratch directory for runs that write files.
pub fn run_case(path: &Path, root: &Path, work: &Path) -> CaseOutcome {
    let clock = std::time::Instant::now();
    let name = case_name(path, root);
    let mut outcome = CaseOutcome {
        case: name.clone(),
        tier: String::new(),
        seconds: 0.0,
        checks: Vec::new(),
        error: None,
    };
    let result = Case::read(path).and_then(|case| {
        outcome.tier = case.tier.name().to_string();
        let measured = measure_case(&case, root, &work.join(name.replace('/', "_")))?;
        case.checks
            .iter()
            .map(|c| check(&name, &case, c, &measured, root))
            .collect::<Result<Vec<_>, String>>()
    });
    match result {
        Ok(checks) => outcome.checks = checks,
        Err(e) => outcome.error = Some(e),
    }
    outcome.seconds = clock.elapsed().as_secs_f64();
    outcome
}

/// `validation/cases/analytic/x.toml` -> `analytic/x`.
fn case_name(path: &Path, root: &Path) -> String {
    let canonical = |p: &Path| p.canonicalize().unwrap_or_else(|_| p.to_path_buf());
    let (path, cases) = (
        canonical(path),
        canonical(&root.join("validation").join("cases")),
    );
    let rel = path.strip_prefix(&cases).unwrap_or(&path);
    rel.with_extension("").to_string_lossy().replace('\\', "/")
}

fn measure_case(case: &Case, root: &Path, work: &Path) -> Result<Measured, String> {
    if let Some(spec) = &case.pair {
        let mut spec = spec.clone();
        // A base config that is not a preset is a file under the root.
        if !crate::config::preset_names().contains(&spec.preset.as_str()) {
            spec.preset = root.join(&spec.preset).to_string_lossy().into_owned();
        }
        let run = PairRun::new(spec).map_err(|e| e.to_string())?;
        let rows = run.run()?;
        let mut text = String::from(CSV_HEADER);
        for r in &rows {
            text.push('\n');
            text.push_str(&r.csv());
        }
        let mut table = Table::parse(&text, Path::new("drum pair"))?;
        // The regularisation length, for checks that undo it.
        if let Some(l) = &run.params.liquid {
            table.scalars.push(("asperity_m".into(), l.asperity));
        }
        return Ok(Measured::Series(table));
    }
    if let Some(spec) = &case.growth_fit {
        let data = Table::read(&root.join(&spec.data))?;
        let (n_r, n_g) = (data.column("n_r")?, data.column("n_g")?);
        let (n_plus, n_minus) = (data.column("n_plus")?, data.column("n_minus")?);
        let model = Model {
            n_wet: spec.n_w,
            n_g0: spec.n_g0,
        };
        let [eq16, eq17, eq18] = fit::fit_all(&model, &n_r, &n_g, &n_plus, &n_minus);
        let mut s = vec![("k_minus_eq17".to_string(), eq17.k_minus)];
        for (tag, f) in [("eq16", &eq16), ("eq18", &eq18)] {
            if !f.converged {
                return Err(format!("the eq. ({}) fit did not converge", &tag[2..]));
            }
            s.push((format!("k_plus_{tag}"), f.k_plus.unwrap_or(f64::NAN)));
            s.push((format!("k_minus_{tag}"), f.k_minus));
        }
        return Ok(Measured::Scalars(s));
    }
    if let Some(spec) = &case.drum_surface_angle {
        let mut spec = spec.clone();
        if let Some(c) = &spec.checkpoint {
            if spec.seeds.len() != 1 {
                return Err(format!(
                    "drum_surface_angle.seeds: a run continued from a checkpoint has one seed, the checkpoint's; {} given",
                    spec.seeds.len()
                ));
            }
            spec.checkpoint = Some(root.join(c).to_string_lossy().into_owned());
        }
        let mut means = Vec::new();
        std::fs::create_dir_all(work).map_err(|e| format!("{}: {e}", work.display()))?;
        for &seed in &spec.seeds {
            let samples = drum_angle::run_seed(&spec, seed)?;
            drum_angle::write_samples(&work.join(format!("seed{seed}.csv")), &samples)?;
            means.push(drum_angle::window_mean(&samples, spec.window)?);
        }
        return Ok(Measured::Seeds(vec![("beta_deg".into(), means)]));
    }
    if let Some(spec) = &case.replay {
        let o = replay::run(spec, work)?;
        if o.checkpoints == 0 || o.resumed_rows == 0 {
            return Err("the replay wrote no checkpoint or compared no row".into());
        }
        return Ok(Measured::Scalars(vec![
            ("checkpoints".into(), o.checkpoints as f64),
            ("resumed_rows".into(), o.resumed_rows as f64),
            (
                "resumed_hash_mismatches".into(),
                o.resumed_mismatches as f64,
            ),
            ("thread_rows".into(), o.thread_rows as f64),
            ("thread_hash_mismatches".into(), o.thread_mismatches as f64),
        ]));
    }
    if let Some(spec) = &case.dt_convergence {
        return Ok(Measured::Study(convergence::read_study(spec, root)?));
    }
    Err("the case has no scenario".into())
}

fn lookup(scalars: &[(String, f64)], name: &str) -> Result<f64, String> {
    scalars
        .iter()
        .find(|(q, _)| q == name)
        .map(|(_, v)| *v)
        .ok_or_else(|| format!("the scenario measured no quantity {name:?}"))
}

/// A reference scalar: looked up in a scalars file, or measured from a
/// reference series by the method applied to ours.
fn reference_scalar(table: &Table, name: &str) -> Result<f64, String> {
    if table.is_scalars() {
        table.scalar(name)
    } else {
        measure::series_scalar(table, name)
    }
}

fn check(
    case_name: &str,
    case: &Case,
    c: &Check,
    measured: &Measured,
    root: &Path,
) -> Result<CheckResult, String> {
    let refs: Vec<Table> = c
        .reference
        .iter()
        .map(|r| Table::read(&root.join(r)))
        .collect::<Result<_, _>>()?;
    let ref_name = c.reference_quantity.as_deref().unwrap_or(&c.quantity);
    let mut detail = if c.reference.is_empty() {
        String::new()
    } else {
        format!("reference {}", c.reference.join(", "))
    };
    let (ours, reference, bounds, tolerance_text) = match (c.compare, measured) {
        (Compare::Scalar, Measured::Seeds(seeds)) => {
            // A drum case: the mean over our seeds against the mean over the
            // reference files' window means (or `reference_value`).
            let spec = case
                .drum_surface_angle
                .as_ref()
                .ok_or("per-seed values need a drum case")?;
            let ours_seeds = per_seed(seeds, &c.quantity)?;
            let (ours, _) = drum_angle::mean_and_std(ours_seeds);
            let reference = match c.reference_value {
                Some(v) => v,
                None => {
                    let theirs = reference_window_means(&refs, ref_name, spec.window)?;
                    detail.push_str(&format!(
                        "; reference per file [{}], their mean",
                        fmt_values(&theirs)
                    ));
                    drum_angle::mean_and_std(&theirs).0
                }
            };
            detail.push_str(&format!(
                "; ours per seed [{}], their mean; window rotations {:?}",
                fmt_values(ours_seeds),
                spec.window
            ));
            let bounds = c.tolerance_kind.bounds(c.tolerance, reference);
            let text = format!("{:.3e} {}", c.tolerance, c.tolerance_kind.name());
            (ours, reference, bounds, text)
        }
        (Compare::Scalar, _) => {
            let ours = match measured {
                Measured::Series(s) => measure::series_scalar(s, &c.quantity)?,
                Measured::Scalars(s) => lookup(s, &c.quantity)?,
                Measured::Seeds(_) => unreachable!("matched above"),
                Measured::Study(_) => {
                    return Err("a convergence case checks with compare = \"dt_converged\"".into())
                }
            };
            let reference = match (c.reference_value, refs.first()) {
                (Some(v), _) => v,
                (None, Some(t)) => reference_scalar(t, ref_name)?,
                (None, None) => unreachable!("Case::read requires a reference"),
            };
            let bounds = c.tolerance_kind.bounds(c.tolerance, reference);
            let text = format!("{:.3e} {}", c.tolerance, c.tolerance_kind.name());
            (ours, reference, bounds, text)
        }
        (Compare::Curve, Measured::Series(s)) => {
            let table = refs.first().ok_or("a curve check needs a reference file")?;
            let gaps = table.column("gap_m")?;
            let window = CurveWindow {
                gap_min: c
                    .gap_min
                    .unwrap_or(gaps.iter().copied().fold(f64::INFINITY, f64::min)),
                gap_max: c
                    .gap_max
                    .unwrap_or(gaps.iter().copied().fold(f64::NEG_INFINITY, f64::max)),
                bridged_only: c.bridged_only.unwrap_or(true),
                remove_asperity: if c.remove_asperity {
                    Some(s.scalar("asperity_m")?)
                } else {
                    None
                },
            };
            let (dev, n) = measure::curve_deviation(s, table, &c.quantity, window)?;
            detail.push_str(&format!(
                "; max |ours - ref| / max |ref| over {n} points, gap in [{:.3e}, {:.3e}] m",
                window.gap_min, window.gap_max
            ));
            (
                dev,
                0.0,
                (-c.tolerance, c.tolerance),
                format!("{:.3e} of scale", c.tolerance),
            )
        }
        (Compare::SeedMeans, Measured::Seeds(seeds)) => {
            let ours_seeds = per_seed(seeds, &c.quantity)?;
            let spec = case
                .drum_surface_angle
                .as_ref()
                .ok_or("seed means need a drum case")?;
            let theirs = reference_window_means(&refs, ref_name, spec.window)?;
            let (m_a, s_a) = drum_angle::mean_and_std(ours_seeds);
            let (m_b, s_b) = drum_angle::mean_and_std(&theirs);
            let se = (s_a * s_a / ours_seeds.len() as f64 + s_b * s_b / theirs.len() as f64).sqrt();
            detail.push_str(&format!(
                "; ours per seed [{}] (std {s_a:.2}), reference per seed [{}] (std {s_b:.2}); window rotations {:?}",
                fmt_values(ours_seeds),
                fmt_values(&theirs),
                spec.window
            ));
            (
                m_a,
                m_b,
                (-c.tolerance * se, c.tolerance * se),
                format!("{} std. errors", c.tolerance),
            )
        }
        (Compare::DtConverged, Measured::Study(study)) => {
            let claim = c
                .reference_value
                .ok_or("a dt_converged check needs `reference_value`, the dt claimed converged")?;
            let dts: Vec<f64> = study
                .dts
                .iter()
                .map(|d| d.parse::<f64>().map_err(|e| format!("dt {d:?}: {e}")))
                .collect::<Result<_, _>>()?;
            if !dts.iter().any(|&d| (d - claim).abs() <= 1e-6 * claim) {
                return Err(format!(
                    "check {:?}: `reference_value` {claim:e} is not one of the study's dts [{}]",
                    c.quantity,
                    study.dts.join(", ")
                ));
            }
            let conv = study.convergence(&c.quantity, c.tolerance)?;
            let cells: Vec<String> = study
                .dts
                .iter()
                .zip(conv.by_dt.iter().zip(&conv.within))
                .map(|(dt, (&(m, se), &ok))| {
                    format!(
                        "{dt} s: {m:.4e} ± {se:.2e}{}",
                        if ok { "" } else { " (outside)" }
                    )
                })
                .collect();
            detail.push_str(&format!(
                "; seed mean ± standard error per dt ({} seeds; the last is the finest): {}; cost per wet rotation: {}",
                study.seeds(),
                cells.join(", "),
                study.cost_text()
            ));
            // Converged dt >= claimed dt, with a relative slack for the
            // spelling of the dts in file names. Without a plateau (only the
            // finest agrees with itself) no dt is shown converged: 0, which
            // fails every claim, the finest's too.
            let shown = match conv.plateau_from() {
                Some(k) => dts[k],
                None => {
                    detail.push_str(
                        "; no dt coarser than the finest agrees with it, so convergence is shown at no dt of the study (reported as 0)",
                    );
                    0.0
                }
            };
            (
                shown,
                claim,
                (-1e-6 * claim, f64::INFINITY),
                format!(
                    "coarsest dt with it and all finer within {} std. errors of the finest",
                    c.tolerance
                ),
            )
        }
        (kind, _) => return Err(format!("compare = {kind:?} does not fit this scenario")),
    };
    let within = case::within(ours, reference, bounds);
    // Symmetric: the half-width; one-sided: the width.
    let tolerance = if bounds.0 == -bounds.1 {
        bounds.1
    } else {
        bounds.1 - bounds.0
    };
    Ok(CheckResult {
        case: case_name.to_string(),
        tier: case.tier.name().to_string(),
        quantity: c.quantity.clone(),
        ours,
        reference,
        tolerance,
        lower: bounds.0,
        upper: bounds.1,
        tolerance_text,
        within,
        known_failure: c.known_failure.clone(),
        // A known failure is a measured value outside the range, never a
        // measurement that failed (non-finite).
        pass: if c.known_failure.is_some() {
            !within && ours.is_finite()
        } else {
            within
        },
        detail,
        why: c.why.clone(),
    })
}

/// Our per-seed values of `quantity`.
fn per_seed<'a>(seeds: &'a [(String, Vec<f64>)], quantity: &str) -> Result<&'a [f64], String> {
    seeds
        .iter()
        .find(|(q, _)| q == quantity)
        .map(|(_, v)| v.as_slice())
        .ok_or_else(|| format!("no per-seed quantity {quantity:?}"))
}

/// Each reference file's mean of column `name` over the rotation window.
fn reference_window_means(
    refs: &[Table],
    name: &str,
    window: [f64; 2],
) -> Result<Vec<f64>, String> {
    if refs.is_empty() {
        return Err("a drum check needs reference files or `reference_value`".into());
    }
    refs.iter()
        .map(|t| {
            let samples: Vec<(f64, f64)> = t
                .column("rotation")?
                .into_iter()
                .zip(t.column(name)?)
                .collect();
            drum_angle::window_mean(&samples, window)
                .map_err(|e| format!("{}: {e}", t.path.display()))
        })
        .collect()
}

fn fmt_values(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.2}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The cases to run: `--case FILE`, or every case under `validation/cases`
/// (only the quick ones with `quick`).
pub fn select(root: &Path, one: Option<&Path>, quick: bool) -> Result<Vec<PathBuf>, String> {
    if let Some(p) = one {
        return Ok(vec![p.to_path_buf()]);
    }
    let all = case::discover(&root.join("validation").join("cases"))?;
    if !quick {
        return Ok(all);
    }
    let mut chosen = Vec::new();
    for p in all {
        if Case::read(&p)?.quick {
            chosen.push(p);
        }
    }
    Ok(chosen)
}
