//! Helpers shared by the integration tests.

use std::path::PathBuf;
use std::process::{Command, Output};

#[allow(dead_code)]
/// Runs the `drum` binary with `args`, backtraces on (so that a panic would show).
pub fn drum(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_drum"))
        .args(args)
        .env("RUST_BACKTRACE", "1")
        .output()
        .expect("drum runs")
}

#[allow(dead_code)]
/// A fresh, empty scratch directory for one test.
pub fn scratch(prefix: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("drum-{prefix}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Pours, settles and spins up a drum on `threads` threads, then rotates to
/// `rotations`, returning the simulation and its summary rows.
#[allow(dead_code)]
pub fn pour_and_rotate(
    params: drum::config::Params,
    seed: u64,
    threads: usize,
    rotations: f64,
) -> (
    drum::scenario::run::Simulation,
    Vec<drum::scenario::run::RotationRow>,
) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sim = drum::scenario::run::Simulation::new(params, seed).unwrap();
        sim.settle(|_| {}).unwrap();
        sim.spin_up();
        let mut rows = Vec::new();
        sim.rotate(
            rotations,
            |_, row| {
                rows.push(row.clone());
                Ok(())
            },
            |_| {},
            |_| {},
        )
        .unwrap();
        (sim, rows)
    })
}
