//! Replay: a short drum run with checkpoints, resumed from each checkpoint,
//! and the same run on other thread counts. Every later `state_blake3` must
//! match the uninterrupted run's. The runs go through the run API with the
//! run-directory writer, as `drum run` and `drum resume` do, and the resumes
//! start from the checkpoint files that writer wrote.

use super::case::ReplaySpec;
use crate::config;
use crate::io::checkpoint;
use crate::io::run_dir;
use crate::io::run_writer::RunDirWriter;
use crate::simulation::{CheckpointEvery, Plan, Run, RunOutcome};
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

/// `(step, state_blake3)` of every summary row.
fn hashes(outcome: &RunOutcome) -> Vec<(u64, String)> {
    outcome
        .tables
        .rows
        .iter()
        .map(|r| (r.step, r.state_blake3.clone()))
        .collect()
}

/// Runs `plan` on `threads` into `out` (replacing it).
fn run_into(plan: Plan, out: &Path, threads: usize) -> Result<RunOutcome, String> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    pool.install(|| {
        let run = Run::prepare(plan).map_err(|e| e.to_string())?;
        let mut writer = RunDirWriter::create(out, true, &run.config, &run.params)?;
        run.execute(&mut [&mut writer]).map_err(|e| e.to_string())
    })
}

pub fn run(spec: &ReplaySpec, work: &Path) -> Result<ReplayOutcome, String> {
    let threads = match spec.threads.as_slice() {
        [] => return Err("replay.threads: give at least one thread count".into()),
        t => t,
    };
    let config = config::load_with_overrides(&spec.preset, &spec.set).map_err(|e| e.to_string())?;
    let every = CheckpointEvery::parse(&spec.checkpoint_every)
        .map_err(|e| format!("replay.checkpoint_every: {e}"))?;
    std::fs::create_dir_all(work).map_err(|e| format!("{}: {e}", work.display()))?;

    let reference = work.join(format!("threads-{}", threads[0]));
    let plan = Plan {
        checkpoint_every: Some(every),
        ..Plan::pour(config.clone())
    };
    let truth = run_into(plan, &reference, threads[0])?;
    let truth = hashes(&truth);
    let mut outcome = ReplayOutcome::default();
    for &t in &threads[1..] {
        let other = work.join(format!("threads-{t}"));
        let theirs = run_into(Plan::pour(config.clone()), &other, t)?;
        let theirs = hashes(&theirs);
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
        let out = run_dir::resumed_out(ckpt);
        let read = checkpoint::read(ckpt)?;
        let resumed = run_into(Plan::resume(read), &out, resume_threads)
            .map_err(|e| format!("resume from {}: {e}", ckpt.display()))?;
        let resumed = hashes(&resumed);
        outcome.checkpoints += 1;
        outcome.resumed_rows += resumed.len();
        outcome.resumed_mismatches += resumed.iter().filter(|row| !truth.contains(row)).count()
            + truth.len().abs_diff(resumed.len());
    }
    Ok(outcome)
}
