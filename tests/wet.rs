//! Wet physics: bridge hysteresis and rupture in a two-particle pull-off, the
//! stiff lubrication at 60 mPa s, the granule bookkeeping, determinism.

mod common;

use drum::config::{self, resolve, Params};
use drum::granule;
use drum::model::hash::state_blake3;
use drum::model::{State, Vec3};
use drum::physics::damping::GuardMode;
use drum::physics::laws::NormalLaw;
use drum::physics::{ContactModel, DampingTreatment, Engine};
use drum::scenario::custom::{facing_pair, refresh_forces};
use drum::scenario::run::Simulation;

fn paper_params(viscosity: f64) -> Params {
    paper_params_with(viscosity, 0.072)
}

fn paper_params_with(viscosity: f64, surface_tension: f64) -> Params {
    let mut c = config::preset("paper").unwrap();
    c.particles.count = 500;
    c.liquid.as_mut().unwrap().viscosity = viscosity;
    c.liquid.as_mut().unwrap().surface_tension = surface_tension;
    resolve(&c).unwrap()
}

/// Two wet smallest-class particles on the x axis, `gap` apart, no gravity.
fn wet_pair(params: Params, gap: f64, speed: f64) -> (Engine, State) {
    let (mut engine, mut state) = facing_pair(params, [0, 0], gap, speed);
    state.particles.wet.iter_mut().for_each(|w| *w = true);
    engine.invalidate_neighbours();
    refresh_forces(&mut engine, &mut state);
    (engine, state)
}

fn bridged(state: &State) -> bool {
    state.contacts.history.iter().any(|h| h.bridge)
}

fn gap_of(state: &State) -> f64 {
    let p = &state.particles;
    (p.position[1] - p.position[0]).norm() - p.radius[0] - p.radius[1]
}

#[test]
fn no_bridge_forms_between_wet_particles_that_do_not_touch() {
    let params = paper_params(1e-3);
    let rupture = ContactModel::new(&params).reach()[0];
    // Start inside the rupture distance, at rest: no contact, so no bridge and no force.
    let (mut engine, mut state) = wet_pair(params, 0.5 * rupture, 0.0);
    for _ in 0..100 {
        engine.step(&mut state);
    }
    assert!(!bridged(&state));
    assert_eq!(state.particles.velocity[0], Vec3::zeros());
}

/// Pull-off: two wet particles pressed into contact are pulled apart at a
/// constant speed (velocities imposed before every step); the bridge holds
/// the force of eq. (4) until the gap exceeds d_rupt and then breaks for good.
#[test]
fn bridge_forms_at_contact_and_ruptures_at_d_rupt() {
    let params = paper_params(0.0);
    let model = ContactModel::new(&params);
    let rupture = model.reach()[0];
    let law = model.wet.as_ref().unwrap()[0].capillary;
    let (mut engine, mut state) = wet_pair(params, -1e-9, 0.0);
    engine.step(&mut state);
    assert!(bridged(&state), "touching wet particles form a bridge");
    let pull = 1e-3;
    let mut last_bridged_gap = f64::NEG_INFINITY;
    let mut checked = 0;
    for _ in 0..200_000 {
        // Imposed motion: the half kick of the step must not change it.
        state.particles.velocity[0] = Vec3::new(-pull, 0.0, 0.0);
        state.particles.velocity[1] = Vec3::new(pull, 0.0, 0.0);
        state.particles.force[0] = Vec3::zeros();
        state.particles.force[1] = Vec3::zeros();
        engine.step(&mut state);
        let gap = gap_of(&state);
        if bridged(&state) {
            last_bridged_gap = gap;
            if gap > 0.0 {
                // The force on particle 1 along +x is the capillary pull, eq. (4).
                let f = state.particles.force[1].x;
                let expected = law.normal(gap).force;
                assert!(
                    (f - expected).abs() <= 1e-9 * expected.abs(),
                    "gap {gap}: {f} vs {expected}"
                );
                checked += 1;
            }
        } else if gap > 0.0 {
            assert_eq!(state.particles.force[1].x, 0.0);
        }
        if gap > 2.0 * rupture {
            break;
        }
    }
    assert!(checked > 10);
    let step_gap = 2.0 * pull * engine.params.dt;
    assert!(
        last_bridged_gap <= rupture && last_bridged_gap > rupture - 2.0 * step_gap,
        "last bridged gap {last_bridged_gap}, d_rupt {rupture}"
    );
    assert!(!bridged(&state));
}

/// Lubrication at 60 mPa s, d_min = 10 um, dt = 1e-7 s: c dt / m_eff ~ 150 at
/// contact. Two wet particles meeting at 1 mm/s (surface tension made
/// negligible, so that no capillary energy enters): the explicit update
/// reverses the approach at ~150 times its speed, the stable one never lets
/// the relative speed grow.
#[test]
fn stiff_lubrication_at_60_mpas_is_stable_where_explicit_diverges() {
    let params = paper_params_with(60e-3, 1e-12);
    assert!(drum::physics::stability::report(&params).lubrication_damping_ratio > 100.0);
    let run = |treatment: DampingTreatment| {
        let (mut engine, mut state) = wet_pair(params.clone(), -1e-10, 5e-4);
        engine.damping_treatment = treatment;
        let mut peak: f64 = 0.0;
        for _ in 0..3000 {
            engine.step(&mut state);
            let v = (state.particles.velocity[0] - state.particles.velocity[1]).norm();
            if !v.is_finite() {
                return f64::INFINITY;
            }
            peak = peak.max(v);
        }
        peak
    };
    let v0 = 1e-3;
    let stable = run(DampingTreatment::Stable);
    assert!(
        stable <= v0 * (1.0 + 1e-9),
        "stable: relative speed grew to {stable}"
    );
    let explicit = run(DampingTreatment::Explicit);
    assert!(
        explicit > 10.0 * v0,
        "explicit lubrication stayed bounded ({explicit})"
    );
}

fn quick_wet(
    count: u64,
    threads: usize,
    rotations: f64,
) -> (Simulation, Vec<drum::scenario::run::RotationRow>) {
    quick_wet_sampled(count, threads, rotations, 0)
}

/// `quick_wet` with granule membership sampled `samples` times per rotation (0: raw).
fn quick_wet_sampled(
    count: u64,
    threads: usize,
    rotations: f64,
    samples: u64,
) -> (Simulation, Vec<drum::scenario::run::RotationRow>) {
    let mut c = config::preset("quick").unwrap();
    c.run.granule_samples_per_rotation = samples;
    c.particles.count = count;
    c.wetting.as_mut().unwrap().after_rotations = 0.2;
    c.wetting.as_mut().unwrap().seed_granule = 40;
    c.wetting.as_mut().unwrap().free_wet = 60;
    let params = resolve(&c).unwrap();
    common::pour_and_rotate(params, c.seed, threads, rotations)
}

#[test]
fn granule_balance_holds_and_events_replay_to_the_summary() {
    let (sim, rows) = quick_wet(500, 2, 1.2);
    let w = sim.state.wetting.expect("wetted");
    let n_g = granule::size(&sim.state);
    assert_eq!(n_g, w.initial_size + w.n_plus - w.n_minus);
    assert!(w.n_plus > 0, "the granule accreted nothing");
    // Replaying the events gives N+, N- and the sizes.
    let mut size = w.initial_size;
    let (mut plus, mut minus) = (0, 0);
    for e in &sim.events {
        match e.kind {
            granule::EventKind::Accretion => {
                size += 1;
                plus += 1
            }
            granule::EventKind::Erosion => {
                size -= 1;
                minus += 1
            }
        }
        assert_eq!(e.granule_size, size);
    }
    assert_eq!((plus, minus, size), (w.n_plus, w.n_minus, n_g));
    for r in &rows {
        assert_eq!(r.granule_size, w.initial_size + r.accretions - r.erosions);
        assert!(r.granule_size + r.free_wet <= 100);
    }
    // Every granule member is wet.
    let p = &sim.state.particles;
    assert!((0..p.len()).all(|i| !p.granule[i] || p.wet[i]));
}

/// Membership rebuilt from the raw event log at an interval
/// (`drum analyze --resample`, `analysis::sampling`) counts what a run that
/// sampled at that interval in flight counted, and the physics is the same.
#[test]
fn resampling_the_raw_events_equals_sampling_in_flight() {
    let (raw, _) = quick_wet_sampled(500, 2, 1.2, 0);
    let w = raw.state.wetting.expect("wetted");
    for samples in [100, 20, 5] {
        let (sampled, _) = quick_wet_sampled(500, 2, 1.2, samples);
        let interval = sampled.params().granule_interval_steps;
        assert!(interval > 1);
        let ws = sampled.state.wetting.expect("wetted");
        // The whole run after wetting as one "rotation": its last sample is the
        // last one the in-flight run took.
        let span = (raw.state.step - w.step) as f64;
        let r = drum::analysis::sampling::resample(&raw.events, w.step, span, interval, 1);
        assert_eq!(
            (r.n_plus[0], r.n_minus[0]),
            (ws.n_plus, ws.n_minus),
            "{samples} samples per rotation ({interval} steps)"
        );
        if samples == 5 {
            assert!(
                ws.n_plus < w.n_plus,
                "sampling every {interval} steps merged no excursion"
            );
        }
    }
}

/// A small wet drum: the quick preset's 300 particles, 40 of the seed
/// granule and 60 free wet ones wetted at 0.2 rotation.
fn small_wet_quick() -> config::Config {
    let mut c = config::preset("quick").unwrap();
    c.particles.count = 300;
    let w = c.wetting.as_mut().unwrap();
    w.after_rotations = 0.2;
    w.seed_granule = 40;
    w.free_wet = 60;
    c
}

/// The fused passes of `Simulation::run_steps` (each step's pass 6 done by
/// the next step's pass 1) in the wet flow, under the `uniform` guard and
/// under the dashpot sweep, whose facet visits pass 6 makes: the bits and
/// the granule events of steps done one at a time, on 1 and 2 threads; and
/// pass 3's cache hints forced on (`physics::prefetch`) the same bits.
#[test]
fn fused_passes_give_the_bits_of_single_steps_in_the_wet_flow() {
    let c = small_wet_quick();
    let (sim, _) = common::pour_and_rotate(resolve(&c).unwrap(), c.seed, 1, 0.3);
    assert!(sim.state.wetting.is_some());
    for guard in [GuardMode::Uniform, GuardMode::DashpotSweep] {
        let mut c = c.clone();
        c.time.guard = guard;
        c.time.wet_guard = None;
        let params = resolve(&c).unwrap();
        for threads in [1, 2] {
            let (fused, single) = common::two_runs(
                &params,
                &sim.state,
                sim.seed,
                threads,
                common::fused_then_single(1200),
            );
            assert!(fused.totals.times.gather_kick_drift > 0.0);
            assert_eq!(
                state_blake3(&fused.state),
                state_blake3(&single.state),
                "{guard:?}, {threads} threads"
            );
            assert_eq!(fused.events, single.events, "{guard:?}, {threads} threads");
            let (without, with) = common::two_runs(
                &params,
                &sim.state,
                sim.seed,
                threads,
                common::without_then_with_prefetch(600),
            );
            assert_eq!(
                state_blake3(&without.state),
                state_blake3(&with.state),
                "cache hints, {guard:?}, {threads} threads"
            );
        }
    }
}

/// The Verlet skin only decides when the neighbour list is rebuilt, and the
/// forces do not depend on that (`physics/neighbours.rs`): runs with three
/// skins rebuild at different steps and end with the same bits.
#[test]
fn the_skin_changes_when_the_list_is_rebuilt_and_no_bit_of_the_state() {
    let run = |skin: f64| {
        let mut c = small_wet_quick();
        c.run.skin_per_d_min = skin;
        let (sim, _) = common::pour_and_rotate(resolve(&c).unwrap(), c.seed, 2, 0.5);
        (state_blake3(&sim.state), sim.engine.neighbours.builds)
    };
    let (a, builds_a) = run(0.1);
    let (b, builds_b) = run(0.25);
    let (c, builds_c) = run(0.6);
    assert!(
        builds_a > builds_b && builds_b > builds_c,
        "{builds_a} {builds_b} {builds_c}"
    );
    assert_eq!(a, b);
    assert_eq!(b, c);
}

/// Pass 3's near lists hold bridged pairs beyond the near skin too: a wet
/// flow continued with the lists made every step (near skin 0), at the
/// default and as wide as the Verlet skin ends in the same bits.
#[test]
fn the_near_skin_changes_no_bit_of_a_wet_flow() {
    let c = small_wet_quick();
    let (sim, _) = common::pour_and_rotate(resolve(&c).unwrap(), c.seed, 1, 0.3);
    let bridged = sim
        .state
        .contacts
        .history
        .iter()
        .filter(|h| h.bridge)
        .count();
    assert!(bridged > 20, "too few bridges to test: {bridged}");
    let runs = common::continued_at_three_near_skins(&sim, 2000);
    assert_eq!(runs[0].0, runs[1].0);
    assert_eq!(runs[0].0, runs[2].0);
    assert!(runs[1].1 < runs[0].1 / 2, "{runs:?}");
}

/// The `dashpots_first` guard (its spring shares, split sums and per-pair
/// factors) keeps the determinism contract: the same bits on 1 and 2 threads,
/// where the guard acts (the quick preset at 4x its time step, so that it does).
#[test]
fn the_dashpots_first_guard_gives_the_same_bits_on_one_and_two_threads() {
    let run = |threads: usize| {
        let mut c = config::preset("quick").unwrap();
        c.particles.count = 300;
        c.time.guard = config::schema::GuardMode::DashpotsFirst;
        c.time.dt_per_collision_time *= 4.0;
        let w = c.wetting.as_mut().unwrap();
        w.after_rotations = 0.2;
        w.seed_granule = 40;
        w.free_wet = 60;
        let (sim, rows) = common::pour_and_rotate(resolve(&c).unwrap(), c.seed, threads, 0.5);
        (state_blake3(&sim.state), rows)
    };
    let (a, rows_a) = run(1);
    let (b, rows_b) = run(2);
    let last = rows_a.last().unwrap();
    assert!(
        last.guard_scaled_fraction > 0.0
            && last.guard_springs_scaled_fraction < last.guard_scaled_fraction,
        "the guard must act, on dashpots more often than on springs: {last:?}"
    );
    assert_eq!(a, b);
    assert_eq!(rows_a, rows_b);
}

#[test]
fn wet_runs_are_identical_on_one_and_two_threads() {
    let (a, rows_a) = quick_wet(300, 1, 0.5);
    let (b, rows_b) = quick_wet(300, 2, 0.5);
    assert_eq!(state_blake3(&a.state), state_blake3(&b.state));
    assert_eq!(rows_a, rows_b);
    assert_eq!(a.events, b.events);
}

/// A wet particle touching a dry one forms no bridge. (Facet contacts cannot
/// carry one at all: `WallContacts` keeps springs only and the wall law is
/// evaluated without wet-pair laws.)
#[test]
fn no_bridge_with_a_dry_particle() {
    let params = paper_params(1e-3);
    let (mut engine, mut state) = facing_pair(params.clone(), [0, 0], -1e-9, 0.0);
    state.particles.wet[0] = true; // particle 1 stays dry
    engine.invalidate_neighbours();
    refresh_forces(&mut engine, &mut state);
    let mut touching = 0;
    for _ in 0..50 {
        engine.step(&mut state);
        touching += (gap_of(&state) < 0.0) as u32;
        assert!(!bridged(&state), "a bridge formed with a dry particle");
    }
    assert!(
        touching > 0,
        "the pair never touched: the test lost its point"
    );
}

/// The wetting probe: the N_g0 particles nearest the bed centre (ties by
/// id) become the seed granule, the free wet ones are drawn from the rest.
#[test]
fn the_wetting_probe_takes_the_particles_nearest_the_bed_centre() {
    let mut c = config::preset("quick").unwrap();
    c.particles.count = 300;
    let w = c.wetting.as_mut().unwrap();
    w.seed_granule = 25;
    w.free_wet = 40;
    let params = resolve(&c).unwrap();
    let mut sim = Simulation::new(params, 3).unwrap();
    sim.settle(|_| {}).unwrap();
    sim.spin_up();
    let report = sim.wet();
    let p = &sim.state.particles;
    let n = p.len();
    let by_id = p.by_id();
    let centre = by_id.iter().fold(drum::model::Vec3::zeros(), |a, &k| {
        a + p.position[k as usize]
    }) / n as f64;
    let mut by_distance: Vec<(f64, u32, usize)> = (0..n)
        .map(|i| ((p.position[i] - centre).norm(), p.id[i], i))
        .collect();
    by_distance.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for (k, &(d, id, i)) in by_distance.iter().enumerate() {
        if k < 25 {
            assert!(
                p.wet[i],
                "particle {id} at {d:.3e} m is among the 25 nearest but dry"
            );
        }
    }
    assert!((report.probe_radius - by_distance[24].0).abs() <= 1e-15 * report.probe_radius);
    assert_eq!(p.wet.iter().filter(|&&w| w).count(), 25 + 40);
    assert_eq!(report.seed, 25);
    assert_eq!(report.free_wet, 40);
}
