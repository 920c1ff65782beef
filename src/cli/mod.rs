//! Command line: parse and dispatch, one module per subcommand.

pub mod analyze;
pub mod bench;
pub mod config_cmd;
pub mod inspect;
pub mod pair;
pub mod resume;
pub mod run;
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
}

/// Where a configuration comes from: a file, a preset, or the `paper` preset.
#[derive(clap::Args, Clone, Debug)]
pub struct ConfigSource {
    /// TOML configuration file.
    pub config: Option<PathBuf>,
    /// Built-in preset (paper, quick, bench-liggghts).
    #[arg(long)]
    pub preset: Option<String>,
}

impl ConfigSource {
    pub fn load(&self, default_preset: &str) -> Result<Config, ConfigError> {
        match (&self.config, &self.preset) {
            (Some(_), Some(_)) => Err(ConfigError::new(
                "--preset",
                "give either a CONFIG file or --preset, not both",
            )),
            (Some(path), None) => config::load_file(path),
            (None, Some(name)) => config::preset(name),
            (None, None) => config::preset(default_preset),
        }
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

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => run::run(args),
        Command::Config(args) => config_cmd::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Analyze(args) => analyze::run(args),
        Command::Resume(args) => resume::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::Validate(args) => validate::run(args),
        Command::Pair(args) => pair::run(args),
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
