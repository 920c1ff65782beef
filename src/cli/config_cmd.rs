//! `drum config`: the resolved configuration, derived values included.

use super::{ConfigSource, Failure};
use crate::config::{resolve, Config, Params};

#[derive(clap::Args)]
pub struct ConfigArgs {
    #[command(flatten)]
    pub source: ConfigSource,
}

#[derive(serde::Serialize)]
struct Derived<'a> {
    derived: &'a Params,
    /// What the integrator can hold at this dt (`physics::stability`).
    stability: crate::physics::stability::StabilityReport,
}

/// The configuration as TOML followed by a `[derived]` table of every value
/// computed from it (SI units).
pub fn render_resolved(config: &Config, params: &Params) -> Result<String, Failure> {
    let input = toml::to_string(config)
        .map_err(|e| Failure::runtime(format!("cannot render config: {e}")))?;
    let derived = toml::to_string(&Derived {
        derived: params,
        stability: crate::physics::stability::report(params),
    })
    .map_err(|e| Failure::runtime(format!("cannot render derived values: {e}")))?;
    Ok(format!(
        "{input}\n# ---- derived values (SI), recomputed from the keys above; not read back ----\n{derived}"
    ))
}

pub fn run(args: ConfigArgs) -> Result<(), Failure> {
    let config = args.source.load("paper")?;
    let params = resolve(&config)?;
    print!("{}", render_resolved(&config, &params)?);
    Ok(())
}
