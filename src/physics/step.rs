//! One time step: velocity-Verlet (eq. 1) in the LAMMPS `nve/sphere` form.
//!
//! 1. half kick and drift of every particle (independent, parallel);
//! 2. neighbour list rebuilt if a particle moved more than half the skin;
//! 3. (stiff damping only) per-particle damping guard sums (`damping.rs`);
//! 4. pair forces, in parallel, each into its own slot of the pair buffer;
//! 5. per particle, in parallel: gravity + its pairs' slots summed in pair order
//!    + its facet contacts, then the second half kick.
//!
//! No step writes to memory another thread reads in the same phase, and every
//! sum runs in a fixed order, so the result is bitwise independent of the
//! number of threads.

use super::damping::{self, exact_decay_coefficient, TANGENTIAL_MASS_FACTOR};
use super::laws::spring_dashpot::{clipped_normal_force, tangential_force, SpringDashpot};
use super::laws::NormalLaw;
use super::neighbours::NeighbourList;
use crate::config::resolve::PairCoefficients;
use crate::config::Params;
use crate::geometry::{DrumMesh, FacetHit, Feature, MAX_WALL_HITS};
use crate::model::state::{PairHistory, WallContacts, MAX_WALL_CONTACTS};
use crate::model::{State, Vec3};
use nalgebra::Rotation3;
use rayon::prelude::*;

/// A pair's contribution: force on i (j gets the opposite) and n x f_t, from
/// which the torques -r_i (n x f_t) on i and -r_j (n x f_t) on j follow.
#[derive(Debug, Clone, Copy, Default)]
pub struct PairForce {
    pub force: Vec3,
    pub n_cross_ft: Vec3,
}

/// Minimum particle count per parallel task; large enough that scheduling
/// costs little, small enough to balance 2 threads on a few thousand particles.
const MIN_TASK: usize = 128;

pub struct Engine {
    pub params: Params,
    pub mesh: DrumMesh,
    pub neighbours: NeighbourList,
    pair_buffer: Vec<PairForce>,
    /// Per-particle damping guard sums s_i (stiff damping only).
    guard_sum: Vec<f64>,
    gravity: Vec3,
    n_classes: usize,
}

/// Kinematics of one contact point: unit normal (towards particle i), overlap,
/// relative velocity of i with respect to the other body at the contact.
struct ContactPoint {
    n: Vec3,
    gap: f64,
    v_rel: Vec3,
}

impl Engine {
    pub fn new(params: Params, n_particles: usize) -> Self {
        let mesh = DrumMesh::new(params.drum.radius, params.drum.length, params.drum.sides);
        let nc = params.n_classes();
        let reach = params.d_max + params.skin;
        let half = Vec3::new(
            params.drum.radius + params.d_max,
            params.drum.radius + params.d_max,
            0.5 * params.drum.length + params.d_max,
        );
        let neighbours = NeighbourList::new(half, reach, params.skin, vec![0.0; nc * nc]);
        Engine {
            gravity: Vec3::new(0.0, -params.drum.gravity, 0.0),
            n_classes: nc,
            params,
            mesh,
            neighbours,
            pair_buffer: Vec::new(),
            guard_sum: vec![0.0; n_particles],
        }
    }

    /// Forces at the current state without advancing time, so that
    /// velocity-Verlet has f(t) for a freshly built state. History is left as it was.
    pub fn initial_forces(&mut self, state: &mut State) {
        self.neighbours.rebuild(
            &state.particles.position,
            &state.particles.radius,
            &state.particles.class,
            self.n_classes,
            &mut state.contacts,
        );
        let history = state.contacts.history.clone();
        let walls = state.walls.clone();
        self.compute_forces(state, false);
        state.contacts.history = history;
        state.walls = walls;
    }

    fn maybe_rebuild(&mut self, state: &mut State) {
        if self.neighbours.needs_rebuild(&state.particles.position) {
            self.neighbours.rebuild(
                &state.particles.position,
                &state.particles.radius,
                &state.particles.class,
                self.n_classes,
                &mut state.contacts,
            );
        }
    }

    /// Advances the state by one time step.
    pub fn step(&mut self, state: &mut State) {
        let dt = self.params.dt;
        let half = 0.5 * dt;
        {
            let p = &mut state.particles;
            p.position
                .par_iter_mut()
                .with_min_len(MIN_TASK)
                .zip(p.velocity.par_iter_mut())
                .zip(p.angular_velocity.par_iter_mut())
                .zip(p.force.par_iter())
                .zip(p.torque.par_iter())
                .zip(p.mass.par_iter())
                .zip(p.inertia.par_iter())
                .for_each(|((((((x, v), w), f), t), m), inertia)| {
                    *v += f * (half / m);
                    *w += t * (half / inertia);
                    *x += *v * dt;
                });
        }
        state.step += 1;
        self.maybe_rebuild(state);
        self.compute_forces(state, true);
    }

    fn wall_frame(&self, state: &State) -> (Rotation3<f64>, f64) {
        let angle = state.drum_angle(self.params.drum.omega, self.params.dt);
        (
            Rotation3::from_axis_angle(&Vec3::z_axis(), angle),
            state.drum_omega(self.params.drum.omega),
        )
    }

    /// Computes forces and torques at the current positions and (half-step)
    /// velocities; with `kick`, finishes the step with the second half kick.
    fn compute_forces(&mut self, state: &mut State, kick: bool) {
        let dt = self.params.dt;
        let nc = self.n_classes;
        let (rot, wall_omega) = self.wall_frame(state);
        let to_drum = rot.inverse();
        let guard = self.params.stability.damping_guard;
        let State {
            particles: p,
            contacts,
            walls,
            ..
        } = state;
        let pairs_coeff = &self.params.pairs;
        let walls_coeff = &self.params.walls;
        let mesh = &self.mesh;

        if guard {
            self.guard_sum.resize(p.len(), 0.0);
            let index = &self.neighbours.index;
            let pos = &p.position;
            let radius = &p.radius;
            let class = &p.class;
            let mass = &p.mass;
            let pair_list = &contacts.pairs;
            self.guard_sum
                .par_iter_mut()
                .with_min_len(MIN_TASK)
                .enumerate()
                .for_each(|(i, s)| {
                    let mut sum = 0.0;
                    for &k in
                        &index.entries[index.offsets[i] as usize..index.offsets[i + 1] as usize]
                    {
                        let [a, b] = pair_list[k as usize];
                        let (a, b) = (a as usize, b as usize);
                        let gap = (pos[a] - pos[b]).norm() - radius[a] - radius[b];
                        let c = &pairs_coeff[class[a] as usize * nc + class[b] as usize];
                        let (cn, ct) = pair_damping(c, gap, dt);
                        sum += damping::guard_share(cn, ct, mass[i], dt);
                    }
                    let local = to_drum * pos[i];
                    let mut hits = [EMPTY_HIT; MAX_WALL_HITS];
                    let nh = mesh.contacts(local, radius[i], &mut hits);
                    let c = &walls_coeff[class[i] as usize];
                    for h in &hits[..nh] {
                        let (cn, ct) = pair_damping(c, -h.overlap, dt);
                        sum += damping::guard_share(cn, ct, mass[i], dt);
                    }
                    *s = sum;
                });
        }
        let guard_sum = &self.guard_sum;

        // Pair forces.
        self.pair_buffer
            .resize(contacts.pairs.len(), PairForce::default());
        {
            let pos = &p.position;
            let vel = &p.velocity;
            let ang = &p.angular_velocity;
            let radius = &p.radius;
            let class = &p.class;
            contacts
                .pairs
                .par_iter()
                .with_min_len(4 * MIN_TASK)
                .zip(contacts.history.par_iter_mut())
                .zip(self.pair_buffer.par_iter_mut())
                .for_each(|((&[i, j], hist), out)| {
                    let (i, j) = (i as usize, j as usize);
                    let d = pos[i] - pos[j];
                    let rsum = radius[i] + radius[j];
                    let dist2 = d.norm_squared();
                    if dist2 >= rsum * rsum {
                        hist.spring = Vec3::zeros();
                        *out = PairForce::default();
                        return;
                    }
                    let dist = dist2.sqrt();
                    let n = d / dist;
                    let v_rel =
                        vel[i] - vel[j] - (ang[i] * radius[i] + ang[j] * radius[j]).cross(&n);
                    let cp = ContactPoint {
                        n,
                        gap: dist - rsum,
                        v_rel,
                    };
                    let c = &pairs_coeff[class[i] as usize * nc + class[j] as usize];
                    let scale = if guard {
                        damping::guard_scale(guard_sum[i], guard_sum[j])
                    } else {
                        1.0
                    };
                    *out = contact_force(c, &cp, hist, dt, scale);
                });
        }

        // Gather, walls, second half kick.
        let index = &self.neighbours.index;
        let buffer = &self.pair_buffer;
        let pair_list = &contacts.pairs;
        let gravity = self.gravity;
        let half = 0.5 * dt;
        let pos = &p.position;
        let radius = &p.radius;
        let class = &p.class;
        let mass = &p.mass;
        let inertia = &p.inertia;
        p.force
            .par_iter_mut()
            .with_min_len(MIN_TASK)
            .zip(p.torque.par_iter_mut())
            .zip(p.velocity.par_iter_mut())
            .zip(p.angular_velocity.par_iter_mut())
            .zip(walls.par_iter_mut())
            .enumerate()
            .for_each(|(i, ((((f, t), v), w), wall_hist))| {
                let r = radius[i];
                let mut force = gravity * mass[i];
                let mut torque = Vec3::zeros();
                for &k in &index.entries[index.offsets[i] as usize..index.offsets[i + 1] as usize] {
                    let pf = &buffer[k as usize];
                    if pair_list[k as usize][0] as usize == i {
                        force += pf.force;
                    } else {
                        force -= pf.force;
                    }
                    torque -= pf.n_cross_ft * r;
                }
                // Facet contacts, computed in the drum frame.
                let local = to_drum * pos[i];
                let mut hits = [EMPTY_HIT; MAX_WALL_HITS];
                let nh = mesh.contacts(local, r, &mut hits);
                let mut next = WallContacts::default();
                let c = &walls_coeff[class[i] as usize];
                let scale = if guard {
                    damping::guard_scale(guard_sum[i], 0.0)
                } else {
                    1.0
                };
                for h in hits[..nh].iter().take(MAX_WALL_CONTACTS) {
                    let n = rot * h.normal;
                    let point = rot * h.point;
                    let wall_velocity = Vec3::new(-point.y, point.x, 0.0) * wall_omega;
                    let cp = ContactPoint {
                        n,
                        gap: -h.overlap,
                        v_rel: *v - (*w * r).cross(&n) - wall_velocity,
                    };
                    let mut hist = PairHistory {
                        spring: wall_hist.spring_of(h.facet),
                        bridge: false,
                    };
                    let pf = contact_force(c, &cp, &mut hist, dt, scale);
                    force += pf.force;
                    torque -= pf.n_cross_ft * r;
                    let slot = next.len as usize;
                    next.facet[slot] = h.facet;
                    next.spring[slot] = hist.spring;
                    next.len += 1;
                }
                *wall_hist = next;
                *f = force;
                *t = torque;
                if kick {
                    *v += force * (half / mass[i]);
                    *w += torque * (half / inertia[i]);
                }
            });
    }
}

const EMPTY_HIT: FacetHit = FacetHit {
    facet: 0,
    overlap: 0.0,
    normal: Vec3::new(0.0, 0.0, 0.0),
    point: Vec3::new(0.0, 0.0, 0.0),
    feature: Feature::Face,
};

/// Effective (exact-decay) normal and tangential damping of a contact at `gap`.
#[inline]
fn pair_damping(c: &PairCoefficients, gap: f64, dt: f64) -> (f64, f64) {
    if gap >= 0.0 {
        return (0.0, 0.0);
    }
    (
        exact_decay_coefficient(c.gamma_n, c.m_eff, dt),
        exact_decay_coefficient(c.gamma_t, TANGENTIAL_MASS_FACTOR * c.m_eff, dt),
    )
}

/// Spring-dashpot contact with Coulomb friction (eqs. 2-3) at one contact point.
#[inline]
fn contact_force(
    c: &PairCoefficients,
    cp: &ContactPoint,
    hist: &mut PairHistory,
    dt: f64,
    guard_scale: f64,
) -> PairForce {
    let law = SpringDashpot {
        k_n: c.k_n,
        gamma_n: c.gamma_n,
    };
    let response = law.normal(cp.gap);
    let (c_n, c_t) = pair_damping(c, cp.gap, dt);
    let (c_n, c_t) = (c_n * guard_scale, c_t * guard_scale);
    let v_n = cp.n.dot(&cp.v_rel);
    let v_t = cp.v_rel - cp.n * v_n;
    let f_n = clipped_normal_force(response.force, c_n, v_n);
    let f_t = tangential_force(
        &mut hist.spring,
        &cp.n,
        &v_t,
        dt,
        c.k_t,
        c_t,
        c.friction * f_n,
    );
    PairForce {
        force: cp.n * f_n + f_t,
        n_cross_ft: cp.n.cross(&f_t),
    }
}
