//! `drum resume CKPT.h5`: continue a run from a checkpoint, bit for bit.
//!
//! A resume never writes into the run it comes from: by default its outputs go
//! to `<run>/resumed-from-<checkpoint>/` (for a checkpoint under
//! `<run>/checkpoints/`), a directory that must not exist unless `--force`.
//! Its `summary.csv` and `events.csv` start with the rows the checkpoint
//! carries, so at rotation m they equal the uninterrupted run's files.

use super::run::{describe, progress_bar, stability_report, OutputArgs, Session};
use super::{thread_pool, Failure};
use crate::config::{self, resolve};
use crate::io::{checkpoint, run_dir};
use crate::model::Phase;
use crate::scenario::run::{RunError, Simulation};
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
    #[command(flatten)]
    pub output: OutputArgs,
}

/// `<run>/resumed-from-<stem>` for `<run>/checkpoints/<stem>.h5`, else next to the file.
pub fn default_out(ckpt: &Path) -> PathBuf {
    let stem = ckpt
        .file_stem()
        .map_or("checkpoint".into(), |s| s.to_string_lossy().to_string());
    let parent = ckpt.parent().unwrap_or(Path::new("."));
    let run = if parent.file_name().is_some_and(|n| n == "checkpoints") {
        parent.parent().unwrap_or(Path::new("."))
    } else {
        parent
    };
    run.join(format!("resumed-from-{stem}"))
}

pub fn run(args: ResumeArgs) -> Result<(), Failure> {
    let ckpt = checkpoint::read(&args.checkpoint).map_err(Failure::runtime)?;
    let state = checkpoint::verified_state(&ckpt).map_err(Failure::runtime)?;
    if state.phase != Phase::Rotating {
        return Err(Failure::runtime(
            "the checkpoint was taken before spin-up; resume needs a rotating drum",
        ));
    }
    let config = config::parse(&ckpt.config_toml, "checkpoint config_toml")?;
    let params = resolve(&config)?;
    let until = match (args.until_rotation, args.rotations) {
        (Some(u), _) => u,
        (None, Some(r)) => ckpt.rotation + r,
        (None, None) => params.rotations,
    };
    if !(until.is_finite() && until > ckpt.rotation) {
        return Err(Failure {
            message: format!(
                "`--until-rotation`/`--rotations`: the run would end at rotation {until}, not after the checkpoint's rotation {:.6}",
                ckpt.rotation
            ),
            code: 2,
        });
    }
    let pool = thread_pool(args.output.threads)?;
    let (dir, checkpoints) =
        args.output
            .prepare(default_out(&args.checkpoint), &config, &params)?;
    let say = |line: &str| {
        println!("{line}");
        run_dir::log_line(&dir, line);
    };
    say(&format!(
        "drum {} resume `{}` from {} (step {}, rotation {:.6}, state_blake3 {}) -> {} ({} threads)",
        env!("CARGO_PKG_VERSION"),
        config.name,
        args.checkpoint.display(),
        ckpt.step,
        ckpt.rotation,
        ckpt.state_blake3,
        dir.display(),
        pool.current_num_threads()
    ));
    if ckpt.program_version != format!("drum {}", env!("CARGO_PKG_VERSION")) {
        say(&format!(
            "note: the checkpoint was written by {}; bitwise continuation is promised for the same program version",
            ckpt.program_version
        ));
    }
    say(&describe(&params));
    say(&stability_report(&params));
    let result = pool.install(|| -> Result<(), RunError> {
        let mut sim = Simulation::from_state(params.clone(), state, config.seed);
        let session = Session {
            dir: &dir,
            config: &config,
            checkpoints,
            summary_lines: ckpt.summary_lines.clone(),
            event_lines: ckpt.event_lines.clone(),
        };
        session.rotate(&mut sim, until, &progress_bar(), &say)
    });
    result.map_err(|e| {
        run_dir::log_line(&dir, &format!("error: {e}"));
        Failure::runtime(e.0)
    })
}
