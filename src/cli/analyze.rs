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
}

pub fn run(args: AnalyzeArgs) -> Result<(), Failure> {
    let points = match args.points.as_str() {
        "rotations" => crate::analysis::Points::Rotations,
        "events" => crate::analysis::Points::Events,
        other => {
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
