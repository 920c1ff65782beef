//! Resume contract at the state level: a snapshot of the state (what a
//! checkpoint stores) restores the same `state_blake3`, and continuing from it
//! gives bitwise the state and granule events of the uninterrupted run.

use drum::config::schema::GuardMode;
use drum::config::{self, resolve};
use drum::model::hash::state_blake3;
use drum::model::snapshot::Snapshot;
use drum::scenario::run::Simulation;

/// Under the explicit update's guard (the default) and under the dashpot
/// sweep, whose visits run in an order of particle ids.
#[test]
fn continuing_from_a_snapshot_is_bitwise_the_uninterrupted_run() {
    for guard in [GuardMode::Uniform, GuardMode::DashpotSweep] {
        snapshot_resume_is_bitwise(guard);
    }
}

fn snapshot_resume_is_bitwise(guard: GuardMode) {
    let mut c = config::preset("quick").unwrap();
    c.particles.count = 300;
    c.time.guard = guard;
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
    assert_eq!(
        state_blake3(&sim.state),
        state_blake3(&resumed.state),
        "{guard:?}"
    );
    assert_eq!(sim.events[events_before..], resumed.events[..], "{guard:?}");
    assert!(
        !resumed.events.is_empty(),
        "{guard:?}: no granule events after the snapshot: the test lost its point"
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
    snap.particles.mass.pop();
    assert!(snap.to_state().unwrap_err().contains("particles/mass"));
    // A bridge between particles that are not both wet (pass 3 reads no
    // bridge flag where no particle is wet, so such a state is refused).
    let mut snap = Snapshot::from_state(&sim.state);
    assert!(!snap.particles.wet.iter().any(|&w| w));
    snap.contact_ids = vec![[0, 1]];
    snap.contact_spring = vec![Default::default()];
    snap.contact_bridge = vec![true];
    let err = snap.to_state().unwrap_err();
    assert!(err.contains("contacts/bridge row 0"), "{err}");
    snap.particles.wet[0] = true;
    snap.particles.wet[1] = true;
    assert!(snap.to_state().is_ok());
}

/// Every per-particle field is listed once (`model::state::per_particle_fields!`);
/// perturbing any one of them changes `state_blake3`, and a checkpoint written
/// and read back restores it exactly. A field missing from the hash or the
/// checkpoint fails here.
#[test]
fn every_per_particle_field_reaches_the_hash_and_the_checkpoint() {
    use drum::io::checkpoint;
    use drum::model::state::{FieldVisitorMut, ParticleValue};

    struct Perturb {
        target: Option<&'static str>,
        names: Vec<&'static str>,
    }
    impl FieldVisitorMut for Perturb {
        fn field<T: ParticleValue>(&mut self, name: &'static str, values: &mut Vec<T>) {
            self.names.push(name);
            if self.target == Some(name) {
                values[7] = values[7].perturbed();
            }
        }
    }

    let mut c = config::preset("quick").unwrap();
    c.particles.count = 200;
    c.wetting = None;
    let params = resolve(&c).unwrap();
    let sim = Simulation::new(params.clone(), 1).unwrap();
    let base = state_blake3(&sim.state);
    let mut all = Perturb {
        target: None,
        names: Vec::new(),
    };
    sim.state.clone().particles.visit_mut(&mut all);
    assert!(all.names.len() >= 11, "fields: {:?}", all.names);
    let dir = std::env::temp_dir().join(format!("drum-fields-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in all.names {
        let mut state = sim.state.clone();
        state.particles.visit_mut(&mut Perturb {
            target: Some(name),
            names: Vec::new(),
        });
        let hash = state_blake3(&state);
        assert_ne!(
            hash, base,
            "perturbing particles/{name} left the hash unchanged"
        );
        let path = dir.join(format!("{name}.h5"));
        let ckpt =
            checkpoint::Checkpoint::new(&state, &params, &c, &[], &[], None, Default::default())
                .unwrap();
        checkpoint::write(&path, &ckpt).unwrap();
        let back = checkpoint::read(&path).unwrap();
        assert!(
            back.snapshot == ckpt.snapshot,
            "particles/{name} did not round-trip"
        );
        let restored = checkpoint::verified_state(&back).unwrap();
        assert_eq!(state_blake3(&restored), hash);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
