//! Two-body and single-particle tests of the engine against closed forms.

use drum::config::resolve::PairLaw;
use drum::config::schema::GuardMode;
use drum::config::{self, resolve, Params};
use drum::model::{State, Vec3};
use drum::physics::stability;
use drum::physics::{DampingTreatment, Engine};
use drum::scenario::custom::{build, facing_pair, refresh_forces, Placed};

/// The `quick` preset resolved with a chosen damping and friction; a 1 mm
/// smallest class; drum at rest.
fn params_with(restitution: Option<f64>, friction: f64) -> Params {
    let mut c = config::preset("quick").unwrap();
    c.contact.friction = friction;
    c.contact.wall_friction = Some(friction);
    match restitution {
        Some(e) => c.contact.restitution = Some(e),
        None => {
            c.contact.damping = Some(config::schema::DampingModel::Constant);
            c.contact.gamma_n = Some(0.0);
            c.contact.gamma_t = Some(0.0);
        }
    }
    c.time.dt_per_collision_time = 0.02;
    resolve(&c).unwrap()
}

fn two_spheres(params: Params, speed: f64) -> (Engine, State) {
    let gap = 0.2 * params.classes[0].radius;
    facing_pair(params, [0, 0], gap, speed)
}

/// Runs a head-on collision; returns (restitution, contact duration [s]).
fn collide(engine: &mut Engine, state: &mut State, speed: f64) -> (f64, f64) {
    let mut touching_steps = 0u64;
    for _ in 0..200_000 {
        engine.step(state);
        if state.particles.force[0].norm() > 0.0 {
            touching_steps += 1;
        }
        let x = &state.particles.position;
        let gap = (x[1] - x[0]).norm() - 2.0 * state.particles.radius[0];
        if touching_steps > 0 && gap > 0.0 {
            break;
        }
    }
    let v = &state.particles.velocity;
    let e = (v[1].x - v[0].x) / (2.0 * speed);
    (e, touching_steps as f64 * engine.params.dt)
}

/// Closed form of the linear spring-dashpot collision whose force is clipped
/// at zero: delta(t) = v0/w e^{-b t} sin(w t); the force k delta + c delta'
/// vanishes at w t_c = pi - atan(2 b w / (w^2 - b^2)), and the restitution is
/// the separating speed then, -delta'(t_c) / v0.
fn clipped_spring_dashpot(k: f64, c: f64, m: f64) -> (f64, f64) {
    let b = c / (2.0 * m);
    let w = (k / m - b * b).sqrt();
    let t_c = (std::f64::consts::PI - (2.0 * b * w).atan2(w * w - b * b)) / w;
    let rate = (-b * t_c).exp() * ((w * t_c).cos() - b / w * (w * t_c).sin());
    (-rate, t_c)
}

#[test]
fn head_on_collision_matches_restitution_and_contact_time() {
    for e_target in [0.1, 0.5, 0.9] {
        let params = params_with(Some(e_target), 0.5);
        let pc = *params.pair(0, 0);
        let speed = 0.05;
        let (mut engine, mut state) = two_spheres(params, speed);
        let (e, t) = collide(&mut engine, &mut state, speed);
        let PairLaw::Linear { k_n, gamma_n, .. } = pc.law else {
            panic!("the quick preset is linear")
        };
        let (e_ref, t_ref) = clipped_spring_dashpot(k_n, gamma_n, pc.m_eff);
        // dt = t_c/50: velocity-Verlet errors are O((w dt)^2) ~ 0.4 % on e;
        // the duration is counted in whole steps, so +-1 step = 2 %.
        assert!(
            (e - e_ref).abs() < 0.01 * e_ref,
            "e = {e}, closed form {e_ref}"
        );
        assert!(
            (t - t_ref).abs() <= 1.01 * engine.params.dt,
            "t_c = {t}, closed form {t_ref}"
        );
        // The clipped law separates earlier than the unclipped half period.
        assert!(t_ref < std::f64::consts::PI / (k_n / pc.m_eff).sqrt());
    }
}

#[test]
fn energy_is_conserved_without_damping() {
    let params = params_with(None, 0.0);
    let speed = 0.05;
    let (mut engine, mut state) = two_spheres(params, speed);
    let e0 = drum::observe::kinetic_energy(&state) + engine.elastic_energy(&state);
    let mut worst: f64 = 0.0;
    for _ in 0..3000 {
        engine.step(&mut state);
        let e = drum::observe::kinetic_energy(&state) + engine.elastic_energy(&state);
        worst = worst.max((e / e0 - 1.0).abs());
    }
    // Velocity-Verlet keeps the energy within O((w dt)^2) = (pi/50)^2 ~ 4e-3
    // during contact; entering and leaving the contact between two steps costs
    // O((w dt)^3) ~ 2.5e-4 each, which is what remains after the collision.
    let wdt = std::f64::consts::PI / 50.0;
    assert!(worst < wdt * wdt, "largest relative energy error {worst}");
    let e_end = drum::observe::kinetic_energy(&state);
    assert!(
        (e_end / e0 - 1.0).abs() < wdt.powi(3),
        "after the collision KE ratio {}",
        e_end / e0
    );
}

/// A sphere resting on a facet of the drum with gravity tilted by `phi` from
/// the facet normal. Rotation is blocked (huge inertia) so that the sphere can
/// only stick or slide, as a block would: the Coulomb law of eq. (3) then says
/// stick for tan(phi) < mu, slide with a = g (sin phi - mu cos phi) above.
fn slide_distance(phi_deg: f64, mu: f64, time: f64) -> (f64, f64) {
    let params = params_with(Some(0.1), mu);
    let g = 9.81;
    let mesh =
        drum::geometry::DrumMesh::new(params.drum.radius, params.drum.length, params.drum.sides);
    let facet = mesh.facets[4 * (3 * params.drum.sides as usize / 4) + 2].clone();
    let centroid = (facet.a + facet.b + facet.c) / 3.0;
    let tangent = Vec3::z().cross(&facet.normal).normalize();
    let r = params.classes[0].radius;
    let m = params.classes[0].mass;
    let phi = phi_deg.to_radians();
    let overlap = m * g * phi.cos() / params.pairs[0].linear_k_n().unwrap();
    let placed = [Placed {
        position: centroid + facet.normal * (r - overlap),
        velocity: Vec3::zeros(),
        class: 0,
    }];
    let (mut engine, mut state) = build(params, &placed);
    state.particles.inertia[0] = 1e30;
    engine.gravity = (-facet.normal * phi.cos() + tangent * phi.sin()) * g;
    refresh_forces(&mut engine, &mut state);
    let x0 = state.particles.position[0];
    let steps = (time / engine.params.dt).round() as u64;
    for _ in 0..steps {
        engine.step(&mut state);
    }
    let moved = (state.particles.position[0] - x0).dot(&tangent);
    let expected = 0.5 * g * (phi.sin() - mu * phi.cos()).max(0.0) * time * time;
    (moved, expected)
}

#[test]
fn particle_on_tilted_facet_sticks_below_friction_angle_and_slides_above() {
    let mu = 0.5; // friction angle atan(0.5) = 26.57 deg
    let time = 0.02;
    let (stuck, _) = slide_distance(24.0, mu, time);
    // Sticking: only the elastic creep of the tangential spring, mg sin(phi)/k_t ~ 1e-8 m.
    assert!(
        stuck.abs() < 1e-7,
        "moved {stuck} m below the friction angle"
    );
    let (slid, expected) = slide_distance(35.0, mu, time);
    assert!(
        (slid - expected).abs() < 0.02 * expected,
        "slid {slid} m, expected {expected} m"
    );
}

/// The paper's Table 1 damping at d_min = 10 um, dt = 1e-7 s: gamma_n dt / m_eff = 5.5
/// for the smallest pair, so an explicit dashpot multiplies the relative velocity
/// by |1 - 5.5| per step. Our treatment must stay bounded and the explicit one must not.
#[test]
fn paper_damping_is_stable_where_explicit_damping_diverges() {
    let mut c = config::preset("paper").unwrap();
    c.particles.count = 500;
    let params = resolve(&c).unwrap();
    assert!(stability::report(&params).normal_damping_ratio > 5.0);
    let run = |treatment: DampingTreatment| {
        let r = params.classes[0].radius;
        let (mut engine, mut state) = facing_pair(params.clone(), [0, 0], 0.002 * r, 1e-3);
        engine.damping_treatment = treatment;
        refresh_forces(&mut engine, &mut state);
        let mut peak: f64 = 0.0;
        for _ in 0..2000 {
            engine.step(&mut state);
            let v = (state.particles.velocity[0] - state.particles.velocity[1]).norm();
            peak = peak.max(v);
            if !v.is_finite() || v > 1e3 {
                return f64::INFINITY;
            }
        }
        peak
    };
    let v0 = 2e-3;
    let stable = run(DampingTreatment::Stable);
    assert!(
        stable <= v0 * (1.0 + 1e-9),
        "relative speed grew from {v0} to {stable}"
    );
    // Explicitly, the dashpot reverses the approach at 4.5 times its speed
    // (restitution > 1, energy created); the clipped force then lets go.
    let explicit = run(DampingTreatment::Explicit);
    assert!(
        explicit > 2.0 * v0,
        "explicit damping stayed bounded ({explicit}): the test lost its point"
    );
}

/// The explicit update with its guard (never acting at t_c/2000) and the dashpot sweep.
const GUARDS: [GuardMode; 2] = [GuardMode::Uniform, GuardMode::DashpotSweep];

/// The `quick` preset with `restitution_clipped` at `target`, no friction
/// (particles or walls), dt = t_c/2000, stability guard `guard` (the
/// dashpot sweep integrates the same law another way: the tests below hold
/// for both).
fn clipped_restitution_params(target: f64, guard: GuardMode) -> Params {
    let mut c = config::preset("quick").unwrap();
    c.time.guard = guard;
    c.contact.damping = Some(config::schema::DampingModel::RestitutionClipped);
    c.contact.restitution = Some(target);
    c.contact.friction = 0.0;
    c.contact.wall_friction = Some(0.0);
    c.time.dt_per_collision_time = 0.0005;
    resolve(&c).unwrap()
}

/// `contact.damping = "restitution_clipped"`: the head-on collision of every
/// pair of size classes (and so of size ratios 1, 2 and 3 in the quick
/// preset) rebounds with the target e although the force is clipped at >= 0,
/// where `restitution` (calibrated for the unclipped force) overshoots.
#[test]
fn clipped_restitution_mode_gives_the_target_for_every_class_pair() {
    for (target, guard) in [0.1, 0.5].into_iter().flat_map(|e| GUARDS.map(|g| (e, g))) {
        let params = clipped_restitution_params(target, guard);
        for classes in [[0u8, 0u8], [0, 1], [0, 2], [1, 2]] {
            let speed = 0.02;
            let r = params.classes[classes[0] as usize].radius;
            let (mut engine, mut state) = facing_pair(params.clone(), classes, 0.01 * r, speed);
            let mut touched = false;
            for _ in 0..400_000 {
                engine.step(&mut state);
                let p = &state.particles;
                let gap = (p.position[1] - p.position[0]).norm() - p.radius[0] - p.radius[1];
                touched |= gap < 0.0;
                if touched && gap > 0.0 {
                    break;
                }
            }
            let v = &state.particles.velocity;
            let e = (v[1].x - v[0].x) / (2.0 * speed);
            // dt = t_c/2000. The exact-decay coefficient (physics::damping)
            // weakens a dashpot by about c dt/(2 m_eff), 0.4 % here for the
            // overdamped e = 0.1 contact (zeta = 1.24), which raises e by
            // about as much; the half-step dashpot adds O(dt/t_c). 1 % allows
            // for both; at t_c/500 the first gives 1.0 % and this fails.
            assert!(
                (e - target).abs() < 0.01 * target,
                "{guard:?} classes {classes:?}: e = {e}, target {target}"
            );
        }
    }
}

/// `contact.damping = "restitution_clipped"` for particle-wall contacts: a
/// sphere of each class thrown head-on at a side facet of the drum (no
/// gravity, no friction, no rotation) rebounds with the target e, with the
/// wall's own effective mass (the particle's) and the force clipped at >= 0.
#[test]
fn clipped_restitution_mode_gives_the_target_at_the_walls() {
    for (target, guard) in [0.1, 0.5].into_iter().flat_map(|e| GUARDS.map(|g| (e, g))) {
        let params = clipped_restitution_params(target, guard);
        let mesh = drum::geometry::DrumMesh::new(
            params.drum.radius,
            params.drum.length,
            params.drum.sides,
        );
        // A side facet (4 per sector: top, bottom, two sides) and its centroid.
        let facet = mesh.facets[4 * (params.drum.sides as usize / 4) + 2].clone();
        let centroid = (facet.a + facet.b + facet.c) / 3.0;
        for class in 0..params.classes.len() as u8 {
            let r = params.classes[class as usize].radius;
            let speed = 0.02;
            let placed = [Placed {
                position: centroid + facet.normal * (1.01 * r),
                velocity: -facet.normal * speed,
                class,
            }];
            let (mut engine, mut state) = build(params.clone(), &placed);
            engine.gravity = Vec3::zeros();
            refresh_forces(&mut engine, &mut state);
            let mut touched = false;
            for _ in 0..400_000 {
                engine.step(&mut state);
                let gap = (state.particles.position[0] - centroid).dot(&facet.normal) - r;
                touched |= gap < 0.0;
                if touched && gap > 0.0 {
                    break;
                }
            }
            assert!(touched, "class {class}: never reached the wall");
            let e = state.particles.velocity[0].dot(&facet.normal) / speed;
            // The tolerance of the pair test above, for the same reasons.
            assert!(
                (e - target).abs() < 0.01 * target,
                "{guard:?} class {class}: wall e = {e}, target {target}"
            );
        }
    }
}

/// A 10 um particle pressed against three 10 um neighbours (x, y, z), at rest,
/// with the paper's Table 1 law at dt = 2.5e-8 s. Each contact's springs add
/// 0.05 to the centre's stability sum and its (saturated) dashpots 0.5, so
/// the sum is 1.6 > 0.9 and the guard must act. `uniform` scales every
/// coefficient by 0.9 / 1.6, the springs included: the static contact force
/// drops to 0.56 k_n delta. `dashpots_first` takes the budget from the
/// dashpots and leaves the force at k_n delta, bit for bit.
#[test]
fn dashpots_first_keeps_the_spring_force_where_uniform_softens_it() {
    let force_ratio = |guard: config::schema::GuardMode| {
        let mut c = config::preset("paper").unwrap();
        c.particles.count = 500;
        c.time.dt = Some(2.5e-8);
        c.time.guard = guard;
        let params = resolve(&c).unwrap();
        let r = params.classes[0].radius;
        let overlap = 1e-3 * r;
        let at = |n: Vec3| Placed {
            position: n * (2.0 * r - overlap),
            velocity: Vec3::zeros(),
            class: 0,
        };
        let placed = [
            at(Vec3::zeros()),
            at(Vec3::x()),
            at(Vec3::y()),
            at(Vec3::z()),
        ];
        let (mut engine, mut state) = build(params.clone(), &placed);
        engine.gravity = Vec3::zeros();
        refresh_forces(&mut engine, &mut state);
        let k_n = match params.pairs[0].law {
            PairLaw::Linear { k_n, .. } => k_n,
            _ => unreachable!("the paper preset is linear"),
        };
        // At rest the dashpots give nothing: the force is the spring's alone.
        let ratio = state.particles.force[1].x / (k_n * overlap);
        let report = engine.step(&mut state);
        (ratio, report)
    };
    let (uniform, u) = force_ratio(config::schema::GuardMode::Uniform);
    let (first, f) = force_ratio(config::schema::GuardMode::DashpotsFirst);
    assert!(u.scaled == 3 && f.scaled == 3, "{u:?} {f:?}");
    assert!(uniform > 0.5 && uniform < 0.6, "uniform: {uniform}");
    assert_eq!(u.min_spring_scale, u.min_scale);
    assert!((first - 1.0).abs() < 1e-12, "dashpots_first: {first}");
    assert_eq!((f.springs_scaled, f.min_spring_scale), (0, 1.0));
    assert!(f.min_scale < 0.6, "the dashpots were not scaled: {f:?}");
}

/// The laws of class pair (a, b) and (b, a) are the same to the bit, for
/// every preset. A pair is evaluated with the law of (class of i, class of j),
/// i its particle with the lower storage index, and storage is re-sorted at
/// every neighbour build; a coefficient that rounds differently for (b, a)
/// would make the state depend on the storage order, and so on when the
/// neighbour list was built (found: the lubrication prefactor was
/// 1.5 pi r_a r_b eta left to right, and the Morton storage order changed
/// the bits of a wet `paper` branch).
#[test]
fn the_laws_of_a_class_pair_do_not_depend_on_its_order() {
    for name in config::preset_names() {
        let params = resolve(&config::preset(name).unwrap()).unwrap();
        let model = drum::physics::ContactModel::new(&params);
        let nc = model.n_classes;
        for a in 0..nc {
            for b in 0..nc {
                let (ab, ba) = (a * nc + b, b * nc + a);
                assert_eq!(
                    format!("{:?}", model.pairs[ab]),
                    format!("{:?}", model.pairs[ba]),
                    "preset {name}: contact law of classes ({a}, {b})"
                );
                if let Some(wet) = &model.wet {
                    assert_eq!(
                        format!("{:?}", wet[ab]),
                        format!("{:?}", wet[ba]),
                        "preset {name}: wet law of classes ({a}, {b})"
                    );
                }
            }
        }
    }
}

/// The engine caches each particle's kick factors dt/(2 m), dt/(2 I) (a
/// cache that must change no bit): after a test or `drum pair` changes the
/// masses by hand and calls `invalidate_neighbours`, the steps must use the
/// new masses, exactly as an engine built afresh for the changed state does.
#[test]
fn changed_masses_are_kicked_with_after_invalidate_neighbours() {
    let params = params_with(Some(0.5), 0.3);
    // In contact from the start, so that the first step's kick has a force.
    let overlap = -0.01 * params.classes[0].radius;
    let (mut cached, mut state) = facing_pair(params.clone(), [0, 0], overlap, 0.05);
    state.particles.mass[0] *= 3.0;
    state.particles.inertia[1] *= 5.0;
    cached.invalidate_neighbours();
    let mut fresh_state = state.clone();
    let mut fresh = Engine::new(params, fresh_state.particles.len());
    fresh.gravity = cached.gravity; // (facing_pair turns gravity off)
    fresh.initial_forces(&mut fresh_state);
    for _ in 0..2000 {
        cached.step(&mut state);
        fresh.step(&mut fresh_state);
    }
    assert_eq!(
        drum::model::hash::state_blake3(&state),
        drum::model::hash::state_blake3(&fresh_state)
    );
    // And the masses mattered: the unequal pair has moved apart unevenly.
    let (v0, v1) = (state.particles.velocity[0].x, state.particles.velocity[1].x);
    assert!((v0 + v1).abs() > 1e-4 * v0.abs(), "{v0} {v1}");
}
