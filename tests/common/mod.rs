//! Helpers shared by the integration tests.

use std::cell::{Cell, RefCell};
use std::path::{Path, PathBuf};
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

/// A fresh, empty scratch directory for one test, removed when the guard is
/// dropped, unless the test is failing: then it is kept for inspection and
/// its path printed. It dereferences to its [`Path`].
#[allow(dead_code)]
pub struct Scratch {
    path: PathBuf,
}

#[allow(dead_code)]
impl Scratch {
    /// `<temp>/drum-<prefix>-<pid>-<name>`, emptied first.
    pub fn new(prefix: &str, name: &str) -> Scratch {
        install_failure_hook();
        let path =
            std::env::temp_dir().join(format!("drum-{prefix}-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path).unwrap();
        Scratch { path }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.path
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        // `panicking()` covers a guard dropped while the test unwinds; the
        // flag covers the guards `scratch` keeps until the test's thread
        // ends, after the harness has caught the panic.
        let failed = std::thread::panicking() || FAILED.try_with(Cell::get).unwrap_or(true);
        if failed {
            eprintln!(
                "scratch directory kept (the test failed): {}",
                self.path.display()
            );
        } else {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

thread_local! {
    /// Whether a panic started on this thread (each test runs on its own thread).
    static FAILED: Cell<bool> = const { Cell::new(false) };
    /// The directories handed out by [`scratch`] on this thread, removed
    /// (or kept, on failure) when the thread ends.
    static HANDED_OUT: RefCell<Vec<Scratch>> = const { RefCell::new(Vec::new()) };
}

/// A panic hook that marks the panicking thread as failed, then reports the
/// panic as before.
fn install_failure_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let _ = FAILED.try_with(|f| f.set(true));
            previous(info);
        }));
    });
}

#[allow(dead_code)]
/// A fresh, empty scratch directory for one test, as a plain path: it is
/// removed when the test's thread ends if the test passed, and kept (its
/// path printed) if it failed. [`Scratch::new`] gives the same as a guard.
pub fn scratch(prefix: &str, name: &str) -> PathBuf {
    let dir = Scratch::new(prefix, name);
    let path = dir.path.clone();
    HANDED_OUT.with(|h| h.borrow_mut().push(dir));
    path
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

/// `sim`'s state continued `steps` steps with pass 3's near lists made every
/// step (near skin 0), at the default near skin and at one as wide as the
/// Verlet skin: each run's `state_blake3` and how often its lists were made.
#[allow(dead_code)]
pub fn continued_at_three_near_skins(
    sim: &drum::scenario::run::Simulation,
    steps: u64,
) -> Vec<(String, u64)> {
    let skin = sim.params().skin;
    [0.0, drum::physics::step::NEAR_SKIN_PER_SKIN, 1.0]
        .iter()
        .map(|&near_per_skin| {
            let mut other = drum::scenario::run::Simulation::from_state(
                sim.params().clone(),
                sim.state.clone(),
                sim.seed,
            );
            other.engine.near_skin = near_per_skin * skin;
            other.run_steps(steps).unwrap();
            (
                drum::model::hash::state_blake3(&other.state),
                other.engine.near_lists_made(),
            )
        })
        .collect()
}

/// Two simulations from `state` on a pool of `threads`, each advanced by
/// `advance(sim, second)` (`second` false for the first, true for the
/// second): (first, second).
#[allow(dead_code)]
pub fn two_runs(
    params: &drum::config::Params,
    state: &drum::model::State,
    seed: u64,
    threads: usize,
    advance: impl Fn(&mut drum::scenario::run::Simulation, bool) + Sync,
) -> (
    drum::scenario::run::Simulation,
    drum::scenario::run::Simulation,
) {
    use drum::scenario::run::Simulation;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut first = Simulation::from_state(params.clone(), state.clone(), seed);
        let mut second = Simulation::from_state(params.clone(), state.clone(), seed);
        advance(&mut first, false);
        advance(&mut second, true);
        (first, second)
    })
}

/// For [`two_runs`]: `steps` steps by one `Simulation::run_steps` (each
/// step's pass 6 fused into the next step's pass 1) for the first, by one
/// `run_steps(1)` per step (every step done alone) for the second.
#[allow(dead_code)]
pub fn fused_then_single(steps: u64) -> impl Fn(&mut drum::scenario::run::Simulation, bool) + Sync {
    move |sim, single| {
        if single {
            for _ in 0..steps {
                sim.run_steps(1).unwrap();
            }
        } else {
            sim.run_steps(steps).unwrap();
        }
    }
}

/// For [`two_runs`]: `steps` steps without the cache hints of pass 3 for
/// the first (a small drum is below `Engine::prefetch_min_particles`), with
/// them at any size for the second.
#[allow(dead_code)]
pub fn without_then_with_prefetch(
    steps: u64,
) -> impl Fn(&mut drum::scenario::run::Simulation, bool) + Sync {
    move |sim, with| {
        assert!(sim.state.particles.len() < drum::physics::prefetch::MIN_PARTICLES);
        if with {
            sim.engine.prefetch_min_particles = 0;
        }
        sim.run_steps(steps).unwrap();
    }
}
