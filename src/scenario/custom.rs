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
