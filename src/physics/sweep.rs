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
//! 3. the corrections are added to the explicit forces in each particle's
//!    fixed pair order, and the second half kick follows, so the stored
//!    forces are the contacts' total forces.
//!
//! The sweep is sequential, in one thread: a visit's result depends on the
//! visits before it, and a fixed order is what makes the state the same bits
//! on any number of threads and after a resume (the order is not the storage
//! order, which changes at neighbour builds). The order is a choice of the
//! splitting, not of the law: its effect vanishes with dt as the explicit
//! update's error does. The springs stay explicit, so the stability sums
//! hold the springs alone (`DampingTreatment::Swept`) and the guard scales a
//! spring only where their own share exceeds the limit (reported as always).

use super::contact::{swept_correction, ContactModel, ContactPoint, PairForce};
use super::damping::GuardScale;
use crate::geometry::FacetHit;
use crate::model::state::{PairHistory, Particles, WallContacts, MAX_WALL_CONTACTS};
use crate::model::Vec3;
use nalgebra::Rotation3;

/// The order of the sweep, made at every neighbour build: it depends on
/// particle ids only, never on the storage order.
#[derive(Debug, Clone, Default)]
pub struct SweepOrder {
    /// Candidate pair indices by (lower particle id, higher particle id).
    pub pairs: Vec<u32>,
    /// Storage indices of the particles by id.
    pub particles: Vec<u32>,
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
        let mut particles: Vec<u32> = (0..id.len() as u32).collect();
        particles.sort_unstable_by_key(|&i| id[i as usize]);
        SweepOrder {
            pairs: by_ids,
            particles,
            build,
        }
    }
}

/// The drum's facets as the sweep needs them (lab frame of the step).
pub struct SweepWalls<'a> {
    pub rot: Rotation3<f64>,
    /// The drum's angular velocity [rad/s].
    pub wall_omega: f64,
    /// Facet contacts of this step per particle (drum frame), `counts` valid.
    pub hits: &'a [[FacetHit; MAX_WALL_CONTACTS]],
    pub counts: &'a [u8],
}

/// What the sweep writes: the velocities it moves, and the corrections of
/// pairs and facet contacts.
pub struct SweepBuffers<'a> {
    /// The velocities and spins the visits move (storage order), filled by
    /// the caller with the half-step ones.
    pub velocity: &'a mut [Vec3],
    pub angular_velocity: &'a mut [Vec3],
    /// Per pair, what to add to its explicit force (active pairs only).
    pub pair_swept: &'a mut [PairForce],
    /// Per particle, the sum of its facet contacts' corrections (force, torque).
    pub wall_swept: &'a mut [[Vec3; 2]],
}

/// Step 2 of the module doc over every interacting pair and facet contact.
/// `history` and `walls` hold the trial springs of this step from the
/// explicit passes and get the springs after the Coulomb cap. `factors` are
/// the guard's (only their spring part applies).
#[allow(clippy::too_many_arguments)]
pub fn sweep(
    model: &ContactModel,
    p: &Particles,
    pairs: &[[u32; 2]],
    active: &[bool],
    history: &mut [PairHistory],
    walls: &mut [WallContacts],
    facets: &SweepWalls,
    factors: &[GuardScale],
    order: &SweepOrder,
    out: SweepBuffers,
) {
    let dt = model.dt;
    let (v, w) = (out.velocity, out.angular_velocity);
    // The change of particle k's velocity and spin over dt under a pair force: +f
    // on the pair's first particle, -f on its second (`sign`), and the torque
    // -r_k (n x f_t) on both (the contact point lies at -r_i n from i and at
    // +r_j n from j).
    let push = |v: &mut Vec3, w: &mut Vec3, k: usize, f: &PairForce, sign: f64| {
        *v += f.force * (sign * dt / p.mass[k]);
        *w -= f.n_cross_ft * (p.radius[k] * dt / p.inertia[k]);
    };
    for &pair in &order.pairs {
        let pair = pair as usize;
        if !active[pair] {
            continue;
        }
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
        let wet = match &model.wet {
            Some(table) if p.wet[i] && p.wet[j] => Some(&table[kind]),
            _ => None,
        };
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
        out.pair_swept[pair] = f;
    }
    for &i in &order.particles {
        let i = i as usize;
        let count = facets.counts[i] as usize;
        out.wall_swept[i] = [Vec3::zeros(); 2];
        if count == 0 {
            continue;
        }
        let law = &model.walls[p.class[i] as usize];
        let r = p.radius[i];
        for (slot, h) in facets.hits[i][..count].iter().enumerate() {
            let n = facets.rot * h.normal;
            let point = facets.rot * h.point;
            let wall_velocity = Vec3::new(-point.y, point.x, 0.0) * facets.wall_omega;
            let cp = ContactPoint {
                n,
                gap: -h.overlap,
                v_rel: v[i] - (w[i] * r).cross(&n) - wall_velocity,
            };
            let after = PairHistory {
                spring: walls[i].spring[slot],
                bridge: false,
            };
            let mut spring = Vec3::zeros();
            let f = swept_correction(law, None, &cp, after, dt, factors[i].spring, &mut spring);
            walls[i].spring[slot] = spring;
            push(&mut v[i], &mut w[i], i, &f, 1.0);
            let c = &mut out.wall_swept[i];
            c[0] += f.force;
            c[1] -= f.n_cross_ft * r;
        }
    }
}
