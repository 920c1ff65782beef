//! The dashpot sweep (`time.guard = "dashpot_sweep"`): every contact's
//! dashpots integrated without ever scaling them.
//!
//! At the paper's d_min = 10 um a dashpot's c dt / m_eff is of order one or
//! more at any affordable dt, and a small particle has several such contacts,
//! so an explicit update of their sum diverges unless the coefficients are
//! scaled (the guard of `physics::damping`), which changes the law. Here the
//! dashpots act one contact after another within the step instead (a
//! Gauss-Seidel form of the same explicit update):
//!
//! 1. the explicit passes compute every force but the dashpots: springs at
//!    this step's overlap and trial spring rot(xi) + v_t dt (no Coulomb cap
//!    yet, as the cap applies to spring plus dashpot), capillary forces,
//!    gravity, all from the half-step velocities v as always;
//! 2. this sweep visits every interacting contact once, in a fixed order
//!    that depends on particle ids only (pairs by (lower id, higher id), then
//!    each particle's facet contacts by particle id). It starts from the
//!    same v and, at each visit, adds the contact's dashpots with their
//!    exact-decay coefficients, unscaled, acting on the relative velocity
//!    it has reached, then applies the law's clip at zero and Coulomb cap to
//!    the contact's total force (`contact::swept_correction`), and moves the
//!    two particles' velocities by the impulse of that correction. Alone, a
//!    visit turns the contact's relative velocity u into u exp(-c dt / m)
//!    (the closed form of m du/dt = -c u) with equal and opposite impulses:
//!    the dashpots never add energy, whatever c dt / m and however many
//!    contacts a particle has. The contact visited first, or alone, gets
//!    exactly the explicit update's force; the others see the dashpot
//!    impulses of the contacts visited before them. At rest every correction
//!    is zero, so the springs alone carry static loads, as in the law;
//! 3. each pair's correction is added to its explicit force; the gather then
//!    sums each particle's pairs in its fixed pair order, visits its facet
//!    contacts (which touch no other particle) and kicks, so the stored
//!    forces are the contacts' total forces.
//!
//! The visits are sequential, in one thread (only the listing of the
//! interacting pairs in the order before them is parallel, which changes
//! nothing): a visit's result depends on the visits before it, and a fixed
//! order is what makes the state the same bits on any number of threads and
//! after a resume (the order is not the storage order, which changes at
//! neighbour builds). The order is a choice of the splitting, not of the
//! law: its effect vanishes with dt as the explicit update's error does. The
//! springs stay explicit, so the stability sums hold the springs alone
//! (`DampingTreatment::Swept`) and the guard scales a spring only where their
//! own share exceeds the limit (reported as always).

use super::contact::{swept_correction, ContactLaw, ContactModel, ContactPoint, PairForce};
use super::damping::GuardScale;
use super::schedule::chunks_per_task;
use crate::model::state::{PairHistory, Particles};
use crate::model::Vec3;
use rayon::prelude::*;

/// The order of the sweep's pair visits, made at every neighbour build: it
/// depends on particle ids only, never on the storage order.
#[derive(Debug, Clone, Default)]
pub struct SweepOrder {
    /// Candidate pair indices by (lower particle id, higher particle id).
    pub pairs: Vec<u32>,
    /// The neighbour build (`NeighbourList::builds`) it was made for.
    pub build: u64,
}

impl SweepOrder {
    /// The order for candidate `pairs` (storage indices) of particles with
    /// ids `id`, made at neighbour build number `build`.
    pub fn new(pairs: &[[u32; 2]], id: &[u32], build: u64) -> Self {
        let key = |&[i, j]: &[u32; 2]| {
            let (a, b) = (id[i as usize], id[j as usize]);
            (a.min(b), a.max(b))
        };
        let mut by_ids: Vec<u32> = (0..pairs.len() as u32).collect();
        by_ids.sort_unstable_by_key(|&k| key(&pairs[k as usize]));
        SweepOrder {
            pairs: by_ids,
            build,
        }
    }
}

/// How many entries of the sweep order one task lists at a time
/// (`sweep_pairs`); the list is the same whatever the split.
const ORDER_CHUNK: usize = 2048;

/// The interacting pairs of a step in the sweep's order, listed before its
/// visits: one list per chunk of [`ORDER_CHUNK`] entries of the order,
/// kept between steps so that no step allocates.
#[derive(Debug, Clone, Default)]
pub struct InteractingInOrder {
    chunks: Vec<Vec<u32>>,
}

impl InteractingInOrder {
    /// Lists the pairs of `order` that interact (`slots[pair]` is not
    /// `step::NO_SLOT`), in parallel over fixed chunks of the order (a slot
    /// lookup per candidate; in the wet `paper` flow about 6 % interact).
    pub fn list(&mut self, order: &SweepOrder, slots: &[u32]) {
        let chunks = order.pairs.len().div_ceil(ORDER_CHUNK);
        self.chunks.resize_with(chunks, Vec::new);
        order
            .pairs
            .par_chunks(ORDER_CHUNK)
            .zip(self.chunks.par_iter_mut())
            .with_min_len(chunks_per_task(order.pairs.len(), ORDER_CHUNK))
            .for_each(|(entries, listed)| {
                listed.clear();
                listed.extend(
                    entries
                        .iter()
                        .copied()
                        .filter(|&pair| slots[pair as usize] != super::step::NO_SLOT),
                );
            });
    }

    /// The pairs listed, in the order's sequence.
    pub fn pairs(&self) -> impl Iterator<Item = &u32> {
        self.chunks.iter().flatten()
    }
}

/// Step 2 of the module doc over every interacting pair, in `order`. On
/// entry `history` holds the trial springs of this step and `forces` the
/// explicit forces (of the interacting pairs, each at its slot
/// `slots[pair]`, `step::NO_SLOT` for the others:
/// `step::Workspace::pair_slot`); on return the springs after the Coulomb
/// cap and the pairs' total forces. `velocity` and `angular_velocity` hold
/// the half-step velocities and are moved by every visit; the facet
/// contacts' visits follow in the gather, per particle
/// ([`visit_facet`]: a particle's facet contacts touch no other particle, so
/// their order across particles changes nothing). `factors` are the guard's
/// (only their spring part applies).
#[allow(clippy::too_many_arguments)]
pub fn sweep_pairs(
    model: &ContactModel,
    p: &Particles,
    pairs: &[[u32; 2]],
    history: &mut [PairHistory],
    forces: &mut [PairForce],
    slots: &[u32],
    factors: &[GuardScale],
    order: &SweepOrder,
    interacting: &mut InteractingInOrder,
    velocity: &mut [Vec3],
    angular_velocity: &mut [Vec3],
) {
    let dt = model.dt;
    interacting.list(order, slots);
    let (v, w) = (velocity, angular_velocity);
    // The change of particle k's velocity and spin over dt under a pair force: +f
    // on the pair's first particle, -f on its second (`sign`), and the torque
    // -r_k (n x f_t) on both (the contact point lies at -r_i n from i and at
    // +r_j n from j).
    let push = |v: &mut Vec3, w: &mut Vec3, k: usize, f: &PairForce, sign: f64| {
        *v += f.force * (sign * dt / p.mass[k]);
        *w -= f.n_cross_ft * (p.radius[k] * dt / p.inertia[k]);
    };
    for &pair in interacting.pairs() {
        let pair = pair as usize;
        let slot = slots[pair];
        let [i, j] = pairs[pair];
        let (i, j) = (i as usize, j as usize);
        let d = p.position[i] - p.position[j];
        let dist = d.norm();
        let n = d / dist;
        let cp = ContactPoint {
            n,
            gap: dist - (p.radius[i] + p.radius[j]),
            v_rel: v[i] - v[j] - (w[i] * p.radius[i] + w[j] * p.radius[j]).cross(&n),
        };
        let kind = model.kind(p.class[i], p.class[j]);
        let wet = model.wet_between((p.class[i], p.wet[i]), (p.class[j], p.wet[j]));
        let scale = factors[i].min(factors[j]).spring;
        let mut spring = Vec3::zeros();
        let f = swept_correction(
            &model.pairs[kind],
            wet,
            &cp,
            history[pair],
            dt,
            scale,
            &mut spring,
        );
        history[pair].spring = spring;
        push(&mut v[i], &mut w[i], i, &f, 1.0);
        push(&mut v[j], &mut w[j], j, &f, -1.0);
        let total = &mut forces[slot as usize];
        total.force += f.force;
        total.n_cross_ft += f.n_cross_ft;
    }
}

/// The visit of one facet contact (after every pair's): its correction
/// (`contact::swept_correction`, a wall of infinite mass moving at
/// `wall_velocity`), the particle's velocity `v` and spin `w` moved by its
/// impulse, and `spring` set from the trial spring to the spring after the
/// cap. Returns the correction of the force on the particle.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn visit_facet(
    law: &ContactLaw,
    (n, gap, wall_velocity): (Vec3, f64, Vec3),
    (mass, radius, inertia): (f64, f64, f64),
    spring_scale: f64,
    dt: f64,
    (v, w): (&mut Vec3, &mut Vec3),
    spring: &mut Vec3,
) -> PairForce {
    let cp = ContactPoint {
        n,
        gap,
        v_rel: *v - (*w * radius).cross(&n) - wall_velocity,
    };
    let after = PairHistory {
        spring: *spring,
        bridge: false,
    };
    let f = swept_correction(law, None, &cp, after, dt, spring_scale, spring);
    *v += f.force * (dt / mass);
    *w -= f.n_cross_ft * (radius * dt / inertia);
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::step::NO_SLOT;

    /// The listing gives the interacting pairs of the order, in its
    /// sequence, whatever the thread count: over an order of several
    /// chunks (and a short last one), with slots at irregular places.
    #[test]
    fn the_listing_keeps_every_interacting_pair_in_the_orders_sequence() {
        let n = 5 * ORDER_CHUNK + 77;
        // A permutation of 0..n as the order, as `SweepOrder::new` makes.
        let order = SweepOrder {
            pairs: (0..n as u32).map(|k| (k * 7919) % n as u32).collect(),
            build: 1,
        };
        let slots: Vec<u32> = (0..n as u32)
            .map(|k| {
                if k % 11 == 3 || k % 13 == 0 {
                    k
                } else {
                    NO_SLOT
                }
            })
            .collect();
        // What one loop over the order that skips the pairs without a slot visits.
        let serial = |order: &SweepOrder| -> Vec<u32> {
            let has_slot = |k: &u32| slots[*k as usize] != NO_SLOT;
            order.pairs.iter().copied().filter(has_slot).collect()
        };
        let want = serial(&order);
        // About one in six interacts, in every one of the order's 6 chunks.
        assert!(want.len() > n / 8);
        // After a neighbour build the order can be shorter: no list of the
        // longer one may be left over.
        let short = SweepOrder {
            pairs: order.pairs[..2 * ORDER_CHUNK + 5].to_vec(),
            build: 2,
        };
        let want_short = serial(&short);
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut listed = InteractingInOrder::default();
            // Twice, as steps reuse the lists.
            for _ in 0..2 {
                pool.install(|| listed.list(&order, &slots));
                let got: Vec<u32> = listed.pairs().copied().collect();
                assert_eq!(got, want, "{threads} threads");
            }
            pool.install(|| listed.list(&short, &slots));
            let got: Vec<u32> = listed.pairs().copied().collect();
            assert_eq!(got, want_short, "{threads} threads, a shorter order");
        }
    }
}
