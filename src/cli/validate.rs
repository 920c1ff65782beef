//! `drum validate`: run the validation cases and print one table.

use super::{thread_pool, Failure};
use crate::validation::{self, report::Report};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct ValidateArgs {
    /// Only the cases that take seconds (those with `quick = true`).
    #[arg(long)]
    pub quick: bool,
    /// Run this one case file.
    #[arg(long)]
    pub case: Option<PathBuf>,
    /// Write the table to <REPORT>.json and <REPORT>.md.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Repository root holding validation/ (cases, references).
    #[arg(long, default_value = ".")]
    pub root: PathBuf,
    /// Scratch directory for runs that write files (default: a temporary directory).
    #[arg(long)]
    pub work: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

pub fn run(args: ValidateArgs) -> Result<(), Failure> {
    let pool = thread_pool(args.threads)?;
    if let Some(c) = &args.case {
        if !c.is_file() {
            return Err(Failure {
                message: format!("`--case`: {} is not a file", c.display()),
                code: 2,
            });
        }
    }
    let cases =
        validation::select(&args.root, args.case.as_deref(), args.quick).map_err(|e| Failure {
            message: e,
            code: 2,
        })?;
    if cases.is_empty() {
        return Err(Failure::runtime(format!(
            "no case found under {}",
            args.root.join("validation/cases").display()
        )));
    }
    let work = args.work.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("drum-validate-{}", std::process::id()))
    });
    let clock = std::time::Instant::now();
    let outcomes = pool.install(|| {
        cases
            .iter()
            .map(|path| {
                let o = validation::run_case(path, &args.root, &work);
                eprintln!(
                    "{} {} ({:.1} s)",
                    if o.pass() { "pass" } else { "FAIL" },
                    o.case,
                    o.seconds
                );
                o
            })
            .collect::<Vec<_>>()
    });
    if args.work.is_none() {
        let _ = std::fs::remove_dir_all(&work);
    }
    let report = Report::new(
        outcomes,
        args.quick,
        clock.elapsed().as_secs_f64(),
        pool.current_num_threads(),
        &args.root,
    );
    print!("{}", report.text());
    if let Some(path) = &args.report {
        report.write(path).map_err(Failure::runtime)?;
    }
    if report.all_pass() {
        Ok(())
    } else {
        Err(Failure::runtime(format!(
            "{} validation case(s) failed",
            report.failed
        )))
    }
}
