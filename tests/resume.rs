//! Resume contract at the state level: a snapshot of the state (what a
//! checkpoint stores) restores the same `state_blake3`, and continuing from it
//! gives bitwise the state and granule events of the uninterrupted run.

use drum::config::{self, resolve};
use drum::model::hash::state_blake3;
use drum::model::snapshot::Snapshot;
use drum::scenario::run::Simulation;

#[test]
fn continuing_from_a_snapshot_is_bitwise_the_uninterrupted_run() {
    let mut c = config::preset("quick").unwrap();
    c.particles.count = 300;
    let w = c.wetting.as_mut().unwrap();
    w.after_rotations = 0.1;
    w.seed_granule = 30;
    w.free_wet = 50;
    let params = resolve(&c).unwrap();
    let mut sim = Simulation::new(params.clone(), c.seed).unwrap();
    sim.settle(|_| {}).unwrap();
    sim.spin_up();
    sim.rotate(0.2, |_, _| Ok(()), |_| {}, |_| {}).unwrap();
    sim.run_steps(777).unwrap();
    let events_before = sim.events.len();

    let snap = Snapshot::from_state(&sim.state);
    let restored = snap.to_state().unwrap();
    assert_eq!(state_blake3(&restored), state_blake3(&sim.state));
    let mut resumed = Simulation::from_state(params, restored, sim.seed);
    for sim in [&mut sim, &mut resumed] {
        sim.rotate(0.45, |_, _| Ok(()), |_| {}, |_| {}).unwrap();
    }
    assert_eq!(state_blake3(&sim.state), state_blake3(&resumed.state));
    assert_eq!(sim.events[events_before..], resumed.events[..]);
    assert!(
        !resumed.events.is_empty(),
        "no granule events after the snapshot: the test lost its point"
    );
}

#[test]
fn damaged_snapshots_are_refused_with_a_message() {
    let mut c = config::preset("quick").unwrap();
    c.particles.count = 400;
    c.wetting = None;
    let params = resolve(&c).unwrap();
    let sim = Simulation::new(params, 1).unwrap();
    let mut snap = Snapshot::from_state(&sim.state);
    snap.mass.pop();
    assert!(snap.to_state().unwrap_err().contains("particles/mass"));
}
