//! `drum analyze RUN_DIR`: fits of eqs. (16)-(18), `fit.json`, PNG plots.

use super::Failure;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct AnalyzeArgs {
    /// A run directory holding summary.csv.
    pub run_dir: PathBuf,
}

pub fn run(args: AnalyzeArgs) -> Result<(), Failure> {
    let a = crate::analysis::analyze(&args.run_dir).map_err(Failure::runtime)?;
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
    println!("N_w = {}, N_g0 = {}", a.model.n_wet, a.model.n_g0);
    show(&a.growth_eq16);
    show(&a.erosion_eq17);
    show(&a.accretion_eq18);
    println!(
        "asymptotic granule size N_w (1 - k-/k+) = {:.1}",
        a.asymptotic_granule_size
    );
    println!(
        "wrote {}/fit.json, granule_size.png, accretion_erosion.png",
        args.run_dir.display()
    );
    Ok(())
}
