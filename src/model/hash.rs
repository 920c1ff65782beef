//! `state_blake3`: blake3 over a canonical little-endian encoding of every
//! field the next step reads, in particle-id order. The neighbour list and the
//! storage order are caches and are not hashed; of the pair table only active
//! history is (see `PairHistory::is_active`), keyed by particle ids, so the
//! hash depends on neither when the list was last rebuilt nor how particles
//! happen to be stored.
//!
//! Encoding version 2 writes every float with the sign of zero normalised
//! (-0.0 as +0.0). The case that needed it: a contact spring is set to zero in the storage
//! orientation of its pair and negated into the canonical (lower-id)
//! orientation, so an exact zero took the sign of whichever orientation the
//! last neighbour build chose: a resumed run, whose first build happens at a
//! different step, could end on a different hash with every value equal.
//! The sign of a zero never reaches a non-zero value in the step (zeros only
//! enter sums and products there, never a division or a sign test), so the
//! normalised encoding loses nothing the next steps can tell apart. Version 1 hashes are still recognised when a
//! checkpoint is verified ([`state_blake3_v1`]).

use super::{State, Vec3};

/// Version of the canonical encoding; bump when it changes.
pub const STATE_ENCODING_VERSION: u32 = 2;

/// `x` with -0.0 replaced by +0.0 (every other value unchanged).
#[inline]
pub fn canonical_zero(x: f64) -> f64 {
    x + 0.0
}

fn put_vec(buf: &mut Vec<u8>, v: &Vec3, version: u32) {
    for c in v.iter() {
        let c = if version >= 2 { canonical_zero(*c) } else { *c };
        buf.extend_from_slice(&c.to_le_bytes());
    }
}

pub fn canonical_bytes(state: &State) -> Vec<u8> {
    encode(state, STATE_ENCODING_VERSION)
}

fn encode(state: &State, version: u32) -> Vec<u8> {
    let p = &state.particles;
    let n = p.len();
    let mut buf = Vec::with_capacity(64 + n * 140);
    buf.extend_from_slice(b"drum-state");
    buf.extend_from_slice(&version.to_le_bytes());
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
        p.put_particle_le(k as usize, &mut buf, version >= 2);
    }
    let active = state.active_contacts_by_id();
    buf.extend_from_slice(&(active.len() as u64).to_le_bytes());
    for ([a, b], h) in active {
        buf.extend_from_slice(&a.to_le_bytes());
        buf.extend_from_slice(&b.to_le_bytes());
        put_vec(&mut buf, &h.spring, version);
        buf.push(h.bridge as u8);
    }
    for &k in &by_id {
        let w = &state.walls[k as usize];
        buf.push(w.len);
        for k in 0..w.len as usize {
            buf.extend_from_slice(&w.facet[k].to_le_bytes());
            put_vec(&mut buf, &w.spring[k], version);
        }
    }
    buf
}

/// Hex blake3 of [`canonical_bytes`].
pub fn state_blake3(state: &State) -> String {
    blake3::hash(&canonical_bytes(state)).to_hex().to_string()
}

/// The hash of encoding version 1 (drum before the signed-zero fix), to
/// verify checkpoints written then.
pub fn state_blake3_v1(state: &State) -> String {
    blake3::hash(&encode(state, 1)).to_hex().to_string()
}
