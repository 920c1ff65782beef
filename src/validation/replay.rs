//! Replay: a short drum run with checkpoints, resumed from each checkpoint,
//! and the same run on other thread counts. Every later `state_blake3` in
//! `summary.csv` must match the uninterrupted run's. The runs go through the
//! same code as `drum run` and `drum resume`.

use super::case::ReplaySpec;
use crate::cli::resume::{self, ResumeArgs};
use crate::cli::run::{self, OutputArgs, RunArgs};
use crate::cli::ConfigSource;
use crate::config;
use std::path::{Path, PathBuf};

/// What the replay compared.
#[derive(Debug, Default)]
pub struct ReplayOutcome {
    pub checkpoints: usize,
    /// Summary rows compared between resumed and uninterrupted runs.
    pub resumed_rows: usize,
    pub resumed_mismatches: usize,
    /// Summary rows compared between thread counts.
    pub thread_rows: usize,
    pub thread_mismatches: usize,
}

/// `rotation -> state_blake3` from a run's summary.csv.
fn hashes(run: &Path) -> Result<Vec<(String, String)>, String> {
    let path = run.join("summary.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|c| *c == name)
            .ok_or_else(|| format!("{}: no column {name}", path.display()))
    };
    let (r, h) = (col("rotation")?, col("state_blake3")?);
    Ok(lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[r].to_string(), f[h].to_string())
        })
        .collect())
}

fn fresh_run(config: &Path, out: &Path, threads: usize, every: Option<&str>) -> Result<(), String> {
    run::run(RunArgs {
        source: ConfigSource {
            config: Some(config.to_path_buf()),
            preset: None,
        },
        rotations: None,
        seed: None,
        output: OutputArgs {
            out: Some(out.to_path_buf()),
            threads: Some(threads),
            force: true,
            checkpoint_every: every.map(str::to_string),
        },
    })
    .map_err(|f| f.message)
}

pub fn run(spec: &ReplaySpec, work: &Path) -> Result<ReplayOutcome, String> {
    let threads = match spec.threads.as_slice() {
        [] => return Err("replay.threads: give at least one thread count".into()),
        t => t,
    };
    let config = config::load_with_overrides(&spec.preset, &spec.set).map_err(|e| e.to_string())?;
    std::fs::create_dir_all(work).map_err(|e| format!("{}: {e}", work.display()))?;
    let config_path = work.join("replay.toml");
    let text = toml::to_string(&config).map_err(|e| e.to_string())?;
    crate::io::write_atomic(&config_path, text.as_bytes()).map_err(|e| e.to_string())?;

    let reference = work.join(format!("threads-{}", threads[0]));
    fresh_run(
        &config_path,
        &reference,
        threads[0],
        Some(&spec.checkpoint_every),
    )?;
    let truth = hashes(&reference)?;
    let mut outcome = ReplayOutcome::default();
    for &t in &threads[1..] {
        let other = work.join(format!("threads-{t}"));
        fresh_run(&config_path, &other, t, None)?;
        let theirs = hashes(&other)?;
        outcome.thread_rows += truth.len().min(theirs.len());
        outcome.thread_mismatches += truth.iter().zip(&theirs).filter(|(a, b)| a != b).count()
            + truth.len().abs_diff(theirs.len());
    }
    let mut checkpoints: Vec<PathBuf> = std::fs::read_dir(reference.join("checkpoints"))
        .map_err(|e| format!("no checkpoints written: {e}"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "h5"))
        .collect();
    checkpoints.sort();
    let resume_threads = *threads.last().unwrap_or(&1);
    for ckpt in &checkpoints {
        let out = resume::default_out(ckpt);
        resume::run(ResumeArgs {
            checkpoint: ckpt.clone(),
            rotations: None,
            until_rotation: None,
            output: OutputArgs {
                out: Some(out.clone()),
                threads: Some(resume_threads),
                force: true,
                checkpoint_every: None,
            },
        })
        .map_err(|f| format!("resume from {}: {}", ckpt.display(), f.message))?;
        let resumed = hashes(&out)?;
        outcome.checkpoints += 1;
        outcome.resumed_rows += resumed.len();
        outcome.resumed_mismatches += resumed.iter().filter(|row| !truth.contains(row)).count()
            + truth.len().abs_diff(resumed.len());
    }
    Ok(outcome)
}
