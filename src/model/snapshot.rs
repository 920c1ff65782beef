//! The whole state in canonical form (particles in id order, contacts keyed
//! by ids): what a checkpoint stores. `Snapshot::from_state` followed by
//! `to_state` gives a state with the same `state_blake3`, and a run continued
//! from it is bitwise identical to the uninterrupted run (the neighbour list
//! and storage order are caches rebuilt on the first step).

use super::state::{ContactTable, PairHistory, WallContacts, WetState, MAX_WALL_CONTACTS};
use super::{Particles, Phase, State, Vec3};

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Snapshot {
    pub step: u64,
    pub phase: u8,
    pub spin_start_step: u64,
    pub rng_fill_counter: u64,
    pub wetting: Option<WetState>,
    pub position: Vec<[f64; 3]>,
    pub velocity: Vec<[f64; 3]>,
    pub angular_velocity: Vec<[f64; 3]>,
    pub force: Vec<[f64; 3]>,
    pub torque: Vec<[f64; 3]>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    pub inertia: Vec<f64>,
    pub class: Vec<u8>,
    pub wet: Vec<u8>,
    pub granule: Vec<u8>,
    /// Active pair history: (lower id, higher id), ascending.
    pub contact_ids: Vec<[u32; 2]>,
    /// Tangential spring of the lower-id particle relative to the other [m].
    pub contact_spring: Vec<[f64; 3]>,
    pub contact_bridge: Vec<u8>,
    /// Facet springs: particle id, facet index, spring [m], in id then facet order.
    pub wall_particle: Vec<u32>,
    pub wall_facet: Vec<u32>,
    pub wall_spring: Vec<[f64; 3]>,
}

fn arr(v: &Vec3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn vec(a: &[f64; 3]) -> Vec3 {
    Vec3::new(a[0], a[1], a[2])
}

impl Snapshot {
    pub fn from_state(state: &State) -> Snapshot {
        let p = &state.particles;
        let by_id: Vec<usize> = p.by_id().iter().map(|&k| k as usize).collect();
        let pick3 = |v: &[Vec3]| by_id.iter().map(|&i| arr(&v[i])).collect::<Vec<_>>();
        let pick = |v: &[f64]| by_id.iter().map(|&i| v[i]).collect::<Vec<_>>();
        let active = state.active_contacts_by_id();
        let mut snap = Snapshot {
            step: state.step,
            phase: state.phase as u8,
            spin_start_step: state.spin_start_step,
            rng_fill_counter: state.rng_fill_counter,
            wetting: state.wetting,
            position: pick3(&p.position),
            velocity: pick3(&p.velocity),
            angular_velocity: pick3(&p.angular_velocity),
            force: pick3(&p.force),
            torque: pick3(&p.torque),
            radius: pick(&p.radius),
            mass: pick(&p.mass),
            inertia: pick(&p.inertia),
            class: by_id.iter().map(|&i| p.class[i]).collect(),
            wet: by_id.iter().map(|&i| p.wet[i] as u8).collect(),
            granule: by_id.iter().map(|&i| p.granule[i] as u8).collect(),
            contact_ids: active.iter().map(|(k, _)| *k).collect(),
            contact_spring: active.iter().map(|(_, h)| arr(&h.spring)).collect(),
            contact_bridge: active.iter().map(|(_, h)| h.bridge as u8).collect(),
            ..Default::default()
        };
        for (id, &i) in by_id.iter().enumerate() {
            let w = &state.walls[i];
            for k in 0..w.len as usize {
                snap.wall_particle.push(id as u32);
                snap.wall_facet.push(w.facet[k]);
                snap.wall_spring.push(arr(&w.spring[k]));
            }
        }
        snap
    }

    /// The state, particles stored in id order. Fails with a message on
    /// inconsistent arrays (a damaged or hand-edited checkpoint).
    pub fn to_state(&self) -> Result<State, String> {
        let n = self.position.len();
        let lengths = [
            ("velocity", self.velocity.len()),
            ("angular_velocity", self.angular_velocity.len()),
            ("force", self.force.len()),
            ("torque", self.torque.len()),
            ("radius", self.radius.len()),
            ("mass", self.mass.len()),
            ("inertia", self.inertia.len()),
            ("class", self.class.len()),
            ("wet", self.wet.len()),
            ("granule", self.granule.len()),
        ];
        for (name, len) in lengths {
            if len != n {
                return Err(format!(
                    "particles/{name} has {len} entries, particles/position {n}"
                ));
            }
        }
        let m = self.contact_ids.len();
        if self.contact_spring.len() != m || self.contact_bridge.len() != m {
            return Err("contacts/* arrays differ in length".into());
        }
        let w = self.wall_particle.len();
        if self.wall_facet.len() != w || self.wall_spring.len() != w {
            return Err("walls/* arrays differ in length".into());
        }
        let mut particles = Particles::default();
        for i in 0..n {
            particles.push(
                vec(&self.position[i]),
                self.class[i],
                self.radius[i],
                self.mass[i],
                self.inertia[i],
            );
            particles.velocity[i] = vec(&self.velocity[i]);
            particles.angular_velocity[i] = vec(&self.angular_velocity[i]);
            particles.force[i] = vec(&self.force[i]);
            particles.torque[i] = vec(&self.torque[i]);
            particles.wet[i] = self.wet[i] != 0;
            particles.granule[i] = self.granule[i] != 0;
        }
        let mut contacts = ContactTable::default();
        for k in 0..m {
            let [a, b] = self.contact_ids[k];
            if a >= b || b as usize >= n || (k > 0 && self.contact_ids[k - 1] >= [a, b]) {
                return Err(format!("contacts/ids row {k} = [{a}, {b}] is not an ascending pair of particle ids below {n}"));
            }
            contacts.pairs.push([a, b]);
            contacts.history.push(PairHistory {
                spring: vec(&self.contact_spring[k]),
                bridge: self.contact_bridge[k] != 0,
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
            walls[i].spring[slot] = vec(&self.wall_spring[k]);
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
