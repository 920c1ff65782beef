//! Observables of the bed: energies, speeds, coordination and the free surface.
//! Sums run over particles in id order (fixed chunks), so they do not depend
//! on the storage order or the thread count.

pub mod surface;

use crate::model::State;
use crate::reduce;

/// Translational plus rotational kinetic energy [J].
pub fn kinetic_energy(state: &State) -> f64 {
    let p = &state.particles;
    let by_id = p.by_id();
    reduce::sum(p.len(), |k| {
        let i = by_id[k] as usize;
        0.5 * p.mass[i] * p.velocity[i].norm_squared()
            + 0.5 * p.inertia[i] * p.angular_velocity[i].norm_squared()
    })
}

/// Mean particle speed |v| [m/s].
pub fn mean_speed(state: &State) -> f64 {
    let p = &state.particles;
    let by_id = p.by_id();
    reduce::sum(p.len(), |k| p.velocity[by_id[k] as usize].norm()) / p.len() as f64
}

/// Mean particle-particle coordination number 2 N_c / N, N_c = pairs in overlap.
pub fn coordination(state: &State) -> f64 {
    let p = &state.particles;
    let c = &state.contacts;
    let touching = reduce::sum(c.pairs.len(), |k| {
        let [i, j] = c.pairs[k];
        let (i, j) = (i as usize, j as usize);
        let r = p.radius[i] + p.radius[j];
        if (p.position[i] - p.position[j]).norm_squared() < r * r {
            1.0
        } else {
            0.0
        }
    });
    2.0 * touching / p.len() as f64
}
