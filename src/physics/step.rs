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

use super::damping;
use super::laws::spring_dashpot::{clipped_normal_force, tangential_force, SpringDashpot};
use super::laws::{NormalLaw, WetPair};
use super::neighbours::{NeighbourList, SECOND};
use crate::config::resolve::PairCoefficients;
use crate::config::Params;
use crate::geometry::{DrumMesh, FacetHit, Feature, MAX_WALL_HITS};
use crate::model::state::{permuted, PairHistory, WallContacts, MAX_WALL_CONTACTS};
use crate::model::{State, Vec3};
use nalgebra::Rotation3;
use rayon::prelude::*;
use std::time::Instant;

/// A pair's contribution: force on i (j gets the opposite) and n x f_t, from
/// which the torques -r_i (n x f_t) on i and -r_j (n x f_t) on j follow.
#[derive(Debug, Clone, Copy, Default)]
pub struct PairForce {
    pub force: Vec3,
    pub n_cross_ft: Vec3,
}

/// What one contact evaluation yields.
#[derive(Debug, Clone, Copy, Default)]
struct ContactResult {
    force: PairForce,
    /// Tangential spring after this step.
    spring: Vec3,
    /// Capillary bridge after this step.
    bridge: bool,
    /// This contact's term of the stability sums, times the particle mass [kg].
    share: f64,
}

impl ContactResult {
    /// The contact's history after this evaluation.
    fn history(&self) -> PairHistory {
        PairHistory {
            spring: self.spring,
            bridge: self.bridge,
        }
    }
}

/// Accumulated wall-clock time per phase of the step [s].
#[derive(Debug, Clone, Copy, Default)]
pub struct PhaseTimes {
    pub kick_and_drift: f64,
    pub neighbours: f64,
    pub pair_forces: f64,
    pub walls_and_sums: f64,
    pub rescale_and_commit: f64,
    pub gather_and_kick: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DampingTreatment {
    /// Exact pair decay plus the per-particle guard (`damping.rs`).
    Stable,
    /// The raw coefficients, explicitly: diverges once c dt / m_eff > 2.
    Explicit,
}

/// Minimum particle count per parallel task; large enough that scheduling
/// costs little, small enough to balance 2 threads on a few thousand particles.
const MIN_TASK: usize = 128;

/// Length of the fixed chunks a particle pass is cut into: a few per thread,
/// so that rayon schedules a handful of large tasks per pass.
fn chunk_len(n: usize) -> usize {
    n.div_ceil(16 * rayon::current_num_threads()).max(MIN_TASK)
}

#[derive(Clone)]
pub struct Engine {
    pub params: Params,
    pub mesh: DrumMesh,
    pub neighbours: NeighbourList,
    pair_force: Vec<PairForce>,
    /// Pair history after this step (committed in pass 3).
    pair_next: Vec<PairHistory>,
    pair_share: Vec<f64>,
    /// Per-particle stability sums s_i (`damping.rs`).
    stability_sum: Vec<f64>,
    /// Facet contacts found in pass 2 (valid up to `wall_hit_count`).
    wall_hits: Vec<[FacetHit; MAX_WALL_CONTACTS]>,
    wall_hit_count: Vec<u8>,
    /// `state.walls[i].len`, kept compact so that pass 4 skips the many
    /// particles with no facet contact without touching their history.
    wall_history_count: Vec<u8>,
    /// Stability share of one facet contact per class [kg].
    wall_share: Vec<f64>,
    /// Largest stability share of a particle pair per class pair [kg].
    pair_share_max: Vec<f64>,
    /// The same for a pair of wet particles (with lubrication at contact).
    pair_share_max_wet: Vec<f64>,
    /// Particles whose stability sum could exceed the limit with every
    /// candidate pair of the current neighbour list touching (set at builds);
    /// only these need their exact sum each step.
    at_risk: Vec<bool>,
    /// Whether any particle is at risk; when none is, the stability sums and
    /// the rescale pass are skipped and the pass-1 history is final.
    any_at_risk: bool,
    /// Gravitational acceleration [m/s^2]; (0, -g, 0) from the config.
    pub gravity: Vec3,
    /// Wall-clock seconds spent in each phase (for `drum bench`; not state).
    pub timings: PhaseTimes,
    /// Whether the last step formed or broke a capillary bridge.
    pub bridges_changed: bool,
    /// How dashpot coefficients enter the step; `Stable` unless a test wants
    /// to show what the plain explicit update does.
    pub damping_treatment: DampingTreatment,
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
        let cell = params.d_min + params.skin;
        let half = Vec3::new(
            params.drum.radius + params.d_max,
            params.drum.radius + params.d_max,
            0.5 * params.drum.length + params.d_max,
        );
        let bridge_reach = match &params.liquid {
            Some(l) => l.rupture_distances.clone(),
            None => vec![0.0; nc * nc],
        };
        let neighbours = NeighbourList::new(half, cell, params.skin, bridge_reach);
        let wall_share = params
            .walls
            .iter()
            .map(|c| {
                let (c_n, c_t) = pair_damping(c, -1.0, true);
                damping::stability_share(c_n, c_t, c.k_n, c.k_t, params.dt)
            })
            .collect();
        let share_with = |extra: &dyn Fn(usize) -> f64| -> Vec<f64> {
            params
                .pairs
                .iter()
                .enumerate()
                .map(|(k, c)| {
                    let c_n =
                        damping::exact_decay_coefficient(c.gamma_n + extra(k), c.m_eff, params.dt);
                    damping::stability_share(c_n, c.gamma_t_eff, c.k_n, c.k_t, params.dt)
                })
                .collect()
        };
        let pair_share_max = share_with(&|_| 0.0);
        let pair_share_max_wet = match &params.liquid {
            Some(l) => share_with(&|k| l.lubrication_max[k]),
            None => pair_share_max.clone(),
        };
        Engine {
            pair_share_max,
            pair_share_max_wet,
            at_risk: Vec::new(),
            any_at_risk: false,
            gravity: Vec3::new(0.0, -params.drum.gravity, 0.0),
            damping_treatment: DampingTreatment::Stable,
            timings: PhaseTimes::default(),
            bridges_changed: false,
            n_classes: nc,
            params,
            mesh,
            neighbours,
            pair_force: Vec::new(),
            pair_next: Vec::new(),
            pair_share: Vec::new(),
            stability_sum: vec![0.0; n_particles],
            wall_hits: vec![[EMPTY_HIT; MAX_WALL_CONTACTS]; n_particles],
            wall_hit_count: vec![0; n_particles],
            wall_history_count: vec![0; n_particles],
            wall_share,
        }
    }

    /// Forces at the current state without advancing time, so that
    /// velocity-Verlet has f(t) for a freshly built state. History is left as it was.
    pub fn initial_forces(&mut self, state: &mut State) {
        self.rebuild_neighbours(state);
        let history = state.contacts.history.clone();
        let walls = state.walls.clone();
        self.detect_walls(state);
        self.compute_forces(state, false);
        state.contacts.history = history;
        state.walls = walls;
    }

    /// Re-sorts the particles in storage by cell, rebuilds the candidate
    /// pairs and carries the active pair history over by particle ids.
    pub fn rebuild_neighbours(&mut self, state: &mut State) {
        let active = state.active_contacts_by_id();
        let perm = self
            .neighbours
            .spatial_order(&state.particles.position, &state.particles.id);
        state.particles.permute(&perm);
        state.walls = permuted(&state.walls, &perm);
        // The drift pass's facet contacts are found again in the new order
        // (cheaper than moving them: most particles have none).
        self.detect_walls(state);
        let p = &state.particles;
        let pairs = self.neighbours.rebuild(
            &p.position,
            &p.radius,
            &p.class,
            &p.id,
            &p.wet,
            self.n_classes,
        );
        let carried = |&[i, j]: &[u32; 2]| -> Option<PairHistory> {
            let (a, b) = (p.id[i as usize], p.id[j as usize]);
            let at = active
                .binary_search_by_key(&[a.min(b), a.max(b)], |(key, _)| *key)
                .ok()?;
            let mut h = active[at].1;
            if a > b {
                h.spring = -h.spring;
            }
            Some(h)
        };
        let history: Vec<PairHistory> = pairs
            .par_iter()
            .with_min_len(1024)
            .map(|pair| carried(pair).unwrap_or_default())
            .collect();
        debug_assert_eq!(
            pairs.iter().filter(|pair| carried(pair).is_some()).count(),
            active.len(),
            "an active contact fell out of the neighbour list"
        );
        let index = &self.neighbours.index;
        let nc = self.n_classes;
        let (wall_share, share_max, share_max_wet) = (
            &self.wall_share,
            &self.pair_share_max,
            &self.pair_share_max_wet,
        );
        self.at_risk = (0..p.len())
            .into_par_iter()
            .with_min_len(256)
            .map(|i| {
                let ci = p.class[i] as usize;
                let mut bound = MAX_WALL_CONTACTS as f64 * wall_share[ci];
                for &e in &index.entries[index.offsets[i] as usize..index.offsets[i + 1] as usize] {
                    let [a, b] = pairs[(e & !SECOND) as usize];
                    let other = (if e & SECOND != 0 { a } else { b }) as usize;
                    let table = if p.wet[i] && p.wet[other] {
                        share_max_wet
                    } else {
                        share_max
                    };
                    bound += table[ci * nc + p.class[other] as usize];
                }
                bound / p.mass[i] > damping::STABILITY_LIMIT
            })
            .collect();
        self.any_at_risk = self.at_risk.iter().any(|&r| r);
        if !self.any_at_risk {
            self.stability_sum.iter_mut().for_each(|s| *s = 0.0);
        }
        state.contacts.pairs = pairs;
        state.contacts.history = history;
        self.wall_history_count = state.walls.iter().map(|w| w.len).collect();
    }

    /// Elastic energy stored in normal and tangential springs of particle
    /// pairs and facet contacts [J] (for energy-conservation checks).
    pub fn elastic_energy(&self, state: &State) -> f64 {
        let p = &state.particles;
        let nc = self.n_classes;
        let mut e = 0.0;
        for (k, &[i, j]) in state.contacts.pairs.iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            let c = &self.params.pairs[p.class[i] as usize * nc + p.class[j] as usize];
            let overlap = p.radius[i] + p.radius[j] - (p.position[i] - p.position[j]).norm();
            if overlap > 0.0 {
                e += 0.5 * c.k_n * overlap * overlap;
            }
            e += 0.5 * c.k_t * state.contacts.history[k].spring.norm_squared();
        }
        let (rot, _) = self.wall_frame(state);
        for i in 0..p.len() {
            let c = &self.params.walls[p.class[i] as usize];
            let mut hits = [EMPTY_HIT; MAX_WALL_HITS];
            let nh = self
                .mesh
                .contacts(rot.inverse() * p.position[i], p.radius[i], &mut hits);
            for h in &hits[..nh] {
                e += 0.5 * c.k_n * h.overlap * h.overlap;
            }
            for k in 0..state.walls[i].len as usize {
                e += 0.5 * c.k_t * state.walls[i].spring[k].norm_squared();
            }
        }
        e
    }

    /// The normal force of candidate pair `k` split by law, as the last step
    /// applied it, given the pair's history before that step (`drum pair`).
    ///
    /// The step evaluated forces at the half-step velocities; they are
    /// recovered from the stored end-of-step velocities as v - f dt / (2 m),
    /// which is exact for driven (immovable) particles and within rounding
    /// otherwise.
    pub fn explain_pair(&self, state: &State, k: usize, before: PairHistory) -> NormalParts {
        let p = &state.particles;
        let [i, j] = state.contacts.pairs[k];
        let (i, j) = (i as usize, j as usize);
        let half = 0.5 * self.params.dt;
        let v = |a: usize| p.velocity[a] - p.force[a] * (half / p.mass[a]);
        let w = |a: usize| p.angular_velocity[a] - p.torque[a] * (half / p.inertia[a]);
        let d = p.position[i] - p.position[j];
        let dist = d.norm();
        let n = d / dist;
        let cp = ContactPoint {
            n,
            gap: dist - p.radius[i] - p.radius[j],
            v_rel: v(i) - v(j) - (w(i) * p.radius[i] + w(j) * p.radius[j]).cross(&n),
        };
        let nc = self.n_classes;
        let kind = p.class[i] as usize * nc + p.class[j] as usize;
        let wet = match &self.params.liquid {
            Some(l) if p.wet[i] && p.wet[j] => Some(&l.wet_pairs[kind]),
            _ => None,
        };
        let stable = self.damping_treatment == DampingTreatment::Stable;
        let scale = if stable {
            damping::guard_scale(self.stability_sum[i], self.stability_sum[j])
        } else {
            1.0
        };
        let c = &self.params.pairs[kind];
        normal_parts(c, wet, &cp, before, self.params.dt, scale, stable).0
    }

    /// Forgets the neighbour list, so that the next step rebuilds it (and
    /// re-sorts the storage) as a freshly resumed run would.
    pub fn invalidate_neighbours(&mut self) {
        self.neighbours.reference.clear();
    }

    /// Advances the state by one time step.
    pub fn step(&mut self, state: &mut State) {
        let dt = self.params.dt;
        let half = 0.5 * dt;
        let clock = Instant::now();
        state.step += 1;
        // One pass per particle: first half kick, drift, the facets it now
        // touches (drum frame of the new step), and whether it moved far
        // enough to need a neighbour rebuild.
        let to_drum = self.wall_frame(state).0.inverse();
        let mesh = &self.mesh;
        let reference = &self.neighbours.reference;
        let have_reference = reference.len() == state.particles.len();
        let limit = self.neighbours.rebuild_displacement_squared();
        let n = state.particles.len();
        self.wall_hits.resize(n, [EMPTY_HIT; MAX_WALL_CONTACTS]);
        self.wall_hit_count.resize(n, 0);
        let p = &mut state.particles;
        let radius = &p.radius;
        let chunk = chunk_len(n);
        let moved_far = p
            .position
            .par_chunks_mut(chunk)
            .zip(p.velocity.par_chunks_mut(chunk))
            .zip(p.angular_velocity.par_chunks_mut(chunk))
            .zip(self.wall_hits.par_chunks_mut(chunk))
            .zip(self.wall_hit_count.par_chunks_mut(chunk))
            .enumerate()
            .map(|(c, ((((xs, vs), ws), hits), counts))| {
                let mut far = !have_reference;
                for (local, x) in xs.iter_mut().enumerate() {
                    let i = c * chunk + local;
                    let (v, w) = (&mut vs[local], &mut ws[local]);
                    *v += p.force[i] * (half / p.mass[i]);
                    *w += p.torque[i] * (half / p.inertia[i]);
                    *x += *v * dt;
                    counts[local] = mesh.contacts(to_drum * *x, radius[i], &mut hits[local]) as u8;
                    far |= have_reference && (*x - reference[i]).norm_squared() > limit;
                }
                far
            })
            .reduce(|| false, |a, b| a || b);
        self.timings.kick_and_drift += clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        if moved_far {
            self.rebuild_neighbours(state);
        }
        self.timings.neighbours += clock.elapsed().as_secs_f64();
        self.compute_forces(state, true);
    }

    /// Finds every particle's facet contacts at the current positions (the
    /// drift pass does this during a step).
    fn detect_walls(&mut self, state: &State) {
        let to_drum = self.wall_frame(state).0.inverse();
        let p = &state.particles;
        let n = p.len();
        self.wall_hits.resize(n, [EMPTY_HIT; MAX_WALL_CONTACTS]);
        self.wall_hit_count.resize(n, 0);
        let mesh = &self.mesh;
        self.wall_hits
            .par_iter_mut()
            .with_min_len(MIN_TASK)
            .zip(self.wall_hit_count.par_iter_mut())
            .enumerate()
            .for_each(|(i, (hits, count))| {
                *count = mesh.contacts(to_drum * p.position[i], p.radius[i], hits) as u8;
            });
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
    ///
    /// Pass 1 computes every pair's force into its buffer slot (history read,
    /// not written); pass 2 finds each particle's facet contacts and its
    /// stability sum s_i (`damping.rs`); pass 3 recomputes the few pairs whose
    /// s_i or s_j exceeds the limit with scaled coefficients and commits the
    /// pair history; pass 4 gathers per particle and kicks.
    fn compute_forces(&mut self, state: &mut State, kick: bool) {
        let dt = self.params.dt;
        let nc = self.n_classes;
        let (rot, wall_omega) = self.wall_frame(state);
        let stable = self.damping_treatment == DampingTreatment::Stable;
        let State {
            particles: p,
            contacts,
            walls,
            ..
        } = state;
        let pairs_coeff = &self.params.pairs;
        let walls_coeff = &self.params.walls;
        let pos = &p.position;
        let vel = &p.velocity;
        let ang = &p.angular_velocity;
        let radius = &p.radius;
        let class = &p.class;
        let mass = &p.mass;
        let wet = &p.wet;
        let wet_pairs = self.params.liquid.as_ref().map(|l| l.wet_pairs.as_slice());
        let n = p.position.len();

        // The force on storage particle i of pair (i, j). Every operation is
        // exactly antisymmetric under swapping i and j, so the result does not
        // depend on storage order; only the stored spring's sign does, which
        // `State::active_contacts_by_id` and `rebuild_neighbours` account for.
        let pair_at = |i: usize, j: usize, hist: &PairHistory, scale: f64| -> ContactResult {
            let d = pos[i] - pos[j];
            let rsum = radius[i] + radius[j];
            let dist2 = d.norm_squared();
            if dist2 >= rsum * rsum && !hist.bridge {
                return ContactResult::default();
            }
            let dist = dist2.sqrt();
            let n = d / dist;
            let cp = ContactPoint {
                n,
                gap: dist - rsum,
                v_rel: vel[i] - vel[j] - (ang[i] * radius[i] + ang[j] * radius[j]).cross(&n),
            };
            let kind = class[i] as usize * nc + class[j] as usize;
            let wet_pair = match wet_pairs {
                Some(w) if wet[i] && wet[j] => Some(&w[kind]),
                _ => None,
            };
            contact_force(&pairs_coeff[kind], wet_pair, &cp, *hist, dt, scale, stable)
        };
        let clock = Instant::now();
        // Pass 1: pair forces, unscaled.
        let np = contacts.pairs.len();
        self.pair_force.resize(np, PairForce::default());
        self.pair_next.resize(np, PairHistory::default());
        self.pair_share.resize(np, 0.0);
        contacts
            .pairs
            .par_iter()
            .with_min_len(4 * MIN_TASK)
            .zip(contacts.history.par_iter())
            .zip(self.pair_force.par_iter_mut())
            .zip(self.pair_next.par_iter_mut())
            .zip(self.pair_share.par_iter_mut())
            .for_each(|((((&[i, j], hist), force), spring), share)| {
                let r = pair_at(i as usize, j as usize, hist, 1.0);
                *force = r.force;
                *spring = r.history();
                *share = r.share;
            });
        let t1 = Instant::now();
        // Pass 2: stability sums of the particles at risk (facet contacts
        // were found in the drift pass or by `detect_walls`).
        self.stability_sum.resize(n, 0.0);
        let index = &self.neighbours.index;
        // Whether any sum exceeds the limit, so that some contact is rescaled.
        let mut exceeded = false;
        if stable && self.any_at_risk {
            let shares = &self.pair_share;
            let wall_share = &self.wall_share;
            let at_risk = &self.at_risk;
            let counts = &self.wall_hit_count;
            exceeded = self
                .stability_sum
                .par_iter_mut()
                .with_min_len(MIN_TASK)
                .enumerate()
                .map(|(i, s)| {
                    *s = if at_risk[i] {
                        let mut sum = counts[i] as f64 * wall_share[class[i] as usize];
                        for &e in
                            &index.entries[index.offsets[i] as usize..index.offsets[i + 1] as usize]
                        {
                            sum += shares[(e & !SECOND) as usize];
                        }
                        sum / mass[i]
                    } else {
                        0.0
                    };
                    *s > damping::STABILITY_LIMIT
                })
                .reduce(|| false, |a, b| a || b);
        }
        let t2 = Instant::now();
        self.bridges_changed = wet_pairs.is_some()
            && self
                .pair_next
                .par_iter()
                .with_min_len(4 * MIN_TASK)
                .zip(contacts.history.par_iter())
                .any(|(next, before)| next.bridge != before.bridge);
        if exceeded {
            // Pass 3: rescale where the stability sum exceeds its limit; commit history.
            let sums = &self.stability_sum;
            contacts
                .pairs
                .par_iter()
                .with_min_len(4 * MIN_TASK)
                .zip(contacts.history.par_iter_mut())
                .zip(self.pair_force.par_iter_mut())
                .zip(self.pair_next.par_iter())
                .for_each(|(((&[i, j], hist), force), spring)| {
                    let (i, j) = (i as usize, j as usize);
                    let scale = damping::guard_scale(sums[i], sums[j]);
                    if scale < 1.0 {
                        let r = pair_at(i, j, hist, scale);
                        *force = r.force;
                        *hist = r.history();
                    } else {
                        *hist = *spring;
                    }
                });
        } else {
            // No coefficient is scaled: pass 1's history is final.
            std::mem::swap(&mut contacts.history, &mut self.pair_next);
        }
        let t3 = Instant::now();
        // Pass 4: gather, facet forces, second half kick.
        let sums = &self.stability_sum;
        let buffer = &self.pair_force;
        let wall_hits = &self.wall_hits;
        let wall_hit_count = &self.wall_hit_count;
        let gravity = self.gravity;
        let half = 0.5 * dt;
        let inertia = &p.inertia;
        let chunk = chunk_len(n);
        p.force
            .par_chunks_mut(chunk)
            .zip(p.torque.par_chunks_mut(chunk))
            .zip(p.velocity.par_chunks_mut(chunk))
            .zip(p.angular_velocity.par_chunks_mut(chunk))
            .zip(walls.par_chunks_mut(chunk))
            .zip(self.wall_history_count.par_chunks_mut(chunk))
            .enumerate()
            .for_each(
                |(c_index, (((((fs, ts), vs), ws), wall_hists), history_counts))| {
                    for (local, f) in fs.iter_mut().enumerate() {
                        let i = c_index * chunk + local;
                        let (t, v, w) = (&mut ts[local], &mut vs[local], &mut ws[local]);
                        let r = radius[i];
                        let mut force = gravity * mass[i];
                        let mut torque = Vec3::zeros();
                        for &e in
                            &index.entries[index.offsets[i] as usize..index.offsets[i + 1] as usize]
                        {
                            let pf = &buffer[(e & !SECOND) as usize];
                            // +f on the pair's first particle, -f on its second;
                            // adding -1 x f is bitwise the same as subtracting f.
                            let sign = 1.0 - 2.0 * f64::from(e >> 31);
                            force += pf.force * sign;
                            torque -= pf.n_cross_ft * r;
                        }
                        let hit_count = wall_hit_count[i] as usize;
                        if hit_count > 0 || history_counts[local] > 0 {
                            let wall_hist = &mut wall_hists[local];
                            let c = &walls_coeff[class[i] as usize];
                            let scale = if stable {
                                damping::guard_scale(sums[i], 0.0)
                            } else {
                                1.0
                            };
                            let mut next = WallContacts::default();
                            for h in &wall_hits[i][..hit_count] {
                                let n = rot * h.normal;
                                let point = rot * h.point;
                                let wall_velocity = Vec3::new(-point.y, point.x, 0.0) * wall_omega;
                                let cp = ContactPoint {
                                    n,
                                    gap: -h.overlap,
                                    v_rel: *v - (*w * r).cross(&n) - wall_velocity,
                                };
                                let before = PairHistory {
                                    spring: wall_hist.spring_of(h.facet),
                                    bridge: false,
                                };
                                let res = contact_force(c, None, &cp, before, dt, scale, stable);
                                force += res.force.force;
                                torque -= res.force.n_cross_ft * r;
                                let slot = next.len as usize;
                                next.facet[slot] = h.facet;
                                next.spring[slot] = res.spring;
                                next.len += 1;
                            }
                            history_counts[local] = next.len;
                            *wall_hist = next;
                        }
                        *f = force;
                        *t = torque;
                        if kick {
                            *v += force * (half / mass[i]);
                            *w += torque * (half / inertia[i]);
                        }
                    }
                },
            );
        let t4 = Instant::now();
        let tm = &mut self.timings;
        tm.pair_forces += (t1 - clock).as_secs_f64();
        tm.walls_and_sums += (t2 - t1).as_secs_f64();
        tm.rescale_and_commit += (t3 - t2).as_secs_f64();
        tm.gather_and_kick += (t4 - t3).as_secs_f64();
    }
}

const EMPTY_HIT: FacetHit = FacetHit {
    facet: 0,
    overlap: 0.0,
    normal: Vec3::new(0.0, 0.0, 0.0),
    point: Vec3::new(0.0, 0.0, 0.0),
    feature: Feature::Face,
};

/// Normal and tangential damping of a contact at `gap`: the exact-decay
/// coefficients when `stable`, else the raw ones.
#[inline]
fn pair_damping(c: &PairCoefficients, gap: f64, stable: bool) -> (f64, f64) {
    if gap >= 0.0 {
        return (0.0, 0.0);
    }
    if !stable {
        return (c.gamma_n, c.gamma_t);
    }
    (c.gamma_n_eff, c.gamma_t_eff)
}

/// The normal force of one contact split by law, as [`contact_force`]
/// applies it: positive is repulsive [N].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NormalParts {
    /// Spring-dashpot contact force, clipped at >= 0 (eq. 2).
    pub contact: f64,
    /// Capillary bridge force (eqs. 4-7; negative, attractive).
    pub capillary: f64,
    /// Lubrication force (eqs. 9-10), as integrated (exact-decay coefficient).
    pub lubrication: f64,
    /// Whether the bridge lives after this evaluation.
    pub bridge: bool,
}

/// Damping coefficients that [`normal_parts`] applied [N s/m].
#[derive(Debug, Clone, Copy, Default)]
struct AppliedDamping {
    normal: f64,
    tangential: f64,
    lubrication: f64,
}

/// Normal part of one contact point: spring-dashpot contact while
/// overlapping, and for a wet pair the capillary bridge (eqs. 4-7) and
/// lubrication (eqs. 9-10) while the bridge lives. `before` is the history
/// before this step; `scale` multiplies every spring and dashpot coefficient
/// (the stability guard of `damping.rs`).
#[inline(always)]
fn normal_parts(
    c: &PairCoefficients,
    wet: Option<&WetPair>,
    cp: &ContactPoint,
    before: PairHistory,
    dt: f64,
    scale: f64,
    stable: bool,
) -> (NormalParts, AppliedDamping) {
    let touching = cp.gap < 0.0;
    // Hysteresis: a bridge forms at contact and lives until the gap exceeds d_rupt.
    let bridge = match wet {
        Some(w) => touching || (before.bridge && cp.gap <= w.capillary.rupture()),
        None => false,
    };
    let law = SpringDashpot {
        k_n: c.k_n,
        gamma_n: c.gamma_n,
    };
    let elastic = law.normal(cp.gap).force;
    let (mut c_n, c_t) = pair_damping(c, cp.gap, stable);
    let mut c_lub = 0.0;
    let mut capillary = 0.0;
    if let (Some(w), true) = (wet, bridge) {
        capillary = w.capillary.normal(cp.gap).force;
        let lub = w.lubrication.normal(cp.gap).damping;
        let gamma_n = if touching { c.gamma_n } else { 0.0 };
        // Exact decay of the pair's total normal damping, split in proportion.
        let total = if stable {
            damping::exact_decay_coefficient(gamma_n + lub, c.m_eff, dt)
        } else {
            gamma_n + lub
        };
        if gamma_n + lub > 0.0 {
            c_n = total * gamma_n / (gamma_n + lub);
            c_lub = total * lub / (gamma_n + lub);
        }
    }
    let applied = AppliedDamping {
        normal: c_n * scale,
        tangential: c_t * scale,
        lubrication: c_lub * scale,
    };
    let v_n = cp.n.dot(&cp.v_rel);
    let contact = if touching {
        clipped_normal_force(scale * elastic, applied.normal, v_n)
    } else {
        0.0
    };
    let parts = NormalParts {
        contact,
        capillary,
        lubrication: -applied.lubrication * v_n,
        bridge,
    };
    (parts, applied)
}

/// One contact point: [`normal_parts`] plus the incremental tangential
/// spring with Coulomb friction (eq. 3), and the contact's stability share.
#[inline(always)]
fn contact_force(
    c: &PairCoefficients,
    wet: Option<&WetPair>,
    cp: &ContactPoint,
    before: PairHistory,
    dt: f64,
    scale: f64,
    stable: bool,
) -> ContactResult {
    let (parts, applied) = normal_parts(c, wet, cp, before, dt, scale, stable);
    let touching = cp.gap < 0.0;
    let k_t = c.k_t * scale;
    let v_n = cp.n.dot(&cp.v_rel);
    let v_t = cp.v_rel - cp.n * v_n;
    let mut spring = before.spring;
    let f_t = if touching {
        tangential_force(
            &mut spring,
            &cp.n,
            &v_t,
            dt,
            k_t,
            applied.tangential,
            c.friction * parts.contact,
        )
    } else {
        spring = Vec3::zeros();
        Vec3::zeros()
    };
    let f_n = parts.contact + parts.capillary + parts.lubrication;
    let k_n = if touching { scale * c.k_n } else { 0.0 };
    ContactResult {
        force: PairForce {
            force: cp.n * f_n + f_t,
            n_cross_ft: cp.n.cross(&f_t),
        },
        spring,
        bridge: parts.bridge,
        share: damping::stability_share(
            applied.normal + applied.lubrication,
            applied.tangential,
            k_n,
            k_t,
            dt,
        ),
    }
}
