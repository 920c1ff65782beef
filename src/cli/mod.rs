//! Command line: parse and dispatch, one module per subcommand.

pub mod analyze;
pub mod bench;
pub mod config_cmd;
pub mod inspect;
pub mod pair;
pub mod render;
pub mod resume;
pub mod run;
pub mod sweep;
pub mod validate;

use crate::config::{self, Config, ConfigError};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "drum",
    version,
    about = "Deterministic DEM of wet granulation in rotating drums (Vo et al. 2019)"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Fill, settle and rotate a drum; writes runs/<name>/.
    Run(run::RunArgs),
    /// Print a fully resolved configuration, every derived value included.
    Config(config_cmd::ConfigArgs),
    /// Time the established drum flow; ends with `particle_steps_per_s=<value>`.
    Bench(bench::BenchArgs),
    /// Fit eqs. (16)-(18) to a run's granule series; writes fit.json and PNG plots.
    Analyze(analyze::AnalyzeArgs),
    /// Continue a run from a checkpoint, bit for bit.
    Resume(resume::ResumeArgs),
    /// Describe an HDF5 file written by drum; --verify rechecks a checkpoint's hash.
    Inspect(inspect::InspectArgs),
    /// Run the validation cases of validation/cases and print one table.
    Validate(validate::ValidateArgs),
    /// Drive or release two spheres and write force and gap time series.
    Pair(pair::PairArgs),
    /// Parameter studies: plan, run (local pool), submit (Slurm), status, collect.
    Sweep(sweep::SweepArgs),
    /// Draw a run's cross-section (particles to scale, dry / free wet / granule) as PNG and GIF.
    Render(render::RenderArgs),
}

/// Where a configuration comes from: a file, a preset, or the `paper` preset.
#[derive(clap::Args, Clone, Debug)]
pub struct ConfigSource {
    /// TOML configuration file (with neither this nor --preset: the `paper` preset).
    pub config: Option<PathBuf>,
    /// Built-in preset, compiled in from runs/<NAME>.toml (paper, paper-protocol,
    /// quick, bench-liggghts); `drum config --preset NAME > my.toml` starts your own.
    #[arg(long)]
    pub preset: Option<String>,
    /// Override one key, `section.key=value` (a TOML value; bare words are
    /// strings), repeatable; recorded in the run's config.toml.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl ConfigSource {
    pub fn load(&self, default_preset: &str) -> Result<Config, ConfigError> {
        let base = match (&self.config, &self.preset) {
            (Some(_), Some(_)) => {
                return Err(ConfigError::new(
                    "--preset",
                    "give either a CONFIG file or --preset, not both",
                ))
            }
            (Some(path), None) => {
                if self.set.is_empty() {
                    return config::load_file(path);
                }
                path.to_string_lossy().into_owned()
            }
            (None, Some(name)) => name.clone(),
            (None, None) => default_preset.to_string(),
        };
        if self.set.is_empty() {
            return config::preset(&base);
        }
        let mut overrides = toml::Table::new();
        for item in &self.set {
            let (key, value) = item.split_once('=').ok_or_else(|| {
                ConfigError::new(
                    "--set",
                    format!("value {item:?} is not KEY=VALUE (e.g. --set particles.count=2000)"),
                )
            })?;
            let (key, value) = (key.trim(), value.trim());
            let parsed = toml::from_str::<toml::Table>(&format!("v = {value}"))
                .ok()
                .and_then(|mut t| t.remove("v"))
                .unwrap_or_else(|| toml::Value::String(value.to_string()));
            overrides.insert(key.to_string(), parsed);
        }
        config::load_with_overrides(&base, &overrides)
    }
}

/// Error of a subcommand: printed as one line, with an exit code.
pub struct Failure {
    pub message: String,
    pub code: u8,
}

impl From<ConfigError> for Failure {
    fn from(e: ConfigError) -> Self {
        Failure {
            message: e.to_string(),
            code: 2,
        }
    }
}

impl Failure {
    pub fn runtime(message: impl Into<String>) -> Self {
        Failure {
            message: message.into(),
            code: 1,
        }
    }
}

/// Where `drum bench` keeps this machine's last measured speed.
pub fn speed_file() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))?;
    Some(base.join("drum").join("speed.toml"))
}

/// Particle-steps per second for `threads` threads and where the figure
/// comes from: the last `drum bench` on this machine, else the README's
/// measurement (2026-12-14, 2-core machine).
pub fn measured_speed(threads: usize) -> (f64, String) {
    if let Some(path) = speed_file() {
        if let Ok(text) = std::fs::read_to_string(&path) {
            if let Ok(t) = text.parse::<toml::Table>() {
                let key = format!("threads_{threads}");
                if let Some(v) = t.get(&key).and_then(|v| v.as_float()) {
                    return (
                        v,
                        format!("the last `drum bench` on this machine ({})", path.display()),
                    );
                }
            }
        }
    }
    let v = if threads >= 2 { 1.55e7 } else { 8.6e6 };
    (
        v,
        "the README's measurement on a 2-core machine (run `drum bench` to measure this one)"
            .into(),
    )
}

/// Longest estimated run started without `--yes` [h].
pub const COST_LIMIT_HOURS: f64 = 24.0;

/// The cost line printed before a run, and whether it needs `--yes`.
pub fn cost_report(cost: &crate::simulation::Cost, threads: usize) -> (String, bool) {
    let (speed, source) = measured_speed(threads);
    let hours = cost.particle_steps / speed / 3600.0;
    let mut text = format!(
        "cost: {:.3e} steps ({:.0} per rotation{}{}), {:.3e} particle-steps; about {} at {speed:.3e} particle-steps/s ({source})",
        cost.settle_steps + cost.rotation_steps,
        cost.steps_per_rotation,
        match cost.wet_steps_per_rotation {
            Some(w) => format!(", {w:.0} per wet rotation"),
            None => String::new(),
        },
        if cost.settle_steps > 0.0 {
            format!(", settling at least {:.3e}", cost.settle_steps)
        } else {
            String::new()
        },
        cost.particle_steps,
        if hours < 1.0 {
            format!("{:.0} min", hours * 60.0)
        } else {
            format!("{hours:.1} h")
        }
    );
    if cost.steps_per_collision < 10.0 {
        text.push_str(&format!(
            "\nnote: t_c/dt = {:.2}: fewer than 10 steps resolve a collision of the smallest pair; explicit contacts are then stiff and the stability guard scales them (summary.csv reports guard_scaled_fraction)",
            cost.steps_per_collision
        ));
    }
    (text, hours > COST_LIMIT_HOURS)
}

pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, Failure> {
    let n = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if n == 0 || n > 1024 {
        return Err(Failure {
            message: format!("`--threads`: value {n} is out of the allowed range [1, 1024]"),
            code: 2,
        });
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| Failure::runtime(format!("cannot start {n} threads: {e}")))
}

/// Prints clap's help and version as they are, and its errors as one line
/// without tips that do not apply (clap suggests `-- --flag` for any
/// unknown flag).
fn parse_error(e: clap::Error) -> ExitCode {
    use clap::error::{ContextKind, ContextValue, ErrorKind};
    match e.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        ErrorKind::UnknownArgument => {
            let arg = match e.get(ContextKind::InvalidArg) {
                Some(ContextValue::String(a)) => a.clone(),
                _ => "?".into(),
            };
            let hint = match e.get(ContextKind::SuggestedArg) {
                Some(ContextValue::String(s)) => format!(" (did you mean `{s}`?)"),
                _ => String::new(),
            };
            eprintln!(
                "drum: unknown option `{arg}`{hint}; `drum help <command>` lists the options"
            );
        }
        _ => {
            let text = e.render().to_string();
            let first = text
                .lines()
                .find(|l| !l.trim().is_empty())
                .unwrap_or("invalid arguments")
                .trim_start_matches("error: ");
            eprintln!("drum: {first}; `drum help <command>` lists the options");
        }
    }
    ExitCode::from(2)
}

pub fn main() -> ExitCode {
    // `drum config | head` closes the pipe early: end quietly, as Unix tools
    // do, instead of Rust's default of a "failed printing to stdout" panic.
    // SAFETY: resetting one signal's disposition before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return parse_error(e),
    };
    let result = match cli.command {
        Command::Run(args) => run::run(args),
        Command::Config(args) => config_cmd::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Analyze(args) => analyze::run(args),
        Command::Resume(args) => resume::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::Validate(args) => validate::run(args),
        Command::Pair(args) => pair::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Render(args) => render::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            // One line, whatever the message carries (HDF5 errors span lines).
            let line: Vec<&str> = f.message.split_whitespace().collect();
            eprintln!("drum: {}", line.join(" "));
            ExitCode::from(f.code)
        }
    }
}
