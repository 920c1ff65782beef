//! Whole-drum tests: determinism across thread counts, the paper's stiff values.

mod common;

use drum::config::{self, resolve};
use drum::model::hash::state_blake3;
use drum::scenario::run::Simulation;

fn run_drum(preset: &str, count: u64, rotations: f64, threads: usize) -> (String, Vec<String>) {
    let mut c = config::preset(preset).unwrap();
    c.particles.count = count;
    let params = resolve(&c).unwrap();
    let (sim, rows) = common::pour_and_rotate(params, c.seed, threads, rotations);
    (
        state_blake3(&sim.state),
        rows.into_iter().map(|r| r.state_blake3).collect(),
    )
}

#[test]
fn same_state_blake3_on_one_and_two_threads() {
    let (one, rows_one) = run_drum("quick", 400, 0.3, 1);
    let (two, rows_two) = run_drum("quick", 400, 0.3, 2);
    assert_eq!(one, two);
    assert_eq!(rows_one, rows_two);
    // And from run to run.
    let (again, _) = run_drum("quick", 400, 0.3, 2);
    assert_eq!(one, again);
}

#[test]
fn different_seeds_give_different_states() {
    let mut c = config::preset("quick").unwrap();
    c.particles.count = 200;
    c.wetting = None;
    let params = resolve(&c).unwrap();
    let a = Simulation::new(params.clone(), 1).unwrap();
    let b = Simulation::new(params, 2).unwrap();
    assert_ne!(state_blake3(&a.state), state_blake3(&b.state));
}

/// Table 1 at d_min = 10 um, dt = 1e-7 s (gamma_n dt / m_eff = 5.5): a bed of
/// 500 particles pours, settles and flows without tripping the health checks.
#[test]
fn paper_values_pour_settle_and_flow() {
    let mut c = config::preset("paper").unwrap();
    c.particles.count = 500;
    let params = resolve(&c).unwrap();
    assert!(drum::physics::stability::report(&params).damping_guard);
    let mut sim = Simulation::new(params, c.seed).unwrap();
    let settle = sim.settle(|_| {}).expect("settles");
    assert!(
        settle.coordination > 2.0,
        "a settled bed has contacts: z = {}",
        settle.coordination
    );
    sim.spin_up();
    sim.rotate(0.25, |_, _| Ok(()), |_| {}, |_| {})
        .expect("flows without blow-up");
}

/// The quick preset with 300 particles, settled, spun up and turned 2000
/// steps, and its configuration.
fn flowing_quick_drum() -> (config::Config, Simulation) {
    let mut c = config::preset("quick").unwrap();
    c.particles.count = 300;
    let mut sim = Simulation::new(resolve(&c).unwrap(), c.seed).unwrap();
    sim.settle(|_| {}).unwrap();
    sim.spin_up();
    sim.run_steps(2000).unwrap();
    (c, sim)
}

/// The neighbour list and the storage order are caches: rebuilding them at
/// arbitrary steps (as a resumed run does on its first step) leaves every bit
/// of the state as it is.
#[test]
fn neighbour_rebuilds_at_arbitrary_steps_do_not_change_the_state() {
    let (_, mut sim) = flowing_quick_drum();
    let mut other = Simulation::from_state(sim.params().clone(), sim.state.clone(), sim.seed);
    other.engine = sim.engine.clone();
    for k in 0..3000u64 {
        if k % 397 == 0 {
            other.engine.invalidate_neighbours();
        }
        other.engine.step(&mut other.state);
        sim.engine.step(&mut sim.state);
    }
    assert!(other.engine.neighbours.builds > sim.engine.neighbours.builds);
    assert_eq!(state_blake3(&sim.state), state_blake3(&other.state));
}

/// `Simulation::run_steps` leaves each step's pass 6 (gather and second
/// half kick) to the next step's pass 1, fused chunk by chunk
/// (`Engine::step_leaving_gather`): the same state, bit for bit, as steps
/// done one at a time, across neighbour rebuilds, on 1 and 2 threads.
#[test]
fn fused_passes_give_the_bits_of_single_steps() {
    let (_, sim) = flowing_quick_drum();
    for threads in [1, 2] {
        let (fused, single) = common::two_runs(
            sim.params(),
            &sim.state,
            sim.seed,
            threads,
            common::fused_then_single(1700),
        );
        assert!(
            fused.engine.neighbours.builds > 2,
            "the steps cross rebuilds"
        );
        assert!(
            fused.totals.times.gather_kick_drift > 0.0,
            "the passes were fused"
        );
        assert_eq!(single.totals.times.gather_kick_drift, 0.0);
        assert!(
            !fused.engine.gather_pending(),
            "run_steps ends with the step done"
        );
        assert_eq!(state_blake3(&fused.state), state_blake3(&single.state));
    }
}

/// Pass 3's cache hints (`physics::prefetch`, on from 30,000 particles)
/// read no value: a small drum with them forced on ends in the bits of the
/// same steps without them, across rebuilds, on 1 and 2 threads.
#[test]
fn cache_hints_do_not_change_the_state() {
    let (_, sim) = flowing_quick_drum();
    for threads in [1, 2] {
        let (without, with) = common::two_runs(
            sim.params(),
            &sim.state,
            sim.seed,
            threads,
            common::without_then_with_prefetch(1700),
        );
        assert!(
            with.engine.neighbours.builds > 2,
            "the steps cross rebuilds"
        );
        assert_eq!(state_blake3(&without.state), state_blake3(&with.state));
    }
}

/// The Verlet skin sizes a cache too: the same state continued with another
/// skin (as `drum bench --skin-per-d-min` does) rebuilds at other steps and
/// keeps other candidate pairs, and ends in the same bits.
#[test]
fn another_verlet_skin_does_not_change_the_state() {
    let (mut c, mut sim) = flowing_quick_drum();
    c.run.skin_per_d_min = 0.1;
    let mut other = Simulation::from_state(resolve(&c).unwrap(), sim.state.clone(), sim.seed);
    let before = sim.engine.neighbours.builds;
    sim.run_steps(3000).unwrap();
    other.run_steps(3000).unwrap();
    assert!(
        other.engine.neighbours.builds > sim.engine.neighbours.builds - before,
        "the thinner skin rebuilds more often"
    );
    assert_eq!(state_blake3(&sim.state), state_blake3(&other.state));
}

/// Pass 3's near lists are a cache as well (`NearPairs`): the same state
/// continued with them made every step (near skin 0), at the default, and
/// with a near skin as wide as the Verlet skin ends in the same bits.
#[test]
fn another_near_skin_does_not_change_the_state() {
    let (_, sim) = flowing_quick_drum();
    let skin = sim.params().skin;
    let runs = common::continued_at_three_near_skins(&sim, 3000);
    assert_eq!(runs[0].0, runs[1].0);
    assert_eq!(runs[0].0, runs[2].0);
    // Made every step at 0, and the wider the skin the more rarely.
    assert!(runs[0].1 >= 3000, "{runs:?}");
    assert!(
        runs[1].1 < runs[0].1 / 2 && runs[2].1 < runs[1].1,
        "{runs:?}"
    );
    // Changed on a running engine whose lists were made with another skin.
    let mut changed = Simulation::from_state(sim.params().clone(), sim.state.clone(), sim.seed);
    changed.run_steps(1500).unwrap();
    changed.engine.near_skin = skin;
    changed.run_steps(1500).unwrap();
    assert_eq!(state_blake3(&changed.state), runs[0].0);
}

/// At 3000 particles every per-particle pass is cut into many chunks and the
/// pair passes into many tasks: the same wet drum (wetted at 0.4 rotations, to 0.9)
/// on 1, 2 and 3 threads gives the same summary rows (every rotation's hash)
/// and the same state at every checkpoint, before and after wetting.
#[test]
fn three_thousand_particles_on_one_two_and_three_threads_agree_at_every_checkpoint() {
    use drum::simulation::{CheckpointEvery, Plan, Recorder, Run};
    let mut c = config::preset("quick").unwrap();
    c.particles.count = 3000;
    c.run.rotations = 0.9;
    c.run.frames_per_rotation = 0;
    c.wetting.as_mut().unwrap().after_rotations = 0.4;
    let runs: Vec<(Vec<String>, Recorder)> = [1, 2, 3]
        .iter()
        .map(|&t| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap();
            let plan = Plan {
                checkpoint_every: Some(CheckpointEvery::Steps(15_000)),
                ..Plan::pour(c.clone())
            };
            let mut rec = Recorder::default();
            let out = pool.install(|| {
                Run::prepare(plan)
                    .unwrap()
                    .execute(&mut [&mut rec])
                    .unwrap()
            });
            let hashes = rec
                .checkpoints
                .iter()
                .map(|k| k.state_blake3.clone())
                .collect();
            assert_eq!(out.tables.rows, rec.rows);
            (hashes, rec)
        })
        .collect();
    let (first, rec) = &runs[0];
    assert!(
        first.len() >= 4,
        "only {} checkpoints compared",
        first.len()
    );
    assert!(rec.checkpoints.iter().any(|k| k.snapshot.wetting.is_none()));
    assert!(rec.checkpoints.iter().any(|k| k.snapshot.wetting.is_some()));
    for (hashes, other) in &runs[1..] {
        assert_eq!(hashes, first);
        assert_eq!(other.rows, rec.rows);
    }
}

/// A Hertz-Mindlin drum keeps its particles in: that law has no bound on its
/// stability share, so every particle's exact sum is computed, with each
/// facet contact's share at its overlap. (Before, a particle touching no
/// facet got 0 x inf = NaN in the a-priori test and one touching a facet an
/// infinite sum, whose guard scale 0 switched its contacts off: the first
/// falling particle went through the wall, at step 7236 of this drum.)
#[test]
fn a_hertz_mindlin_drum_fills_settles_and_turns() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("validation/configs/hertz_mindlin_1mm.toml");
    let mut c = config::parse(&std::fs::read_to_string(path).unwrap(), "hertz").unwrap();
    c.particles.count = 300;
    c.time.dt = Some(5e-6);
    let mut sim = Simulation::new(resolve(&c).unwrap(), c.seed).unwrap();
    sim.settle(|_| {}).unwrap();
    sim.spin_up();
    sim.run_steps(5000).unwrap();
    sim.check_health().unwrap();
}
