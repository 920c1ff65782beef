//! Wetting (section 2.3): the seed granule and the free wet particles.
//!
//! A spherical probe is placed at the centre of the bed (the mean of all
//! particle centres) and grown until exactly N_g0 particles are inside: the
//! N_g0 particles nearest to the centre (ties by id). They and N_w - N_g0
//! further particles chosen at random (seeded counter-based RNG, partial
//! Fisher-Yates over the remaining ids) become wet. The seed is a pre-nucleated
//! granule, so bridges are created at once between seed particles closer than
//! the rupture distance, and between any two wet particles in contact.

use crate::config::Params;
use crate::model::rng::{CounterRng, Stream};
use crate::model::state::WetState;
use crate::model::{State, Vec3};
use crate::physics::Engine;

#[derive(Debug, Clone)]
pub struct WettingReport {
    pub probe_radius: f64,
    pub seed: usize,
    pub free_wet: usize,
    pub granule_size: u64,
}

pub fn wet(engine: &mut Engine, state: &mut State, seed: u64) -> WettingReport {
    let params: &Params = &engine.params;
    let w = params.wetting.clone().expect("wetting configured");
    let n = state.particles.len();
    let by_id = state.particles.by_id();
    let centre = by_id.iter().fold(Vec3::zeros(), |a, &k| {
        a + state.particles.position[k as usize]
    }) / n as f64;
    let mut order: Vec<(f64, u32)> = (0..n as u32)
        .map(|id| {
            (
                (state.particles.position[by_id[id as usize] as usize] - centre).norm(),
                id,
            )
        })
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let probe_radius = order[w.seed_granule - 1].0;
    let mut is_seed = vec![false; n];
    for &(_, id) in &order[..w.seed_granule] {
        is_seed[id as usize] = true;
    }
    let mut rest: Vec<u32> = (0..n as u32).filter(|&id| !is_seed[id as usize]).collect();
    let mut rng = CounterRng::new(seed, Stream::Wetting);
    for k in 0..w.free_wet {
        let pick = k + rng.below((rest.len() - k) as u64) as usize;
        rest.swap(k, pick);
    }
    let p = &mut state.particles;
    for id in 0..n {
        let i = by_id[id] as usize;
        p.wet[i] = is_seed[id];
        p.granule[i] = is_seed[id];
    }
    for &id in &rest[..w.free_wet] {
        p.wet[by_id[id as usize] as usize] = true;
    }
    // Candidate pairs now reach the bridge rupture distance.
    engine.rebuild_neighbours(state);
    let model = &engine.model;
    let p = &state.particles;
    for (k, &[i, j]) in state.contacts.pairs.iter().enumerate() {
        let (i, j) = (i as usize, j as usize);
        if !(p.wet[i] && p.wet[j]) {
            continue;
        }
        let gap = (p.position[i] - p.position[j]).norm() - p.radius[i] - p.radius[j];
        let law = model
            .wet_pair(p.class[i], p.class[j])
            .expect("liquid configured");
        // The seed is pre-nucleated: its pairs bridge within d_rupt, as if
        // they had touched; any other wet pair needs contact.
        let both_seed = p.granule[i] && p.granule[j];
        if law.bridge_after(gap, both_seed) {
            state.contacts.history[k].bridge = true;
        }
    }
    state.wetting = Some(WetState {
        step: state.step,
        rng_counter: rng.counter,
        initial_size: w.seed_granule as u64,
        n_plus: 0,
        n_minus: 0,
    });
    WettingReport {
        probe_radius,
        seed: w.seed_granule,
        free_wet: w.free_wet,
        granule_size: w.seed_granule as u64,
    }
}
