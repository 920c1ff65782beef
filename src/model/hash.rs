//! `state_blake3`: blake3 over a canonical little-endian encoding of every
//! field the next step reads, in particle-id order. The neighbour list and the
//! storage order are caches and are not hashed; of the pair table only active
//! history is (see `PairHistory::is_active`), keyed by particle ids, so the
//! hash depends on neither when the list was last rebuilt nor how particles
//! happen to be stored.

use super::{State, Vec3};

/// Version of the canonical encoding; bump when it changes.
pub const STATE_ENCODING_VERSION: u32 = 1;

fn put_vec(buf: &mut Vec<u8>, v: &Vec3) {
    for c in v.iter() {
        buf.extend_from_slice(&c.to_le_bytes());
    }
}

pub fn canonical_bytes(state: &State) -> Vec<u8> {
    let p = &state.particles;
    let n = p.len();
    let mut buf = Vec::with_capacity(64 + n * 140);
    buf.extend_from_slice(b"drum-state");
    buf.extend_from_slice(&STATE_ENCODING_VERSION.to_le_bytes());
    buf.extend_from_slice(&(n as u64).to_le_bytes());
    buf.extend_from_slice(&state.step.to_le_bytes());
    buf.push(state.phase as u8);
    buf.extend_from_slice(&state.spin_start_step.to_le_bytes());
    buf.extend_from_slice(&state.rng_fill_counter.to_le_bytes());
    match &state.wetting {
        None => buf.push(0),
        Some(w) => {
            buf.push(1);
            for v in [w.step, w.rng_counter, w.initial_size, w.n_plus, w.n_minus] {
                buf.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    let by_id = p.by_id();
    for &k in &by_id {
        p.put_particle_le(k as usize, &mut buf);
    }
    let active = state.active_contacts_by_id();
    buf.extend_from_slice(&(active.len() as u64).to_le_bytes());
    for ([a, b], h) in active {
        buf.extend_from_slice(&a.to_le_bytes());
        buf.extend_from_slice(&b.to_le_bytes());
        put_vec(&mut buf, &h.spring);
        buf.push(h.bridge as u8);
    }
    for &k in &by_id {
        let w = &state.walls[k as usize];
        buf.push(w.len);
        for k in 0..w.len as usize {
            buf.extend_from_slice(&w.facet[k].to_le_bytes());
            put_vec(&mut buf, &w.spring[k]);
        }
    }
    buf
}

/// Hex blake3 of [`canonical_bytes`].
pub fn state_blake3(state: &State) -> String {
    blake3::hash(&canonical_bytes(state)).to_hex().to_string()
}
