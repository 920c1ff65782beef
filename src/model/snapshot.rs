//! The whole state in canonical form (particles in id order, contacts keyed
//! by ids): what a checkpoint stores. `Snapshot::from_state` followed by
//! `to_state` gives a state with the same `state_blake3`, and a run continued
//! from it is bitwise identical to the uninterrupted run (the neighbour list
//! and storage order are caches rebuilt on the first step).

use super::state::{
    ContactTable, FieldVisitor, PairHistory, ParticleValue, WallContacts, WetState,
    MAX_WALL_CONTACTS,
};
use super::{Particles, Phase, State, Vec3};

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Snapshot {
    pub step: u64,
    pub phase: u8,
    pub spin_start_step: u64,
    pub rng_fill_counter: u64,
    pub wetting: Option<WetState>,
    /// Every per-particle field, particles in id order (`id[k] == k`).
    pub particles: Particles,
    /// Active pair history: (lower id, higher id), ascending.
    pub contact_ids: Vec<[u32; 2]>,
    /// Tangential spring of the lower-id particle relative to the other [m].
    pub contact_spring: Vec<Vec3>,
    pub contact_bridge: Vec<bool>,
    /// Facet springs: particle id, facet index, spring [m], in id then facet order.
    pub wall_particle: Vec<u32>,
    pub wall_facet: Vec<u32>,
    pub wall_spring: Vec<Vec3>,
}

/// Checks that every per-particle field has `n` entries.
struct LengthCheck {
    n: usize,
    error: Option<String>,
}

impl FieldVisitor for LengthCheck {
    fn field<T: ParticleValue>(&mut self, name: &'static str, values: &[T]) {
        if self.error.is_none() && values.len() != self.n {
            self.error = Some(format!(
                "particles/{name} has {} entries, particles/position {}",
                values.len(),
                self.n
            ));
        }
    }
}

impl Snapshot {
    pub fn from_state(state: &State) -> Snapshot {
        let p = &state.particles;
        let by_id = p.by_id();
        let mut particles = p.clone();
        particles.permute(&by_id);
        let active = state.active_contacts_by_id();
        let mut snap = Snapshot {
            step: state.step,
            phase: state.phase as u8,
            spin_start_step: state.spin_start_step,
            rng_fill_counter: state.rng_fill_counter,
            wetting: state.wetting,
            particles,
            contact_ids: active.iter().map(|(k, _)| *k).collect(),
            // Signs of zero normalised, as in the hash (`hash.rs`).
            contact_spring: active
                .iter()
                .map(|(_, h)| h.spring.map(super::hash::canonical_zero))
                .collect(),
            contact_bridge: active.iter().map(|(_, h)| h.bridge).collect(),
            ..Default::default()
        };
        for (id, &i) in by_id.iter().enumerate() {
            let w = &state.walls[i as usize];
            for k in 0..w.len as usize {
                snap.wall_particle.push(id as u32);
                snap.wall_facet.push(w.facet[k]);
                snap.wall_spring.push(w.spring[k]);
            }
        }
        snap
    }

    /// The state, particles stored in id order. Fails with a message on
    /// inconsistent arrays (a damaged or hand-edited checkpoint).
    pub fn to_state(&self) -> Result<State, String> {
        let n = self.particles.position.len();
        let mut check = LengthCheck { n, error: None };
        self.particles.visit(&mut check);
        if let Some(e) = check.error {
            return Err(e);
        }
        let mut particles = self.particles.clone();
        particles.id = (0..n as u32).collect();
        let m = self.contact_ids.len();
        if self.contact_spring.len() != m || self.contact_bridge.len() != m {
            return Err("contacts/* arrays differ in length".into());
        }
        let w = self.wall_particle.len();
        if self.wall_facet.len() != w || self.wall_spring.len() != w {
            return Err("walls/* arrays differ in length".into());
        }
        let mut contacts = ContactTable::default();
        for k in 0..m {
            let [a, b] = self.contact_ids[k];
            if a >= b || b as usize >= n || (k > 0 && self.contact_ids[k - 1] >= [a, b]) {
                return Err(format!("contacts/ids row {k} = [{a}, {b}] is not an ascending pair of particle ids below {n}"));
            }
            // (Only two wet particles hold a bridge; pass 3 relies on it.)
            if self.contact_bridge[k] && !(particles.wet[a as usize] && particles.wet[b as usize]) {
                return Err(format!(
                    "contacts/bridge row {k}: pair [{a}, {b}] is bridged but not both particles are wet"
                ));
            }
            contacts.pairs.push([a, b]);
            contacts.history.push(PairHistory {
                spring: self.contact_spring[k],
                bridge: self.contact_bridge[k],
            });
        }
        let mut walls = vec![WallContacts::default(); n];
        for k in 0..w {
            let i = self.wall_particle[k] as usize;
            if i >= n || walls[i].len as usize >= MAX_WALL_CONTACTS {
                return Err(format!(
                    "walls row {k}: particle {i} out of range or with too many facet contacts"
                ));
            }
            let slot = walls[i].len as usize;
            walls[i].facet[slot] = self.wall_facet[k];
            walls[i].spring[slot] = self.wall_spring[k];
            walls[i].len += 1;
        }
        let phase = match self.phase {
            0 => Phase::Settling,
            1 => Phase::Rotating,
            other => {
                return Err(format!(
                    "scenario phase {other} is not 0 (settling) or 1 (rotating)"
                ))
            }
        };
        Ok(State {
            particles,
            contacts,
            walls,
            step: self.step,
            phase,
            spin_start_step: self.spin_start_step,
            rng_fill_counter: self.rng_fill_counter,
            wetting: self.wetting,
        })
    }
}
