//! The dashpot sweep (`time.guard = "dashpot_sweep"`, `physics::sweep`):
//! closed forms of one contact, stability where the explicit update diverges
//! with no coefficient scaled, and the determinism contract (resuming under
//! the sweep: `tests/resume.rs`).

mod common;

use drum::config::schema::GuardMode;
use drum::config::{self, resolve, Params};
use drum::model::hash::state_blake3;
use drum::model::state::PairHistory;
use drum::model::{State, Vec3};
use drum::observe::kinetic_energy;
use drum::physics::contact::{swept_correction, ContactPoint};
use drum::physics::{DampingTreatment, Engine};
use drum::scenario::custom::{build, Placed};
use drum::scenario::run::Simulation;
use drum::validation::reference::Table;
use std::path::Path;

/// The `paper` preset (d_min = 10 um) at t_c/20 (the convergence study's
/// finest dt, 1.50362e-8 s; the preset's wet dt is 2.5e-8 s), with `guard`,
/// `viscosity` [Pa s] and a negligible surface tension (so that no capillary
/// energy enters the energy balance).
fn paper_at_tc20(guard: GuardMode, viscosity: f64) -> Params {
    paper_at(1.50362e-8, guard, viscosity)
}

/// [`paper_at_tc20`] at time step `dt` [s] throughout (no wet phase).
fn paper_at(dt: f64, guard: GuardMode, viscosity: f64) -> Params {
    let mut c = config::preset("paper").unwrap();
    c.particles.count = 500;
    c.time.dt = Some(dt);
    c.time.wet_dt = None;
    c.time.wet_guard = None;
    c.time.guard = guard;
    let l = c.liquid.as_mut().unwrap();
    l.viscosity = viscosity;
    l.surface_tension = 1e-12;
    resolve(&c).unwrap()
}

/// A wet 10 um sphere at the origin touching six wet neighbours along +-x,
/// +-y, +-z (overlap 1 % of r), every one moving at `speed` in its own
/// direction, spinning, no gravity.
fn wet_cluster(params: Params, speed: f64) -> (Engine, State) {
    let r = params.classes[0].radius;
    let dirs = [
        Vec3::x(),
        -Vec3::x(),
        Vec3::y(),
        -Vec3::y(),
        Vec3::z(),
        -Vec3::z(),
    ];
    let mut placed = vec![Placed {
        position: Vec3::zeros(),
        velocity: Vec3::new(0.3, -0.2, 0.1) * speed,
        class: 0,
    }];
    for (k, d) in dirs.iter().enumerate() {
        let tangent = if k < 2 { Vec3::y() } else { Vec3::x() };
        placed.push(Placed {
            position: d * (2.0 * r * (1.0 - 0.005)),
            velocity: (-d + tangent * (0.5 - 0.2 * k as f64)) * speed,
            class: 0,
        });
    }
    let (mut engine, mut state) = build(params, &placed);
    engine.gravity = Vec3::zeros();
    state.particles.wet.iter_mut().for_each(|w| *w = true);
    for (k, w) in state.particles.angular_velocity.iter_mut().enumerate() {
        *w = Vec3::new(1.0, -2.0, 0.5) * (speed / r) * (0.1 * k as f64);
    }
    engine.invalidate_neighbours();
    engine.initial_forces(&mut state);
    (engine, state)
}

fn energy(engine: &Engine, state: &State) -> f64 {
    kinetic_energy(state) + engine.elastic_energy(state)
}

fn momentum_and_scale(state: &State) -> (Vec3, f64) {
    let p = &state.particles;
    (0..p.len()).fold((Vec3::zeros(), 0.0), |(m, s), i| {
        (
            m + p.velocity[i] * p.mass[i],
            s + p.velocity[i].norm() * p.mass[i],
        )
    })
}

/// One visit of a dry 10-10 contact at t_c/20 (overlap 1e-18 m, a fresh
/// spring): with the explicit pass's spring force, the impulse it returns turns the relative normal velocity u_n
/// into u_n exp(-gamma_n dt / m_eff) + k_n delta dt / m_eff and the
/// tangential one into u_t exp(-gamma_t dt / m_t), m_t = m_eff / 3.5 for
/// solid spheres: the closed form of m du/dt = -c u over dt, plus the
/// spring's impulse. Tolerance 1e-12 relative (rounding of a few operations).
#[test]
fn one_visit_decays_a_contact_by_the_closed_form() {
    let params = paper_at_tc20(GuardMode::DashpotSweep, 1e-3);
    let (engine, _) = build(params.clone(), &[]);
    let c = &params.classes[0];
    let dt = params.dt;
    let n = Vec3::new(0.6, 0.8, 0.0);
    let (u_n, u_t) = (-1e-3, Vec3::new(-0.8, 0.6, 0.0) * 3e-4 + Vec3::z() * 2e-4);
    let cp = ContactPoint {
        n,
        gap: -1e-18,
        v_rel: n * u_n + u_t,
    };
    // Friction high enough that the cap does not bite.
    let mut law = engine.model.pairs[0];
    law.friction = 1e6;
    let mut spring = Vec3::zeros();
    let f = swept_correction(
        &law,
        None,
        &cp,
        PairHistory::default(),
        dt,
        1.0,
        &mut spring,
    );
    // The explicit pass's force (the spring at the overlap; the trial spring
    // is zero) plus the correction, f dt on i and -f dt on j, with the torque
    // -r (n x f_t) dt on both.
    let k_n = 100.0; // Table 1
    let dv = (f.force + n * (k_n * 1e-18)) * (dt / c.mass);
    let dw = -f.n_cross_ft * (c.radius * dt / c.inertia);
    let after = cp.v_rel + dv + dv - (dw * c.radius + dw * c.radius).cross(&n);
    let (gamma_n, gamma_t) = (law.gamma_n_at_contact().unwrap(), law.gamma_t().unwrap());
    let m_eff = law.m_eff;
    assert!(gamma_n * dt / m_eff > 0.5, "the test wants a stiff dashpot");
    let expected_n = u_n * (-gamma_n * dt / m_eff).exp() + k_n * 1e-18 * dt / m_eff;
    let expected_t = u_t * (-gamma_t * dt / (m_eff / 3.5)).exp();
    let got_n = after.dot(&n);
    let got_t = after - n * got_n;
    assert!(
        (got_n - expected_n).abs() < 1e-12 * u_n.abs(),
        "u_n {u_n} -> {got_n}, closed form {expected_n}"
    );
    assert!(
        (got_t - expected_t).norm() < 1e-12 * u_t.norm(),
        "u_t {u_t:?} -> {got_t:?}, closed form {expected_t:?}"
    );
}

/// Seven wet 10 um spheres in a cluster at t_c/20 with 60 mPa s: the
/// lubrication's c dt / m_eff is ~23 per contact at contact and the centre
/// has six. The explicit update diverges; `dashpots_first` stays stable by
/// scaling every contact's dashpots; the sweep stays stable with none
/// scaled: kinetic plus elastic energy never exceeds its start by more than
/// 1e-3 (no capillary energy enters, surface tension 1e-12 N/m; the
/// leapfrog's own energy error for these springs at t_c/20 is below that)
/// and falls, and the momentum is kept to rounding (1e-12 of sum m |v|).
#[test]
fn a_stiff_wet_cluster_is_stable_with_no_dashpot_scaled() {
    let run = |guard: GuardMode, treatment: Option<DampingTreatment>| {
        let (mut engine, mut state) = wet_cluster(paper_at_tc20(guard, 60e-3), 1e-3);
        if let Some(t) = treatment {
            engine.damping_treatment = t;
        }
        let e0 = energy(&engine, &state);
        let (p0, scale) = momentum_and_scale(&state);
        let (mut peak, mut scaled, mut contacts) = (0.0f64, 0, 0);
        for _ in 0..3000 {
            let r = engine.step(&mut state);
            scaled += r.scaled;
            contacts += r.contacts;
            let e = energy(&engine, &state);
            peak = peak.max(if e.is_finite() { e / e0 } else { f64::INFINITY });
        }
        let drift = (momentum_and_scale(&state).0 - p0).norm() / scale;
        (peak, energy(&engine, &state) / e0, scaled, contacts, drift)
    };
    let (peak, end, scaled, contacts, drift) = run(GuardMode::DashpotSweep, None);
    assert!(
        contacts > 6 * 2000,
        "the cluster fell apart: {contacts} pair-steps"
    );
    assert!(
        peak <= 1.0 + 1e-3,
        "sweep: energy rose to {peak} of its start"
    );
    assert!(end < 0.5, "sweep: energy fell only to {end} of its start");
    assert_eq!(scaled, 0, "sweep: {scaled} pair-steps scaled");
    assert!(drift < 1e-12, "sweep: momentum drifted by {drift}");
    let (_, _, scaled, ..) = run(GuardMode::DashpotsFirst, None);
    assert!(
        scaled > 0,
        "dashpots_first scaled nothing: the test lost its point"
    );
    let (peak, ..) = run(GuardMode::DashpotsFirst, Some(DampingTreatment::Explicit));
    assert!(peak > 10.0, "the explicit update stayed bounded ({peak})");
}

/// The quick preset, wet from rotation 0.2, at 4x its time step, under the
/// sweep: 300 particles for 0.5 rotation.
fn quick_swept(
    skin_per_d_min: f64,
    threads: usize,
) -> (Simulation, Vec<drum::scenario::run::RotationRow>) {
    let mut c = config::preset("quick").unwrap();
    c.particles.count = 300;
    c.time.guard = GuardMode::DashpotSweep;
    c.time.dt_per_collision_time *= 4.0;
    c.run.skin_per_d_min = skin_per_d_min;
    let w = c.wetting.as_mut().unwrap();
    w.after_rotations = 0.2;
    w.seed_granule = 40;
    w.free_wet = 60;
    common::pour_and_rotate(resolve(&c).unwrap(), c.seed, threads, 0.5)
}

/// The determinism contract under the sweep, whose visits run in an order
/// of particle ids: the same bits on 1 and 2 threads, and whatever the skin
/// (which changes when storage is re-sorted and the candidate list rebuilt).
#[test]
fn the_sweep_gives_the_same_bits_on_any_thread_count_and_skin() {
    let (a, rows_a) = quick_swept(0.25, 1);
    let (b, rows_b) = quick_swept(0.25, 2);
    let (c, _) = quick_swept(0.6, 2);
    assert!(c.engine.neighbours.builds < b.engine.neighbours.builds);
    assert_eq!(state_blake3(&a.state), state_blake3(&b.state));
    assert_eq!(rows_a, rows_b);
    assert_eq!(a.events, b.events);
    assert_eq!(state_blake3(&b.state), state_blake3(&c.state));
    let last = rows_a.last().unwrap();
    assert_eq!(
        last.guard_scaled_fraction, last.guard_springs_scaled_fraction,
        "the sweep scales springs only: {last:?}"
    );
}

/// Two 10 um spheres stacked on a facet of the drum under gravity (along
/// the facet's inward normal), released at half their static overlaps: once
/// settled, the springs alone carry the static load, as in the law: the
/// facet contact's overlap is 2 m g / k_n and the pair's m g / k_n (relative
/// 1e-6: the damping time m / gamma_n is 4e-8 s, 0.2 ms of settling is 5000
/// of them). A dashpot that answered the step's own gravity impulse would
/// carry part of the load (k delta = m g exp(-gamma dt / m) for one sphere
/// on a facet); `dashpots_first` is held to the same.
#[test]
fn static_loads_are_carried_by_the_springs_alone() {
    for guard in [GuardMode::DashpotSweep, GuardMode::DashpotsFirst] {
        let params = paper_at_tc20(guard, 1e-3);
        let mesh = drum::geometry::DrumMesh::new(
            params.drum.radius,
            params.drum.length,
            params.drum.sides,
        );
        let facet = mesh.facets[4 * (3 * params.drum.sides as usize / 4) + 2].clone();
        let centroid = (facet.a + facet.b + facet.c) / 3.0;
        let (r, m) = (params.classes[0].radius, params.classes[0].mass);
        let k_n = params.pairs[0].linear_k_n().unwrap();
        let k_wall = params.walls[0].linear_k_n().unwrap();
        let g = 9.81;
        let (wall_overlap, pair_overlap) = (2.0 * m * g / k_wall, m * g / k_n);
        let up = facet.normal;
        let placed = [
            Placed {
                position: centroid + up * (r - 0.5 * wall_overlap),
                velocity: Vec3::zeros(),
                class: 0,
            },
            Placed {
                position: centroid + up * (3.0 * r - 0.5 * wall_overlap - 0.5 * pair_overlap),
                velocity: Vec3::zeros(),
                class: 0,
            },
        ];
        let (mut engine, mut state) = build(params.clone(), &placed);
        engine.gravity = -up * g;
        engine.initial_forces(&mut state);
        let steps = (2e-4 / params.dt).round() as u64;
        for _ in 0..steps {
            engine.step(&mut state);
        }
        let p = &state.particles;
        let (lower, upper) =
            if (p.position[0] - centroid).dot(&up) < (p.position[1] - centroid).dot(&up) {
                (0, 1)
            } else {
                (1, 0)
            };
        let got_wall = r - (p.position[lower] - centroid).dot(&up);
        let got_pair = 2.0 * r - (p.position[upper] - p.position[lower]).norm();
        assert!(
            (got_wall / wall_overlap - 1.0).abs() < 1e-6,
            "{guard:?}: facet overlap {got_wall}, static {wall_overlap}"
        );
        assert!(
            (got_pair / pair_overlap - 1.0).abs() < 1e-6,
            "{guard:?}: pair overlap {got_pair}, static {pair_overlap}"
        );
    }
}

/// `drum pair`'s per-slot columns are the explicit update's, so a pair run
/// under the sweep is refused with the key and the allowed values.
#[test]
fn a_pair_run_refuses_the_sweep_with_the_key_and_allowed_values() {
    let mut set = toml::Table::new();
    set.insert("time.guard".into(), "dashpot_sweep".into());
    let spec = drum::scenario::pair::PairSpec {
        preset: "quick".into(),
        set,
        classes: [0, 0],
        wet: false,
        initial_bridge: false,
        motion: drum::scenario::pair::Motion::Collision,
        speed: 0.01,
        start_gap: 1e-5,
        end_gap: 1e-5,
        record_every: 1,
    };
    let err = drum::scenario::pair::PairRun::new(spec)
        .err()
        .expect("refused")
        .to_string();
    assert!(
        err.contains("time.guard")
            && err.contains("dashpot_sweep")
            && err.contains("\"dashpots_first\""),
        "{err}"
    );
    assert!(!err.contains('\n'), "one line: {err}");
}

/// A lone head-on collision of the paper preset's small pairs (10-10 and
/// 10-50 um, 0.02 m/s, no gravity) at the preset's wet dt under its wet
/// guard, the dashpot sweep: the restitution is what drum's explicit scheme
/// gives at that dt with nothing scaled (`validation/analytic/paper_collision.py`'s
/// emulation), to 1e-8 relative, the rounding of the same operations in two
/// orders. For one contact a visit is the explicit exact-decay dashpot, so
/// the sweep changes no lone pair's physics; and that physics is not the
/// law's: e = 0.059 for 10-10 (law 0.030) and 0.073 for 10-50 (law 0.054)
/// from mid-step, 0.059 and 0.073 averaged over start phases (docs/model.md
/// 3.1). The start gap is 1e-7 m plus half a step's approach: from 1e-7 m
/// the contact would begin exactly at a step's end, where rounding picks the
/// step.
#[test]
fn a_lone_pair_rebounds_under_the_sweep_as_the_explicit_scheme_does() {
    let preset = config::preset("paper").unwrap();
    let dt = preset.time.wet_dt.unwrap();
    assert_eq!(
        dt, 2.5e-8,
        "the reference rows are the emulation at 2.5e-8 s"
    );
    assert_eq!(preset.time.wet_guard, Some(GuardMode::DashpotSweep));
    let (speed, gap) = (0.02, 1e-7 + 0.5 * 0.02 * dt);
    for (classes, file) in [
        (
            [0u8, 0u8],
            "validation/reference/analytic/collision_paper_equal_scalars.csv",
        ),
        (
            [0, 2],
            "validation/reference/analytic/collision_paper_ratio5_scalars.csv",
        ),
    ] {
        // (Dry spheres: the viscosity and surface tension do not act.)
        let params = paper_at(dt, GuardMode::DashpotSweep, 1e-3);
        let (mut engine, mut state) =
            drum::scenario::custom::facing_pair(params, classes, gap, 0.5 * speed);
        // (gap, relative normal velocity) of sphere 2 against sphere 1.
        let normal = |s: &State| {
            let p = &s.particles;
            let (a, b) = if p.id[0] == 0 { (0, 1) } else { (1, 0) };
            let d = p.position[b] - p.position[a];
            let n = d / d.norm();
            (
                d.norm() - p.radius[a] - p.radius[b],
                n.dot(&(p.velocity[b] - p.velocity[a])),
            )
        };
        let before = normal(&state).1;
        let mut touched = false;
        let mut e = f64::NAN;
        for _ in 0..100_000 {
            engine.step(&mut state);
            let (g, v) = normal(&state);
            touched |= g < 0.0;
            if touched && g > gap {
                e = -v / before;
                break;
            }
        }
        let emulated = Table::read(&Path::new(env!("CARGO_MANIFEST_DIR")).join(file))
            .and_then(|t| t.scalar("restitution_verlet_exact_decay_dt_2.5e-8_midstep"))
            .unwrap();
        assert!(
            (e / emulated - 1.0).abs() < 1e-8,
            "{classes:?}: swept e {e}, emulated {emulated}"
        );
    }
}
