//! Hand-placed particles instead of a poured bed: two-particle tests, the
//! `drum pair` runner and validation cases build their states here.

use crate::config::Params;
use crate::model::{Particles, State, Vec3};
use crate::physics::Engine;

/// One hand-placed particle.
#[derive(Debug, Clone, Copy)]
pub struct Placed {
    pub position: Vec3,
    pub velocity: Vec3,
    /// Size class index into `Params::classes`.
    pub class: u8,
}

/// A state holding exactly `placed`, with forces computed, and its engine.
pub fn build(params: Params, placed: &[Placed]) -> (Engine, State) {
    let mut particles = Particles::default();
    for p in placed {
        let c = &params.classes[p.class as usize];
        particles.push(p.position, p.class, c.radius, c.mass, c.inertia);
        let i = particles.len() - 1;
        particles.velocity[i] = p.velocity;
    }
    let n = particles.len();
    let mut state = State::new(particles, 0);
    let mut engine = Engine::new(params, n);
    engine.initial_forces(&mut state);
    (engine, state)
}

/// Recomputes f(t) after a test changed gravity or velocities by hand.
pub fn refresh_forces(engine: &mut Engine, state: &mut State) {
    engine.initial_forces(state);
}

/// Two spheres of size classes `classes` on the x axis, `gap` apart (surface
/// separation, negative in overlap), sphere 1 at -x moving at +`speed` and
/// sphere 2 at +x moving at -`speed` [m/s], without gravity, forces computed.
/// The two-particle tests and `drum pair` start from this.
pub fn facing_pair(params: Params, classes: [u8; 2], gap: f64, speed: f64) -> (Engine, State) {
    let [c1, c2] = classes;
    let (r1, r2) = (
        params.classes[c1 as usize].radius,
        params.classes[c2 as usize].radius,
    );
    let placed = [
        Placed {
            position: Vec3::new(-(r1 + 0.5 * gap), 0.0, 0.0),
            velocity: Vec3::new(speed, 0.0, 0.0),
            class: c1,
        },
        Placed {
            position: Vec3::new(r2 + 0.5 * gap, 0.0, 0.0),
            velocity: Vec3::new(-speed, 0.0, 0.0),
            class: c2,
        },
    ];
    let (mut engine, mut state) = build(params, &placed);
    engine.gravity = Vec3::zeros();
    refresh_forces(&mut engine, &mut state);
    (engine, state)
}
