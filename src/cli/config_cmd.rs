//! `drum config`: the resolved configuration, derived values included.

use super::{ConfigSource, Failure};
use crate::config::{resolve, Config, Params};

#[derive(clap::Args)]
pub struct ConfigArgs {
    #[command(flatten)]
    pub source: ConfigSource,
}

/// The configuration as TOML followed by every derived value (`io::run_writer`).
pub fn render_resolved(config: &Config, params: &Params) -> Result<String, Failure> {
    crate::io::run_writer::render_resolved(config, params).map_err(Failure::runtime)
}

pub fn run(args: ConfigArgs) -> Result<(), Failure> {
    let config = args.source.load("paper")?;
    let params = resolve(&config)?;
    print!("{}", render_resolved(&config, &params)?);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let cost = crate::simulation::Cost::of(&params, None, params.rotations);
    let (text, too_long) = super::cost_report(&cost, threads);
    for line in text.lines() {
        println!("# {line} [{threads} threads]");
    }
    if too_long {
        println!(
            "# over {} h: `drum run` asks for --yes",
            super::COST_LIMIT_HOURS
        );
    }
    Ok(())
}
