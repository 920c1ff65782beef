//! `drum analyze RUN_DIR`: fits of eqs. (16)-(18), `fit.json`, PNG plots.

use super::Failure;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct AnalyzeArgs {
    /// A run directory holding summary.csv.
    pub run_dir: PathBuf,
    /// Fit one point per rotation (`rotations`, the paper's, default) or one
    /// after every granule event (`events`).
    #[arg(long, default_value = "rotations")]
    pub points: String,
    /// Fit eq. (17) only over N_r in A:B (rotations since wetting), e.g. 0:20.
    #[arg(long)]
    pub erosion_window: Option<String>,
    /// Fit per-rotation points with granule membership rebuilt from the raw
    /// events.csv as if sampled N times per rotation (0: every step). Needs a
    /// run counted raw (`run.granule_samples_per_rotation = 0`).
    #[arg(long, value_name = "N")]
    pub resample: Option<u64>,
    /// Print and write sampling.csv: N+, N-, k+ and k- with membership rebuilt
    /// at every step and at 10000, 3000, ..., 1 samples per rotation.
    #[arg(long)]
    pub sampling_scan: bool,
}

pub fn run(args: AnalyzeArgs) -> Result<(), Failure> {
    use crate::analysis::Points;
    let points = match (args.points.as_str(), args.resample) {
        ("rotations", Some(n)) => Points::Resampled(n),
        ("rotations", None) => Points::Rotations,
        ("events", None) => Points::Events,
        ("events", Some(_)) => return Err(Failure {
            message:
                "`--resample` fits one point per rotation; it cannot be used with `--points events`"
                    .into(),
            code: 2,
        }),
        (other, _) => {
            return Err(Failure {
                message: format!("`--points`: value {other:?} is not `rotations` or `events`"),
                code: 2,
            })
        }
    };
    let window = match &args.erosion_window {
        None => None,
        Some(text) => {
            let bad = || {
                Failure {
                message: format!(
                    "`--erosion-window`: value {text:?} is not A:B with 0 <= A < B (rotations since wetting)"
                ),
                code: 2,
            }
            };
            let (a, b) = text.split_once(':').ok_or_else(bad)?;
            let (a, b): (f64, f64) = (a.parse().map_err(|_| bad())?, b.parse().map_err(|_| bad())?);
            if !(a >= 0.0 && b > a && b.is_finite()) {
                return Err(bad());
            }
            Some((a, b))
        }
    };
    if args.sampling_scan {
        let rows =
            crate::analysis::sampling_scan(&args.run_dir, window).map_err(Failure::runtime)?;
        println!(
            "samples/rotation  interval (steps)     N+     N-   k+ (eq. 18)          k- (eq. 17)"
        );
        for r in &rows {
            let label = if r.samples_per_rotation == 0 {
                "every step".to_string()
            } else {
                r.samples_per_rotation.to_string()
            };
            println!(
                "{label:>16}  {:>16} {:>6} {:>6}   {:>8.3} +- {:<7.3}  {:>8.3} +- {:<7.3}",
                r.interval_steps,
                r.n_plus,
                r.n_minus,
                r.k_plus,
                r.k_plus_std_error,
                r.k_minus,
                r.k_minus_std_error
            );
        }
        println!("wrote {}/sampling.csv", args.run_dir.display());
    }
    let a = crate::analysis::analyze(&args.run_dir, points, window).map_err(Failure::runtime)?;
    let show = |f: &crate::analysis::fit::FitResult| {
        let kp = match (f.k_plus, f.k_plus_std_error) {
            (Some(k), Some(e)) => format!("k+ = {k:.4} +- {e:.4}, "),
            _ => String::new(),
        };
        println!(
            "eq. ({}): {kp}k- = {:.4} +- {:.4}, rms residual {:.3} over {} points{}",
            f.equation,
            f.k_minus,
            f.k_minus_std_error,
            f.rms_residual,
            f.points,
            if f.converged { "" } else { " (NOT converged)" }
        );
    };
    println!(
        "N_w = {}, N_g0 = {}; points from {}",
        a.model.n_wet, a.model.n_g0, a.data
    );
    println!("procedure: {}", a.procedure);
    show(&a.erosion_eq17);
    print!("k- fixed: ");
    show(&a.accretion_eq18);
    show(&a.growth_eq16);
    print!("both free: ");
    show(&a.accretion_eq18_free);
    println!(
        "asymptotic granule size N_w (1 - k-/k+) = {:.1}",
        a.asymptotic_granule_size
    );
    println!(
        "wrote {}/fit.json, granule_size.png/.svg, accretion_erosion.png/.svg",
        args.run_dir.display()
    );
    Ok(())
}
