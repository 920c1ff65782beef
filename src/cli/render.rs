//! `drum render RUN_DIR`: pictures of a run's cross-section (`analysis::render`).

use super::Failure;
use crate::analysis::render::{render, Frames};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct RenderArgs {
    /// A run directory holding trajectory.h5.
    pub run_dir: PathBuf,
    /// The frame nearest to this rotation (since spin-up).
    #[arg(long, conflicts_with = "all")]
    pub rotation: Option<f64>,
    /// Every frame as PNG, and an animated GIF of them.
    #[arg(long)]
    pub all: bool,
    /// Output directory (default RUN_DIR/render).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(args: RenderArgs) -> Result<(), Failure> {
    let which = match (args.rotation, args.all) {
        (Some(r), _) if !(r.is_finite() && r >= 0.0) => {
            return Err(Failure {
                message: format!("`--rotation`: value {r} is out of the allowed range [0, inf)"),
                code: 2,
            })
        }
        (Some(r), _) => Frames::Rotation(r),
        (None, true) => Frames::All,
        (None, false) => Frames::Last,
    };
    let files = render(&args.run_dir, which, args.out.as_deref()).map_err(Failure::runtime)?;
    for f in files {
        println!("{}", f.display());
    }
    Ok(())
}
