//! The convergence tier: time-step convergence of a preset's wet observables
//! from committed branch summaries (`validation/convergence/`: the wetting
//! checkpoint of each seed continued at several dt with `drum resume --dt`,
//! each branch's `summary.csv` copied to `summary_seed<S>_dt<DT>.csv`).
//!
//! Running the branches takes hours, so this tier reads their results, as
//! the cross-code tier reads YADE's; `validation/convergence/run.sh` makes
//! them. Per seed and dt, an observable is reduced over the wet rows (those
//! with `rotation_since_wetting > 0` up to the last wet rotation): a mean
//! for the flow observables, a minimum for the guard's smallest scale, and
//! for N+ and N- the increase of the cumulative count from the wetting row,
//! per wet rotation. Over seeds, the mean and its standard error (sample
//! standard deviation / sqrt(n)). A dt is within tolerance of the finest
//! when |mean(dt) - mean(finest)| <= k sqrt(SE(dt)^2 + SE(finest)^2), k the
//! check's `tolerance`; the converged dt of an observable is the coarsest
//! one that is within together with every finer one.

use crate::io::summary::read_csv;
use crate::scenario::run::RotationRow;
use serde::Deserialize;
use std::path::Path;

/// `[dt_convergence]` of a case file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DtConvergenceSpec {
    /// Directory of the branch summaries, relative to the repository root.
    pub results: String,
    /// Seeds of the study; every one must be present at every dt.
    pub seeds: Vec<u64>,
    /// The dts as the file names spell them (`1e-7`, `1.503620e-08`), coarsest
    /// first, finest last.
    pub dts: Vec<String>,
    /// Rotation (since spin-up) of the wetting checkpoint the branches start from.
    pub wet_from_rotation: f64,
    /// Last wet rotation (since spin-up) every branch reaches.
    pub wet_to_rotation: f64,
    /// Particles in the drum, for the cost in particle-steps.
    pub particles: u64,
    /// The stability guard the branches ran their wet rotations with
    /// (`drum resume --guard`): a claim about a preset's dt holds for this
    /// guard only.
    pub guard: crate::config::schema::GuardMode,
}

/// How an observable is reduced over one branch's wet rows.
#[derive(Debug, Clone, Copy)]
enum Reduce {
    Mean,
    Min,
    /// Increase of a cumulative count from the wetting row, per wet rotation.
    Rate,
}

/// The observables a case may check: the quantity's name, how a branch's
/// wet rows reduce it, and its `summary.csv` column.
type Column = fn(&RotationRow) -> f64;
const OBSERVABLES: [(&str, Reduce, Column); 10] = [
    ("surface_angle_deg", Reduce::Mean, |r| r.surface_angle_deg),
    ("mean_speed_m_per_s", Reduce::Mean, |r| r.mean_speed),
    ("coordination", Reduce::Mean, |r| r.coordination),
    ("bridges_per_particle", Reduce::Mean, |r| {
        r.bridges_per_particle
    }),
    ("accretions_per_rotation", Reduce::Rate, |r| {
        r.accretions as f64
    }),
    ("erosions_per_rotation", Reduce::Rate, |r| r.erosions as f64),
    ("guard_scaled_fraction", Reduce::Mean, |r| {
        r.guard_scaled_fraction
    }),
    ("guard_min_scale", Reduce::Min, |r| r.guard_min_scale),
    ("guard_springs_scaled_fraction", Reduce::Mean, |r| {
        r.guard_springs_scaled_fraction
    }),
    ("guard_min_spring_scale", Reduce::Min, |r| {
        r.guard_min_spring_scale
    }),
];

/// One branch (seed, dt) reduced: each observable's value and the steps per
/// wet rotation.
#[derive(Debug, Clone)]
struct Branch {
    values: Vec<f64>,
    steps_per_rotation: f64,
}

/// Rows within 0.01 rotation count as at a rotation (rows are written at
/// whole rotations of the branch's own dt, which lands a few 1e-7 off).
const ROTATION_SLACK: f64 = 0.01;

fn reduce_branch(rows: &[RotationRow], spec: &DtConvergenceSpec) -> Result<Branch, String> {
    let at_wetting = rows
        .iter()
        .rposition(|r| {
            r.rotation_since_wetting == 0.0
                && (r.rotation - spec.wet_from_rotation).abs() < ROTATION_SLACK
        })
        .ok_or(format!(
            "no row at the wetting rotation {}",
            spec.wet_from_rotation
        ))?;
    let wet: Vec<&RotationRow> = rows
        .iter()
        .filter(|r| {
            r.rotation_since_wetting > 0.0 && r.rotation <= spec.wet_to_rotation + ROTATION_SLACK
        })
        .collect();
    let last = *wet.last().ok_or("no wet rows")?;
    if last.rotation < spec.wet_to_rotation - ROTATION_SLACK {
        return Err(format!(
            "incomplete: reaches rotation {:.3} of {}",
            last.rotation, spec.wet_to_rotation
        ));
    }
    let wet_rotations = spec.wet_to_rotation - spec.wet_from_rotation;
    let values = OBSERVABLES
        .iter()
        .map(|&(_, how, column)| match how {
            Reduce::Rate => (column(last) - column(&rows[at_wetting])) / wet_rotations,
            Reduce::Mean => wet.iter().map(|r| column(r)).sum::<f64>() / wet.len() as f64,
            Reduce::Min => wet.iter().map(|r| column(r)).fold(f64::INFINITY, f64::min),
        })
        .collect();
    // Steps per rotation between the wet rows: the rows up to wetting were
    // carried from the base and count its dt's steps (`drum resume --dt`
    // rescales the counter), so the wetting row is used only when a single
    // wet row leaves no other choice (exact at the base's own dt).
    let first = if wet.len() >= 2 {
        wet[0]
    } else {
        &rows[at_wetting]
    };
    let steps_per_rotation = (last.step - first.step) as f64 / (last.rotation - first.rotation);
    Ok(Branch {
        values,
        steps_per_rotation,
    })
}

/// Mean and standard error of the mean (NaN with fewer than 2 values).
pub fn mean_and_se(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return (mean, f64::NAN);
    }
    let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// The study read from its summaries: per dt, per seed, the reduced branch.
#[derive(Debug, Clone)]
pub struct Study {
    pub dts: Vec<String>,
    branches: Vec<Vec<Branch>>,
    particles: u64,
}

/// Reads every planned (seed, dt); fails listing every missing or unusable one.
pub fn read_study(spec: &DtConvergenceSpec, root: &Path) -> Result<Study, String> {
    if spec.dts.len() < 2 || spec.seeds.len() < 2 {
        return Err(format!(
            "dt_convergence: needs at least 2 dts and 2 seeds; {} and {} given",
            spec.dts.len(),
            spec.seeds.len()
        ));
    }
    let mut missing = Vec::new();
    let mut branches = Vec::new();
    for dt in &spec.dts {
        let mut per_seed = Vec::new();
        for seed in &spec.seeds {
            let file = root
                .join(&spec.results)
                .join(format!("summary_seed{seed}_dt{dt}.csv"));
            if !file.exists() {
                missing.push(format!("seed {seed} dt {dt}: absent"));
                continue;
            }
            match read_csv::<RotationRow>(&file).and_then(|rows| reduce_branch(&rows, spec)) {
                Ok(b) => per_seed.push(b),
                Err(e) => missing.push(format!("seed {seed} dt {dt}: {e}")),
            }
        }
        branches.push(per_seed);
    }
    if !missing.is_empty() {
        return Err(format!(
            "{} of {} planned branches missing or unusable ({}): {}",
            missing.len(),
            spec.dts.len() * spec.seeds.len(),
            spec.results,
            missing.join("; ")
        ));
    }
    Ok(Study {
        dts: spec.dts.clone(),
        branches,
        particles: spec.particles,
    })
}

/// One observable across the dts: mean and standard error per dt, and the
/// verdict against the finest.
#[derive(Debug, Clone)]
pub struct Convergence {
    /// (mean, standard error) per dt, in the study's order.
    pub by_dt: Vec<(f64, f64)>,
    /// Per dt, whether it is within `k` standard errors of the finest.
    pub within: Vec<bool>,
    /// Index of the coarsest dt within tolerance together with every finer one.
    pub converged_from: usize,
}

impl Convergence {
    /// `converged_from` when at least one dt coarser than the finest agrees
    /// with it (a plateau of two dts or more); `None` when only the finest
    /// agrees with itself, which shows convergence at no dt of the study.
    pub fn plateau_from(&self) -> Option<usize> {
        (self.converged_from + 1 < self.within.len()).then_some(self.converged_from)
    }
}

impl Study {
    /// The convergence of `quantity` with a tolerance of `k` standard errors.
    pub fn convergence(&self, quantity: &str, k: f64) -> Result<Convergence, String> {
        let at = OBSERVABLES
            .iter()
            .position(|(q, _, _)| *q == quantity)
            .ok_or_else(|| {
                let names: Vec<&str> = OBSERVABLES.iter().map(|(q, _, _)| *q).collect();
                format!(
                    "quantity {quantity:?} is not an observable of the convergence tier ({})",
                    names.join(", ")
                )
            })?;
        let by_dt: Vec<(f64, f64)> = self
            .branches
            .iter()
            .map(|seeds| mean_and_se(&seeds.iter().map(|b| b.values[at]).collect::<Vec<_>>()))
            .collect();
        let (finest, finest_se) = *by_dt.last().expect("at least 2 dts");
        let within: Vec<bool> = by_dt
            .iter()
            .map(|&(m, se)| (m - finest).abs() <= k * (se * se + finest_se * finest_se).sqrt())
            .collect();
        let mut converged_from = within.len() - 1;
        while converged_from > 0 && within[converged_from - 1] {
            converged_from -= 1;
        }
        Ok(Convergence {
            by_dt,
            within,
            converged_from,
        })
    }

    /// Number of seeds.
    pub fn seeds(&self) -> usize {
        self.branches.first().map_or(0, Vec::len)
    }

    /// The cost per wet rotation at each dt: "dt: steps (particle-steps)".
    pub fn cost_text(&self) -> String {
        self.dts
            .iter()
            .zip(&self.branches)
            .map(|(dt, seeds)| {
                let steps =
                    seeds.iter().map(|b| b.steps_per_rotation).sum::<f64>() / seeds.len() as f64;
                format!(
                    "{dt} s: {steps:.0} steps ({:.2e} particle-steps)",
                    steps * self.particles as f64
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(
        rotation: f64,
        since_wetting: f64,
        step: u64,
        beta: f64,
        accretions: u64,
    ) -> RotationRow {
        RotationRow {
            rotation,
            rotation_since_wetting: since_wetting,
            step,
            time: 0.0,
            kinetic_energy: 0.0,
            mean_speed: 0.0,
            coordination: 0.0,
            surface_angle_deg: beta,
            fill_level: 0.0,
            granule_size: 0,
            accretions,
            erosions: 0,
            free_wet: 0,
            granule_volume: 0.0,
            granule_gyration_radius: 0.0,
            state_blake3: String::new(),
            bridges_per_particle: 0.0,
            guard_scaled_fraction: 0.0,
            guard_min_scale: 1.0,
            guard_springs_scaled_fraction: 0.0,
            guard_min_spring_scale: 1.0,
            schema_version: 4,
        }
    }

    fn spec(dts: &[&str]) -> DtConvergenceSpec {
        DtConvergenceSpec {
            results: String::new(),
            seeds: vec![1, 2],
            dts: dts.iter().map(|d| d.to_string()).collect(),
            wet_from_rotation: 4.0,
            wet_to_rotation: 6.0,
            particles: 10,
            guard: crate::config::schema::GuardMode::DashpotsFirst,
        }
    }

    /// A branch at `steps` per rotation whose angle is `beta` in both wet
    /// rotations, with 6 accretions after wetting. The rows before wetting
    /// count 100 steps per rotation (the base's dt), as `resume --dt` leaves them.
    fn branch(steps: u64, beta: f64) -> Vec<RotationRow> {
        let wet = 400 * steps / 100;
        vec![
            row(3.0, 0.0, 300, 99.0, 0),
            row(4.000001, 0.0, 400, 99.0, 2),
            row(4.9999995, 0.9999995, wet + steps, beta, 5),
            row(5.9999990, 1.999999, wet + 2 * steps, beta, 8),
        ]
    }

    #[test]
    fn a_branch_is_reduced_over_its_wet_rows_only() {
        let b = reduce_branch(&branch(400, 30.0), &spec(&["1e-7", "2.5e-8"])).unwrap();
        let at = |q: &str| b.values[OBSERVABLES.iter().position(|(n, _, _)| *n == q).unwrap()];
        assert_eq!(
            at("surface_angle_deg"),
            30.0,
            "the dry rows' 99 deg must not count"
        );
        assert_eq!(
            at("accretions_per_rotation"),
            3.0,
            "(8 - 2) over 2 wet rotations"
        );
        assert!(
            (b.steps_per_rotation - 400.0).abs() < 1e-3,
            "not the base's 100"
        );
    }

    #[test]
    fn an_incomplete_branch_is_refused() {
        let mut rows = branch(100, 30.0);
        rows.pop();
        let e = reduce_branch(&rows, &spec(&["1e-7", "5e-8"])).unwrap_err();
        assert!(e.contains("incomplete"), "{e}");
    }

    /// Three dts, two seeds each: the coarsest is off by 10 standard
    /// errors, the middle one by less than one.
    #[test]
    fn the_converged_dt_is_the_coarsest_within_together_with_every_finer() {
        let values = [[40.0, 41.0], [30.2, 31.2], [30.0, 31.0]];
        let study = Study {
            dts: vec!["1e-7".into(), "5e-8".into(), "2.5e-8".into()],
            branches: values
                .iter()
                .zip([100, 200, 400])
                .map(|(seeds, steps)| {
                    seeds
                        .iter()
                        .map(|&beta| reduce_branch(&branch(steps, beta), &spec(&[])).unwrap())
                        .collect()
                })
                .collect(),
            particles: 10,
        };
        let c = study.convergence("surface_angle_deg", 2.0).unwrap();
        assert_eq!(c.within, vec![false, true, true]);
        assert_eq!(c.converged_from, 1);
        assert_eq!(c.plateau_from(), Some(1));
        assert_eq!(c.by_dt[2], (30.5, 0.5));
        // A looser tolerance takes in the coarsest too.
        assert_eq!(
            study
                .convergence("surface_angle_deg", 20.0)
                .unwrap()
                .converged_from,
            0
        );
        assert!(study.convergence("no_such_column", 2.0).is_err());
        // A tolerance so tight that only the finest agrees with itself: no
        // plateau, so no dt is shown converged (not even the finest).
        let tight = study.convergence("surface_angle_deg", 0.1).unwrap();
        assert_eq!((tight.converged_from, tight.plateau_from()), (2, None));
        assert!(study
            .cost_text()
            .contains("5e-8 s: 200 steps (2.00e3 particle-steps)"));
    }

    #[test]
    fn missing_branches_are_all_listed() {
        let dir = std::env::temp_dir().join(format!("drum-conv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut s = spec(&["1e-7", "5e-8"]);
        s.results = dir.to_string_lossy().into_owned();
        let text = crate::io::summary::summary_csv(&branch(100, 30.0)).unwrap();
        std::fs::write(dir.join("summary_seed1_dt1e-7.csv"), text).unwrap();
        let e = read_study(&s, Path::new("/")).unwrap_err();
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(e.starts_with("3 of 4 planned branches"), "{e}");
        for absent in ["seed 2 dt 1e-7: absent", "seed 1 dt 5e-8", "seed 2 dt 5e-8"] {
            assert!(e.contains(absent), "{e}");
        }
    }
}
