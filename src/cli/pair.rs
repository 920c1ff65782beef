//! `drum pair CASE.toml --out FILE.csv`: the two-particle runner on its own.
//! Reads the `[pair]` table of a case file (or of any TOML file) and writes
//! the time series t, gap, relative normal velocity and the normal force
//! split into contact, capillary and lubrication parts.

use super::{thread_pool, Failure};
use crate::config::ConfigError;
use crate::scenario::pair::{PairRun, PairSpec, CSV_HEADER};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct PairArgs {
    /// TOML file with a [pair] table (a validation case file, for instance).
    pub case: PathBuf,
    /// Output CSV (schema: schemas/pair.md).
    #[arg(long)]
    pub out: PathBuf,
    /// Overwrite an existing output file.
    #[arg(long)]
    pub force: bool,
}

pub fn run(args: PairArgs) -> Result<(), Failure> {
    let text = std::fs::read_to_string(&args.case)
        .map_err(|e| Failure::runtime(format!("cannot read {}: {e}", args.case.display())))?;
    let table: toml::Table = toml::from_str(&text).map_err(|e| {
        ConfigError::new(
            "",
            format!("{}: {}", args.case.display(), e.to_string().trim_end()),
        )
    })?;
    let pair = table.get("pair").cloned().ok_or_else(|| {
        ConfigError::new(
            "pair",
            format!("{} has no [pair] table", args.case.display()),
        )
    })?;
    let spec: PairSpec = pair
        .try_into()
        .map_err(|e: toml::de::Error| ConfigError::new("pair", e.to_string().trim_end()))?;
    if args.out.exists() && !args.force {
        return Err(Failure::runtime(format!(
            "{} exists; pass --force to overwrite it",
            args.out.display()
        )));
    }
    let run = PairRun::new(spec)?;
    let rows = thread_pool(Some(1))?
        .install(|| run.run())
        .map_err(Failure::runtime)?;
    let mut csv = format!(
        "# drum pair {} (drum {})\n# schema: schemas/pair.md, version 1\n{CSV_HEADER}\n",
        args.case.display(),
        env!("CARGO_PKG_VERSION")
    );
    for r in &rows {
        csv.push_str(&r.csv());
        csv.push('\n');
    }
    crate::io::write_atomic(&args.out, csv.as_bytes())
        .map_err(|e| Failure::runtime(format!("cannot write {}: {e}", args.out.display())))?;
    println!("{} rows -> {}", rows.len(), args.out.display());
    Ok(())
}
