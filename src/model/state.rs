//! State as structure-of-arrays. Everything here is read by the next step;
//! [`super::hash::state_blake3`] encodes all of it.

use super::Vec3;

/// Particle arrays, indexed by particle id.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Particles {
    pub position: Vec<Vec3>,
    pub velocity: Vec<Vec3>,
    pub angular_velocity: Vec<Vec3>,
    /// Force at the current positions and half-step velocities [N] (velocity-Verlet carries it).
    pub force: Vec<Vec3>,
    pub torque: Vec<Vec3>,
    /// Size class index into `Params::classes`.
    pub class: Vec<u8>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    pub inertia: Vec<f64>,
    /// Carries liquid (section 2.3).
    pub wet: Vec<bool>,
    /// Member of the tracked granule (section 3).
    pub granule: Vec<bool>,
    /// The particle's permanent id. Storage order is spatial (re-sorted at
    /// neighbour-list builds for cache locality); everything that leaves the
    /// engine (hash, files, reductions) is ordered by id.
    pub id: Vec<u32>,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.position.len()
    }
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
    pub fn push(&mut self, position: Vec3, class: u8, radius: f64, mass: f64, inertia: f64) {
        self.position.push(position);
        self.velocity.push(Vec3::zeros());
        self.angular_velocity.push(Vec3::zeros());
        self.force.push(Vec3::zeros());
        self.torque.push(Vec3::zeros());
        self.class.push(class);
        self.radius.push(radius);
        self.mass.push(mass);
        self.inertia.push(inertia);
        self.wet.push(false);
        self.granule.push(false);
        self.id.push(self.id.len() as u32);
    }

    /// Storage index of every id: `by_id()[id]`.
    pub fn by_id(&self) -> Vec<u32> {
        let mut order = vec![0u32; self.len()];
        for (k, &id) in self.id.iter().enumerate() {
            order[id as usize] = k as u32;
        }
        order
    }

    /// Reorders every array so that new index k holds old index `perm[k]`.
    pub fn permute(&mut self, perm: &[u32]) {
        fn apply<T: Copy + Send + Sync>(v: &mut Vec<T>, perm: &[u32]) {
            *v = permuted(v, perm);
        }
        apply(&mut self.position, perm);
        apply(&mut self.velocity, perm);
        apply(&mut self.angular_velocity, perm);
        apply(&mut self.force, perm);
        apply(&mut self.torque, perm);
        apply(&mut self.class, perm);
        apply(&mut self.radius, perm);
        apply(&mut self.mass, perm);
        apply(&mut self.inertia, perm);
        apply(&mut self.wet, perm);
        apply(&mut self.granule, perm);
        apply(&mut self.id, perm);
    }
}

/// `v` reordered so that new index k holds old index `perm[k]` (in parallel).
pub fn permuted<T: Copy + Send + Sync>(v: &[T], perm: &[u32]) -> Vec<T> {
    use rayon::prelude::*;
    perm.par_iter()
        .with_min_len(1024)
        .map(|&k| v[k as usize])
        .collect()
}

/// History of one particle pair: the tangential elastic displacement (eq. 3),
/// kept while in contact, and whether a capillary bridge exists (eq. 4).
/// In the contact table the spring is that of storage particle i relative to
/// j; in canonical (id-keyed) form that of the lower id relative to the higher.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PairHistory {
    pub spring: Vec3,
    pub bridge: bool,
}

impl PairHistory {
    /// Only active history is state; an inactive entry is equivalent to none.
    pub fn is_active(&self) -> bool {
        self.bridge || self.spring != Vec3::zeros()
    }
}

/// Candidate pairs (storage indices i < j) of the neighbour list sorted by
/// (i, j), each with its history.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ContactTable {
    pub pairs: Vec<[u32; 2]>,
    pub history: Vec<PairHistory>,
}

/// Most wall contacts a particle keeps history for.
pub const MAX_WALL_CONTACTS: usize = 4;

/// Tangential springs of one particle's facet contacts, sorted by facet index.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WallContacts {
    pub len: u8,
    pub facet: [u32; MAX_WALL_CONTACTS],
    pub spring: [Vec3; MAX_WALL_CONTACTS],
}

impl WallContacts {
    pub fn spring_of(&self, facet: u32) -> Vec3 {
        (0..self.len as usize)
            .find(|&k| self.facet[k] == facet)
            .map(|k| self.spring[k])
            .unwrap_or_else(Vec3::zeros)
    }
}

/// Stage of the scenario (fill -> settle -> rotate).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Phase {
    Settling = 0,
    Rotating = 1,
}

#[derive(Debug, Clone, PartialEq)]
pub struct State {
    pub particles: Particles,
    pub contacts: ContactTable,
    pub walls: Vec<WallContacts>,
    /// Steps taken since the particles were placed.
    pub step: u64,
    pub phase: Phase,
    /// Step at which the drum started to turn (meaningful when rotating).
    pub spin_start_step: u64,
    /// Draws taken from the fill stream of the RNG.
    pub rng_fill_counter: u64,
    /// Set once the particles are wetted.
    pub wetting: Option<WetState>,
}

/// Granule bookkeeping since wetting: N_g = initial_size + n_plus - n_minus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WetState {
    /// Step at which the particles were wetted.
    pub step: u64,
    /// Draws taken from the wetting stream of the RNG.
    pub rng_counter: u64,
    /// Granule size right after wetting.
    pub initial_size: u64,
    /// Cumulative accretions N+.
    pub n_plus: u64,
    /// Cumulative erosions N-.
    pub n_minus: u64,
}

impl State {
    /// A freshly placed state: no contacts, not turning, not wetted.
    pub fn new(particles: Particles, rng_fill_counter: u64) -> State {
        let n = particles.len();
        State {
            particles,
            contacts: ContactTable::default(),
            walls: vec![WallContacts::default(); n],
            step: 0,
            phase: Phase::Settling,
            spin_start_step: 0,
            rng_fill_counter,
            wetting: None,
        }
    }

    /// Active pair history keyed by (lower id, higher id), sorted: the
    /// storage-order-free form of the contact table.
    pub fn active_contacts_by_id(&self) -> Vec<([u32; 2], PairHistory)> {
        let id = &self.particles.id;
        use rayon::prelude::*;
        let mut out: Vec<([u32; 2], PairHistory)> = self
            .contacts
            .pairs
            .par_iter()
            .with_min_len(1024)
            .zip(&self.contacts.history)
            .filter(|(_, h)| h.is_active())
            .map(|(&[i, j], h)| {
                let (a, b) = (id[i as usize], id[j as usize]);
                let mut h = *h;
                if a > b {
                    h.spring = -h.spring;
                }
                ([a.min(b), a.max(b)], h)
            })
            .collect();
        // Keys are unique pairs of ids, so the order is too.
        out.par_sort_unstable_by_key(|(k, _)| *k);
        out
    }

    /// Drum angle [rad] from the integer step count, never accumulated.
    pub fn drum_angle(&self, omega: f64, dt: f64) -> f64 {
        match self.phase {
            Phase::Settling => 0.0,
            Phase::Rotating => omega * ((self.step - self.spin_start_step) as f64 * dt),
        }
    }
    pub fn drum_omega(&self, omega: f64) -> f64 {
        match self.phase {
            Phase::Settling => 0.0,
            Phase::Rotating => omega,
        }
    }
    /// Rotations since wetting, the paper's N_r (0 before wetting).
    pub fn rotations_since_wetting(&self, steps_per_rotation: f64) -> f64 {
        match self.wetting {
            Some(w) => (self.step - w.step) as f64 / steps_per_rotation,
            None => 0.0,
        }
    }

    /// Rotations since the drum started turning.
    pub fn rotations(&self, steps_per_rotation: f64) -> f64 {
        match self.phase {
            Phase::Settling => 0.0,
            Phase::Rotating => (self.step - self.spin_start_step) as f64 / steps_per_rotation,
        }
    }
}
