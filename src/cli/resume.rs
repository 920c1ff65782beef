//! `drum resume CKPT.h5`: continue a run from a checkpoint, bit for bit.
//!
//! A resume never writes into the run it comes from: by default its outputs go
//! to `<run>/resumed-from-<checkpoint>/` (for a checkpoint under
//! `<run>/checkpoints/`), a directory that must not exist unless `--force`,
//! and an `--out` that is (or holds) the checkpoint's own run is refused. Its
//! `summary.csv` and `events.csv` start with the rows the checkpoint carries,
//! so at rotation m they equal the uninterrupted run's files. It keeps the
//! checkpoint's cadence unless `--checkpoint-every` is given.

use super::run::{execute_into, OutputArgs};
use super::{thread_pool, Failure};
use crate::config::schema::GuardMode;
use crate::io::checkpoint;
use crate::io::run_dir::{resumed_out as default_out, run_of};
use crate::simulation::{Plan, Run, Stop};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct ResumeArgs {
    /// Checkpoint file written by `drum run --checkpoint-every`.
    pub checkpoint: PathBuf,
    /// Rotations to run beyond the checkpoint.
    #[arg(long, conflicts_with = "until_rotation")]
    pub rotations: Option<f64>,
    /// Rotation (counted from spin-up) to run to; default: the config's run.rotations.
    #[arg(long)]
    pub until_rotation: Option<f64>,
    /// Continue at this time step [s] (convergence studies): step counters
    /// are rescaled so that time is continuous; nothing else changes. Before
    /// the wetting it also replaces the config's `time.wet_dt` (a pending
    /// `time.wet_guard` still acts at the wetting unless `--guard` is given).
    #[arg(long)]
    pub dt: Option<f64>,
    /// Continue with this stability guard, `uniform`, `dashpots_first` or `dashpot_sweep`
    /// (`time.guard`; convergence studies): like --dt, a numerical treatment
    #[arg(long)]
    pub guard: Option<String>,
    #[command(flatten)]
    pub output: OutputArgs,
}

/// Refuses an output directory that is the checkpoint's own run or one of
/// its ancestors (writing there would replace the run, or delete it with
/// `--force`).
fn check_out(out: &Path, ckpt: &Path) -> Result<(), Failure> {
    let canon = |p: &Path| std::fs::canonicalize(p).ok();
    let (Some(out_c), Some(ckpt_c)) = (canon(out), canon(ckpt)) else {
        return Ok(()); // `out` does not exist yet: it cannot hold the checkpoint.
    };
    let run = canon(&run_of(ckpt));
    if ckpt_c.starts_with(&out_c) || run.as_ref() == Some(&out_c) {
        return Err(Failure {
            message: format!(
                "`--out`: {} holds the run the checkpoint {} comes from; a resume never writes into it (choose another directory or leave --out out for {})",
                out.display(),
                ckpt.display(),
                default_out(ckpt).display()
            ),
            code: 2,
        });
    }
    Ok(())
}

pub fn run(args: ResumeArgs) -> Result<(), Failure> {
    let ckpt = checkpoint::read(&args.checkpoint).map_err(Failure::runtime)?;
    let out = args
        .output
        .out
        .clone()
        .unwrap_or_else(|| default_out(&args.checkpoint));
    check_out(&out, &args.checkpoint)?;
    let stop = match (args.until_rotation, args.rotations) {
        (Some(u), _) => Stop::AtRotation(u),
        (None, Some(r)) => Stop::MoreRotations(r),
        (None, None) => Stop::ConfigRotations,
    };
    let header_from = format!(
        "from {} (step {}, rotation {:.6}, state_blake3 {})",
        args.checkpoint.display(),
        ckpt.step,
        ckpt.rotation,
        ckpt.state_blake3
    );
    if let Some(dt) = args.dt {
        if !(dt.is_finite() && dt > 0.0 && dt <= 1.0) {
            return Err(Failure {
                message: format!("`--dt`: value {dt} is out of the allowed range (0, 1] s"),
                code: 2,
            });
        }
    }
    let new_guard = match args.guard.as_deref() {
        None => None,
        Some(name) => Some(GuardMode::from_name(name).ok_or_else(|| Failure {
            message: format!(
                "`--guard`: value {name:?} is not one of {}",
                GuardMode::ALL.map(|g| format!("{:?}", g.name())).join(", ")
            ),
            code: 2,
        })?),
    };
    let plan = Plan {
        stop,
        new_dt: args.dt,
        new_guard,
        interrupt: Some(super::run::interrupt_flag()?),
        checkpoint_every: args.output.cadence()?,
        ..Plan::resume(ckpt)
    };
    let pool = thread_pool(args.output.threads)?;
    let run = pool.install(|| Run::prepare(plan))?;
    let header = format!(
        "drum {} resume `{}` {header_from} -> {} ({} threads)",
        env!("CARGO_PKG_VERSION"),
        run.config.name,
        out.display(),
        pool.current_num_threads()
    );
    execute_into(
        run,
        &out,
        (args.output.force, args.output.yes),
        &pool,
        header,
    )
}
