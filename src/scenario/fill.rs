//! Filling (section 2.3): N dry particles placed at random, non-overlapping
//! positions inside the whole drum (largest first, seeded counter-based RNG),
//! then left to fall and settle under gravity.

use crate::config::Params;
use crate::model::rng::{CounterRng, Stream};
use crate::model::{Particles, State, Vec3};

/// Clearance between placed spheres and to the walls, in units of d_min.
const CLEARANCE_PER_D_MIN: f64 = 0.05;
/// Placement attempts per particle before giving up.
const MAX_ATTEMPTS: u64 = 100_000;

#[derive(Debug)]
pub struct FillError(pub String);

/// Places the particles of `params` with `seed`; ids follow placement order
/// (largest class first).
pub fn place_particles(params: &Params, seed: u64) -> Result<State, FillError> {
    let mut rng = CounterRng::new(seed, Stream::Fill);
    let gap = CLEARANCE_PER_D_MIN * params.d_min;
    let r_in = params.drum.radius * (std::f64::consts::PI / params.drum.sides as f64).cos();
    let half_len = 0.5 * params.drum.length;
    // Uniform grid of cell size >= d_max + gap for the overlap test.
    let cell = params.d_max + gap;
    let dims = [
        (2.0 * r_in / cell).ceil() as usize + 1,
        (2.0 * r_in / cell).ceil() as usize + 1,
        (2.0 * half_len / cell).ceil() as usize + 1,
    ];
    let cell_of = |p: &Vec3| {
        [
            (((p.x + r_in) / cell) as usize).min(dims[0] - 1),
            (((p.y + r_in) / cell) as usize).min(dims[1] - 1),
            (((p.z + half_len) / cell) as usize).min(dims[2] - 1),
        ]
    };
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
    let mut particles = Particles::default();
    for class in (0..params.n_classes()).rev() {
        let c = &params.classes[class];
        let r = c.radius;
        let rmax = r_in - r - gap;
        let zmax = half_len - r - gap;
        if rmax <= 0.0 || zmax <= 0.0 {
            return Err(FillError(format!(
                "particles of diameter {:.3e} m do not fit in the drum",
                c.diameter
            )));
        }
        for _ in 0..c.count {
            let mut placed = false;
            for _ in 0..MAX_ATTEMPTS {
                let x = rng.uniform(-rmax, rmax);
                let y = rng.uniform(-rmax, rmax);
                let z = rng.uniform(-zmax, zmax);
                if x * x + y * y > rmax * rmax {
                    continue;
                }
                let p = Vec3::new(x, y, z);
                let [cx, cy, cz] = cell_of(&p);
                let mut free = true;
                'search: for gz in cz.saturating_sub(1)..=(cz + 1).min(dims[2] - 1) {
                    for gy in cy.saturating_sub(1)..=(cy + 1).min(dims[1] - 1) {
                        for gx in cx.saturating_sub(1)..=(cx + 1).min(dims[0] - 1) {
                            for &j in &grid[(gz * dims[1] + gy) * dims[0] + gx] {
                                let j = j as usize;
                                let min = r + particles.radius[j] + gap;
                                if (particles.position[j] - p).norm_squared() < min * min {
                                    free = false;
                                    break 'search;
                                }
                            }
                        }
                    }
                }
                if free {
                    grid[(cz * dims[1] + cy) * dims[0] + cx].push(particles.len() as u32);
                    particles.push(p, class as u8, r, c.mass, c.inertia);
                    placed = true;
                    break;
                }
            }
            if !placed {
                return Err(FillError(format!(
                    "could not place particle {} (class {class}) without overlap after {MAX_ATTEMPTS} attempts: the drum is too full",
                    particles.len()
                )));
            }
        }
    }
    Ok(State::new(particles, rng.counter))
}
