//! `drum sweep collect`: one table across a study's points and the paper's
//! figures drawn from it.
//!
//! - `sweep.csv`: one row per point (parameters, seed, state, N_g0, final
//!   N_g, N+, N-, k+ and k- with their standard errors, survived or not);
//!   points not done are listed with their state and empty results, never
//!   dropped.
//! - `sweep_summary.csv`: per parameter combination, the mean and the standard
//!   error over the seeds that are done.
//! - Figures, PNG and SVG: `growth` (N_g against N_r, Fig. 6), `accretion_erosion`
//!   (cumulative N+ and N- with the fits of eqs. 17-18, Figs. 8, 10, 11, 13),
//!   `rates` (k+ and k- against the first axis with seed error bars, Figs. 9,
//!   12, 14) and, for a study over two numeric axes, `phase_diagram` (survived
//!   or vanished at each point with the frontier between them, Fig. 15).
//!
//! The fits are those of `drum analyze` (the paper's procedure: k- from
//! eq. 17, then k+ from eq. 18 with k- fixed), one point per rotation.

use super::point::{self, PointState};
use super::{value_number, value_text, Point, Sweep};
use crate::analysis::figure::{model_line, save, Curve, Figure, PALETTE};
use crate::analysis::{self, fit::Model, Points, Series};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The survival criterion, as written into the outputs.
pub fn criterion(fraction: f64) -> String {
    format!("survived = final N_g >= {fraction} N_g0 (collect.survival_fraction)")
}

/// One done point's results.
#[derive(Debug, Clone)]
pub struct PointResult {
    pub model: Model,
    pub series: Series,
    pub final_n_g: f64,
    pub final_n_plus: f64,
    pub final_n_minus: f64,
    pub rotations_since_wetting: f64,
    /// eq. (18) with k- fixed at eq. (17)'s.
    pub k_plus: f64,
    pub k_plus_err: f64,
    /// eq. (17).
    pub k_minus: f64,
    pub k_minus_err: f64,
    pub survived: bool,
}

/// A point and what was found for it.
pub struct Row<'a> {
    pub point: &'a Point,
    pub state: PointState,
    pub result: Option<PointResult>,
    /// Why a fit or a result is missing (empty when all is there).
    pub note: String,
}

/// What `collect` wrote.
pub struct Collected {
    pub files: Vec<PathBuf>,
    pub done: usize,
    /// Points without results: index, id, state and why.
    pub missing: Vec<String>,
}

/// A done point's numbers; a fit that cannot be made (too few rotations
/// after wetting, say) leaves k+ and k- empty and says why in `note`.
fn analyse(sweep: &Sweep, point: &Point, attempt: &Path) -> Result<(PointResult, String), String> {
    let window = sweep.file.collect.erosion_window.map(|[a, b]| (a, b));
    let (model, series) = analysis::read_summary(&attempt.join("summary.csv"))
        .map_err(|e| format!("point {} ({}): {e}", point.index, point.id))?;
    let (k, note) = match analysis::analyze(attempt, Points::Rotations, window) {
        Ok(a) => (
            [
                a.accretion_eq18.k_plus.unwrap_or(f64::NAN),
                a.accretion_eq18.k_plus_std_error.unwrap_or(f64::NAN),
                a.erosion_eq17.k_minus,
                a.erosion_eq17.k_minus_std_error,
            ],
            String::new(),
        ),
        Err(e) => ([f64::NAN; 4], format!("no fit: {e}")),
    };
    let last = |v: &[f64]| v.last().copied().unwrap_or(f64::NAN);
    let final_n_g = last(&series.n_g);
    Ok((
        PointResult {
            model,
            final_n_g,
            final_n_plus: last(&series.n_plus),
            final_n_minus: last(&series.n_minus),
            rotations_since_wetting: last(&series.n_r),
            k_plus: k[0],
            k_plus_err: k[1],
            k_minus: k[2],
            k_minus_err: k[3],
            survived: final_n_g >= sweep.file.collect.survival_fraction * model.n_g0,
            series,
        },
        note,
    ))
}

/// Reads every point: its state, and its results when done.
pub fn rows(sweep: &Sweep) -> Result<Vec<Row<'_>>, String> {
    let mut rows = Vec::with_capacity(sweep.points.len());
    for p in &sweep.points {
        let state = point::state(sweep, p);
        let (result, note) = match &state {
            PointState::Done(done) => {
                match analyse(sweep, p, &sweep.point_dir(p).join(&done.attempt)) {
                    Ok((r, note)) => (Some(r), note),
                    Err(e) => (None, e),
                }
            }
            PointState::Failed { message, .. } => (None, message.clone()),
            _ => (None, String::new()),
        };
        rows.push(Row {
            point: p,
            state,
            result,
            note,
        });
    }
    Ok(rows)
}

/// A free text as one CSV field.
fn csv_text(s: &str) -> String {
    if s.is_empty() {
        String::new()
    } else {
        format!("\"{}\"", s.replace('"', "'"))
    }
}

fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        String::new()
    }
}

/// Mean and standard error of the mean (NaN error for one value).
pub fn mean_and_error(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    if xs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = xs.iter().sum::<f64>() / n;
    if xs.len() < 2 {
        return (mean, f64::NAN);
    }
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// A parameter combination (the axes' values without the seed), in plan order.
fn group_key(p: &Point) -> String {
    p.values
        .iter()
        .map(|(k, v)| format!("{}={}", k.rsplit('.').next().unwrap_or(k), value_text(v)))
        .collect::<Vec<_>>()
        .join(", ")
}

pub fn collect(sweep: &Sweep) -> Result<Collected, String> {
    std::fs::create_dir_all(&sweep.root)
        .map_err(|e| format!("cannot create {}: {e}", sweep.root.display()))?;
    let rows = rows(sweep)?;
    let keys = sweep.axis_keys();
    let crit = criterion(sweep.file.collect.survival_fraction);

    let mut csv = String::new();
    let _ = writeln!(csv, "# {} ({}); {crit}; k+ from eq. (18) with k- fixed at eq. (17)'s, errors one standard error", sweep.file.name, sweep.path.display());
    let _ = write!(csv, "index,id");
    for k in &keys {
        let _ = write!(csv, ",{k}");
    }
    let _ = writeln!(csv, ",seed,state,rotation_reached,n_g0,n_wet,final_n_g,n_plus,n_minus,rotations_since_wetting,k_plus,k_plus_err,k_minus,k_minus_err,survived,note");
    let mut missing = Vec::new();
    for r in &rows {
        let _ = write!(csv, "{},{}", r.point.index, r.point.id);
        for (_, v) in &r.point.values {
            let _ = write!(csv, ",{}", value_text(v));
        }
        let reached = match &r.state {
            PointState::Done(d) => Some(d.rotation),
            PointState::Running { rotation }
            | PointState::Stopped { rotation, .. }
            | PointState::Failed { rotation, .. } => *rotation,
            PointState::NotStarted => None,
        };
        let _ = write!(
            csv,
            ",{},{},{}",
            r.point.seed,
            r.state.label(),
            reached.map_or(String::new(), num)
        );
        match &r.result {
            Some(x) => {
                let _ = writeln!(
                    csv,
                    ",{},{},{},{},{},{},{},{},{},{},{},{}",
                    num(x.model.n_g0),
                    num(x.model.n_wet),
                    num(x.final_n_g),
                    num(x.final_n_plus),
                    num(x.final_n_minus),
                    num(x.rotations_since_wetting),
                    num(x.k_plus),
                    num(x.k_plus_err),
                    num(x.k_minus),
                    num(x.k_minus_err),
                    x.survived,
                    csv_text(&r.note)
                );
            }
            None => {
                let _ = writeln!(csv, ",,,,,,,,,,,,{}", csv_text(&r.note));
                missing.push(format!(
                    "{} {} ({}{})",
                    r.point.index,
                    r.point.id,
                    r.state.label(),
                    if r.note.is_empty() {
                        String::new()
                    } else {
                        format!(": {}", r.note)
                    }
                ));
            }
        }
    }
    let mut files = Vec::new();
    let write = |name: &str, text: &str, files: &mut Vec<PathBuf>| -> Result<(), String> {
        let path = sweep.root.join(name);
        crate::io::write_atomic(&path, text.as_bytes())
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        files.push(path);
        Ok(())
    };
    write("sweep.csv", &csv, &mut files)?;

    // Groups of seeds, in plan order.
    let mut order: Vec<String> = Vec::new();
    let mut groups: BTreeMap<String, Vec<&Row>> = BTreeMap::new();
    for r in &rows {
        let key = group_key(r.point);
        if !groups.contains_key(&key) {
            order.push(key.clone());
        }
        groups.entry(key).or_default().push(r);
    }
    let mut summary = String::new();
    let _ = writeln!(
        summary,
        "# {}: mean and standard error over the seeds that are done; {crit}",
        sweep.file.name
    );
    let _ = write!(summary, "group");
    for k in &keys {
        let _ = write!(summary, ",{k}");
    }
    let _ = writeln!(summary, ",seeds_done,seeds_planned,final_n_g,final_n_g_err,n_plus,n_plus_err,n_minus,n_minus_err,k_plus,k_plus_err,k_minus,k_minus_err,survived_fraction");
    for key in &order {
        let g = &groups[key];
        let done: Vec<&PointResult> = g.iter().filter_map(|r| r.result.as_ref()).collect();
        let _ = write!(summary, "\"{key}\"");
        for (_, v) in &g[0].point.values {
            let _ = write!(summary, ",{}", value_text(v));
        }
        let _ = write!(summary, ",{},{}", done.len(), g.len());
        for f in [
            |x: &PointResult| x.final_n_g,
            |x: &PointResult| x.final_n_plus,
            |x: &PointResult| x.final_n_minus,
            |x: &PointResult| x.k_plus,
            |x: &PointResult| x.k_minus,
        ] {
            let (m, e) = mean_and_error(&done.iter().map(|x| f(x)).collect::<Vec<_>>());
            let _ = write!(summary, ",{},{}", num(m), num(e));
        }
        let survived = done.iter().filter(|x| x.survived).count() as f64;
        let _ = writeln!(
            summary,
            ",{}",
            if done.is_empty() {
                String::new()
            } else {
                num(survived / done.len() as f64)
            }
        );
    }
    write("sweep_summary.csv", &summary, &mut files)?;
    let missing_text = if missing.is_empty() {
        "all points done\n".to_string()
    } else {
        format!(
            "{} of {} points without results:\n{}\n",
            missing.len(),
            rows.len(),
            missing.join("\n")
        )
    };
    write("missing.txt", &missing_text, &mut files)?;

    let done = rows.iter().filter(|r| r.result.is_some()).count();
    if done > 0 {
        files.extend(figures(sweep, &rows, &order, &groups)?);
    }
    Ok(Collected {
        files,
        done,
        missing,
    })
}

fn figures(
    sweep: &Sweep,
    rows: &[Row],
    order: &[String],
    groups: &BTreeMap<String, Vec<&Row>>,
) -> Result<Vec<PathBuf>, String> {
    let mut files = Vec::new();
    let name = &sweep.file.name;
    let mut growth = Vec::new();
    let mut events = Vec::new();
    for (gi, key) in order.iter().enumerate() {
        let color = PALETTE[gi % PALETTE.len()];
        let done: Vec<&PointResult> = groups[key]
            .iter()
            .filter_map(|r| r.result.as_ref())
            .collect();
        if done.is_empty() {
            continue;
        }
        let label = if key.is_empty() {
            "all".to_string()
        } else {
            key.clone()
        };
        let n_r_max = done
            .iter()
            .map(|x| x.rotations_since_wetting)
            .fold(0.0, f64::max);
        let pts = |f: fn(&Series) -> &Vec<f64>| -> Vec<(f64, f64)> {
            done.iter()
                .flat_map(|x| {
                    x.series
                        .n_r
                        .iter()
                        .copied()
                        .zip(f(&x.series).iter().copied())
                })
                .collect()
        };
        let m = done[0].model;
        let kp = mean_and_error(&done.iter().map(|x| x.k_plus).collect::<Vec<_>>()).0;
        let km = mean_and_error(&done.iter().map(|x| x.k_minus).collect::<Vec<_>>()).0;
        growth.push(
            Curve::markers(
                format!("{label} ({} seeds)", done.len()),
                color,
                pts(|s| &s.n_g),
            )
            .with_line(model_line(n_r_max, |x| m.granule_size(x, kp, km)), false),
        );
        events.push(
            Curve::markers(format!("N+ {label}"), color, pts(|s| &s.n_plus))
                .with_line(model_line(n_r_max, |x| m.accretions(x, kp, km)), false),
        );
        events.push(
            Curve::markers(format!("N- {label}"), color, pts(|s| &s.n_minus))
                .with_line(model_line(n_r_max, |x| m.erosions(x, km)), true)
                .open(),
        );
    }
    files.extend(save(
        &sweep.root.join("growth"),
        &Figure {
            title: format!("{name}: granule size (line: eq. 16 with the mean k+, k-)"),
            x_desc: "N_r (rotations since wetting)".into(),
            y_desc: "N_g".into(),
            curves: growth,
            frontier: Vec::new(),
        },
    )?);
    files.extend(save(
        &sweep.root.join("accretion_erosion"),
        &Figure {
            title: format!(
                "{name}: cumulative accretion (filled, eq. 18) and erosion (open, eq. 17)"
            ),
            x_desc: "N_r (rotations since wetting)".into(),
            y_desc: "N+, N-".into(),
            curves: events,
            frontier: Vec::new(),
        },
    )?);

    // Rates against the first numeric axis, one curve per combination of the others.
    let Some(first) = sweep.file.axis.first() else {
        return Ok(files);
    };
    let x_of = |p: &Point| value_number(&p.values[0].1);
    if sweep.points.iter().all(|p| x_of(p).is_some()) {
        let mut by_rest: Vec<(String, Vec<&str>)> = Vec::new();
        for key in order {
            let p = groups[key][0].point;
            let rest: String = p.values[1..]
                .iter()
                .map(|(k, v)| format!("{}={}", k.rsplit('.').next().unwrap_or(k), value_text(v)))
                .collect::<Vec<_>>()
                .join(", ");
            match by_rest.iter_mut().find(|(r, _)| *r == rest) {
                Some((_, ks)) => ks.push(key),
                None => by_rest.push((rest, vec![key])),
            }
        }
        let mut curves = Vec::new();
        for (ci, (rest, keys)) in by_rest.iter().enumerate() {
            let color = PALETTE[ci % PALETTE.len()];
            let mut plus = (Vec::new(), Vec::new());
            let mut minus = (Vec::new(), Vec::new());
            for key in keys {
                let g = &groups[*key];
                let done: Vec<&PointResult> = g.iter().filter_map(|r| r.result.as_ref()).collect();
                if done.is_empty() {
                    continue;
                }
                let x = x_of(g[0].point).unwrap_or(f64::NAN);
                let (kp, kpe) = mean_and_error(&done.iter().map(|r| r.k_plus).collect::<Vec<_>>());
                let (km, kme) = mean_and_error(&done.iter().map(|r| r.k_minus).collect::<Vec<_>>());
                plus.0.push((x, kp));
                plus.1.push(kpe);
                minus.0.push((x, km));
                minus.1.push(kme);
            }
            let suffix = if rest.is_empty() {
                String::new()
            } else {
                format!(" ({rest})")
            };
            curves.push(
                Curve::markers(format!("k+{suffix}"), color, plus.0.clone())
                    .with_line(plus.0, false)
                    .with_errors(plus.1),
            );
            curves.push(
                Curve::markers(format!("k-{suffix}"), color, minus.0.clone())
                    .with_line(minus.0, true)
                    .with_errors(minus.1)
                    .open(),
            );
        }
        files.extend(save(
            &sweep.root.join("rates"),
            &Figure {
                title: format!("{name}: accretion rate k+ (eq. 18) and erosion rate k- (eq. 17), +- seed standard error"),
                x_desc: first.key.clone(),
                y_desc: "rate per rotation".into(),
                curves,
                frontier: Vec::new(),
            },
        )?);
    }

    // Phase diagram over two numeric axes.
    if sweep.file.axis.len() == 2
        && sweep
            .points
            .iter()
            .all(|p| p.values.iter().all(|(_, v)| value_number(v).is_some()))
    {
        let mut survived = Vec::new();
        let mut vanished = Vec::new();
        let mut cells: Vec<(f64, f64, bool)> = Vec::new();
        for key in order {
            let g = &groups[key];
            let done: Vec<&PointResult> = g.iter().filter_map(|r| r.result.as_ref()).collect();
            if done.is_empty() {
                continue;
            }
            let p = g[0].point;
            let x = value_number(&p.values[0].1).unwrap_or(f64::NAN);
            let y = value_number(&p.values[1].1).unwrap_or(f64::NAN);
            // The majority of seeds decides; a tie counts as vanished.
            let s = 2 * done.iter().filter(|r| r.survived).count() > done.len();
            if s {
                survived.push((x, y));
            } else {
                vanished.push((x, y));
            }
            cells.push((x, y, s));
        }
        let frontier = frontier(&cells);
        let crit = criterion(sweep.file.collect.survival_fraction);
        files.extend(save(
            &sweep.root.join("phase_diagram"),
            &Figure {
                title: format!("{name}: filled survived, open vanished (majority of seeds)"),
                x_desc: format!("{}   [{crit}]", sweep.file.axis[0].key),
                y_desc: sweep.file.axis[1].key.clone(),
                curves: vec![
                    Curve::markers("survived", PALETTE[0], survived),
                    Curve::markers("vanished", PALETTE[3], vanished).open(),
                ],
                frontier,
            },
        )?);
    }
    let _ = rows;
    Ok(files)
}

/// The frontier of a phase diagram on its grid: the cell edges between
/// neighbouring points of different outcome. Each grid point owns the cell
/// reaching halfway to its neighbours (as far again past the outermost); a
/// vertical edge lies halfway between x-neighbours, a horizontal one halfway
/// between y-neighbours. Returns the segments, each two end points.
pub fn frontier(cells: &[(f64, f64, bool)]) -> Vec<Vec<(f64, f64)>> {
    let axis = |f: fn(&(f64, f64, bool)) -> f64| {
        let mut v: Vec<f64> = cells.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let (xs, ys) = (axis(|c| c.0), axis(|c| c.1));
    // The cell bounds around grid value k of `v`.
    let bounds = |v: &[f64], k: usize| -> (f64, f64) {
        let lo = if k > 0 {
            0.5 * (v[k - 1] + v[k])
        } else if v.len() > 1 {
            v[0] - 0.5 * (v[1] - v[0])
        } else {
            v[0] - 0.5
        };
        let n = v.len();
        let hi = if k + 1 < n {
            0.5 * (v[k] + v[k + 1])
        } else if n > 1 {
            v[n - 1] + 0.5 * (v[n - 1] - v[n - 2])
        } else {
            v[0] + 0.5
        };
        (lo, hi)
    };
    let outcome = |i: usize, j: usize| {
        cells
            .iter()
            .find(|c| c.0 == xs[i] && c.1 == ys[j])
            .map(|c| c.2)
    };
    let mut segments = Vec::new();
    for i in 0..xs.len() {
        for j in 0..ys.len() {
            let Some(here) = outcome(i, j) else { continue };
            if i + 1 < xs.len() && outcome(i + 1, j).is_some_and(|o| o != here) {
                let x = 0.5 * (xs[i] + xs[i + 1]);
                let (y0, y1) = bounds(&ys, j);
                segments.push(vec![(x, y0), (x, y1)]);
            }
            if j + 1 < ys.len() && outcome(i, j + 1).is_some_and(|o| o != here) {
                let y = 0.5 * (ys[j] + ys[j + 1]);
                let (x0, x1) = bounds(&xs, i);
                segments.push(vec![(x0, y), (x1, y)]);
            }
        }
    }
    segments
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_standard_error() {
        let (m, e) = mean_and_error(&[1.0, 2.0, 3.0]);
        assert_eq!(m, 2.0);
        assert!((e - (1.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!(mean_and_error(&[4.0]).1.is_nan());
    }

    #[test]
    fn frontier_lies_between_outcomes() {
        let cells = [
            (1.0, 1.0, false),
            (1.0, 3.0, true),
            (2.0, 1.0, false),
            (2.0, 3.0, false),
            (2.0, 5.0, true),
        ];
        // Grid x = {1, 2}, y = {1, 3, 5}; (1, 5) is not computed.
        assert_eq!(
            frontier(&cells),
            vec![
                vec![(0.5, 2.0), (1.5, 2.0)], // (1,1) vanished | (1,3) survived
                vec![(1.5, 2.0), (1.5, 4.0)], // (1,3) survived | (2,3) vanished
                vec![(1.5, 4.0), (2.5, 4.0)], // (2,3) vanished | (2,5) survived
            ]
        );
    }
}
