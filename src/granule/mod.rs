//! The granule (section 3): the connected set of wet particles linked by live
//! capillary bridges that holds the granule of the previous step.
//!
//! When bridges change, the bridge graph of the wet particles is split into
//! connected components; the granule continues as the component holding most
//! members of the previous granule (ties: the larger component, then the one
//! with the lowest particle id). Particles that join are accretion events, those
//! that leave erosion events, so N_g = N_g0 + N+ - N- holds by construction and
//! is checked in the tests. Events of one step are emitted in ascending particle
//! id, each with the granule size after it.

use crate::model::State;

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    Accretion,
    Erosion,
}

impl EventKind {
    pub fn name(&self) -> &'static str {
        match self {
            EventKind::Accretion => "accretion",
            EventKind::Erosion => "erosion",
        }
    }
}

/// One accretion or erosion: a row of `events.csv` (`schemas/events.md`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GranuleEvent {
    pub step: u64,
    /// Simulated time [s].
    #[serde(rename = "time_s")]
    pub time: f64,
    /// Rotations since spin-up.
    pub rotation: f64,
    /// Rotations since wetting, N_r.
    pub rotation_since_wetting: f64,
    /// Particle id.
    pub particle: u32,
    pub kind: EventKind,
    /// N_g after this event.
    pub granule_size: u64,
    /// `io::summary::EVENTS_SCHEMA_VERSION` of the writer (absent in version 0 files).
    #[serde(default)]
    pub schema_version: u32,
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let up = parent[parent[x as usize] as usize];
        parent[x as usize] = up;
        x = up;
    }
    x
}

/// Connected components of the bridge graph over particle ids: `label[id]`
/// is the smallest id of the component (every particle is its own component
/// unless bridged).
pub fn components(state: &State) -> Vec<u32> {
    let p = &state.particles;
    let n = p.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    for (&[i, j], h) in state.contacts.pairs.iter().zip(&state.contacts.history) {
        if h.bridge {
            let (a, b) = (p.id[i as usize], p.id[j as usize]);
            let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
            if ra != rb {
                // Union by smaller root id: the label is the component's smallest id.
                let (lo, hi) = (ra.min(rb), ra.max(rb));
                parent[hi as usize] = lo;
            }
        }
    }
    (0..n as u32).map(|x| find(&mut parent, x)).collect()
}

/// Picks the granule among the components and updates membership and
/// counters; returns the events, in ascending particle id.
pub fn update(
    state: &mut State,
    time: f64,
    rotation: f64,
    rotation_since_wetting: f64,
) -> Vec<GranuleEvent> {
    let Some(mut wet_state) = state.wetting else {
        return Vec::new();
    };
    let label = components(state);
    let p = &state.particles;
    let n = p.len();
    let by_id = p.by_id();
    // Per component label: (members of the previous granule, size).
    let mut score = vec![(0u64, 0u64); n];
    for id in 0..n {
        let i = by_id[id] as usize;
        if !p.wet[i] {
            continue;
        }
        let s = &mut score[label[id] as usize];
        s.1 += 1;
        if p.granule[i] {
            s.0 += 1;
        }
    }
    let mut best: Option<usize> = None;
    for l in 0..n {
        let (kept, size) = score[l];
        if kept == 0 {
            continue;
        }
        let better = match best {
            None => true,
            Some(b) => (kept, size) > score[b],
        };
        if better {
            best = Some(l);
        }
    }
    let mut events = Vec::new();
    let mut size = wet_state.initial_size + wet_state.n_plus - wet_state.n_minus;
    for id in 0..n {
        let i = by_id[id] as usize;
        let now = p.wet[i] && Some(label[id] as usize) == best;
        let before = p.granule[i];
        if now == before {
            continue;
        }
        let kind = if now {
            size += 1;
            wet_state.n_plus += 1;
            EventKind::Accretion
        } else {
            size -= 1;
            wet_state.n_minus += 1;
            EventKind::Erosion
        };
        events.push(GranuleEvent {
            step: state.step,
            time,
            rotation,
            rotation_since_wetting,
            particle: id as u32,
            kind,
            granule_size: size,
            schema_version: crate::io::summary::EVENTS_SCHEMA_VERSION,
        });
    }
    for e in &events {
        let i = by_id[e.particle as usize] as usize;
        state.particles.granule[i] = e.kind == EventKind::Accretion;
    }
    state.wetting = Some(wet_state);
    events
}

/// Granule size N_g.
pub fn size(state: &State) -> u64 {
    state.particles.granule.iter().filter(|&&g| g).count() as u64
}

/// Total particle volume of the granule [m^3] (Fig. 7) and its radius of
/// gyration [m] (unweighted, about the mean of the member centres), summed in id order.
pub fn volume_and_gyration(state: &State) -> (f64, f64) {
    let p = &state.particles;
    let by_id = p.by_id();
    let members: Vec<usize> = by_id
        .iter()
        .map(|&k| k as usize)
        .filter(|&i| p.granule[i])
        .collect();
    if members.is_empty() {
        return (0.0, 0.0);
    }
    let volume: f64 = members
        .iter()
        .map(|&i| 4.0 / 3.0 * std::f64::consts::PI * p.radius[i].powi(3))
        .sum();
    let m = members.len() as f64;
    let centre = members
        .iter()
        .fold(crate::model::Vec3::zeros(), |a, &i| a + p.position[i])
        / m;
    let rg2 = members
        .iter()
        .map(|&i| (p.position[i] - centre).norm_squared())
        .sum::<f64>()
        / m;
    (volume, rg2.sqrt())
}

#[cfg(test)]
mod tie_tests {
    use super::*;
    use crate::model::state::{ContactTable, PairHistory, WetState};
    use crate::model::{Particles, Vec3};

    /// Six wet particles, ids 0-5, the previous granule {0, 1, 2, 3}, and
    /// bridges as given.
    fn state(bridges: &[[u32; 2]]) -> State {
        let mut p = Particles::default();
        for k in 0..6 {
            p.push(Vec3::new(k as f64, 0.0, 0.0), 0, 0.4, 1.0, 0.1);
        }
        p.wet.iter_mut().for_each(|w| *w = true);
        for id in 0..4 {
            p.granule[id] = true;
        }
        let mut s = State::new(p, 0);
        s.contacts = ContactTable {
            pairs: bridges.to_vec(),
            history: vec![
                PairHistory {
                    spring: Vec3::zeros(),
                    bridge: true,
                };
                bridges.len()
            ],
        };
        s.wetting = Some(WetState {
            step: 0,
            rng_counter: 0,
            initial_size: 4,
            n_plus: 0,
            n_minus: 0,
        });
        s
    }

    fn members(s: &State) -> Vec<u32> {
        (0..6u32)
            .filter(|&i| s.particles.granule[i as usize])
            .collect()
    }

    /// The granule continues as the component holding most previous members;
    /// on a tie the larger component; on a tie of both the lowest id.
    #[test]
    fn ties_go_to_the_larger_component_then_the_lowest_id() {
        // {0,1} and {2,3}: 2 previous members each, both of size 2 -> lowest id.
        let mut s = state(&[[0, 1], [2, 3]]);
        let events = update(&mut s, 0.0, 0.0, 0.0);
        assert_eq!(members(&s), vec![0, 1]);
        assert_eq!(
            events
                .iter()
                .map(|e| (e.particle, e.kind))
                .collect::<Vec<_>>(),
            vec![(2, EventKind::Erosion), (3, EventKind::Erosion)]
        );
        // {0,1} and {2,3,4}: 2 previous members each, the larger wins.
        let mut s = state(&[[0, 1], [2, 3], [3, 4]]);
        update(&mut s, 0.0, 0.0, 0.0);
        assert_eq!(members(&s), vec![2, 3, 4]);
        let w = s.wetting.unwrap();
        assert_eq!((w.n_plus, w.n_minus), (1, 2));
        // {0,1,2} holds 3 previous members against {3,4,5}'s 1, although equal in size.
        let mut s = state(&[[0, 1], [1, 2], [3, 4], [4, 5]]);
        update(&mut s, 0.0, 0.0, 0.0);
        assert_eq!(members(&s), vec![0, 1, 2]);
    }
}
