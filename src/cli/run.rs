//! `drum run`: fill, settle, spin up and rotate; outputs in `runs/<name>/`.

use super::{thread_pool, ConfigSource, Failure};
use crate::io::run_writer::RunDirWriter;
use crate::simulation::{CheckpointEvery, Observer, Plan, Progress, Run, RunFailure, StopReason};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

#[derive(clap::Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub source: ConfigSource,
    /// Drum rotations from the start of rotation (overrides run.rotations).
    #[arg(long)]
    pub rotations: Option<f64>,
    /// RNG seed (overrides `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    #[command(flatten)]
    pub output: OutputArgs,
}

/// Where and how a run (fresh or resumed) writes.
#[derive(clap::Args)]
pub struct OutputArgs {
    /// Output directory (run: runs/<name>; resume: <run>/resumed-from-<checkpoint>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Overwrite an existing output directory.
    #[arg(long)]
    pub force: bool,
    /// Write a checkpoint every `1rot`, `<N>rot` or `<N>steps` (counted from
    /// spin-up); a resume inherits the checkpoint's cadence unless given.
    #[arg(long)]
    pub checkpoint_every: Option<String>,
    /// Start even if the estimated cost exceeds 24 hours.
    #[arg(long)]
    pub yes: bool,
}

impl OutputArgs {
    /// `--checkpoint-every`, parsed.
    pub fn cadence(&self) -> Result<Option<CheckpointEvery>, Failure> {
        match &self.checkpoint_every {
            Some(text) => CheckpointEvery::parse(text).map(Some).map_err(|e| Failure {
                message: format!("`--checkpoint-every`: {e}"),
                code: 2,
            }),
            None => Ok(None),
        }
    }
}

impl From<RunFailure> for Failure {
    fn from(f: RunFailure) -> Self {
        match f {
            RunFailure::Config(e) => e.into(),
            RunFailure::Run(e) => Failure::runtime(e),
        }
    }
}

/// A progress bar on a terminal; elsewhere (a pipe, a Slurm log) a plain
/// progress line every [`PLAIN_PROGRESS_EVERY_S`] seconds.
pub struct ConsoleProgress {
    pub bar: indicatif::ProgressBar,
    terminal: bool,
    particles: usize,
    last_line: Instant,
    /// Steps run, fraction and instant at the first rotating progress.
    rotating_from: Option<(u64, f64, Instant)>,
}

/// Seconds between plain progress lines when stderr is not a terminal.
pub const PLAIN_PROGRESS_EVERY_S: f64 = 60.0;

impl ConsoleProgress {
    pub fn new(particles: usize) -> Self {
        let terminal = std::io::stderr().is_terminal();
        let bar = if terminal {
            indicatif::ProgressBar::new(1000)
        } else {
            indicatif::ProgressBar::hidden()
        };
        bar.set_style(
            indicatif::ProgressStyle::with_template("{msg:>24} [{bar:40}] {percent:>3}% eta {eta}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        ConsoleProgress {
            bar,
            terminal,
            particles,
            last_line: Instant::now(),
            rotating_from: None,
        }
    }

    /// A writer echo that prints above the bar.
    pub fn echo(&self) -> crate::io::run_writer::Echo {
        let bar = self.bar.clone();
        Box::new(move |line: &str| bar.suspend(|| println!("{line}")))
    }
}

impl Observer for ConsoleProgress {
    fn progress(&mut self, p: &Progress) {
        self.bar.set_message(p.phase);
        self.bar
            .set_position((p.fraction.clamp(0.0, 1.0) * 1000.0) as u64);
        // Speed and eta from the first rotating progress on, by the steps run
        // (not `step`, which a change of dt rescales).
        if p.phase == "rotating" && self.rotating_from.is_none() {
            self.rotating_from = Some((p.steps_run, p.fraction, Instant::now()));
        }
        if !self.terminal && self.last_line.elapsed().as_secs_f64() >= PLAIN_PROGRESS_EVERY_S {
            self.last_line = Instant::now();
            let (speed, eta) = match self.rotating_from {
                Some((steps0, fraction0, since)) if p.phase == "rotating" => {
                    let wall = since.elapsed().as_secs_f64().max(1e-9);
                    let speed = (p.steps_run - steps0) as f64 * self.particles as f64 / wall;
                    let done = p.fraction - fraction0;
                    let eta = if done > 0.0 {
                        format!("{:.0} s", wall * (1.0 - p.fraction) / done)
                    } else {
                        "unknown".into()
                    };
                    (speed, eta)
                }
                _ => (0.0, "unknown".into()),
            };
            println!(
                "progress: {} step {} ({:.1} %), {:.3e} particle-steps/s, eta {eta}",
                p.phase,
                p.step,
                100.0 * p.fraction,
                speed
            );
        }
    }

    fn finished(
        &mut self,
        _o: &crate::simulation::RunOutcome,
    ) -> Result<(), crate::scenario::run::RunError> {
        self.bar.finish_and_clear();
        Ok(())
    }

    fn failed(&mut self, _error: &str) {
        self.bar.finish_and_clear();
    }
}

/// Exit status of a run stopped by SIGTERM, SIGINT or SIGUSR1 after writing
/// its checkpoint (EX_TEMPFAIL: resume it).
pub const EXIT_INTERRUPTED: u8 = 75;
/// Exit status when a second signal arrives before the checkpoint is written.
pub const EXIT_SECOND_SIGNAL: i32 = 130;

/// A flag set by the first SIGTERM, SIGINT or SIGUSR1; a second one exits
/// at once with [`EXIT_SECOND_SIGNAL`].
pub fn interrupt_flag() -> Result<Arc<AtomicBool>, Failure> {
    use signal_hook::consts::{SIGINT, SIGTERM, SIGUSR1};
    let flag = Arc::new(AtomicBool::new(false));
    for sig in [SIGTERM, SIGINT, SIGUSR1] {
        signal_hook::flag::register_conditional_shutdown(sig, EXIT_SECOND_SIGNAL, flag.clone())
            .and_then(|_| signal_hook::flag::register(sig, flag.clone()))
            .map_err(|e| Failure::runtime(format!("cannot install the signal handlers: {e}")))?;
    }
    Ok(flag)
}

/// Executes a prepared run into `dir` on `threads`, with the console
/// progress display and `header` as the log's first line. A failure names
/// the last good checkpoint; an interrupted run exits with
/// [`EXIT_INTERRUPTED`] after its checkpoint.
pub fn execute_into(
    run: Run,
    dir: &Path,
    (force, yes): (bool, bool),
    pool: &rayon::ThreadPool,
    header: String,
) -> Result<(), Failure> {
    let threads = pool.current_num_threads();
    let cost = crate::simulation::Cost::of(
        &run.params,
        run.resumed_from.as_ref().map(|r| r.rotation),
        run.until_rotation,
    );
    let (cost_text, too_long) = super::cost_report(&cost, threads);
    if too_long && !yes {
        return Err(Failure {
            message: format!(
                "{cost_text}; over {} h: check the configuration's units, or pass --yes to start it",
                super::COST_LIMIT_HOURS
            ),
            code: 2,
        });
    }
    let mut writer =
        RunDirWriter::create(dir, force, &run.config, &run.params).map_err(Failure::runtime)?;
    let mut console = ConsoleProgress::new(run.params.n_particles());
    writer.set_echo(console.echo());
    writer.log(&header);
    writer.log(&cost_text);
    let result = pool.install(|| run.execute(&mut [&mut writer, &mut console]));
    let last = writer.last_checkpoint.clone();
    match result {
        Ok(outcome) if outcome.stopped == StopReason::Completed => Ok(()),
        Ok(outcome) => {
            let path = last.map_or("(none)".to_string(), |p| p.display().to_string());
            Err(Failure {
                message: format!(
                    "{} at step {} (rotation {:.6}); checkpoint {path}; continue with `drum resume {path}`",
                    if outcome.stopped == StopReason::Interrupted {
                        "interrupted by a signal"
                    } else {
                        "stopped at the deadline"
                    },
                    outcome.step,
                    outcome.rotation
                ),
                code: EXIT_INTERRUPTED,
            })
        }
        Err(e) => {
            let mut f = Failure::from(e);
            f.message = match last {
                Some(p) => format!("{}; last good checkpoint: {}", f.message, p.display()),
                None => format!(
                    "{}; no checkpoint was written (use --checkpoint-every)",
                    f.message
                ),
            };
            Err(f)
        }
    }
}

pub fn run(args: RunArgs) -> Result<(), Failure> {
    let mut config = args.source.load("paper")?;
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(r) = args.rotations {
        config.run.rotations = r;
    }
    let checkpoint_every = args.output.cadence()?;
    let pool = thread_pool(args.output.threads)?;
    let name = config.name.clone();
    let plan = Plan {
        checkpoint_every,
        interrupt: Some(interrupt_flag()?),
        ..Plan::pour(config)
    };
    let run = pool.install(|| Run::prepare(plan))?;
    let dir = args
        .output
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(&name));
    let header = format!(
        "drum {} run `{name}` -> {} ({} threads)",
        env!("CARGO_PKG_VERSION"),
        dir.display(),
        pool.current_num_threads()
    );
    execute_into(
        run,
        &dir,
        (args.output.force, args.output.yes),
        &pool,
        header,
    )
}
