//! State as structure-of-arrays. Everything here is read by the next step;
//! [`super::hash::state_blake3`] encodes all of it.

use super::Vec3;

/// One per-particle value as it is hashed and stored in files.
pub trait ParticleValue: Copy + Default + PartialEq + Send + Sync + std::fmt::Debug {
    /// Scalars per value in a file (3 for a vector, 1 otherwise).
    const COLUMNS: usize;
    /// The scalar type of its file column.
    const SCALAR: Scalar;
    /// Appends the little-endian encoding (`hash::canonical_bytes`); with
    /// `zero_sign_free`, -0.0 is written as +0.0 (encoding version 2).
    fn put_le(&self, buf: &mut Vec<u8>, zero_sign_free: bool);
    /// The values as file columns, row-major.
    fn flatten(values: &[Self]) -> Flat;
    /// The values from file columns; `None` if the length or a value is not
    /// one this type can hold.
    fn unflatten(flat: Flat) -> Option<Vec<Self>>;
    /// A different value (for the test that every field reaches the hash).
    fn perturbed(&self) -> Self;
}

/// The scalar type of a file column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scalar {
    F64,
    U8,
}

/// File columns of one field.
#[derive(Debug, Clone, PartialEq)]
pub enum Flat {
    F64(Vec<f64>),
    U8(Vec<u8>),
}

impl ParticleValue for Vec3 {
    const COLUMNS: usize = 3;
    const SCALAR: Scalar = Scalar::F64;
    fn put_le(&self, buf: &mut Vec<u8>, zero_sign_free: bool) {
        for c in self.iter() {
            c.put_le(buf, zero_sign_free);
        }
    }
    fn flatten(values: &[Self]) -> Flat {
        Flat::F64(values.iter().flat_map(|v| [v.x, v.y, v.z]).collect())
    }
    fn unflatten(flat: Flat) -> Option<Vec<Self>> {
        match flat {
            Flat::F64(v) if v.len().is_multiple_of(3) => {
                Some(v.chunks(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect())
            }
            _ => None,
        }
    }
    fn perturbed(&self) -> Self {
        Vec3::new(self.x, self.y, self.z * 1.5 + 1e-3)
    }
}

impl ParticleValue for f64 {
    const COLUMNS: usize = 1;
    const SCALAR: Scalar = Scalar::F64;
    fn put_le(&self, buf: &mut Vec<u8>, zero_sign_free: bool) {
        let x = if zero_sign_free { self + 0.0 } else { *self };
        buf.extend_from_slice(&x.to_le_bytes());
    }
    fn flatten(values: &[Self]) -> Flat {
        Flat::F64(values.to_vec())
    }
    fn unflatten(flat: Flat) -> Option<Vec<Self>> {
        match flat {
            Flat::F64(v) => Some(v),
            Flat::U8(_) => None,
        }
    }
    fn perturbed(&self) -> Self {
        self * 1.5 + 1e-3
    }
}

impl ParticleValue for u8 {
    const COLUMNS: usize = 1;
    const SCALAR: Scalar = Scalar::U8;
    fn put_le(&self, buf: &mut Vec<u8>, _zero_sign_free: bool) {
        buf.push(*self);
    }
    fn flatten(values: &[Self]) -> Flat {
        Flat::U8(values.to_vec())
    }
    fn unflatten(flat: Flat) -> Option<Vec<Self>> {
        match flat {
            Flat::U8(v) => Some(v),
            Flat::F64(_) => None,
        }
    }
    fn perturbed(&self) -> Self {
        self.wrapping_add(1)
    }
}

impl ParticleValue for bool {
    const COLUMNS: usize = 1;
    const SCALAR: Scalar = Scalar::U8;
    fn put_le(&self, buf: &mut Vec<u8>, _zero_sign_free: bool) {
        buf.push(*self as u8);
    }
    fn flatten(values: &[Self]) -> Flat {
        Flat::U8(values.iter().map(|&b| b as u8).collect())
    }
    fn unflatten(flat: Flat) -> Option<Vec<Self>> {
        match flat {
            Flat::U8(v) if v.iter().all(|&b| b <= 1) => Some(v.iter().map(|&b| b != 0).collect()),
            _ => None,
        }
    }
    fn perturbed(&self) -> Self {
        !self
    }
}

/// Visits every per-particle field, in the order of [`per_particle_fields!`].
pub trait FieldVisitor {
    fn field<T: ParticleValue>(&mut self, name: &'static str, values: &[T]);
}

/// Visits every per-particle field mutably.
pub trait FieldVisitorMut {
    fn field<T: ParticleValue>(&mut self, name: &'static str, values: &mut Vec<T>);
}

/// The per-particle fields of the state, listed once. The struct
/// [`Particles`], its `permute`, the canonical hash encoding, the snapshot and
/// the checkpoint datasets (`particles/<name>`) all expand from this list, in
/// this order, so a new field is added here and nowhere else. The permanent
/// `id` is the key, kept apart.
macro_rules! per_particle_fields {
    ($callback:ident) => {
        $callback! {
            /// Centre position [m].
            position: Vec3,
            /// Velocity [m/s] (end of step; velocity-Verlet).
            velocity: Vec3,
            /// Angular velocity [rad/s].
            angular_velocity: Vec3,
            /// Force at the current positions and half-step velocities [N] (velocity-Verlet carries it).
            force: Vec3,
            /// Torque [N m], as the force.
            torque: Vec3,
            /// Radius [m].
            radius: f64,
            /// Mass [kg].
            mass: f64,
            /// Moment of inertia 2/5 m r^2 [kg m^2].
            inertia: f64,
            /// Size class index into `Params::classes`.
            class: u8,
            /// Carries liquid (section 2.3).
            wet: bool,
            /// Member of the tracked granule (section 3).
            granule: bool,
        }
    };
}

macro_rules! define_particles {
    ($($(#[doc = $doc:literal])* $name:ident: $ty:ty,)*) => {
        /// Particle arrays (structure of arrays), one entry per particle in
        /// storage order.
        #[derive(Debug, Clone, Default, PartialEq)]
        pub struct Particles {
            $($(#[doc = $doc])* pub $name: Vec<$ty>,)*
            /// The particle's permanent id. Storage order is spatial (re-sorted at
            /// neighbour-list builds for cache locality); everything that leaves the
            /// engine (hash, files, reductions) is ordered by id.
            pub id: Vec<u32>,
        }

        impl Particles {
            /// Reorders every array so that new index k holds old index `perm[k]`.
            pub fn permute(&mut self, perm: &[u32]) {
                $(self.$name = permuted(&self.$name, perm);)*
                self.id = permuted(&self.id, perm);
            }

            /// Appends storage particle `i`'s fields to `buf` (`ParticleValue::put_le`).
            pub fn put_particle_le(&self, i: usize, buf: &mut Vec<u8>, zero_sign_free: bool) {
                $(self.$name[i].put_le(buf, zero_sign_free);)*
            }

            /// Calls `v` with every per-particle field (not the id).
            pub fn visit(&self, v: &mut impl FieldVisitor) {
                $(v.field(stringify!($name), &self.$name);)*
            }

            /// Calls `v` with every per-particle field, mutably (not the id).
            pub fn visit_mut(&mut self, v: &mut impl FieldVisitorMut) {
                $(v.field(stringify!($name), &mut self.$name);)*
            }

            /// Appends one particle with every field at its default but
            /// those given; its id is the next one.
            fn push_default(&mut self) {
                $(self.$name.push(Default::default());)*
                self.id.push(self.id.len() as u32);
            }
        }
    };
}

per_particle_fields!(define_particles);

impl Particles {
    pub fn len(&self) -> usize {
        self.position.len()
    }
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
    pub fn push(&mut self, position: Vec3, class: u8, radius: f64, mass: f64, inertia: f64) {
        self.push_default();
        let i = self.len() - 1;
        self.position[i] = position;
        self.class[i] = class;
        self.radius[i] = radius;
        self.mass[i] = mass;
        self.inertia[i] = inertia;
    }

    /// Storage index of every id: `by_id()[id]`.
    pub fn by_id(&self) -> Vec<u32> {
        let mut order = vec![0u32; self.len()];
        for (k, &id) in self.id.iter().enumerate() {
            order[id as usize] = k as u32;
        }
        order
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
