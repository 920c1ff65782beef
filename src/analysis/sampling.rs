//! Granule membership sampled at an interval, rebuilt from a raw event log
//! (`run.granule_samples_per_rotation = 0`: membership tested whenever a
//! bridge forms or breaks, so every change is in `events.csv`).
//!
//! A particle's membership is known at every step from its events alone: it
//! flips at each of them. Sampled every `interval` steps after wetting, the
//! granule sees particle i change between two samples only if i has an odd
//! number of events in between, and the direction is that of the last one. A
//! particle that brushes the granule and leaves (an accretion and an erosion
//! inside one interval) then counts for nothing; that is the flicker that the
//! sampling interval removes (`docs/model.md` §6.2).
//!
//! The granule is picked as the component holding most of the previous
//! granule (`granule::update`), so a run sampled in flight can pick another
//! component than this rebuild when the granule splits into near-equal parts
//! between two samples; otherwise the two agree event for event (tested in
//! `tests/analysis.rs`).

use crate::granule::{EventKind, GranuleEvent};
use std::collections::BTreeMap;

/// Per-rotation points (N_r = 1, 2, ...) of N+ and N- as membership sampled
/// every `interval` steps after wetting would count them.
#[derive(Debug, Clone, PartialEq)]
pub struct Resampled {
    /// Steps between two membership samples.
    pub interval_steps: u64,
    /// Cumulative N+ and N- at the end of each whole rotation after wetting.
    pub n_plus: Vec<u64>,
    pub n_minus: Vec<u64>,
}

/// The step of the sample that first sees an event of `step`: samples fall on
/// `wet_step + k interval`, k = 1, 2, ...
fn sample_index(step: u64, wet_step: u64, interval: u64) -> u64 {
    (step - wet_step).div_ceil(interval)
}

/// Rebuilds N+ and N- at an interval of `interval` steps (1: every step, the
/// raw count) from the events of one run, for `rotations` whole rotations after
/// wetting at `wet_step`, `steps_per_rotation` steps each. A rotation's point
/// counts the samples up to its last step, as a run sampling in flight would.
pub fn resample(
    events: &[GranuleEvent],
    wet_step: u64,
    steps_per_rotation: f64,
    interval: u64,
    rotations: u64,
) -> Resampled {
    let interval = interval.max(1);
    // (sample index, particle) -> (events in that interval, kind of the last).
    let mut changes: BTreeMap<(u64, u32), (u64, EventKind)> = BTreeMap::new();
    for e in events.iter().filter(|e| e.step > wet_step) {
        let k = sample_index(e.step, wet_step, interval);
        let c = changes.entry((k, e.particle)).or_insert((0, e.kind));
        c.0 += 1;
        c.1 = e.kind;
    }
    let mut out = Resampled {
        interval_steps: interval,
        n_plus: Vec::with_capacity(rotations as usize),
        n_minus: Vec::with_capacity(rotations as usize),
    };
    let mut net = changes
        .iter()
        .filter(|(_, (count, _))| count % 2 == 1)
        .map(|(&(k, _), &(_, kind))| (k, kind))
        .peekable();
    let (mut plus, mut minus) = (0, 0);
    for r in 1..=rotations {
        // The step that ends rotation r after wetting, as the run's summary row.
        let end = wet_step + (r as f64 * steps_per_rotation).round() as u64;
        let last_sample = (end - wet_step) / interval;
        while let Some(&(k, kind)) = net.peek() {
            if k > last_sample {
                break;
            }
            match kind {
                EventKind::Accretion => plus += 1,
                EventKind::Erosion => minus += 1,
            }
            net.next();
        }
        out.n_plus.push(plus);
        out.n_minus.push(minus);
    }
    out
}

/// The sampling ladder of `drum analyze --sampling-scan`, in samples per
/// rotation (0: every step, the raw count).
pub const SCAN_SAMPLES_PER_ROTATION: [u64; 10] = [0, 10000, 3000, 1000, 300, 100, 30, 10, 3, 1];

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(step: u64, particle: u32, kind: EventKind) -> GranuleEvent {
        GranuleEvent {
            step,
            time: 0.0,
            rotation: 0.0,
            rotation_since_wetting: 0.0,
            particle,
            kind,
            granule_size: 0,
            schema_version: 2,
        }
    }

    #[test]
    fn a_brush_inside_one_interval_counts_nothing_and_a_stay_counts_once() {
        use EventKind::*;
        // Particle 7 joins at step 3 and leaves at step 8; particle 9 joins at
        // step 4 and stays; particle 2 leaves at step 12 (second interval).
        let events = [
            ev(3, 7, Accretion),
            ev(4, 9, Accretion),
            ev(8, 7, Erosion),
            ev(12, 2, Erosion),
        ];
        let raw = resample(&events, 0, 20.0, 1, 1);
        assert_eq!((raw.n_plus[0], raw.n_minus[0]), (2, 2));
        let sampled = resample(&events, 0, 20.0, 10, 1);
        assert_eq!((sampled.n_plus[0], sampled.n_minus[0]), (1, 1));
        // N+ - N- is the same at every interval at a sample step (here 20).
        assert_eq!(
            raw.n_plus[0] - raw.n_minus[0],
            sampled.n_plus[0] - sampled.n_minus[0]
        );
    }

    #[test]
    fn an_event_after_the_last_sample_of_a_rotation_falls_in_the_next() {
        use EventKind::*;
        // 25 steps per rotation, samples every 10: the samples at 10 and 20 are
        // rotation 1's, the event at step 23 is first seen at 30 (rotation 2).
        let events = [ev(23, 1, Accretion)];
        let s = resample(&events, 0, 25.0, 10, 2);
        assert_eq!(s.n_plus, vec![0, 1]);
        let raw = resample(&events, 0, 25.0, 1, 2);
        assert_eq!(raw.n_plus, vec![1, 1]);
    }
}
