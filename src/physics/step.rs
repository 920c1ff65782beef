//! One time step: velocity-Verlet (eq. 1) in the LAMMPS `nve/sphere` form, as
//! a short list of named passes over separate data (rapier's pipeline shape):
//!
//! 1. [`Engine::kick_drift_and_find_walls`]: per particle, the first half kick,
//!    the drift, the facets it now touches (drum frame of the new step; only
//!    its listed candidate facets are tested, `FacetCandidates`, and only
//!    the particles that list some are visited), whether its
//!    stability sum can exceed the limit this step, and whether it moved far
//!    enough to need a neighbour rebuild;
//! 2. [`Engine::rebuild_neighbours`], only then: storage re-sorted by cell
//!    (within each thread's block, the blocks cut by planes: `neighbours`),
//!    candidate pairs rebuilt, pair history carried over by particle ids;
//! 3. [`Engine::pair_forces`]: for every candidate pair whether it interacts
//!    (touches, or held a bridge; only the pairs of the chunk's near list are
//!    tested, `NearPairs`, made again every few steps from all candidates
//!    with a thinner skin), and the force of those that do, unscaled,
//!    into their own slots of the pair buffer (history read, not written),
//!    and a bit per interacting pair; dry linear contacts four at a time
//!    (`pair_lanes`, the same bits); from 30,000 particles on it asks the
//!    cache a few pairs ahead for each listed pair's history and second
//!    particle (`prefetch`, hints that change no bit);
//! 4. [`Engine::stability_sums`]: per particle at risk, its stability sum s_i
//!    and guard factors (`damping.rs`); whether any exceeds the limit (skipped
//!    when no particle is at risk). At risk is a particle whose bound, the
//!    largest shares of its candidate pairs (from 30,000 particles on, of
//!    its pairs on pass 3's near lists: `Engine::bound_by_near_lists`) plus
//!    its facet contacts, could exceed the limit;
//! 5. [`Engine::guard_and_commit`]: the few pairs whose s_i or s_j exceeds the
//!    limit recomputed with scaled coefficients; the pair history committed;
//! 6. [`Engine::gather_walls_and_kick`]: per particle, gravity + its pairs'
//!    slots summed in pair order (its partners' ids ascending; the pairs that
//!    do not interact skipped, their force being zero) + its facet contacts,
//!    then the second half kick. The entries of the pairs that interact
//!    (one in ten) are marked at the end of pass 3 in a bit per entry; each
//!    chunk visits its set bits in entry order and adds them to their
//!    particles, so that every sum is that of a loop per particle (pass 4's
//!    sums visit the same bits). The facet contacts of the few particles at
//!    a facet follow, in hit order; under the stable treatment, those of a
//!    dry linear wall law on an unscaled particle go four at a time across
//!    particles through the pair kernel's law (`FacetLanes`, the same bits
//!    as `FacetContacts::add`); the facet data of a chunk's particles at a
//!    facet are asked of the cache first, all at once (`prefetch`).
//!
//! Under the `dashpot_sweep` guard ([`DampingTreatment::Swept`]) passes 3-5
//! leave the dashpots out (springs and capillary forces from the half-step
//! velocities, no Coulomb cap), and before pass 6
//! 7. [`Engine::sweep_dashpots`] visits every interacting pair serially in a
//!    fixed order of particle ids (lower id, then higher) and adds its
//!    dashpots and lubrication, unscaled, with the clip and the Coulomb cap
//!    on the total (`physics::sweep`), into the pair's own slot; pass 6 then
//!    visits each particle's facet contacts the same way inside its gather
//!    (they touch no other particle) before the second half kick.
//!
//! Passes 6 and 1 are fused across the step boundary inside
//! `Simulation::run_steps` ([`Engine::step_leaving_gather`]): each chunk of
//! the next step's pass 1 first does this step's pass 6 for its particles,
//! so that their fields are read once for both. Neither pass reads another
//! particle's fields, so the arithmetic of every particle, and its order,
//! is that of the two passes one after the other: the same bits. On the
//! 100,000-particle drum, whose fields do not fit the caches, this took 7 %
//! off the step (`benches/paired.py`, 3 rounds, 2026-12-24); on the
//! 5,000-particle bench drum 1-2.5 %.
//!
//! No pass writes memory another thread reads in the same pass, and every sum
//! runs in a fixed order over fixed chunks, so the result is bitwise
//! independent of the number of threads. Which thread runs which chunks is
//! set in `schedule` (one block of chunks per thread, the same in every
//! pass). [`Engine::step`] returns a
//! [`StepReport`] (per-pass wall-clock times and what happened); buffers live
//! in a [`Workspace`], the contact laws in a [`ContactModel`].

use super::contact::{
    evaluate, normal_parts, ContactLaw, ContactModel, ContactPoint, NormalParts, PairForce,
};
use super::damping::{self, DampingTreatment, GuardMode, GuardScale};
use super::neighbours::{NeighbourList, PairIndex, SECOND};
use super::pair_lanes::{self, DryLinear, LANES};
use super::prefetch;
use super::schedule::{block_bounds, chunks_per_task};
use super::sweep::{self, InteractingInOrder, SweepOrder};
use crate::config::Params;
use crate::geometry::{DrumMesh, FacetHit, Feature, MAX_WALL_HITS};
use crate::model::state::{permuted, PairHistory, Particles, WallContacts, MAX_WALL_CONTACTS};
use crate::model::{State, Vec3};
use nalgebra::Rotation3;
use rayon::prelude::*;
use std::time::Instant;

/// Wall-clock time per pass of the step [s] (one step, or a sum of steps).
#[derive(Debug, Clone, Copy, Default)]
pub struct PhaseTimes {
    pub kick_and_drift: f64,
    pub neighbours: f64,
    pub pair_forces: f64,
    pub walls_and_sums: f64,
    pub rescale_and_commit: f64,
    pub gather_and_kick: f64,
    /// Pass 6 of the step before and pass 1 of this one, fused
    /// (`Engine::step_leaving_gather`, i.e. inside `Simulation::run_steps`):
    /// a step's report then holds it instead of `kick_and_drift`, and holds
    /// no `gather_and_kick` (the pass 6 done alone by `finish_step` at the
    /// end of a stretch of steps is added to the totals there).
    pub gather_kick_drift: f64,
    /// The dashpot sweep's pair visits (`dashpot_sweep` guard only; its
    /// facet visits are timed with pass 6, where they happen:
    /// `gather_and_kick` or `gather_kick_drift`).
    pub dashpot_sweep: f64,
}

impl std::ops::AddAssign for PhaseTimes {
    fn add_assign(&mut self, o: Self) {
        self.kick_and_drift += o.kick_and_drift;
        self.neighbours += o.neighbours;
        self.pair_forces += o.pair_forces;
        self.walls_and_sums += o.walls_and_sums;
        self.rescale_and_commit += o.rescale_and_commit;
        self.gather_and_kick += o.gather_and_kick;
        self.gather_kick_drift += o.gather_kick_drift;
        self.dashpot_sweep += o.dashpot_sweep;
    }
}

/// What one step did (not state: nothing here is read by the next step).
#[derive(Debug, Clone, Copy, Default)]
pub struct StepReport {
    pub times: PhaseTimes,
    /// The neighbour list was rebuilt this step.
    pub rebuilt: bool,
    /// A capillary bridge formed or broke this step.
    pub bridges_changed: bool,
    /// The stability guard scaled at least one contact this step.
    pub guard_acted: bool,
    /// Interacting pairs this step (touching or bridged).
    pub contacts: u64,
    /// Pairs whose coefficients the guard scaled this step.
    pub scaled: u64,
    /// Of those, the pairs whose springs it scaled (all of them under the
    /// `uniform` and `dashpot_sweep` guards; under `dashpots_first` only
    /// where the dashpots alone could not keep the sum within the limit).
    pub springs_scaled: u64,
    /// The smallest guard scale applied this step, spring or dashpot (1 when none).
    pub min_scale: f64,
    /// The smallest spring scale applied this step (1 when none).
    pub min_spring_scale: f64,
}

/// Running totals of step reports (for `drum bench` and the run log).
#[derive(Debug, Clone, Copy, Default)]
pub struct StepTotals {
    pub steps: u64,
    pub times: PhaseTimes,
    pub rebuilds: u64,
    pub guarded_steps: u64,
}

impl StepTotals {
    pub fn add(&mut self, r: &StepReport) {
        self.steps += 1;
        self.times += r.times;
        self.rebuilds += r.rebuilt as u64;
        self.guarded_steps += r.guard_acted as u64;
    }
}

/// What the stability guard did over a span of steps (one rotation in
/// `summary.csv`): a numerical treatment that changes the model, so it is
/// reported, never silent. Integer counts and a minimum, so the tally does
/// not depend on the order it is summed in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardTally {
    /// Interacting pair-steps (touching or bridged pairs, summed over steps).
    pub contact_steps: u64,
    /// Pair-steps whose coefficients the guard scaled.
    pub scaled_steps: u64,
    /// Pair-steps whose springs it scaled (k_n, k_t: the contact's stiffness).
    pub springs_scaled_steps: u64,
    /// The smallest scale applied, spring or dashpot (1 when none).
    pub min_scale: f64,
    /// The smallest spring scale applied (1 when none).
    pub min_spring_scale: f64,
}

impl Default for GuardTally {
    fn default() -> Self {
        GuardTally {
            contact_steps: 0,
            scaled_steps: 0,
            springs_scaled_steps: 0,
            min_scale: 1.0,
            min_spring_scale: 1.0,
        }
    }
}

impl GuardTally {
    pub fn add(&mut self, r: &StepReport) {
        self.contact_steps += r.contacts;
        self.scaled_steps += r.scaled;
        self.springs_scaled_steps += r.springs_scaled;
        self.min_scale = self.min_scale.min(r.min_scale);
        self.min_spring_scale = self.min_spring_scale.min(r.min_spring_scale);
    }

    fn fraction(&self, steps: u64) -> f64 {
        if self.contact_steps == 0 {
            0.0
        } else {
            steps as f64 / self.contact_steps as f64
        }
    }

    /// Fraction of interacting pair-steps the guard scaled.
    pub fn scaled_fraction(&self) -> f64 {
        self.fraction(self.scaled_steps)
    }

    /// Fraction of interacting pair-steps whose springs the guard scaled.
    pub fn springs_scaled_fraction(&self) -> f64 {
        self.fraction(self.springs_scaled_steps)
    }
}

/// What pass 5 scaled: counts and minima, so that the merge does not depend
/// on how the pairs are split among threads.
#[derive(Debug, Clone, Copy, PartialEq)]
struct GuardActed {
    pairs: u64,
    springs: u64,
    min_scale: f64,
    min_spring_scale: f64,
}

impl GuardActed {
    const NOTHING: GuardActed = GuardActed {
        pairs: 0,
        springs: 0,
        min_scale: 1.0,
        min_spring_scale: 1.0,
    };

    fn pair(scale: GuardScale) -> Self {
        GuardActed {
            pairs: 1,
            springs: u64::from(scale.spring < 1.0),
            min_scale: scale.smallest(),
            min_spring_scale: scale.spring,
        }
    }

    fn merge(a: Self, b: Self) -> Self {
        GuardActed {
            pairs: a.pairs + b.pairs,
            springs: a.springs + b.springs,
            min_scale: a.min_scale.min(b.min_scale),
            min_spring_scale: a.min_spring_scale.min(b.min_spring_scale),
        }
    }
}

/// Minimum particle count per parallel task; large enough that scheduling
/// costs little, small enough to balance 2 threads on a few thousand particles.
const MIN_TASK: usize = 128;

/// Pairs per chunk of the pair pass (fixed, like [`PARTICLE_CHUNK`]; at
/// most 2^16, as pass 3 lists a chunk's pairs by u16).
const PAIR_CHUNK: usize = 4 * MIN_TASK;
// A chunk's interaction bits are whole words of `Workspace::pair_interacts`,
// so that no two chunks (threads) write one word; pass 3 lists a chunk's
// pairs by u16.
const _: () = assert!(PAIR_CHUNK.is_multiple_of(64) && PAIR_CHUNK <= 1 << 16);
// The per-particle passes list a chunk's particles by u8 (`list_chunk`).
const _: () = assert!(PARTICLE_CHUNK <= 1 << 8);

/// `Workspace::pair_slot` of a pair that does not interact.
pub const NO_SLOT: u32 = u32::MAX;

/// Particles per chunk of a per-particle pass. Fixed, never derived from
/// the thread count: the chunks only set which particles a task handles and
/// no sum crosses them today, but a reduction added over chunks later would
/// then still be independent of the thread count.
pub const PARTICLE_CHUNK: usize = 192;

/// Length of the chunks a particle pass over `n` particles is cut into.
fn chunk_len(_n: usize) -> usize {
    PARTICLE_CHUNK
}

/// The storage index at which each thread's block of a particle pass
/// starts (rayon's halving of the particle chunks, `schedule::block_bounds`),
/// and the particle count at the end: one block on one thread, and where
/// the thread count is not a power of two (the passes are then balanced
/// chunk by chunk, with no blocks to keep apart).
fn particle_block_starts(n: usize) -> Vec<usize> {
    let chunk = chunk_len(n);
    let threads = rayon::current_num_threads();
    if threads < 2 || !threads.is_power_of_two() {
        return vec![0, n];
    }
    block_bounds(n.div_ceil(chunk), chunks_per_task(n, chunk))
        .into_iter()
        .map(|c| (c * chunk).min(n))
        .collect()
}

/// The particles `k` in `0..len` of one particle chunk (`len` <=
/// [`PARTICLE_CHUNK`]) for which `keep(k)`, in ascending order, listed
/// without a branch: where a pass needs only a few of a chunk's particles,
/// a test per particle mispredicts at each of them.
#[inline(always)]
fn list_chunk(len: usize, mut keep: impl FnMut(usize) -> bool) -> ChunkList {
    let mut list = ChunkList {
        at: [0; 256],
        len: 0,
    };
    for k in 0..len {
        list.at[usize::from(list.len as u8)] = k as u8;
        list.len += usize::from(keep(k));
    }
    list
}

/// What [`list_chunk`] lists.
struct ChunkList {
    /// Chunk positions (indexed by a u8, so without bounds checks).
    at: [u8; 256],
    len: usize,
}

impl ChunkList {
    fn iter(&self) -> impl Iterator<Item = usize> + '_ {
        self.at[..self.len].iter().map(|&k| usize::from(k))
    }
}

/// Asks the cache for what pass 3 reads of listed pair `k` through its
/// index: its history and its second particle's kinematics (the first's
/// are read in storage order).
#[inline(always)]
fn prefetch_pair(p: &Particles, pairs: &[[u32; 2]], hist: &[PairHistory], k: usize) {
    let j = pairs[k][1] as usize;
    prefetch::item(hist, k);
    prefetch::item(&p.position, j);
    prefetch::item(&p.velocity, j);
    prefetch::item(&p.angular_velocity, j);
}

/// Each candidate pair's largest stability share [kg] (`GuardTables::
/// pair_share_bound`): that of its class pair, with lubrication at contact
/// where both particles are wet.
fn pair_share_bounds(
    p: &Particles,
    pairs: &[[u32; 2]],
    guard: &GuardTables,
    n_classes: usize,
) -> Vec<f64> {
    let (share_max, share_max_wet) = (&guard.pair_share_max, &guard.pair_share_max_wet);
    pairs
        .par_iter()
        .with_min_len(1024)
        .map(|&[a, b]| {
            let (a, b) = (a as usize, b as usize);
            let table = if p.wet[a] && p.wet[b] {
                share_max_wet
            } else {
                share_max
            };
            table[p.class[a] as usize * n_classes + p.class[b] as usize]
        })
        .collect()
}

/// Each particle's pair bound (`GuardTables::pair_bound`): the largest
/// shares of its candidate pairs (`GuardTables::pair_share_bound`, through
/// the entries of `index`) for which `counted(pair)` holds, summed in entry
/// order as if every one of them touched; and [`at_risk`] of it without
/// facets.
fn pair_bounds(
    p: &Particles,
    index: &PairIndex,
    guard: &GuardTables,
    counted: impl Fn(usize) -> bool + Sync,
) -> (Vec<f64>, Vec<bool>) {
    let (share_bound, wall_share) = (&guard.pair_share_bound, &guard.wall_share);
    (0..p.len())
        .into_par_iter()
        .with_min_len(256)
        .map(|i| {
            let mut bound = 0.0;
            for &e in &index.entries[index.offsets[i] as usize..index.offsets[i + 1] as usize] {
                let pair = (e & !SECOND) as usize;
                if counted(pair) {
                    bound += share_bound[pair];
                }
            }
            (
                bound,
                at_risk(bound, 0, wall_share[p.class[i] as usize], p.mass[i]),
            )
        })
        .unzip()
}

/// Pass 3's listing of the pairs `near` of a chunk (indices in the chunk,
/// ascending) that may interact (touching by `pair_at`'s reach test, NaN
/// included, or with `BRIDGES` also bridged) into `listed`, without a
/// branch; returns their number. Each of them is given no slot and the
/// fresh history, which pass 3 then overwrites for those that interact.
/// Without `BRIDGES` (no particle is wet, so no pair is bridged) the bridge
/// flags are not read.
#[inline(always)]
fn list_interacting<const BRIDGES: bool>(
    p: &Particles,
    pairs: &[[u32; 2]],
    hist: &[PairHistory],
    slot: &mut [u32],
    next: &mut [PairHistory],
    near: &[u16],
    listed: &mut [u16; PAIR_CHUNK],
) -> usize {
    let n = pairs.len();
    let (hist, slot, next) = (&hist[..n], &mut slot[..n], &mut next[..n]);
    let mut count = 0;
    for &k in near {
        let k = usize::from(k);
        let (d2, rsum) = dist2_and_rsum(p, pairs[k]);
        let out_of_reach = d2 >= rsum * rsum;
        listed[count % PAIR_CHUNK] = k as u16;
        count += usize::from(!out_of_reach | (BRIDGES && hist[k].bridge));
        slot[k] = NO_SLOT;
        next[k] = PairHistory::default();
    }
    count
}

/// The squared centre distance [m^2] and the radius sum [m] of a pair of
/// storage particles, as `pair_at` computes them.
#[inline(always)]
fn dist2_and_rsum(p: &Particles, [i, j]: [u32; 2]) -> (f64, f64) {
    let (i, j) = (i as usize, j as usize);
    let d = p.position[i] - p.position[j];
    (d.norm_squared(), p.radius[i] + p.radius[j])
}

/// Makes a chunk's near list (`NearPairs`): every pair of the chunk within
/// r_i + r_j + `near_skin` (NaN included) or holding any history (a spring
/// of any bits, or a bridge) goes into `near`, in ascending order, without
/// a branch; returns their number. Every pair of the chunk is given no slot
/// and the fresh history, as `list_interacting` gives those it visits: a
/// pair left out then keeps them (and both history buffers keep the fresh
/// history) until the lists are made again, as no pass writes them for a
/// pair that does not interact.
fn make_near_list(
    p: &Particles,
    pairs: &[[u32; 2]],
    hist: &[PairHistory],
    slot: &mut [u32],
    next: &mut [PairHistory],
    near_skin: f64,
    near: &mut [u16],
) -> usize {
    let n = pairs.len();
    let (hist, slot, next) = (&hist[..n], &mut slot[..n], &mut next[..n]);
    let near = &mut near[..PAIR_CHUNK];
    let mut count = 0;
    for k in 0..n {
        let (d2, rsum) = dist2_and_rsum(p, pairs[k]);
        let reach = rsum + near_skin;
        let h = &hist[k];
        // (By the bits: a spring of -0 compares equal to the fresh +0 but
        // would come back through the buffer swap.)
        let held = h.bridge | (h.spring.iter().fold(0, |a, c| a | c.to_bits()) != 0);
        near[count % PAIR_CHUNK] = k as u16;
        let out_of_reach = d2 >= reach * reach;
        count += usize::from(!out_of_reach | held);
        slot[k] = NO_SLOT;
        next[k] = PairHistory::default();
    }
    count
}

/// Sets in `bits` (one per entry of `index.entries`, cleared first) the
/// bits of both entries of every pair whose bit is set in `interacts` (one
/// per pair, pass 3). A serial loop over the few pairs that interact (one in
/// ten; a few microseconds a step), as one pair's entries lie in any
/// particle chunks. With it, the passes that visit a particle's
/// interacting entries do so by set bits, without a branch per entry: where
/// each chunk scanned all its entries for the live ones, the gather took 1.3
/// times as long (`benches/paired.py`, 1 thread).
fn mark_live_entries(index: &PairIndex, interacts: &[u64], bits: &mut Vec<u64>) {
    bits.clear();
    bits.resize(index.entries.len().div_ceil(64), 0);
    for (w, &word) in interacts.iter().enumerate() {
        let mut pairs = word;
        while pairs != 0 {
            let k = w * 64 + pairs.trailing_zeros() as usize;
            pairs &= pairs - 1;
            for q in index.pair_entries[k] {
                bits[q as usize / 64] |= 1 << (q % 64);
            }
        }
    }
}

/// Calls `visit` with every entry position q in `q0..q1` whose bit is set
/// in `bits` (`mark_live_entries`), in ascending order: a particle's
/// entries in that range are then visited in entry order.
#[inline(always)]
fn for_each_live_entry(bits: &[u64], q0: usize, q1: usize, mut visit: impl FnMut(usize)) {
    let words = q0 / 64..q1.div_ceil(64);
    for (&word, w) in bits[words.clone()].iter().zip(words) {
        let mut set = word;
        // (Only the entries of the range.)
        if w == q0 / 64 {
            set &= u64::MAX << (q0 % 64);
        }
        if w == q1 / 64 {
            set &= (1u64 << (q1 % 64)).wrapping_sub(1);
        }
        while set != 0 {
            visit(w * 64 + set.trailing_zeros() as usize);
            set &= set - 1;
        }
    }
}

const EMPTY_HIT: FacetHit = FacetHit {
    facet: 0,
    overlap: 0.0,
    normal: Vec3::new(0.0, 0.0, 0.0),
    point: Vec3::new(0.0, 0.0, 0.0),
    feature: Feature::Face,
};

/// Per-step buffers and caches of the step (overwritten every step, or, the
/// near lists and facet candidates, made again when stale); never state.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    /// Force of each interacting candidate pair (pass 3; rescaled in pass 5),
    /// at its `pair_slot`; stale elsewhere.
    pair_force: Vec<PairForce>,
    /// Where the forces and shares of a pair that interacts this step
    /// (touching or bridged; pass 3) are kept, [`NO_SLOT`] for the others,
    /// which is how every later pass tells them apart: the pairs of pass-3 chunk c that
    /// interact fill the slots from c x [`PAIR_CHUNK`] on, in the order
    /// pass 3 evaluates them, so the one in ten that interact lie together.
    /// Spread over the slots of every candidate, the gather's reads missed
    /// the cache; packed, they fit it. The slots depend on the chunks
    /// alone, never on the threads, and a value's slot changes none of its bits.
    /// The force of a pair without a slot would be exactly zero, so the
    /// gather and the sums skip it: adding a zero changes no sum that does
    /// not hold -0 (and no sum here does: they start at gravity x mass,
    /// whose g is not zero, or at a share >= +0), and nine in ten
    /// candidates of a flowing drum do not touch.
    pair_slot: Vec<u32>,
    /// One bit per candidate pair, set where it has a slot (pass 3), from
    /// which `mark_live_entries` marks the entries of the pairs that
    /// interact (a 64th of the slots' reads).
    pair_interacts: Vec<u64>,
    /// Per class pair, `pair_lanes`' coefficients under the current
    /// treatment where the kernel serves (refilled by pass 3 in place).
    lane_laws: Vec<Option<DryLinear>>,
    /// Per class, `pair_lanes`' coefficients of its facet contacts where
    /// the kernel serves them (stable treatment only; refilled in place by
    /// `Engine::prepare_gather` before every pass 6).
    wall_lane_laws: Vec<Option<DryLinear>>,
    /// Pair history after this step (committed in pass 5).
    pair_next: Vec<PairHistory>,
    /// Each interacting pair's stability share (pass 3), at its
    /// `pair_slot`; stale elsewhere (the sums skip the other pairs).
    pair_share: Vec<f64>,
    /// Its spring part (pass 3, at its slot; written only for the
    /// `dashpots_first` guard).
    pair_spring_share: Vec<f64>,
    /// Per-particle guard factors from the stability sums s_i (pass 4;
    /// unscaled where s_i is within the limit or not computed).
    guard_factor: Vec<GuardScale>,
    /// Facet contacts found in pass 1 (valid up to `wall_hit_count`).
    wall_hits: Vec<[FacetHit; MAX_WALL_CONTACTS]>,
    wall_hit_count: Vec<u8>,
    /// `state.walls[i].len`, kept compact so that pass 6 skips the many
    /// particles with no facet contact without touching their history.
    wall_history_count: Vec<u8>,
    /// The facets each particle can touch until the next refresh (a cache:
    /// see [`FacetCandidates`]).
    facets: FacetCandidates,
    /// Per particle, the half kick's factors dt/(2 m) [s/kg] and dt/(2 I)
    /// [s/(kg m^2)]: the very quotients the kicks of passes 1 and 6 took
    /// each step (a cache, so it changes no bit), kept because four
    /// divisions per particle cost as much as the rest of the two kicks.
    /// Made again whenever storage is re-sorted (every neighbour build) or
    /// the particle count changes; empty after `invalidate_neighbours`. The
    /// engine's dt is fixed (a change of dt builds a new engine).
    kick_factors: Vec<[f64; 2]>,
    /// The dashpot sweep's fixed order (made at the first sweep after each
    /// build; `dashpot_sweep` only).
    sweep_order: SweepOrder,
    /// The dashpot sweep's interacting pairs of this step, in its order.
    sweep_interacting: InteractingInOrder,
    /// The velocities and spins the sweep's visits move (storage order;
    /// the half-step ones before it), read by the facet visits of pass 6.
    sweep_velocity: Vec<Vec3>,
    sweep_angular_velocity: Vec<Vec3>,
    /// A bit per entry of `PairIndex::entries`, set at both entries of
    /// every pair that interacts (`mark_live_entries`, at the end of pass 3),
    /// by which passes 4 and 6 visit a particle's interacting entries.
    live_entry_bits: Vec<u64>,
    /// Pass 3's near lists (a cache: see [`NearPairs`]).
    near: NearPairs,
    /// A bit per candidate pair on them, set when they are made
    /// (`Engine::bound_by_near_lists`).
    near_bits: Vec<u64>,
}

/// Pass 3's near lists: per pass-3 chunk, the candidate pairs that can
/// interact before the lists are made again, so that pass 3 tests those
/// (about half the candidates on the bench drum) instead of every
/// candidate of the Verlet list, a two-level Verlet list. A cache that
/// changes no bit: a pair left out is farther than r_i + r_j + near skin
/// apart and holds no history when the lists are made, so it does not
/// touch (and cannot have formed a bridge, which forms at contact) while
/// no particle has moved half the near skin, and its result is the one it
/// gets when listed: no slot and the fresh history (`make_near_list`).
/// Made again at every neighbour build and whenever `travel` reaches 0.99
/// of half the near skin (1 % for rounding).
#[derive(Debug, Clone, Default)]
struct NearPairs {
    /// Per chunk, [`PAIR_CHUNK`] places; the first `count[c]` hold its near
    /// pairs' indices in the chunk, ascending.
    local: Vec<u16>,
    count: Vec<u16>,
    /// `NeighbourList::builds` when they were made (`None`: not made).
    build: Option<u64>,
    /// The near skin they were made with [m].
    skin: f64,
    /// How many times they were made (for tests and benchmarks).
    made: u64,
    /// An upper bound of how far any particle has moved since they were
    /// made [m]: the sum over the steps of max_i |v_i| dt (pass 1's drift),
    /// NaN once a velocity is not a number (so that they are made again).
    travel: f64,
}

impl NearPairs {
    fn stale(&self, builds: u64, chunks: usize, near_skin: f64) -> bool {
        // (False also when the travel is not a number.)
        let within = 2.0 * self.travel <= 0.99 * near_skin;
        self.build != Some(builds)
            || self.count.len() != chunks
            || self.skin != near_skin
            || !within
    }
}

/// Fills `out` with dt/(2 m) and dt/(2 I) of every particle
/// (`Workspace::kick_factors`), reusing its storage.
fn fill_kick_factors(out: &mut Vec<[f64; 2]>, p: &Particles, dt: f64) {
    let half = 0.5 * dt;
    out.resize(p.len(), [0.0; 2]);
    out.par_iter_mut()
        .with_min_len(MIN_TASK)
        .zip(p.mass.par_iter().zip(&p.inertia))
        .for_each(|(k, (&m, &inertia))| *k = [half / m, half / inertia]);
}

/// Facet candidates listed per particle, so that pass 1 tests a few
/// triangles (none for the many particles far from every wall) instead of
/// searching the mesh. A cache that changes no bit: `DrumMesh::contacts_among`
/// gives what `DrumMesh::contacts` gives whenever the list holds every facet
/// the sphere touches, which the margin guarantees. Refreshed at every
/// neighbour build and whenever the drum has turned far enough since the last
/// refresh; between two refreshes a particle moves at most one skin (half a
/// skin on each side of its build position, or a rebuild follows and finds
/// its facets again) and the drum turns it by at most half a skin, so the
/// list is made with the reach r + 1.5 skin (plus 1 % of a skin for rounding).
#[derive(Debug, Clone, Default)]
struct FacetCandidates {
    ids: Vec<[u16; MAX_WALL_HITS]>,
    /// Number of valid `ids`, or [`FacetCandidates::SEARCH`] where more
    /// facets are in reach than a list holds (the particle searches the mesh).
    count: Vec<u8>,
    /// Drum angle of the last refresh [rad]; `None` before the first.
    angle: Option<f64>,
}

impl FacetCandidates {
    const SEARCH: u8 = u8::MAX;
    /// Reach beyond the radius, in skins.
    const MARGIN_SKINS: f64 = 1.51;
    /// Particle `i`'s facet contacts at lab-frame position `x` (`to_drum`
    /// turns it into the drum frame): among its listed candidates, or by
    /// searching the mesh where its list overflowed (pass 1 calls it only
    /// for particles that list some).
    #[inline]
    fn contacts(
        &self,
        mesh: &DrumMesh,
        i: usize,
        to_drum: &Rotation3<f64>,
        x: Vec3,
        r: f64,
        out: &mut [FacetHit],
    ) -> u8 {
        let k = self.count[i];
        (match k {
            0 => 0,
            Self::SEARCH => mesh.contacts(to_drum * x, r, out),
            _ => mesh.contacts_among(to_drum * x, r, &self.ids[i][..k as usize], out),
        }) as u8
    }
}

/// `v`, or -v when `negate`, without a branch: the sign bits flipped, which
/// is exactly -v (and so bitwise what v x -1 was, which this replaced).
#[inline(always)]
fn negated_if(v: Vec3, negate: bool) -> Vec3 {
    let mask = u64::from(negate) << 63;
    v.map(|c| f64::from_bits(c.to_bits() ^ mask))
}

/// A-priori stability shares and the particles they put at risk.
#[derive(Debug, Clone, Default)]
struct GuardTables {
    /// Stability share of one facet contact per class [kg]. Under the
    /// `dashpot_sweep` guard, this and the pair tables hold the springs' shares alone.
    wall_share: Vec<f64>,
    /// Its spring part per class [kg].
    wall_spring_share: Vec<f64>,
    /// Largest stability share of a particle pair per class pair [kg].
    pair_share_max: Vec<f64>,
    /// The same for a pair of wet particles (with lubrication at contact).
    pair_share_max_wet: Vec<f64>,
    /// Per candidate pair, the largest share it can add [kg] (set at builds).
    pair_share_bound: Vec<f64>,
    /// Per particle, the largest share its candidate pairs can add [kg],
    /// every one of them touching: all of them at builds, (from
    /// `Engine::near_bound_min_particles` on) those on pass 3's
    /// near lists when these are made (`Engine::bound_by_near_lists`).
    pair_bound: Vec<f64>,
    /// Per particle, [`at_risk`] with no facet contact (set at builds): the
    /// answer for the many particles that touch no facet, without the
    /// division.
    at_risk_without_walls: Vec<bool>,
    /// Particles whose stability sum could exceed the limit this step: the
    /// pair bound plus their facet contacts of this step (set in pass 1, and
    /// after a build); only these need their exact sum.
    at_risk: Vec<bool>,
    /// Whether any particle is at risk this step; when none is, the stability
    /// sums and the rescale pass are skipped and the pass-3 history is final.
    any_at_risk: bool,
    /// Some guard factor is not `UNSCALED` (reset before a step that skips
    /// the sums).
    factors_set: bool,
}

/// The a-priori test of `GuardTables::at_risk`: pair bound plus facet
/// contacts over the mass, against the limit less a relative 1e-12, so that
/// the rounding of a sum taken in another order can never hide a particle
/// whose exact sum (`Engine::stability_sums`) exceeds the limit.
/// A law without a bound (Hertz-Mindlin: `f64::INFINITY`) puts every
/// particle at risk, so that its exact sums are always computed.
#[inline]
fn at_risk(pair_bound: f64, walls: u8, wall_share: f64, mass: f64) -> bool {
    if !(pair_bound.is_finite() && wall_share.is_finite()) {
        return true;
    }
    (pair_bound + walls as f64 * wall_share) / mass > damping::STABILITY_LIMIT * (1.0 - 1e-12)
}

#[derive(Clone)]
pub struct Engine {
    pub params: Params,
    /// The contact laws of every kind of contact (`contact.rs`).
    pub model: ContactModel,
    pub mesh: DrumMesh,
    /// Candidate pairs: a cache, rebuilt when particles moved half the skin.
    pub neighbours: NeighbourList,
    /// Gravitational acceleration [m/s^2]; (0, -g, 0) from the config.
    pub gravity: Vec3,
    /// How dashpot coefficients enter the step: `Swept` under the
    /// `dashpot_sweep` guard, else `Stable`, unless a test wants to show what
    /// the plain explicit update does (`Explicit`).
    pub damping_treatment: DampingTreatment,
    /// How the guard splits the stability budget (`time.guard`).
    pub guard_mode: GuardMode,
    /// The near skin of pass 3's near lists [m] (`NearPairs`; a cache's
    /// size, so any value >= 0 gives the same bits, also when changed
    /// between steps: lists made with another skin are made again):
    /// [`NEAR_SKIN_PER_SKIN`] of the Verlet skin unless set otherwise
    /// (`drum bench --near-skin-per-skin`, tests).
    pub near_skin: f64,
    /// From how many particles pass 3 asks the cache ahead for its pairs'
    /// scattered data (`prefetch`): [`prefetch::MIN_PARTICLES`] unless set
    /// otherwise (tests, to cover the hints on small drums). A hint only:
    /// any value gives the same bits.
    pub prefetch_min_particles: usize,
    /// From how many particles the guard's bound is taken over the near
    /// pairs each time pass 3 makes its near lists
    /// (`Engine::bound_by_near_lists`; below it, over all candidates at
    /// builds): [`NEAR_BOUND_MIN_PARTICLES`] unless set otherwise (tests).
    /// Either bound gives the same bits.
    pub near_bound_min_particles: usize,
    guard: GuardTables,
    work: Workspace,
    /// The last step's pass 6 is yet to be done (`step_leaving_gather`).
    gather_pending: bool,
}

/// From how many particles the guard's bound follows the near lists
/// (`Engine::near_bound_min_particles`). Paired over the bound of all
/// candidates (`benches/paired.py`, 1 thread, 2026-12-24): on the
/// 100,000-particle drum the stability sums took 0.14 of their time and the
/// step 0.957 (10 rounds of 150 steps); on the 5000-particle bench drum
/// the sums 0.19, but the bound made again at every remake cost the pair
/// pass 17 % and the step 1.019 (12 rounds of 2000 steps).
pub const NEAR_BOUND_MIN_PARTICLES: usize = 30_000;

/// The near skin / the Verlet skin (`Engine::near_skin`). Measured on the
/// bench drum (`benches/paired.py`, 1 thread, 3000 steps, 5 rounds, over
/// the step without near lists): 0.1 and 0.15 the step 0.96 (pair forces
/// 0.88), 0.25 0.98 (there 62 % of the candidates are near, made every 13
/// steps; at 0.1 46 %, every 8); 0.05 slower.
pub const NEAR_SKIN_PER_SKIN: f64 = 0.15;

/// The force of pair (i, j) of storage particles, from the particle arrays.
/// Every operation is exactly antisymmetric under swapping i and j, and the
/// laws of classes (a, b) and (b, a) are the same bits (`ContactModel::new`
/// mirrors them), so the result does not depend on storage order; only the
/// stored spring's sign does, which `State::active_contacts_by_id` and
/// `rebuild_neighbours` account for.
/// `None` when the pair neither touches nor holds a bridge: its result is
/// then the zero `ContactResult` (no force, no share, fresh history).
#[inline(always)]
fn pair_at(
    model: &ContactModel,
    p: &Particles,
    i: usize,
    j: usize,
    hist: &PairHistory,
    scale: GuardScale,
    treatment: DampingTreatment,
) -> Option<super::contact::ContactResult> {
    let d = p.position[i] - p.position[j];
    let rsum = p.radius[i] + p.radius[j];
    let dist2 = d.norm_squared();
    if dist2 >= rsum * rsum && !hist.bridge {
        return None;
    }
    let dist = dist2.sqrt();
    let n = d / dist;
    let cp = ContactPoint {
        n,
        gap: dist - rsum,
        v_rel: p.velocity[i]
            - p.velocity[j]
            - (p.angular_velocity[i] * p.radius[i] + p.angular_velocity[j] * p.radius[j]).cross(&n),
    };
    let (a, b) = (p.class[i], p.class[j]);
    let kind = model.kind(a, b);
    let wet = model.wet_between((a, p.wet[i]), (b, p.wet[j]));
    Some(evaluate(
        &model.pairs[kind],
        wet,
        &cp,
        *hist,
        model.dt,
        scale,
        treatment,
    ))
}

/// Pass 1's inputs, shared by its chunks: the first half kick and drift,
/// the facet contacts at the new positions, in the drum frame of this step,
/// and each particle's risk.
struct Drift<'a> {
    dt: f64,
    /// Lab frame to drum frame at this step.
    to_drum: Rotation3<f64>,
    mesh: &'a DrumMesh,
    facets: &'a FacetCandidates,
    fixed: FixedFields<'a>,
    /// Whether `reference` holds the positions at the last neighbour build.
    have_reference: bool,
    reference: &'a [Vec3],
    /// The squared displacement since the build that makes a rebuild [m^2].
    limit: f64,
    /// Whether `pair_bound` and `risk_without_walls` hold each particle's
    /// pair bound and risk without facets (after a build); `wall_share` is
    /// per class a facet contact's share.
    have_bounds: bool,
    pair_bound: &'a [f64],
    risk_without_walls: &'a [bool],
    wall_share: &'a [f64],
}

/// The per-particle fields that passes 1 and 6 read and no pass of a step
/// changes (storage order; made again at each neighbour build).
#[derive(Clone, Copy)]
struct FixedFields<'a> {
    /// dt/(2 m) and dt/(2 I) per particle (`Workspace::kick_factors`).
    half_kick: &'a [[f64; 2]],
    mass: &'a [f64],
    radius: &'a [f64],
    inertia: &'a [f64],
    class: &'a [u8],
}

/// One particle chunk's fields as pass 1 reads and moves them.
struct DriftChunk<'c> {
    /// Storage index of the chunk's first particle.
    first: usize,
    xs: &'c mut [Vec3],
    vs: &'c mut [Vec3],
    ws: &'c mut [Vec3],
    f: &'c [Vec3],
    t: &'c [Vec3],
    hits: &'c mut [[FacetHit; MAX_WALL_CONTACTS]],
    counts: &'c mut [u8],
    risks: &'c mut [bool],
}

impl Drift<'_> {
    /// Pass 1 over one chunk: whether a particle moved far enough for a
    /// rebuild, whether any is at risk, and the bits of the largest |v|^2.
    fn chunk(&self, c: DriftChunk) -> (bool, bool, u64) {
        let (have_reference, have_bounds, dt) = (self.have_reference, self.have_bounds, self.dt);
        let mut far = !have_reference || !have_bounds;
        let mut risky = false;
        // This chunk's particles, every slice of the same length, so that
        // the loop needs no bounds checks.
        let (first, len) = (c.first, c.xs.len());
        let range = first..first + len;
        let (f, t) = (&c.f[..len], &c.t[..len]);
        let fixed = &self.fixed;
        let (m, half_kick) = (&fixed.mass[range.clone()], &fixed.half_kick[range.clone()]);
        let (r, class) = (&fixed.radius[range.clone()], &fixed.class[range.clone()]);
        let listed = &self.facets.count[range.clone()];
        let (xs, vs, ws) = (c.xs, &mut c.vs[..len], &mut c.ws[..len]);
        let (hits, counts, risks) = (
            &mut c.hits[..len],
            &mut c.counts[..len],
            &mut c.risks[..len],
        );
        let reference = if have_reference {
            &self.reference[range.clone()]
        } else {
            &[]
        };
        let (pair_bound, risk_without_walls) = if have_bounds {
            (
                &self.pair_bound[range.clone()],
                &self.risk_without_walls[range],
            )
        } else {
            (&[][..], &[][..])
        };
        // Every particle: the kick and drift, and its risk as if it touched
        // no facet.
        for k in 0..len {
            let (x, v, w) = (&mut xs[k], &mut vs[k], &mut ws[k]);
            let [over_m, over_inertia] = half_kick[k];
            *v += f[k] * over_m;
            *w += t[k] * over_inertia;
            *x += *v * dt;
            counts[k] = 0;
            far |= have_reference && (*x - reference[k]).norm_squared() > self.limit;
            if have_bounds {
                risks[k] = risk_without_walls[k];
            }
        }
        // The facet contacts at the new positions of the few that list
        // candidates, and the risk of those that touch one.
        for k in list_chunk(len, |k| listed[k] != 0).iter() {
            counts[k] = self.facets.contacts(
                self.mesh,
                first + k,
                &self.to_drum,
                xs[k],
                r[k],
                &mut hits[k],
            );
            if have_bounds && counts[k] > 0 {
                let share = self.wall_share[class[k] as usize];
                risks[k] = at_risk(pair_bound[k], counts[k], share, m[k]);
            }
        }
        if have_bounds {
            risky = risks.iter().any(|&r| r);
        }
        // The largest |v|^2 of the drift (for pass 3's near lists), by its
        // bits: for numbers >= +0 their order, and any NaN above +inf, so
        // that a NaN wins. (In its own loop: inside the kick's, it slowed
        // the pass by a third; here by a twelfth.)
        let speed2_max = vs
            .iter()
            .map(|v| v.norm_squared().to_bits())
            .fold(0, u64::max);
        (far, risky, speed2_max)
    }
}

/// Pass 6's inputs, shared by its chunks: the pair forces of this step
/// (pass 3, rescaled in pass 5), its facet contacts (pass 1) in the drum
/// frame of this step, and the kick.
struct Gather<'a> {
    facet_contacts: FacetContacts<'a>,
    gravity: Vec3,
    /// Whether to kick (not for `Engine::initial_forces`).
    kick: bool,
    index: &'a PairIndex,
    /// The entries of the pairs that interact (`mark_live_entries`).
    entry_bits: &'a [u64],
    /// The forces of the pairs that interact, at their `slots`.
    buffer: &'a [PairForce],
    slots: &'a [u32],
    factors: &'a [GuardScale],
    /// Per class, the facet lanes' law where it serves (`Engine::prepare_gather`).
    wall_lane_laws: &'a [Option<DryLinear>],
    fixed: FixedFields<'a>,
}

/// One particle chunk's fields as pass 6 reads and sets them.
struct GatherChunk<'c> {
    /// Storage index of the chunk's first particle.
    first: usize,
    fs: &'c mut [Vec3],
    ts: &'c mut [Vec3],
    vs: &'c mut [Vec3],
    ws: &'c mut [Vec3],
    wall_hists: &'c mut [WallContacts],
    history_counts: &'c mut [u8],
    /// The sweep's velocities (read and moved by its facet visits; swept only).
    svs: &'c mut [Vec3],
    sws: &'c mut [Vec3],
    hits: &'c [[FacetHit; MAX_WALL_CONTACTS]],
    hit_counts: &'c [u8],
}

impl Gather<'_> {
    /// Pass 6 over one chunk.
    fn chunk(&self, c: GatherChunk) {
        let fc = &self.facet_contacts;
        let (stable, swept) = (
            fc.treatment != DampingTreatment::Explicit,
            fc.treatment == DampingTreatment::Swept,
        );
        let (index, buffer, slots) = (self.index, self.buffer, self.slots);
        // This chunk's particles, every slice of the same length, so that
        // the loop needs no bounds checks.
        let (first, len) = (c.first, c.fs.len());
        let range = first..first + len;
        let fixed = &self.fixed;
        let (r, m) = (&fixed.radius[range.clone()], &fixed.mass[range.clone()]);
        let inertia = &fixed.inertia[range.clone()];
        let (half_kick, class) = (&fixed.half_kick[range.clone()], &fixed.class[range.clone()]);
        let (hits, hit_counts) = (&c.hits[..len], &c.hit_counts[..len]);
        let factors = &self.factors[range];
        let fs = c.fs;
        let (ts, vs, ws) = (&mut c.ts[..len], &mut c.vs[..len], &mut c.ws[..len]);
        let (wall_hists, history_counts) = (&mut c.wall_hists[..len], &mut c.history_counts[..len]);
        let (svs, sws) = (c.svs, c.sws);
        // Per particle: gravity, then its pairs' forces in entry order (the
        // set bits of the chunk's entry range, in ascending order), so that
        // each sum is the one a loop over the particle's entries would make.
        for k in 0..len {
            fs[k] = self.gravity * m[k];
            ts[k] = Vec3::zeros();
        }
        let (q0, q1) = (
            index.offsets[first] as usize,
            index.offsets[first + len] as usize,
        );
        for_each_live_entry(self.entry_bits, q0, q1, |q| {
            let (e, k) = (index.entries[q], index.owner[q] as usize - first);
            let pf = &buffer[slots[(e & !SECOND) as usize] as usize];
            // +f on the pair's first particle, -f on its second.
            fs[k] += negated_if(pf.force, e & SECOND != 0);
            ts[k] -= pf.n_cross_ft * r[k];
        });
        // Then the facets of the few particles that touch one or did last
        // step.
        let at_walls = list_chunk(len, |k| hit_counts[k] | history_counts[k] != 0);
        // (Few and far apart: their facet data asked for all at once.)
        for k in at_walls.iter() {
            prefetch::whole_item(wall_hists, k);
            prefetch::item(&hits[k], 0);
        }
        let mut lanes = FacetLanes::new();
        let mut sums = FacetSums {
            force: fs,
            torque: ts,
            history: wall_hists,
            radius: r,
        };
        for k in at_walls.iter() {
            let hit_count = hit_counts[k] as usize;
            let lane_law = self.wall_lane_laws[class[k] as usize]
                .filter(|_| factors[k] == GuardScale::UNSCALED);
            if let Some(law) = lane_law {
                history_counts[k] =
                    lanes.queue(fc, law, k, (vs[k], ws[k]), &hits[k][..hit_count], &mut sums);
                continue;
            }
            let scale = if stable {
                factors[k]
            } else {
                GuardScale::UNSCALED
            };
            let sweep = if swept {
                Some((&mut svs[k], &mut sws[k], m[k], inertia[k]))
            } else {
                None
            };
            history_counts[k] = fc.add(
                class[k],
                r[k],
                (vs[k], ws[k]),
                scale,
                &hits[k][..hit_count],
                &mut sums.history[k],
                (&mut sums.force[k], &mut sums.torque[k]),
                sweep,
            );
        }
        lanes.flush(fc.dt, &mut sums);
        if self.kick {
            for k in 0..len {
                let [over_m, over_inertia] = half_kick[k];
                vs[k] += fs[k] * over_m;
                ws[k] += ts[k] * over_inertia;
            }
        }
    }
}

/// What pass 6 needs to turn one particle's facet contacts of this step
/// (found in pass 1, drum frame) into forces in the lab frame.
struct FacetContacts<'a> {
    /// Drum frame to lab frame.
    rot: Rotation3<f64>,
    /// The drum's angular velocity [rad/s].
    wall_omega: f64,
    /// The contact law of each class with a facet.
    laws: &'a [ContactLaw],
    dt: f64,
    treatment: DampingTreatment,
}

impl FacetContacts<'_> {
    /// Adds the forces and torques of `hits` (a particle of class `class`,
    /// radius `r`, velocity v and angular velocity w) to its `(force,
    /// torque)` sums, in hit order, and replaces `history` by the springs of
    /// this step; returns their number. Under the dashpot sweep, `swept`
    /// holds the particle's velocity and spin as the sweep left them, its
    /// mass and moment of inertia: each contact is then visited after its
    /// explicit evaluation (`sweep::visit_facet`) and its correction added.
    /// Not inlined: a minority of particles touch a facet, and
    /// kept out of the particle loop it leaves that loop small.
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    fn add(
        &self,
        class: u8,
        r: f64,
        (v, w): (Vec3, Vec3),
        scale: GuardScale,
        hits: &[FacetHit],
        history: &mut WallContacts,
        (force, torque): (&mut Vec3, &mut Vec3),
        mut swept: Option<(&mut Vec3, &mut Vec3, f64, f64)>,
    ) -> u8 {
        let law = &self.laws[class as usize];
        let mut next = WallContacts::default();
        for h in hits {
            let (cp, wall_velocity) = self.point(h, r, (v, w));
            let n = cp.n;
            let before = PairHistory {
                spring: history.spring_of(h.facet),
                bridge: false,
            };
            let res = evaluate(law, None, &cp, before, self.dt, scale, self.treatment);
            let mut spring = res.spring;
            let mut f = res.force;
            if let Some((sv, sw, mass, inertia)) = swept.as_mut() {
                let c = sweep::visit_facet(
                    law,
                    (n, -h.overlap, wall_velocity),
                    (*mass, r, *inertia),
                    scale.spring,
                    self.dt,
                    (&mut **sv, &mut **sw),
                    &mut spring,
                );
                f.force += c.force;
                f.n_cross_ft += c.n_cross_ft;
            }
            *force += f.force;
            *torque -= f.n_cross_ft * r;
            let slot = next.len as usize;
            next.facet[slot] = h.facet;
            next.spring[slot] = spring;
            next.len += 1;
        }
        *history = next;
        next.len
    }

    /// The contact point of `hit` (drum frame) in the lab frame, for a
    /// particle of radius `r`, velocity v and angular velocity w, and the
    /// wall's velocity at the contact (the drum turning about z).
    #[inline(always)]
    fn point(&self, hit: &FacetHit, r: f64, (v, w): (Vec3, Vec3)) -> (ContactPoint, Vec3) {
        let n = self.rot * hit.normal;
        let point = self.rot * hit.point;
        let wall_velocity = Vec3::new(-point.y, point.x, 0.0) * self.wall_omega;
        let cp = ContactPoint {
            n,
            gap: -hit.overlap,
            v_rel: v - (w * r).cross(&n) - wall_velocity,
        };
        (cp, wall_velocity)
    }
}

/// Pass 6's facet contacts on their way through `pair_lanes`, [`LANES`] at
/// a time across the particles of a chunk: those of a particle under a dry
/// linear wall law, unscaled, under the stable treatment (every other goes
/// through [`FacetContacts::add`]). Each contact's result is added to its
/// particle when its batch is full (or at the chunk's end), and a
/// particle's contacts are queued in hit order, so that each particle's
/// sum takes its facet forces in the order `add` takes them, and the same
/// bits: the kernel gives those of `evaluate` (`pair_lanes`' test), and
/// its inputs are the contact points `add` makes. Every queued contact
/// touches (a facet hit's overlap is > 0), so no lane goes back to the
/// scalar path, as a pair that does not touch does in pass 3.
struct FacetLanes {
    points: [ContactPoint; LANES],
    laws: [DryLinear; LANES],
    springs: [Vec3; LANES],
    /// Per queued contact, its particle (within the chunk) and its slot
    /// in that particle's history.
    at: [(usize, usize); LANES],
    waiting: usize,
}

impl FacetLanes {
    fn new() -> Self {
        FacetLanes {
            points: [ContactPoint {
                n: Vec3::zeros(),
                gap: 0.0,
                v_rel: Vec3::zeros(),
            }; LANES],
            laws: [DryLinear::default(); LANES],
            springs: [Vec3::zeros(); LANES],
            at: [(0, 0); LANES],
            waiting: 0,
        }
    }

    /// Queues particle `k`'s contacts `hits` (velocity v, spin w, wall law
    /// `law`): its history in `sums` becomes these facets, their springs
    /// written as their batches are evaluated.
    fn queue(
        &mut self,
        walls: &FacetContacts<'_>,
        law: DryLinear,
        k: usize,
        (v, w): (Vec3, Vec3),
        hits: &[FacetHit],
        sums: &mut FacetSums<'_>,
    ) -> u8 {
        let before = sums.history[k];
        let mut next = WallContacts::default();
        for (slot, h) in hits.iter().enumerate() {
            next.facet[slot] = h.facet;
            next.len += 1;
        }
        sums.history[k] = next;
        let r = sums.radius[k];
        for (slot, h) in hits.iter().enumerate() {
            let l = self.waiting;
            self.points[l] = walls.point(h, r, (v, w)).0;
            self.laws[l] = law;
            self.springs[l] = before.spring_of(h.facet);
            self.at[l] = (k, slot);
            self.waiting += 1;
            if self.waiting == LANES {
                self.flush(walls.dt, sums);
            }
        }
        next.len
    }

    /// Evaluates the queued contacts (a short batch padded with its first,
    /// computed again and not written) and adds each to its particle.
    fn flush(&mut self, dt: f64, out: &mut FacetSums<'_>) {
        if self.waiting == 0 {
            return;
        }
        for l in self.waiting..LANES {
            self.points[l] = self.points[0];
            self.laws[l] = self.laws[0];
            self.springs[l] = self.springs[0];
        }
        let results = pair_lanes::dry_linear_at(
            &pair_lanes::LanePoints::of(&self.points),
            &self.laws,
            self.springs,
            dt,
        );
        for (res, &(k, slot)) in results.iter().zip(&self.at).take(self.waiting) {
            out.force[k] += res.force.force;
            out.torque[k] -= res.force.n_cross_ft * out.radius[k];
            out.history[k].spring[slot] = res.spring;
        }
        self.waiting = 0;
    }
}

/// A chunk's per-particle sums and facet histories, which `FacetLanes`
/// adds to.
struct FacetSums<'a> {
    force: &'a mut [Vec3],
    torque: &'a mut [Vec3],
    history: &'a mut [WallContacts],
    radius: &'a [f64],
}

/// One chunk of pass 3: its pairs and history, the inputs, and its output
/// slots; `SPLIT` also writes the spring shares.
struct PairChunk<'a, const SPLIT: bool> {
    model: &'a ContactModel,
    p: &'a Particles,
    treatment: DampingTreatment,
    /// Per class pair, the coefficients of `pair_lanes` where it serves.
    lane_laws: &'a [Option<DryLinear>],
    pairs: &'a [[u32; 2]],
    hist: &'a [PairHistory],
    /// The chunk's pair slots (`Workspace::pair_slot`); the first slot of
    /// the chunk is `first_slot`, and `filled` are taken.
    slot: &'a mut [u32],
    /// The chunk's words of `Workspace::pair_interacts`, cleared first.
    interacts: &'a mut [u64],
    first_slot: u32,
    filled: usize,
    /// Indexed by slot, less `first_slot`.
    force: &'a mut [PairForce],
    next: &'a mut [PairHistory],
    share: &'a mut [f64],
    spring_share: &'a mut [f64],
    /// Interacting pairs so far, and whether a bridge formed or broke.
    counts: (u64, bool),
}

impl<const SPLIT: bool> PairChunk<'_, SPLIT> {
    /// Marks pair `k` interacting and gives it the chunk's next slot
    /// (less `first_slot`).
    fn take_slot(&mut self, k: usize) -> usize {
        let m = self.filled;
        self.filled += 1;
        self.slot[k] = self.first_slot + m as u32;
        self.interacts[k / 64] |= 1 << (k % 64);
        m
    }

    /// Pair `k` on the scalar path (`pair_at`); left as the fresh,
    /// inactive pair it was listed as when it does not interact.
    fn one(&mut self, k: usize) {
        let [i, j] = self.pairs[k];
        let r = pair_at(
            self.model,
            self.p,
            i as usize,
            j as usize,
            &self.hist[k],
            GuardScale::UNSCALED,
            self.treatment,
        );
        let Some(r) = r else {
            return;
        };
        let m = self.take_slot(k);
        self.force[m] = r.force;
        self.next[k] = r.history();
        self.share[m] = r.share;
        if SPLIT {
            self.spring_share[m] = r.spring_share;
        }
        self.counts.0 += u64::from(r.share > 0.0);
        self.counts.1 |= r.bridge != self.hist[k].bridge;
    }

    /// The lane law of listed pair `k`, if it goes through `pair_lanes`:
    /// dry (no liquid between them), unbridged, of a law the kernel serves.
    fn lane_law(&self, k: usize) -> Option<DryLinear> {
        let [i, j] = self.pairs[k].map(|x| x as usize);
        let p = self.p;
        let dry = self
            .model
            .wet_between((p.class[i], p.wet[i]), (p.class[j], p.wet[j]))
            .is_none();
        if !dry || self.hist[k].bridge {
            return None;
        }
        self.lane_laws[self.model.kind(p.class[i], p.class[j])]
    }

    /// The first `waiting` pairs of `batch` (pair, its lane law) through
    /// `pair_lanes`; a short batch is padded with its first pair, computed
    /// again and not written. A lane that does not touch after all goes
    /// the scalar way.
    fn lanes(&mut self, batch: &[(usize, DryLinear); LANES], waiting: usize) {
        let lane = |l: usize| batch[if l < waiting { l } else { 0 }];
        let ks: [usize; LANES] = std::array::from_fn(|l| lane(l).0);
        let laws: [DryLinear; LANES] = std::array::from_fn(|l| lane(l).1);
        let i = ks.map(|k| self.pairs[k][0] as usize);
        let j = ks.map(|k| self.pairs[k][1] as usize);
        let springs = ks.map(|k| self.hist[k].spring);
        let out = pair_lanes::dry_linear(self.p, i, j, &laws, springs, self.model.dt);
        for l in 0..waiting {
            let k = ks[l];
            if !out[l].touching {
                self.one(k);
                continue;
            }
            let m = self.take_slot(k);
            self.force[m] = out[l].force;
            self.next[k] = PairHistory {
                spring: out[l].spring,
                bridge: false,
            };
            self.share[m] = laws[l].share;
            if SPLIT {
                self.spring_share[m] = laws[l].spring_share;
            }
            self.counts.0 += u64::from(laws[l].share > 0.0);
        }
    }
}

impl Engine {
    pub fn new(params: Params, n_particles: usize) -> Self {
        let model = ContactModel::new(&params);
        let mesh = DrumMesh::new(params.drum.radius, params.drum.length, params.drum.sides);
        let cell = params.d_min + params.skin;
        let half = Vec3::new(
            params.drum.radius + params.d_max,
            params.drum.radius + params.d_max,
            0.5 * params.drum.length + params.d_max,
        );
        let neighbours = NeighbourList::new(half, cell, params.skin, model.reach());
        let dt = params.dt;
        // (Under the dashpot sweep the sums hold the springs alone.)
        let swept = params.guard == GuardMode::DashpotSweep;
        let share_of =
            |l: &ContactLaw, lubrication: f64| l.max_guarded_share(params.guard, lubrication, dt);
        let pair_share_max: Vec<f64> = model.pairs.iter().map(|l| share_of(l, 0.0)).collect();
        let pair_share_max_wet = match &model.wet {
            Some(_) => model
                .pairs
                .iter()
                .zip(model.lubrication_max())
                .map(|(l, lub)| share_of(l, lub))
                .collect(),
            None => pair_share_max.clone(),
        };
        let guard = GuardTables {
            wall_share: model.walls.iter().map(|l| share_of(l, 0.0)).collect(),
            wall_spring_share: model.walls.iter().map(|l| l.max_spring_share(dt)).collect(),
            pair_share_max,
            pair_share_max_wet,
            pair_share_bound: Vec::new(),
            pair_bound: Vec::new(),
            at_risk_without_walls: Vec::new(),
            at_risk: Vec::new(),
            any_at_risk: false,
            factors_set: false,
        };
        let work = Workspace {
            guard_factor: vec![GuardScale::UNSCALED; n_particles],
            wall_hits: vec![[EMPTY_HIT; MAX_WALL_CONTACTS]; n_particles],
            wall_hit_count: vec![0; n_particles],
            wall_history_count: vec![0; n_particles],
            ..Default::default()
        };
        Engine {
            gravity: Vec3::new(0.0, -params.drum.gravity, 0.0),
            damping_treatment: if swept {
                DampingTreatment::Swept
            } else {
                DampingTreatment::Stable
            },
            guard_mode: params.guard,
            near_skin: NEAR_SKIN_PER_SKIN * params.skin,
            prefetch_min_particles: prefetch::MIN_PARTICLES,
            near_bound_min_particles: NEAR_BOUND_MIN_PARTICLES,
            params,
            model,
            mesh,
            neighbours,
            guard,
            work,
            gather_pending: false,
        }
    }

    /// Advances the state by one time step (the passes of the module doc).
    pub fn step(&mut self, state: &mut State) -> StepReport {
        let mut report = self.step_leaving_gather(state);
        report.times.gather_and_kick = self.finish_step(state);
        report
    }

    /// Advances the state by one time step but for its pass 6 (the gather
    /// and second half kick), which is left pending: the next step's pass 1
    /// does it, chunk by chunk, with its own kick and drift, so that the
    /// particles are read once for both (the same bits: see
    /// `kick_drift_and_find_walls`). Until [`Engine::finish_step`] the
    /// forces, torques, velocities and facet springs of `state` are those
    /// before pass 6; its positions, pair history (bridges included) and
    /// everything else are the step's. Nothing may change the state or the
    /// engine before the next step or `finish_step`: `Simulation::run_steps`
    /// steps so, and only tracks the granule in between (from the bridges
    /// and ids, which the pending pass does not touch).
    pub(crate) fn step_leaving_gather(&mut self, state: &mut State) -> StepReport {
        let mut report = StepReport {
            min_scale: 1.0,
            min_spring_scale: 1.0,
            ..Default::default()
        };
        let mut clock = Instant::now();
        let lap = |clock: &mut Instant| {
            let now = Instant::now();
            let t = (now - *clock).as_secs_f64();
            *clock = now;
            t
        };
        // The guard's tables follow `guard_mode`, the forces `damping_treatment`.
        debug_assert!(
            self.damping_treatment == DampingTreatment::Explicit
                || (self.damping_treatment == DampingTreatment::Swept)
                    == (self.guard_mode == GuardMode::DashpotSweep),
            "damping treatment {:?} with guard {:?}",
            self.damping_treatment,
            self.guard_mode
        );
        // (The gather pending from the step before is that step's, in its
        // drum frame.)
        let gather_frame = self.gather_pending.then(|| self.wall_frame(state));
        state.step += 1;
        let moved_far = self.kick_drift_and_find_walls(state, gather_frame);
        self.gather_pending = false;
        if gather_frame.is_some() {
            report.times.gather_kick_drift = lap(&mut clock);
        } else {
            report.times.kick_and_drift = lap(&mut clock);
        }
        if moved_far {
            self.rebuild_neighbours(state);
            report.rebuilt = true;
        }
        report.times.neighbours = lap(&mut clock);
        (report.contacts, report.bridges_changed) = self.pair_forces(state);
        report.times.pair_forces = lap(&mut clock);
        let exceeded = self.stability_sums(state);
        report.times.walls_and_sums = lap(&mut clock);
        report.guard_acted = exceeded;
        let scaled = self.guard_and_commit(state, exceeded);
        (report.scaled, report.springs_scaled) = (scaled.pairs, scaled.springs);
        (report.min_scale, report.min_spring_scale) = (scaled.min_scale, scaled.min_spring_scale);
        report.times.rescale_and_commit = lap(&mut clock);
        if self.damping_treatment == DampingTreatment::Swept {
            self.sweep_dashpots(state);
            report.times.dashpot_sweep = lap(&mut clock);
        }
        self.gather_pending = true;
        report
    }

    /// Does the pending pass 6 of the last step (`step_leaving_gather`),
    /// if any, so that `state` is the end of that step; returns its time [s].
    pub(crate) fn finish_step(&mut self, state: &mut State) -> f64 {
        if !self.gather_pending {
            return 0.0;
        }
        let clock = Instant::now();
        self.gather_walls_and_kick(state, true);
        self.gather_pending = false;
        clock.elapsed().as_secs_f64()
    }

    /// Whether a step's pass 6 is pending (`step_leaving_gather`; for tests:
    /// `Simulation::run_steps` never returns with one).
    pub fn gather_pending(&self) -> bool {
        self.gather_pending
    }

    /// Forces at the current state without advancing time, so that
    /// velocity-Verlet has f(t) for a freshly built state. History is left as it was.
    pub fn initial_forces(&mut self, state: &mut State) {
        self.finish_step(state);
        self.rebuild_neighbours(state);
        let history = state.contacts.history.clone();
        let walls = state.walls.clone();
        // (The rebuild found the facet contacts and the particles at risk.)
        let _ = self.pair_forces(state);
        let exceeded = self.stability_sums(state);
        let _ = self.guard_and_commit(state, exceeded);
        if self.damping_treatment == DampingTreatment::Swept {
            self.sweep_dashpots(state);
        }
        self.gather_walls_and_kick(state, false);
        state.contacts.history = history;
        state.walls = walls;
    }

    /// How many times pass 3's near lists have been made (`NearPairs`).
    pub fn near_lists_made(&self) -> u64 {
        self.work.near.made
    }

    /// Forgets the neighbour list, so that the next step rebuilds it (and
    /// re-sorts the storage) as a freshly resumed run would.
    pub fn invalidate_neighbours(&mut self) {
        debug_assert!(
            !self.gather_pending,
            "neighbours invalidated under a pending pass 6"
        );
        self.neighbours.reference.clear();
        self.work.facets.angle = None;
        self.work.kick_factors.clear();
    }

    /// Lists every particle's facet candidates at the current positions, in
    /// the drum frame of the current step (see [`FacetCandidates`]).
    fn refresh_facet_candidates(&mut self, state: &State) {
        let (rot, _) = self.wall_frame(state);
        let to_drum = rot.inverse();
        let p = &state.particles;
        let n = p.len();
        let reach_extra = FacetCandidates::MARGIN_SKINS * self.params.skin;
        let mesh = &self.mesh;
        let facets = &mut self.work.facets;
        facets.ids.resize(n, [0; MAX_WALL_HITS]);
        facets.count.resize(n, 0);
        facets
            .ids
            .par_iter_mut()
            .with_min_len(MIN_TASK)
            .zip(facets.count.par_iter_mut())
            .enumerate()
            .for_each(|(i, (ids, count))| {
                let reach = p.radius[i] + reach_extra;
                *count = match mesh.candidates(to_drum * p.position[i], reach, ids) {
                    Some(k) => k as u8,
                    None => FacetCandidates::SEARCH,
                };
            });
        facets.angle = Some(state.drum_angle(self.params.drum.omega, self.params.dt));
    }

    /// Marks the particles at risk from the pair bounds and the facet
    /// contacts found by `detect_walls` (pass 1 does this during a step).
    fn mark_at_risk(&mut self, state: &State) {
        let p = &state.particles;
        let guard = &mut self.guard;
        let (bound, walls, share) = (
            &guard.pair_bound,
            &self.work.wall_hit_count,
            &guard.wall_share,
        );
        guard.at_risk = (0..p.len())
            .into_par_iter()
            .with_min_len(256)
            .map(|i| at_risk(bound[i], walls[i], share[p.class[i] as usize], p.mass[i]))
            .collect();
        guard.any_at_risk = guard.at_risk.iter().any(|&r| r);
    }

    /// Whether the facet candidates must be listed again before this step's
    /// pass 1: never listed, or the drum turned a particle on the rim by
    /// more than half a skin since.
    fn facet_candidates_stale(&self, state: &State) -> bool {
        let Some(angle) = self.work.facets.angle else {
            return true;
        };
        let turned = state.drum_angle(self.params.drum.omega, self.params.dt) - angle;
        let rim = self.params.drum.radius + self.params.d_max;
        self.work.facets.count.len() != state.particles.len()
            || turned.abs() * rim > 0.5 * self.params.skin
    }

    fn wall_frame(&self, state: &State) -> (Rotation3<f64>, f64) {
        let angle = state.drum_angle(self.params.drum.omega, self.params.dt);
        (
            Rotation3::from_axis_angle(&Vec3::z_axis(), angle),
            state.drum_omega(self.params.drum.omega),
        )
    }

    /// Pass 1: first half kick and drift of every particle, its facet
    /// contacts at the new position, and whether any particle moved more
    /// than half the skin since the last neighbour build. With
    /// `gather_frame` (the drum frame of the step before), each chunk first
    /// does the step before's pass 6 (`Gather`, with its kick), so that the
    /// particles are read once for both: the same arithmetic per particle,
    /// in the same order, as the two passes one after the other, since
    /// neither reads another particle's fields that the other writes.
    fn kick_drift_and_find_walls(
        &mut self,
        state: &mut State,
        gather_frame: Option<(Rotation3<f64>, f64)>,
    ) -> bool {
        // (The particles at risk of this step are marked on the way; a
        // rebuild that follows marks them again in the new storage order.)
        if self.facet_candidates_stale(state) {
            self.refresh_facet_candidates(state);
        }
        self.particle_passes(state, gather_frame.map(|frame| (frame, true)), true)
    }

    /// Passes 1 and 6 over the particle chunks: with `gather` (the drum frame
    /// of its step, and whether to kick) each chunk first does pass 6
    /// (`Gather`), then with `drift` pass 1 (`Drift`); returns pass 1's
    /// `far` (false without it).
    fn particle_passes(
        &mut self,
        state: &mut State,
        gather: Option<((Rotation3<f64>, f64), bool)>,
        drift: bool,
    ) -> bool {
        let dt = self.params.dt;
        let n = state.particles.len();
        if self.work.kick_factors.len() != n {
            fill_kick_factors(&mut self.work.kick_factors, &state.particles, dt);
        }
        self.work
            .wall_hits
            .resize(n, [EMPTY_HIT; MAX_WALL_CONTACTS]);
        self.work.wall_hit_count.resize(n, 0);
        self.guard.at_risk.resize(n, false);
        self.prepare_gather(n);
        let to_drum = self.wall_frame(state).0.inverse();
        let reference = &self.neighbours.reference;
        let guard = &mut self.guard;
        let have_bounds = guard.pair_bound.len() == n;
        let p = &mut state.particles;
        let work = &mut self.work;
        let fixed = FixedFields {
            half_kick: &work.kick_factors,
            mass: &p.mass,
            radius: &p.radius,
            inertia: &p.inertia,
            class: &p.class,
        };
        let drift = drift.then(|| Drift {
            dt,
            to_drum,
            mesh: &self.mesh,
            facets: &work.facets,
            fixed,
            have_reference: reference.len() == n,
            reference,
            limit: self.neighbours.rebuild_displacement_squared(),
            have_bounds,
            pair_bound: &guard.pair_bound,
            wall_share: &guard.wall_share,
            risk_without_walls: &guard.at_risk_without_walls,
        });
        let gather = gather.map(|((rot, wall_omega), kick)| Gather {
            facet_contacts: FacetContacts {
                rot,
                wall_omega,
                laws: &self.model.walls,
                dt,
                treatment: self.damping_treatment,
            },
            gravity: self.gravity,
            kick,
            index: &self.neighbours.index,
            entry_bits: &work.live_entry_bits,
            buffer: &work.pair_force,
            slots: &work.pair_slot,
            factors: &work.guard_factor,
            wall_lane_laws: &work.wall_lane_laws,
            fixed,
        });
        let chunk = chunk_len(n);
        // (Nested zips: a tuple of the twelve, rayon's `MultiZip`, reads
        // flatter but made this pass 3-4 % slower, paired on 2026-12-24.)
        let (far, risky, speed2_max) = p
            .position
            .par_chunks_mut(chunk)
            .zip(p.velocity.par_chunks_mut(chunk))
            .zip(p.angular_velocity.par_chunks_mut(chunk))
            .zip(p.force.par_chunks_mut(chunk))
            .zip(p.torque.par_chunks_mut(chunk))
            .zip(state.walls.par_chunks_mut(chunk))
            .zip(work.wall_history_count.par_chunks_mut(chunk))
            .zip(work.sweep_velocity.par_chunks_mut(chunk))
            .zip(work.sweep_angular_velocity.par_chunks_mut(chunk))
            .zip(work.wall_hits.par_chunks_mut(chunk))
            .zip(work.wall_hit_count.par_chunks_mut(chunk))
            .zip(guard.at_risk.par_chunks_mut(chunk))
            .enumerate()
            .with_min_len(chunks_per_task(n, chunk))
            .map(
                |(
                    c,
                    (
                        (
                            (
                                (
                                    (
                                        ((((((xs, vs), ws), fs), ts), wall_hists), history_counts),
                                        svs,
                                    ),
                                    sws,
                                ),
                                hits,
                            ),
                            counts,
                        ),
                        risks,
                    ),
                )|
                 -> (bool, bool, u64) {
                    let first = c * chunk;
                    if let Some(gather) = &gather {
                        gather.chunk(GatherChunk {
                            first,
                            fs: &mut *fs,
                            ts: &mut *ts,
                            vs: &mut *vs,
                            ws: &mut *ws,
                            wall_hists,
                            history_counts,
                            svs,
                            sws,
                            hits: &*hits,
                            hit_counts: &*counts,
                        });
                    }
                    let Some(drift) = &drift else {
                        return (false, false, 0);
                    };
                    drift.chunk(DriftChunk {
                        first,
                        xs,
                        vs,
                        ws,
                        f: &*fs,
                        t: &*ts,
                        hits,
                        counts,
                        risks,
                    })
                },
            )
            .reduce(
                || (false, false, 0),
                |a, b| (a.0 || b.0, a.1 || b.1, a.2.max(b.2)),
            );
        if drift.is_some() {
            guard.any_at_risk = risky;
            // (A NaN makes the travel NaN, and the lists stale.)
            work.near.travel += f64::from_bits(speed2_max).sqrt() * dt;
        }
        far
    }

    /// Finds every particle's facet contacts at the current positions (pass 1
    /// does this during a step), among the candidates just listed by
    /// `refresh_facet_candidates` for these positions.
    fn detect_walls(&mut self, state: &State) {
        let to_drum = self.wall_frame(state).0.inverse();
        let p = &state.particles;
        let n = p.len();
        let work = &mut self.work;
        work.wall_hits.resize(n, [EMPTY_HIT; MAX_WALL_CONTACTS]);
        work.wall_hit_count.resize(n, 0);
        let (mesh, facets) = (&self.mesh, &work.facets);
        work.wall_hits
            .par_iter_mut()
            .with_min_len(MIN_TASK)
            .zip(work.wall_hit_count.par_iter_mut())
            .enumerate()
            .for_each(|(i, (hits, count))| {
                *count = facets.contacts(mesh, i, &to_drum, p.position[i], p.radius[i], hits);
            });
    }

    /// Pass 2: re-sorts the particles in storage by cell, rebuilds the
    /// candidate pairs and carries the active pair history over by particle
    /// ids; marks the particles whose stability sum could exceed the limit.
    pub fn rebuild_neighbours(&mut self, state: &mut State) {
        debug_assert!(
            !self.gather_pending,
            "storage re-sorted under a pending pass 6"
        );
        let active = state.active_contacts_by_id();
        let perm = self.neighbours.spatial_order(
            &state.particles.position,
            &state.particles.id,
            &particle_block_starts(state.particles.len()),
        );
        state.particles.permute(&perm);
        state.walls = permuted(&state.walls, &perm);
        fill_kick_factors(
            &mut self.work.kick_factors,
            &state.particles,
            self.params.dt,
        );
        // The facet candidates are listed from the new positions and pass
        // 1's facet contacts found again among them in the new order
        // (cheaper than moving them: most particles have none).
        self.refresh_facet_candidates(state);
        self.detect_walls(state);
        let p = &state.particles;
        let nc = self.model.n_classes;
        let pairs = self
            .neighbours
            .rebuild(&p.position, &p.radius, &p.class, &p.id, &p.wet, nc);
        // Each active contact's slot in the new (sorted) pair list, found
        // from its particles' new storage indices; its spring is stored
        // for the pair's storage order (negated where the lower storage
        // index holds the higher id). Every other pair starts fresh.
        let storage_of = p.by_id();
        let slots: Vec<(usize, PairHistory)> = active
            .par_iter()
            .with_min_len(256)
            .filter_map(|&([a, b], h)| {
                let (ia, ib) = (storage_of[a as usize], storage_of[b as usize]);
                let at = pairs.binary_search(&[ia.min(ib), ia.max(ib)]).ok()?;
                let mut h = h;
                if ia > ib {
                    h.spring = -h.spring;
                }
                Some((at, h))
            })
            .collect();
        debug_assert_eq!(
            slots.len(),
            active.len(),
            "an active contact fell out of the neighbour list"
        );
        let mut history = vec![PairHistory::default(); pairs.len()];
        for (at, h) in slots {
            history[at] = h;
        }
        let guard = &mut self.guard;
        guard.pair_share_bound = pair_share_bounds(p, &pairs, guard, nc);
        (guard.pair_bound, guard.at_risk_without_walls) =
            pair_bounds(p, &self.neighbours.index, guard, |_| true);
        self.mark_at_risk(state);
        state.contacts.pairs = pairs;
        state.contacts.history = history;
        self.work.wall_history_count = state.walls.iter().map(|w| w.len).collect();
    }

    /// Pass 3: whether each candidate pair interacts, and the force of those
    /// that do with unscaled coefficients, each into its own slot; every
    /// pair's next history (fresh when it does not interact) and the
    /// stability share of those that do; returns
    /// the number of interacting (touching or bridged) pairs and whether any
    /// bridge formed or broke (before pass 5 commits; a sum and an `or`, so
    /// independent of how the pairs are split among threads).
    fn pair_forces(&mut self, state: &State) -> (u64, bool) {
        let np = state.contacts.pairs.len();
        let work = &mut self.work;
        work.pair_force.resize(np, PairForce::default());
        work.pair_slot.resize(np, NO_SLOT);
        work.pair_interacts
            .resize(np.div_ceil(PAIR_CHUNK) * (PAIR_CHUNK / 64), 0);
        work.pair_next.resize(np, PairHistory::default());
        work.pair_share.resize(np, 0.0);
        // (Sized always, so that the chunks zip; written only when split.)
        work.pair_spring_share.resize(np, 0.0);
        // The spring parts are needed only to split the budget.
        let lists_made = work.near.made;
        let counts = if self.guard_mode == GuardMode::DashpotsFirst {
            self.pair_chunks::<true>(state)
        } else {
            self.pair_chunks::<false>(state)
        };
        if self.work.near.made != lists_made
            && state.particles.len() >= self.near_bound_min_particles
        {
            self.bound_by_near_lists(state);
        }
        let work = &mut self.work;
        mark_live_entries(
            &self.neighbours.index,
            &work.pair_interacts,
            &mut work.live_entry_bits,
        );
        counts
    }

    /// After pass 3 made its near lists: each particle's pair bound over its
    /// near pairs only, and the particles at risk this step from it. Pass 3
    /// evaluates no other pair (one off the lists neither touches nor holds
    /// history until they are made again), so the bound holds for every step
    /// until then, and only the particles it puts at risk need their exact
    /// sums (pass 4). The candidates' bound of the build counts pairs up to
    /// a skin away: on the bench drums 15-18 % of the particles were at risk
    /// by it, and 77 % of their exact sums were below a quarter of the
    /// limit (2026-12-24).
    fn bound_by_near_lists(&mut self, state: &State) {
        let np = state.contacts.pairs.len();
        let lists = &self.work.near;
        let bits = &mut self.work.near_bits;
        bits.clear();
        bits.resize(np.div_ceil(PAIR_CHUNK) * (PAIR_CHUNK / 64), 0);
        bits.par_chunks_mut(PAIR_CHUNK / 64)
            .zip(lists.local.par_chunks(PAIR_CHUNK))
            .zip(lists.count.par_iter())
            .for_each(|((words, local), &count)| {
                for &k in &local[..usize::from(count)] {
                    words[usize::from(k) / 64] |= 1 << (k % 64);
                }
            });
        let bits = &self.work.near_bits[..];
        let near = |pair: usize| bits[pair / 64] & (1 << (pair % 64)) != 0;
        let guard = &mut self.guard;
        (guard.pair_bound, guard.at_risk_without_walls) =
            pair_bounds(&state.particles, &self.neighbours.index, guard, near);
        self.mark_at_risk(state);
    }

    /// Pass 3 over fixed chunks of [`PAIR_CHUNK`] pairs (the counts are
    /// integer sums and an `or`, exact in any order); `SPLIT` also writes
    /// each pair's spring share. In each chunk, first the pairs of its near
    /// list (`NearPairs`, made again first when stale) that may interact
    /// are listed (touching, or bridged), without a branch; then
    /// those of a dry linear law go through `pair_lanes`, [`LANES`] at a
    /// time, and the others one by one (`pair_at`). Each pair's results
    /// are the same bits either way, so which way it goes changes nothing.
    fn pair_chunks<const SPLIT: bool>(&mut self, state: &State) -> (u64, bool) {
        let model = &self.model;
        let treatment = self.damping_treatment;
        let p = &state.particles;
        let contacts = &state.contacts;
        let work = &mut self.work;
        // Per class pair, the lanes' coefficients where they serve (pass 3
        // is always unscaled); refilled in place, as the treatment can change.
        work.lane_laws.clear();
        work.lane_laws.extend(
            model
                .pairs
                .iter()
                .map(|law| DryLinear::of(law, model.dt, treatment)),
        );
        let lane_laws = &work.lane_laws[..];
        let any_lanes = lane_laws.iter().any(Option::is_some);
        let any_wet = p.wet.iter().any(|&w| w);
        // (Where the pass's data outgrow the caches; `prefetch`.)
        let ask_ahead = p.len() >= self.prefetch_min_particles;
        // The near lists, made again here (in every chunk, from its pairs
        // at the current positions) when stale.
        let chunks = contacts.pairs.len().div_ceil(PAIR_CHUNK);
        // (A negative near skin would leave out pairs about to touch.)
        let near_skin = self.near_skin.max(0.0);
        let lists = &mut work.near;
        let make_near = lists.stale(self.neighbours.builds, chunks, near_skin);
        if make_near {
            lists.local.resize(chunks * PAIR_CHUNK, 0);
            lists.count.resize(chunks, 0);
            lists.build = Some(self.neighbours.builds);
            lists.skin = near_skin;
            lists.travel = 0.0;
            lists.made += 1;
        }
        contacts
            .pairs
            .par_chunks(PAIR_CHUNK)
            .zip(contacts.history.par_chunks(PAIR_CHUNK))
            .zip(work.pair_force.par_chunks_mut(PAIR_CHUNK))
            .zip(work.pair_slot.par_chunks_mut(PAIR_CHUNK))
            .zip(work.pair_interacts.par_chunks_mut(PAIR_CHUNK / 64))
            .zip(work.pair_next.par_chunks_mut(PAIR_CHUNK))
            .zip(work.pair_share.par_chunks_mut(PAIR_CHUNK))
            .zip(work.pair_spring_share.par_chunks_mut(PAIR_CHUNK))
            .zip(lists.local.par_chunks_mut(PAIR_CHUNK))
            .zip(lists.count.par_iter_mut())
            .enumerate()
            .with_min_len(chunks_per_task(contacts.pairs.len(), PAIR_CHUNK))
            .map(
                |(
                    c,
                    (
                        (
                            (((((((pairs, hist), force), slot), interacts), next), share), spring),
                            near_list,
                        ),
                        near_count,
                    ),
                )| {
                    // (Every chunk as long as `pairs`, so that no index below
                    // needs its own bounds check.)
                    let n = pairs.len();
                    let (hist, force) = (&hist[..n], &mut force[..n]);
                    let (next, share, slot) = (&mut next[..n], &mut share[..n], &mut slot[..n]);
                    let spring = &mut spring[..n];
                    interacts.fill(0);
                    // First the pairs that may interact, listed (without a
                    // branch) so that the lanes can take them four at a
                    // time: touching (not out of reach by `pair_at`'s test,
                    // NaN included) or bridged, about one in ten, among the
                    // chunk's near list. Every other pair is out of reach,
                    // with the fresh history (its force and share slots are
                    // left stale, as nothing reads those of an inactive
                    // pair; its history is written, as the buffers swap,
                    // for a pair on the near list, and was written in both
                    // buffers when the list was made for one not on it).
                    // (Where no particle is wet no pair is bridged, and the
                    // listing does not read the bridge flags: a bridge forms
                    // only between two wet particles, `ContactModel::
                    // wet_between`, and a checkpoint that says otherwise is
                    // refused, `Snapshot::to_state`.)
                    if make_near {
                        *near_count =
                            make_near_list(p, pairs, hist, slot, next, near_skin, near_list) as u16;
                    }
                    let near = &near_list[..usize::from(*near_count)];
                    let mut listed = [0u16; PAIR_CHUNK];
                    let count = if any_wet {
                        list_interacting::<true>(p, pairs, hist, slot, next, near, &mut listed)
                    } else {
                        list_interacting::<false>(p, pairs, hist, slot, next, near, &mut listed)
                    };
                    let mut chunk = PairChunk::<SPLIT> {
                        model,
                        p,
                        treatment,
                        lane_laws,
                        pairs,
                        hist,
                        slot,
                        interacts,
                        first_slot: (c * PAIR_CHUNK) as u32,
                        filled: 0,
                        force,
                        next,
                        share,
                        spring_share: spring,
                        counts: (0, false),
                    };
                    // The lanes' pairs wait in `batch` until it is full.
                    let mut batch = [(0, DryLinear::default()); LANES];
                    let mut waiting = 0;
                    for (c, &k) in listed[..count].iter().enumerate() {
                        if ask_ahead {
                            if let Some(&ahead) = listed[..count].get(c + prefetch::AHEAD) {
                                prefetch_pair(p, pairs, hist, usize::from(ahead));
                            }
                        }
                        let k = usize::from(k);
                        let Some(law) = any_lanes.then(|| chunk.lane_law(k)).flatten() else {
                            chunk.one(k);
                            continue;
                        };
                        batch[waiting] = (k, law);
                        waiting += 1;
                        if waiting == LANES {
                            chunk.lanes(&batch, waiting);
                            waiting = 0;
                        }
                    }
                    if waiting > 0 {
                        chunk.lanes(&batch, waiting);
                    }
                    chunk.counts
                },
            )
            .reduce(|| (0, false), |a, b| (a.0 + b.0, a.1 || b.1))
    }

    /// Pass 4: the stability sums s_i of the particles at risk (facet
    /// contacts were found in pass 1 or by `detect_walls`) and the guard
    /// factors they give (`damping::particle_factors`); whether any sum
    /// exceeds the limit, so that some contact is rescaled in pass 5.
    fn stability_sums(&mut self, state: &State) -> bool {
        let p = &state.particles;
        let n = p.len();
        let work = &mut self.work;
        work.guard_factor.resize(n, GuardScale::UNSCALED);
        if self.damping_treatment == DampingTreatment::Explicit || !self.guard.any_at_risk {
            if self.guard.factors_set {
                work.guard_factor
                    .iter_mut()
                    .for_each(|f| *f = GuardScale::UNSCALED);
                self.guard.factors_set = false;
            }
            return false;
        }
        let mode = self.guard_mode;
        let split = mode == GuardMode::DashpotsFirst;
        let swept = self.damping_treatment == DampingTreatment::Swept;
        let index = &self.neighbours.index;
        let (shares, spring_shares) = (&work.pair_share, &work.pair_spring_share);
        let (wall_share, wall_spring_share) =
            (&self.guard.wall_share, &self.guard.wall_spring_share);
        let (at_risk, counts, slots) = (
            &self.guard.at_risk[..],
            &work.wall_hit_count[..],
            &work.pair_slot[..],
        );
        let (class, mass) = (&p.class[..], &p.mass[..]);
        let (wall_hits, wall_laws, dt) =
            (&work.wall_hits[..], &self.model.walls[..], self.params.dt);
        // The shares of a particle's pairs in pair order (entries q0..q1);
        // a pair that does not interact has share zero and is skipped
        // (adding +0 changes no bit).
        let entry_bits = &work.live_entry_bits[..];
        let sum_of = |(q0, q1): (usize, usize), start: f64, shares: &[f64]| {
            let mut sum = start;
            for_each_live_entry(entry_bits, q0, q1, |q| {
                sum += shares[slots[(index.entries[q] & !SECOND) as usize] as usize];
            });
            sum
        };
        let chunk = chunk_len(n);
        let exceeded = work
            .guard_factor
            .par_chunks_mut(chunk)
            .enumerate()
            .with_min_len(chunks_per_task(n, chunk))
            .map(|(c, factors)| {
                let (first, len) = (c * chunk, factors.len());
                let range = first..first + len;
                let (at_risk, counts) = (&at_risk[range.clone()], &counts[range.clone()]);
                let hits = &wall_hits[range.clone()];
                let (class, mass) = (&class[range.clone()], &mass[range]);
                let offsets = &index.offsets[first..first + len + 1];
                let mut exceeded = false;
                // The particles at risk; every other is unscaled.
                factors.fill(GuardScale::UNSCALED);
                for k in list_chunk(len, |k| at_risk[k]).iter() {
                    let class = class[k] as usize;
                    let walls = counts[k] as f64;
                    let (wall_term, wall_spring_term) = if wall_share[class].is_finite() {
                        (walls * wall_share[class], walls * wall_spring_share[class])
                    } else {
                        // A law without a bound (Hertz): each facet contact's
                        // share at its overlap.
                        let law = &wall_laws[class];
                        hits[k][..counts[k] as usize]
                            .iter()
                            .map(|h| law.share_at(-h.overlap, dt))
                            .fold((0.0, 0.0), |(a, b), (s, k)| (a + s, b + k))
                    };
                    // (Swept: the sums hold the springs alone.)
                    let wall_term = if swept { wall_spring_term } else { wall_term };
                    let entries = (offsets[k] as usize, offsets[k + 1] as usize);
                    let s = sum_of(entries, wall_term, shares) / mass[k];
                    let springs = if split {
                        sum_of(entries, wall_spring_term, spring_shares) / mass[k]
                    } else {
                        0.0
                    };
                    factors[k] = damping::particle_factors(mode, s, springs);
                    exceeded |= s > damping::STABILITY_LIMIT;
                }
                exceeded
            })
            .reduce(|| false, |a, b| a || b);
        self.guard.factors_set = exceeded;
        exceeded
    }

    /// Pass 5: where a stability sum exceeds its limit, the pair is
    /// recomputed with scaled coefficients; the pair history is committed.
    /// Returns what was scaled.
    fn guard_and_commit(&mut self, state: &mut State, exceeded: bool) -> GuardActed {
        let State {
            particles: p,
            contacts,
            ..
        } = state;
        let work = &mut self.work;
        if !exceeded {
            // No coefficient is scaled: pass 3's history is final.
            std::mem::swap(&mut contacts.history, &mut work.pair_next);
            return GuardActed::NOTHING;
        }
        let model = &self.model;
        let treatment = self.damping_treatment;
        let factors = &work.guard_factor[..];
        let slots = &work.pair_slot[..];
        let inputs = &*p;
        contacts
            .pairs
            .par_chunks(PAIR_CHUNK)
            .zip(contacts.history.par_chunks_mut(PAIR_CHUNK))
            .zip(work.pair_force.par_chunks_mut(PAIR_CHUNK))
            .zip(work.pair_next.par_chunks(PAIR_CHUNK))
            .zip(slots.par_chunks(PAIR_CHUNK))
            .enumerate()
            .with_min_len(chunks_per_task(contacts.pairs.len(), PAIR_CHUNK))
            .map(|(c, ((((pairs, hist), force), next), slots))| {
                let n = pairs.len();
                let (hist, force) = (&mut hist[..n], &mut force[..n]);
                let (next, slots) = (&next[..n], &slots[..n]);
                // (A slot of this chunk, less its first.)
                let local = |k: usize| (slots[k] as usize) - c * PAIR_CHUNK;
                let mut acted = GuardActed::NOTHING;
                for k in 0..n {
                    // A pair out of reach stays so whatever its scale: its
                    // zero result (and fresh history) is kept.
                    if slots[k] == NO_SLOT {
                        hist[k] = next[k];
                        continue;
                    }
                    let (i, j) = (pairs[k][0] as usize, pairs[k][1] as usize);
                    let scale = factors[i].min(factors[j]);
                    if scale.is_unscaled() {
                        hist[k] = next[k];
                        continue;
                    }
                    let r = pair_at(model, inputs, i, j, &hist[k], scale, treatment)
                        .unwrap_or_default();
                    force[local(k)] = r.force;
                    hist[k] = r.history();
                    // Only pairs that interact are changed by their scale.
                    if r.share > 0.0 {
                        acted = GuardActed::merge(acted, GuardActed::pair(scale));
                    }
                }
                acted
            })
            .reduce(|| GuardActed::NOTHING, GuardActed::merge)
    }

    /// Refills pass 6's per-class facet lane laws and sizes the sweep's
    /// velocities, before `Gather` runs.
    fn prepare_gather(&mut self, n: usize) {
        let work = &mut self.work;
        // The sweep's velocities, which its facet visits read and move
        // (sized always, so that the chunks zip; used only when swept).
        work.sweep_velocity.resize(n, Vec3::zeros());
        work.sweep_angular_velocity.resize(n, Vec3::zeros());
        // Per class, the lanes' wall law where it serves (pass 6 is under
        // the guard's factors: only an unscaled particle takes the lanes).
        let (dt, treatment) = (self.params.dt, self.damping_treatment);
        work.wall_lane_laws.clear();
        work.wall_lane_laws
            .extend(self.model.walls.iter().map(|law| {
                (treatment == DampingTreatment::Stable)
                    .then(|| DryLinear::of(law, dt, treatment))
                    .flatten()
            }));
    }

    /// Pass 6: per particle, gravity plus its pairs' forces in pair order,
    /// its facet contacts (history updated), and with `kick` the second half
    /// kick of velocity-Verlet (`Gather`). Within `Simulation::run_steps`
    /// it is done by the next step's pass 1, chunk by chunk, but for the
    /// last step of each stretch (`finish_step` calls this).
    fn gather_walls_and_kick(&mut self, state: &mut State, kick: bool) {
        let frame = self.wall_frame(state);
        self.particle_passes(state, Some((frame, kick)), false);
    }

    /// The dashpot sweep (`physics::sweep`) over the interacting contacts in
    /// its fixed order, from the half-step velocities the explicit forces
    /// were computed with: sets each contact's correction and the springs
    /// the Coulomb cap resets.
    fn sweep_dashpots(&mut self, state: &mut State) {
        let State {
            particles: p,
            contacts,
            ..
        } = state;
        let work = &mut self.work;
        // Made once per neighbour build, at its first sweep.
        let build = self.neighbours.builds;
        if work.sweep_order.build != build || work.sweep_order.pairs.len() != contacts.pairs.len() {
            work.sweep_order = SweepOrder::new(&contacts.pairs, &p.id, build);
        }
        let n = p.len();
        work.sweep_velocity.resize(n, Vec3::zeros());
        work.sweep_angular_velocity.resize(n, Vec3::zeros());
        work.sweep_velocity.copy_from_slice(&p.velocity);
        work.sweep_angular_velocity
            .copy_from_slice(&p.angular_velocity);
        sweep::sweep_pairs(
            &self.model,
            p,
            &contacts.pairs,
            &mut contacts.history,
            &mut work.pair_force,
            &work.pair_slot,
            &work.guard_factor,
            &work.sweep_order,
            &mut work.sweep_interacting,
            &mut work.sweep_velocity,
            &mut work.sweep_angular_velocity,
        );
    }

    /// Elastic energy stored in normal and tangential springs of particle
    /// pairs and facet contacts [J] (for energy-conservation checks; linear
    /// law: 1/2 k delta^2, Hertz: 2/5 f delta).
    pub fn elastic_energy(&self, state: &State) -> f64 {
        let p = &state.particles;
        let m = &self.model;
        let energy = |law: &super::contact::ContactLaw, overlap: f64, spring: f64| -> f64 {
            let mut e = 0.0;
            if overlap > 0.0 {
                e += match law.elastic {
                    super::contact::Elastic::Hooke { k_n } => 0.5 * k_n * overlap * overlap,
                    super::contact::Elastic::Hertz { .. } => {
                        0.4 * law.elastic.force(-overlap) * overlap
                    }
                };
            }
            let k_t = match law.tangential {
                super::contact::Tangential::Linear { k_t, .. } => k_t,
                super::contact::Tangential::Mindlin(l) => l.tangential_stiffness(overlap),
            };
            e + 0.5 * k_t * spring
        };
        let mut e = 0.0;
        for (k, &[i, j]) in state.contacts.pairs.iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            let law = &m.pairs[m.kind(p.class[i], p.class[j])];
            let overlap = p.radius[i] + p.radius[j] - (p.position[i] - p.position[j]).norm();
            e += energy(
                law,
                overlap,
                state.contacts.history[k].spring.norm_squared(),
            );
        }
        let (rot, _) = self.wall_frame(state);
        for i in 0..p.len() {
            let law = &m.walls[p.class[i] as usize];
            let mut hits = [EMPTY_HIT; MAX_WALL_HITS];
            let nh = self
                .mesh
                .contacts(rot.inverse() * p.position[i], p.radius[i], &mut hits);
            for h in &hits[..nh] {
                e += energy(law, h.overlap, 0.0);
            }
            for k in 0..state.walls[i].len as usize {
                e += energy(law, 0.0, state.walls[i].spring[k].norm_squared());
            }
        }
        e
    }

    /// The normal force of candidate pair `k` split by slot, as the last step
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
        let m = &self.model;
        let kind = m.kind(p.class[i], p.class[j]);
        let wet = m.wet_between((p.class[i], p.wet[i]), (p.class[j], p.wet[j]));
        let stable = self.damping_treatment == DampingTreatment::Stable;
        let factors = &self.work.guard_factor;
        let scale = if stable {
            factors[i].min(factors[j])
        } else {
            GuardScale::UNSCALED
        };
        normal_parts(
            &m.pairs[kind],
            wet,
            &cp,
            before,
            self.params.dt,
            scale,
            self.damping_treatment,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pass 3 sends each pair one of two ways (four at a time through
    /// `pair_lanes`, or one by one through `pair_at`); either way every
    /// pair must get the bits `pair_at` gives it: whether it interacts, its
    /// force, next history and shares. Checked on the committed flowing
    /// bench drum (dry, stable treatment) and on a wetted `paper` state
    /// (wet and dry pairs, bridges), under the dashpot sweep and the stable
    /// treatment.
    #[test]
    fn pass_three_gives_every_pair_the_bits_of_pair_at() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let cases = [
            (
                "validation/reference/drum/bench_liggghts_seed1_rot1.5.h5",
                vec![DampingTreatment::Stable],
            ),
            (
                "validation/convergence/state/guard-dashpot_sweep/s3_dt7.518102e-09.h5",
                vec![DampingTreatment::Swept, DampingTreatment::Stable],
            ),
        ];
        for (file, treatments) in cases {
            let ckpt = crate::io::checkpoint::read(&root.join(file)).expect(file);
            let mut plan = crate::simulation::Plan::resume(ckpt);
            plan.stop = crate::simulation::Stop::MoreRotations(1.0);
            let mut run = crate::simulation::Run::prepare(plan).expect(file);
            run.sim.run_steps(3).expect(file);
            let (engine, state) = (&mut run.sim.engine, &run.sim.state);
            for treatment in treatments {
                engine.damping_treatment = treatment;
                let _ = engine.pair_forces(state);
                let (p, work) = (&state.particles, &engine.work);
                let (mut interacting, mut laned) = (0, 0);
                for (k, &[i, j]) in state.contacts.pairs.iter().enumerate() {
                    let (i, j) = (i as usize, j as usize);
                    let hist = &state.contacts.history[k];
                    let want = pair_at(
                        &engine.model,
                        p,
                        i,
                        j,
                        hist,
                        GuardScale::UNSCALED,
                        treatment,
                    );
                    let slot = work.pair_slot[k];
                    // The interaction bit says what the slot says.
                    let bit = (work.pair_interacts[k / 64] >> (k % 64)) & 1;
                    assert_eq!(bit == 1, slot != NO_SLOT, "{file}: pair {k}'s bit");
                    // And so do the bits of its two entries.
                    for q in engine.neighbours.index.pair_entries[k] {
                        let live = (work.live_entry_bits[q as usize / 64] >> (q % 64)) & 1;
                        assert_eq!(live, bit, "{file}: pair {k}'s entry {q}");
                    }
                    let Some(want) = want else {
                        assert_eq!(slot, NO_SLOT, "{file}: pair {k}");
                        assert_eq!(work.pair_next[k].spring, Vec3::zeros());
                        continue;
                    };
                    assert_ne!(slot, NO_SLOT, "{file}: pair {k}");
                    let slot = slot as usize;
                    let bits = |v: Vec3| v.map(f64::to_bits);
                    let got = &work.pair_force[slot];
                    assert_eq!(bits(got.force), bits(want.force.force), "{file}: pair {k}");
                    assert_eq!(bits(got.n_cross_ft), bits(want.force.n_cross_ft));
                    let next = work.pair_next[k];
                    assert_eq!(bits(next.spring), bits(want.spring), "{file}: pair {k}");
                    assert_eq!(next.bridge, want.bridge);
                    assert_eq!(work.pair_share[slot].to_bits(), want.share.to_bits());
                    interacting += 1;
                    let kind = engine.model.kind(p.class[i], p.class[j]);
                    laned += usize::from(
                        work.lane_laws[kind].is_some()
                            && !hist.bridge
                            && !(p.wet[i] && p.wet[j] && engine.model.wet.is_some()),
                    );
                }
                // The lanes took most pairs; in the wetted state the bridged
                // wet pairs went one by one.
                assert!(
                    laned > 100,
                    "{file}: {laned} of {interacting} through the lanes"
                );
                let wet = engine.model.wet.is_some();
                assert!(
                    !wet || interacting > laned + 100,
                    "{file}: {laned} of {interacting}"
                );
            }
        }
    }

    /// Pass 6 sends a particle's facet contacts one of two ways (four at a
    /// time across particles through `FacetLanes`, or one particle at a time
    /// through `FacetContacts::add`); either way each particle must get the
    /// bits `add` gives it: its force and torque sums (added in hit order
    /// after what it held) and its new history. Random contacts of a
    /// turning drum, sticking and sliding, fresh and carried springs, with
    /// batches that straddle particles.
    #[test]
    fn facet_lanes_give_the_bits_of_add() {
        use crate::physics::pair_lanes::tests::{linear_law, uniform};
        let dt = 4.7e-6;
        let law = linear_law([1000.0, 800.0, 0.02, 0.01], 0.5, (5.0e-6, 1.0e-3), dt);
        let fast = DryLinear::of(&law, dt, DampingTreatment::Stable).expect("a linear law");
        let laws = [law];
        let walls = FacetContacts {
            rot: Rotation3::from_axis_angle(&Vec3::z_axis(), 0.7),
            wall_omega: 2.5,
            laws: &laws,
            dt,
            treatment: DampingTreatment::Stable,
        };
        let mut seed = 11u64;
        let mut u = |lo: f64, hi: f64| lo + (hi - lo) * uniform(&mut seed);
        let n = 150;
        let mut hits = vec![Vec::new(); n];
        let (mut radius, mut v, mut w) = (Vec::new(), Vec::new(), Vec::new());
        let mut history = vec![WallContacts::default(); n];
        let mut force = Vec::new();
        let mut torque = Vec::new();
        for k in 0..n {
            radius.push(u(5e-4, 2.5e-3));
            let speed = if k % 3 == 0 { 1e-3 } else { 0.5 };
            v.push(Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)) * speed);
            w.push(Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)) * 100.0);
            force.push(Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)) * 1e-3);
            torque.push(Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)) * 1e-6);
            // 0 to 3 hits (0: a history to clear), some facets carried over.
            for slot in 0..k % 4 {
                let facet = (4 * k + slot) as u32;
                let normal = Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)).normalize();
                hits[k].push(FacetHit {
                    facet,
                    overlap: radius[k] * u(1e-5, 1e-2),
                    normal,
                    point: Vec3::new(u(-0.1, 0.1), u(-0.1, 0.1), u(-0.05, 0.05)),
                    feature: Feature::Face,
                });
                if k % 5 != 0 {
                    let h = &mut history[k];
                    let at = h.len as usize;
                    h.facet[at] = facet;
                    h.spring[at] = Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)) * 1e-4;
                    h.len += 1;
                }
            }
            if k % 4 == 0 {
                history[k].len = 1;
                history[k].facet[0] = 9999;
            }
        }
        let (mut want_f, mut want_t, mut want_h) = (force.clone(), torque.clone(), history.clone());
        let mut want_len = vec![0u8; n];
        for k in 0..n {
            want_len[k] = walls.add(
                0,
                radius[k],
                (v[k], w[k]),
                GuardScale::UNSCALED,
                &hits[k],
                &mut want_h[k],
                (&mut want_f[k], &mut want_t[k]),
                None,
            );
        }
        let mut lanes = FacetLanes::new();
        let mut got_len = vec![0u8; n];
        let mut sums = FacetSums {
            force: &mut force,
            torque: &mut torque,
            history: &mut history,
            radius: &radius,
        };
        for k in 0..n {
            got_len[k] = lanes.queue(&walls, fast, k, (v[k], w[k]), &hits[k], &mut sums);
        }
        lanes.flush(dt, &mut sums);
        let bits = |v: Vec3| v.map(f64::to_bits);
        let (mut sliding, mut sticking) = (0, 0);
        for k in 0..n {
            assert_eq!(got_len[k], want_len[k], "particle {k}");
            assert_eq!(bits(force[k]), bits(want_f[k]), "particle {k}");
            assert_eq!(bits(torque[k]), bits(want_t[k]), "particle {k}");
            assert_eq!(history[k].len, want_h[k].len, "particle {k}");
            for s in 0..MAX_WALL_CONTACTS {
                assert_eq!(history[k].facet[s], want_h[k].facet[s], "particle {k}");
                assert_eq!(
                    bits(history[k].spring[s]),
                    bits(want_h[k].spring[s]),
                    "particle {k}"
                );
            }
            for (spring, hit) in history[k].spring.iter().zip(&hits[k]) {
                // Roughly: a spring that the cap reset carries mu f_n.
                if spring.norm() * 800.0 < 0.5 * 1000.0 * hit.overlap * (1.0 - 1e-9) {
                    sticking += 1;
                } else {
                    sliding += 1;
                }
            }
        }
        assert!(
            sliding > 10 && sticking > 10,
            "{sliding} sliding, {sticking} sticking"
        );
    }

    /// `for_each_live_entry` visits exactly the set bits of its range, in
    /// ascending order, for ranges starting and ending inside words and on
    /// their edges (the passes' sums rely on that order).
    #[test]
    fn live_entries_are_the_set_bits_of_the_range_in_order() {
        let bits: Vec<u64> = (0..4u64)
            .map(|w| 0x9e37_79b9_7f4a_7c15u64.wrapping_mul(w + 1) ^ (1 << 63) ^ 1)
            .collect();
        for q0 in 0..=256 {
            for q1 in q0..=256 {
                let mut got = vec![];
                for_each_live_entry(&bits, q0, q1, |q| got.push(q));
                let want: Vec<usize> = (q0..q1)
                    .filter(|&q| (bits[q / 64] >> (q % 64)) & 1 == 1)
                    .collect();
                assert_eq!(got, want, "range {q0}..{q1}");
            }
        }
    }

    /// The guard's bound over the near pairs (`Engine::bound_by_near_lists`)
    /// must stay a bound: at every step, each particle's exact pair sum (the
    /// shares of its interacting pairs, pass 3) is at most its bound, so
    /// that no particle whose stability sum could exceed the limit is left
    /// out of pass 4; and it puts fewer particles at risk than the bound
    /// over all candidates. On the committed bench drum (dry) and on a
    /// wetted `paper` state (bridges, lubrication), across near-list
    /// remakes.
    #[test]
    fn the_near_pairs_bound_bounds_every_exact_sum() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        for (file, steps) in [
            (
                "validation/reference/drum/bench_liggghts_seed1_rot1.5.h5",
                60,
            ),
            (
                "validation/convergence/state/guard-dashpots_first/base_s1_rot0004.h5",
                400,
            ),
        ] {
            let ckpt = crate::io::checkpoint::read(&root.join(file)).expect(file);
            let mut plan = crate::simulation::Plan::resume(ckpt);
            plan.stop = crate::simulation::Stop::MoreRotations(1.0);
            let mut run = crate::simulation::Run::prepare(plan).expect(file);
            let sim = &mut run.sim;
            sim.engine.near_bound_min_particles = 0;
            let made = sim.engine.near_lists_made();
            let (mut near_risky, mut candidate_risky, mut checked) = (0, 0, 0);
            for _ in 0..steps {
                sim.engine.step(&mut sim.state);
                let (engine, p) = (&sim.engine, &sim.state.particles);
                let (work, index) = (&engine.work, &engine.neighbours.index);
                let bound = &engine.guard.pair_bound;
                for (i, &bound_i) in bound.iter().enumerate() {
                    let (q0, q1) = (index.offsets[i] as usize, index.offsets[i + 1] as usize);
                    let mut sum = 0.0;
                    for_each_live_entry(&work.live_entry_bits, q0, q1, |q| {
                        let pair = (index.entries[q] & !SECOND) as usize;
                        sum += work.pair_share[work.pair_slot[pair] as usize];
                    });
                    assert!(
                        sum <= bound_i * (1.0 + 1e-12),
                        "{file}: particle {i}: exact pair sum {sum} above its bound {bound_i}"
                    );
                    checked += usize::from(sum > 0.0);
                }
                let (all, _) = pair_bounds(p, index, &engine.guard, |_| true);
                let share = &engine.guard.wall_share;
                let risky = |b: &[f64]| {
                    (0..p.len())
                        .filter(|&i| at_risk(b[i], 0, share[p.class[i] as usize], p.mass[i]))
                        .count()
                };
                near_risky += risky(bound);
                candidate_risky += risky(&all);
            }
            assert!(
                sim.engine.near_lists_made() > made + 2,
                "{file}: lists made again ({} times)",
                sim.engine.near_lists_made() - made
            );
            assert!(checked > 0, "{file}: pairs interacted");
            assert!(
                near_risky < candidate_risky,
                "{file}: at risk {near_risky} by the near pairs, {candidate_risky} by all"
            );
        }
    }

    /// Chunk boundaries must not move with the thread count (determinism
    /// contract: reductions over fixed chunks).
    #[test]
    fn chunk_sizes_do_not_depend_on_the_thread_count() {
        let sizes: Vec<Vec<usize>> = [1, 2, 3, 7]
            .iter()
            .map(|&t| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build()
                    .unwrap();
                pool.install(|| [10, 1000, 5000, 100_000].map(chunk_len).to_vec())
            })
            .collect();
        assert!(sizes.windows(2).all(|w| w[0] == w[1]), "{sizes:?}");
    }
}
