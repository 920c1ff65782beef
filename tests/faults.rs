//! Nothing lost whatever happens: resume from every checkpoint, kill -9 at
//! random moments, signals, a full disk, blow-ups, failures after a
//! checkpoint, `--force` and resume directory guards, tampered parameters.

use drum::config::{self, Config};
use drum::io::{checkpoint, run_writer::RunDirWriter};
use drum::simulation::{CheckpointEvery, Observer, Plan, Recorder, Run};
mod common;
use common::Scratch;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn drum_bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_drum"));
    c.env("RUST_BACKTRACE", "1");
    c
}

fn drum(args: &[&str]) -> Output {
    drum_bin().args(args).output().expect("drum runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn final_hash(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .find_map(|l| l.strip_prefix("state_blake3="))
        .unwrap_or_else(|| panic!("no final hash; stderr: {}", stderr(o)))
        .to_string()
}

/// The quick preset, 400 particles, wetted at 0.5 rotations, 1.2 rotations.
fn small() -> Config {
    let mut c = config::preset("quick").unwrap();
    c.name = "faults".into();
    c.particles.count = 400;
    c.run.rotations = 1.2;
    let w = c.wetting.as_mut().unwrap();
    w.after_rotations = 0.5;
    w.seed_granule = 30;
    w.free_wet = 60;
    c
}

fn write_config(dir: &Path, c: &Config) -> PathBuf {
    let path = dir.join("small.toml");
    std::fs::write(&path, toml::to_string(c).unwrap()).unwrap();
    path
}

fn on_threads<T: Send>(n: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
        .install(f)
}

/// Resumes `ck` on `threads` threads to its configured end, with no observer.
fn resume_on(threads: usize, ck: drum::simulation::Checkpoint) -> drum::simulation::RunOutcome {
    on_threads(threads, || {
        Run::prepare(Plan::resume(ck))
            .unwrap()
            .execute(&mut [])
            .unwrap()
    })
}

/// Every checkpoint of a step-cadence run, before and after wetting, written
/// to a file, read back and resumed, ends on the uninterrupted run's hash
/// with the same tables.
#[test]
fn resuming_every_checkpoint_of_a_step_cadence_run_is_bitwise() {
    let dir = Scratch::new("faults", "every");
    let plan = Plan {
        checkpoint_every: Some(CheckpointEvery::Steps(10_000)),
        ..Plan::pour(small())
    };
    let mut rec = Recorder::default();
    let truth = on_threads(2, || {
        Run::prepare(plan)
            .unwrap()
            .execute(&mut [&mut rec])
            .unwrap()
    });
    assert!(rec.wetted.is_some(), "the run wets");
    let before = rec
        .checkpoints
        .iter()
        .filter(|c| c.snapshot.wetting.is_none())
        .count();
    assert!(
        before >= 1 && rec.checkpoints.len() - before >= 3,
        "{before} of {}",
        rec.checkpoints.len()
    );
    for (k, ck) in rec.checkpoints.iter().enumerate() {
        let path = dir.join(format!("c{k}.h5"));
        checkpoint::write(&path, ck).unwrap();
        let back = checkpoint::read(&path).unwrap();
        let out = resume_on(1 + k % 3, back);
        assert_eq!(
            out.final_hash, truth.final_hash,
            "resumed from checkpoint {k} (step {})",
            ck.step
        );
        assert_eq!(out.tables, truth.tables, "tables after checkpoint {k}");
    }
}

/// A checkpoint whose configuration was changed after it was written is refused.
#[test]
fn a_checkpoint_with_altered_parameters_is_refused() {
    let plan = Plan {
        checkpoint_every: Some(CheckpointEvery::Steps(20_000)),
        ..Plan::pour(small())
    };
    let mut rec = Recorder::default();
    on_threads(2, || {
        Run::prepare(plan)
            .unwrap()
            .execute(&mut [&mut rec])
            .unwrap()
    });
    let mut ck = rec.checkpoints[0].clone();
    assert!(checkpoint::verified_state(&ck).is_ok());
    ck.config_toml = ck.config_toml.replace("k_n = 1000.0", "k_n = 500.0");
    let err = checkpoint::verified_state(&ck).unwrap_err();
    assert!(err.contains("config_blake3 mismatch"), "{err}");
    let err = Run::prepare(Plan::resume(ck))
        .err()
        .expect("refused")
        .to_string();
    assert!(err.contains("config_blake3"), "{err}");
}

/// An observer that fails at the second checkpoint (a disk error, say).
struct FailAtSecondCheckpoint(usize);

impl Observer for FailAtSecondCheckpoint {
    fn checkpoint(
        &mut self,
        _c: &drum::simulation::Checkpoint,
        _w: drum::simulation::CheckpointReason,
    ) -> Result<(), drum::scenario::run::RunError> {
        self.0 += 1;
        if self.0 == 2 {
            return Err(drum::scenario::run::RunError("simulated failure".into()));
        }
        Ok(())
    }
}

/// A run that fails after a checkpoint keeps that checkpoint, which verifies
/// and resumes to the uninterrupted run's hash.
#[test]
fn the_last_good_checkpoint_survives_a_failure_and_resumes() {
    let dir = Scratch::new("faults", "fail");
    let plan = || Plan {
        checkpoint_every: Some(CheckpointEvery::Steps(20_000)),
        ..Plan::pour(small())
    };
    let truth = on_threads(2, || {
        Run::prepare(plan()).unwrap().execute(&mut []).unwrap()
    });
    let out = dir.join("run");
    let (err, last) = on_threads(2, || {
        let run = Run::prepare(plan()).unwrap();
        let mut writer = RunDirWriter::create(&out, false, &run.config, &run.params).unwrap();
        let mut fail = FailAtSecondCheckpoint(0);
        let err = run
            .execute(&mut [&mut writer, &mut fail])
            .expect_err("fails");
        (
            err,
            writer
                .last_checkpoint
                .clone()
                .expect("a checkpoint was written"),
        )
    });
    assert!(err.to_string().contains("simulated failure"));
    let log = std::fs::read_to_string(out.join("log.txt")).unwrap();
    assert!(log.contains("error: simulated failure"), "{log}");
    let ck = checkpoint::read(&last).unwrap();
    let resumed = resume_on(1, ck);
    assert_eq!(resumed.final_hash, truth.final_hash);
}

/// A NaN or an escaped particle stops the run with the step, the particle
/// and its state.
#[test]
fn blow_ups_are_diagnosed_with_step_particle_and_state() {
    let params = config::resolve(&small()).unwrap();
    for (what, needle) in [("nan", "non-finite"), ("escape", "outside the drum")] {
        let mut sim = drum::scenario::run::Simulation::new(params.clone(), 1).unwrap();
        let p = &mut sim.state.particles;
        let i = p.by_id()[17] as usize;
        match what {
            "nan" => p.velocity[i].x = f64::NAN,
            _ => p.position[i].x = 10.0 * params.drum.radius,
        }
        let err = sim.run_steps(1000).unwrap_err().0;
        for n in [needle, "particle 17", "stopped at step", "x = [", "v = ["] {
            assert!(err.contains(n), "{what}: {n:?} missing in {err}");
        }
    }
}

fn newest_checkpoint(dir: &Path) -> Option<PathBuf> {
    let mut all: Vec<PathBuf> = std::fs::read_dir(dir.join("checkpoints"))
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "h5"))
        .collect();
    all.sort();
    all.pop()
}

/// `drum run` killed with SIGKILL at a few seeded random moments: each time
/// the newest checkpoint verifies and resumes to the uninterrupted run's
/// final hash and summary (`benches/faults/kill9.sh` runs 50).
#[test]
fn kill_9_at_random_moments_loses_nothing() {
    let dir = Scratch::new("faults", "kill9");
    let cfg = write_config(&dir, &small());
    let cfg = cfg.to_str().unwrap();
    let reference = dir.join("reference");
    let out = drum(&[
        "run",
        cfg,
        "--out",
        reference.to_str().unwrap(),
        "--threads",
        "2",
    ]);
    let truth = final_hash(&out);
    let summary = std::fs::read(reference.join("summary.csv")).unwrap();
    // Seeded moments between 0.3 s and 3 s (the run takes a few seconds).
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    for k in 0..3 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let wait = 0.3 + (x % 2700) as f64 / 1000.0;
        let run = dir.join(format!("killed-{k}"));
        let mut child = drum_bin()
            .args(["run", cfg, "--out", run.to_str().unwrap(), "--threads", "2"])
            .args(["--checkpoint-every", "5000steps"])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_secs_f64(wait));
        let _ = child.kill();
        let _ = child.wait();
        let Some(ckpt) = newest_checkpoint(&run) else {
            continue; // killed before the first checkpoint: nothing to lose
        };
        let c = ckpt.to_str().unwrap();
        let v = drum(&["inspect", "--verify", c]);
        assert!(
            v.status.success(),
            "kill {k} after {wait} s: {c} does not verify: {}",
            stderr(&v)
        );
        let r = drum(&["resume", c, "--threads", "1"]);
        assert!(r.status.success(), "{}", stderr(&r));
        assert_eq!(
            final_hash(&r),
            truth,
            "kill {k} after {wait} s, resumed from {c}"
        );
        let resumed = drum::io::run_dir::resumed_out(&ckpt);
        assert_eq!(
            std::fs::read(resumed.join("summary.csv")).unwrap(),
            summary,
            "kill {k}"
        );
    }
}

/// SIGTERM: the run finishes its step, writes a checkpoint, says where and
/// exits 75; the checkpoint resumes bit for bit, and the resumed run keeps
/// the checkpoint cadence.
#[test]
fn sigterm_writes_a_checkpoint_and_the_resume_keeps_checkpointing() {
    let dir = Scratch::new("faults", "term");
    let cfg = write_config(&dir, &small());
    let cfg = cfg.to_str().unwrap();
    let reference = dir.join("reference");
    let truth = final_hash(&drum(&["run", cfg, "--out", reference.to_str().unwrap()]));
    let run = dir.join("run");
    let child = drum_bin()
        .args([
            "run",
            cfg,
            "--out",
            run.to_str().unwrap(),
            "--checkpoint-every",
            "10000steps",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the first checkpoint, then terminate.
    for _ in 0..600 {
        if newest_checkpoint(&run).is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let kill = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(75), "{err}");
    assert!(
        err.contains("interrupted by a signal") && err.contains("drum resume"),
        "{err}"
    );
    let ckpt = newest_checkpoint(&run).unwrap();
    assert!(
        ckpt.file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("stop_step_"),
        "{}",
        ckpt.display()
    );
    let r = drum(&["resume", ckpt.to_str().unwrap()]);
    assert_eq!(final_hash(&r), truth);
    let resumed = drum::io::run_dir::resumed_out(&ckpt);
    assert!(
        newest_checkpoint(&resumed).is_some(),
        "the resumed run wrote no checkpoint"
    );
}

/// A full disk (RLIMIT_FSIZE): the run fails with a message naming the
/// file, and its previous checkpoint survives and resumes.
#[test]
fn a_full_disk_fails_cleanly_and_keeps_the_last_checkpoint() {
    let dir = Scratch::new("faults", "disk");
    let cfg = write_config(&dir, &small());
    let run = dir.join("run");
    let script = format!(
        "trap '' XFSZ; ulimit -f 200; exec {} run {} --out {} --checkpoint-every 10000steps --threads 2",
        env!("CARGO_BIN_EXE_drum"),
        cfg.display(),
        run.display()
    );
    let out = Command::new("bash").args(["-c", &script]).output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("File too large") || err.contains("rror"),
        "{err}"
    );
    assert!(
        err.contains(run.to_str().unwrap()),
        "the message names no file: {err}"
    );
    assert!(err.contains("last good checkpoint"), "{err}");
    let ckpt = newest_checkpoint(&run).expect("a checkpoint survived");
    let v = drum(&["inspect", "--verify", ckpt.to_str().unwrap()]);
    assert!(v.status.success(), "{}", stderr(&v));
    let r = drum(&["resume", ckpt.to_str().unwrap(), "--rotations", "0.01"]);
    assert!(r.status.success(), "{}", stderr(&r));
}

/// `--force` removes only drum's own files; a directory holding anything
/// else is refused, naming it, and left as it was.
#[test]
fn force_never_deletes_a_file_drum_did_not_write() {
    let dir = Scratch::new("faults", "force");
    let mut c = small();
    c.run.rotations = 0.05;
    let cfg = write_config(&dir, &c);
    let cfg = cfg.to_str().unwrap();
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    assert!(drum(&["run", cfg, "--out", o]).status.success());
    // drum's own files are replaced.
    let again = drum(&["run", cfg, "--out", o, "--force"]);
    assert!(again.status.success(), "{}", stderr(&again));
    // A user's file is never deleted.
    std::fs::write(out.join("thesis.txt"), "precious").unwrap();
    let refused = drum(&["run", cfg, "--out", o, "--force"]);
    let err = stderr(&refused);
    assert_ne!(refused.status.code(), Some(0));
    assert!(
        err.contains("thesis.txt") && err.contains("did not write"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("thesis.txt")).unwrap(),
        "precious"
    );
    assert!(
        out.join("summary.csv").exists(),
        "drum's files were removed before refusing"
    );
}

/// A resume never writes into the run it comes from, with or without --force.
#[test]
fn resume_into_its_own_run_is_refused() {
    let dir = Scratch::new("faults", "own");
    let cfg = write_config(&dir, &small());
    let run = dir.join("run");
    let r = run.to_str().unwrap();
    let out = drum(&[
        "run",
        cfg.to_str().unwrap(),
        "--out",
        r,
        "--checkpoint-every",
        "20000steps",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let ckpt = newest_checkpoint(&run).unwrap();
    let before = std::fs::read(run.join("summary.csv")).unwrap();
    for extra in [&[][..], &["--force"][..]] {
        let mut args = vec!["resume", ckpt.to_str().unwrap(), "--out", r];
        args.extend_from_slice(extra);
        let o = drum(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains("holds the run the checkpoint"), "{err}");
    }
    assert!(ckpt.exists());
    assert_eq!(std::fs::read(run.join("summary.csv")).unwrap(), before);
}

/// A wall-clock deadline stops the run with a checkpoint that resumes to the
/// uninterrupted run's hash.
#[test]
fn a_deadline_stops_with_a_checkpoint_that_resumes_bitwise() {
    let truth = on_threads(2, || {
        Run::prepare(Plan::pour(small()))
            .unwrap()
            .execute(&mut [])
            .unwrap()
    });
    let plan = Plan {
        deadline: Some(std::time::Instant::now()),
        ..Plan::pour(small())
    };
    let mut rec = Recorder::default();
    let out = on_threads(2, || {
        Run::prepare(plan)
            .unwrap()
            .execute(&mut [&mut rec])
            .unwrap()
    });
    assert_eq!(out.stopped, drum::simulation::StopReason::Deadline);
    let ck = rec.checkpoints.pop().expect("a checkpoint at the deadline");
    assert_eq!(ck.step, out.step);
    let resumed = resume_on(1, ck);
    assert_eq!(resumed.final_hash, truth.final_hash);
}

/// Runs `small()` in `dir/run` with a checkpoint every 20000 steps: its final
/// hash and its newest checkpoint (for the resume-with-a-change tests).
fn small_run_and_its_newest_checkpoint(dir: &Path) -> (String, PathBuf) {
    let cfg = write_config(dir, &small());
    let run = dir.join("run");
    let o = drum(&[
        "run",
        cfg.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--checkpoint-every",
        "20000steps",
    ]);
    (final_hash(&o), newest_checkpoint(&run).unwrap())
}

/// `resume --guard`: the checkpoint's own guard is no change (bitwise),
/// another is recorded in the log and config.toml, and an unknown name is
/// refused in one line naming the option, the value and the allowed names.
#[test]
fn resume_with_another_guard_is_recorded_and_a_bad_name_refused() {
    let dir = Scratch::new("faults", "guard");
    let (truth, ckpt) = small_run_and_its_newest_checkpoint(&dir);
    let c = ckpt.to_str().unwrap();
    let resume = |guard: &str, out: &str| {
        drum(&[
            "resume",
            c,
            "--guard",
            guard,
            "--out",
            dir.join(out).to_str().unwrap(),
        ])
    };
    let same = resume("uniform", "same");
    assert_eq!(final_hash(&same), truth, "{}", stderr(&same));
    let other = resume("dashpots_first", "other");
    assert!(other.status.success(), "{}", stderr(&other));
    let log = std::fs::read_to_string(dir.join("other").join("log.txt")).unwrap();
    assert!(
        log.contains("stability guard changed on resume: time.guard uniform -> dashpots_first"),
        "{log}"
    );
    let recorded = drum::config::load_file(&dir.join("other").join("config.toml")).unwrap();
    assert_eq!(
        recorded.time.guard,
        drum::config::schema::GuardMode::DashpotsFirst
    );
    let bad = resume("softest", "bad");
    assert_eq!(bad.status.code(), Some(2));
    let err = stderr(&bad);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("`--guard`")
            && err.contains("\"softest\"")
            && err.contains("\"dashpots_first\""),
        "{err}"
    );
    assert!(!dir.join("bad").exists());
}

/// `resume --dt`: the checkpoint's own dt is no change (bitwise), another dt
/// is recorded in the log and config.toml and keeps time continuous.
#[test]
fn resume_at_another_time_step_is_recorded_and_the_same_one_is_no_change() {
    let dir = Scratch::new("faults", "dt");
    let (truth, ckpt) = small_run_and_its_newest_checkpoint(&dir);
    let c = ckpt.to_str().unwrap();
    let dt = drum::config::resolve(&small()).unwrap().dt;
    let same = dir.join("same");
    let r = drum(&[
        "resume",
        c,
        "--dt",
        &format!("{dt:?}"),
        "--out",
        same.to_str().unwrap(),
    ]);
    assert_eq!(final_hash(&r), truth, "{}", stderr(&r));
    let half = dir.join("half");
    let r = drum(&[
        "resume",
        c,
        "--dt",
        &format!("{:?}", dt / 2.0),
        "--out",
        half.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", stderr(&r));
    let log = std::fs::read_to_string(half.join("log.txt")).unwrap();
    assert!(log.contains("time step changed on resume"), "{log}");
    let recorded = drum::config::load_file(&half.join("config.toml")).unwrap();
    assert_eq!(recorded.time.dt, Some(dt / 2.0));
    let rows: Vec<drum::scenario::run::RotationRow> =
        drum::io::summary::read_csv(&half.join("summary.csv")).unwrap();
    let last = rows.last().unwrap();
    assert!(
        (last.rotation - 1.2).abs() < 1e-4,
        "rotation {}",
        last.rotation
    );
}

/// `time.wet_dt` and `time.wet_guard`: a run that changes dt and guard at the
/// wetting is bit for bit the study's branch of it (the plain run's pre-wetting
/// checkpoint resumed with `--dt` and `--guard`), its dry part is the plain
/// run's, and a resume of its own pre-wetting checkpoint makes the change too;
/// for the guard the `paper` presets used until 2026-12-22 and the dashpot
/// sweep they use since (which also switches the damping treatment).
#[test]
fn a_wet_phase_at_another_dt_is_the_resumed_branch_bit_for_bit() {
    use drum::config::schema::GuardMode;
    for wet_guard in [GuardMode::DashpotsFirst, GuardMode::DashpotSweep] {
        a_wet_phase_is_the_resumed_branch(wet_guard);
    }
}

fn a_wet_phase_is_the_resumed_branch(wet_guard: drum::config::schema::GuardMode) {
    use drum::config::schema::GuardMode;
    use drum::simulation::Stop;
    let mut plain = small();
    plain.run.rotations = 1.5;
    plain.wetting.as_mut().unwrap().after_rotations = 1.0;
    let dt = drum::config::resolve(&plain).unwrap().dt;
    let mut phased = plain.clone();
    phased.time.wet_dt = Some(dt / 2.0);
    phased.time.wet_guard = Some(wet_guard);
    let every_rotation = Some(CheckpointEvery::Rotations(1));
    let run = |plan: Plan, rec: &mut Recorder| {
        on_threads(2, || {
            Run::prepare(plan).unwrap().execute(&mut [rec]).unwrap()
        })
    };

    let mut phased_rec = Recorder::default();
    let phased_run = Plan {
        checkpoint_every: every_rotation,
        ..Plan::pour(phased)
    };
    let phased_out = run(phased_run, &mut phased_rec);
    let mut plain_rec = Recorder::default();
    let dry_part = Plan {
        checkpoint_every: every_rotation,
        stop: Stop::AtRotation(1.0),
        ..Plan::pour(plain.clone())
    };
    run(dry_part, &mut plain_rec);
    let wetting_ckpt = |rec: &Recorder| {
        rec.checkpoints
            .iter()
            .find(|c| c.snapshot.wetting.is_none() && (c.rotation - 1.0).abs() < 1e-3)
            .cloned()
            .unwrap_or_else(|| {
                let seen: Vec<_> = rec
                    .checkpoints
                    .iter()
                    .map(|c| (c.rotation, c.snapshot.wetting.is_some()))
                    .collect();
                panic!("no checkpoint at rotation 1 before the wetting: {seen:?}")
            })
    };
    let (ours, theirs) = (wetting_ckpt(&phased_rec), wetting_ckpt(&plain_rec));
    assert_eq!(
        ours.state_blake3, theirs.state_blake3,
        "the dry part differs"
    );

    let branch = Plan {
        new_dt: Some(dt / 2.0),
        new_guard: Some(wet_guard),
        ..Plan::resume(theirs)
    };
    let branch_out = run(branch, &mut Recorder::default());
    assert_eq!(phased_out.final_hash, branch_out.final_hash);
    let own_resume = run(Plan::resume(ours.clone()), &mut Recorder::default());
    assert_eq!(phased_out.final_hash, own_resume.final_hash);

    let plain_out = run(Plan::pour(plain), &mut Recorder::default());
    assert_ne!(
        phased_out.final_hash, plain_out.final_hash,
        "the wet phase changed nothing"
    );
    // A resume's --dt and --guard hold for the rest of the run and replace the
    // wet keys: the checkpoint's own dt and guard give the plain run, and the
    // log says which keys they replaced.
    let mut replaced_rec = Recorder::default();
    let replaced = Plan {
        new_dt: Some(dt),
        new_guard: Some(GuardMode::Uniform),
        ..Plan::resume(ours)
    };
    assert_eq!(
        run(replaced, &mut replaced_rec).final_hash,
        plain_out.final_hash
    );
    assert_logged(&replaced_rec, |m| {
        m.contains("replace the checkpoint's time.wet_dt and time.wet_guard")
    });
    assert_logged(&phased_rec, |m| m.starts_with("wet phase"));
    // Time is continuous: the run ends at rotation 1.5, and its last half
    // rotation took as many steps of dt/2 as a whole rotation of dt (the
    // step counter was doubled at the change).
    assert!(
        (phased_out.rotation - 1.5).abs() < 1e-3,
        "{}",
        phased_out.rotation
    );
    let at_wetting = phased_rec
        .rows
        .iter()
        .find(|row| (row.rotation - 1.0).abs() < 1e-3)
        .unwrap()
        .step;
    let spr = drum::config::resolve(&small()).unwrap().steps_per_rotation;
    let wet_half = phased_out.step as f64 - 2.0 * at_wetting as f64;
    assert!(
        (wet_half - spr).abs() <= 1.0,
        "{wet_half} steps of dt/2 for half a rotation, spr {spr}"
    );
}

/// `time.wet_dt` outside (0, time.dt], or a wet phase without `[wetting]`,
/// is refused naming the key.
#[test]
fn a_wet_dt_out_of_range_or_without_wetting_is_refused() {
    let mut c = small();
    let dt = drum::config::resolve(&c).unwrap().dt;
    c.time.wet_dt = Some(2.0 * dt);
    let e = drum::config::resolve(&c).unwrap_err();
    assert_eq!(e.key, "time.wet_dt", "{e}");
    assert!(e.to_string().contains("allowed range"), "{e}");
    c.time.wet_dt = Some(0.0);
    assert_eq!(drum::config::resolve(&c).unwrap_err().key, "time.wet_dt");
    c.time.wet_dt = Some(dt / 4.0);
    c.wetting = None;
    let e = drum::config::resolve(&c).unwrap_err();
    assert!(
        e.key == "time.wet_dt" && e.to_string().contains("[wetting]"),
        "{e}"
    );
}

/// The cost estimate counts the rotations after the wetting at `time.wet_dt`.
#[test]
fn the_cost_of_a_wet_phase_counts_its_finer_steps() {
    let mut c = small();
    c.run.rotations = 1.5;
    c.wetting.as_mut().unwrap().after_rotations = 1.0;
    let plain = drum::config::resolve(&c).unwrap();
    c.time.wet_dt = Some(plain.dt / 4.0);
    let phased = drum::config::resolve(&c).unwrap();
    let spr = plain.steps_per_rotation;
    let cost = drum::simulation::Cost::of(&phased, None, 1.5);
    assert!(
        (cost.rotation_steps - (spr + 0.5 * 4.0 * spr)).abs() < 1e-6 * spr,
        "{cost:?}"
    );
    assert_eq!(cost.wet_steps_per_rotation, Some(4.0 * spr));
    // A start past the wetting rotation counts only wet rotations.
    let late = drum::simulation::Cost::of(&phased, Some(1.2), 1.5);
    assert!(
        (late.rotation_steps - 0.3 * 4.0 * spr).abs() < 1e-6 * spr,
        "{late:?}"
    );
    assert_eq!(
        drum::simulation::Cost::of(&plain, None, 1.5).wet_steps_per_rotation,
        None
    );
}

/// A wet phase that starts between whole rotations adds no summary row at
/// the change, its trajectory's drum turns at the same rate before and after
/// the change of dt, and a run that ends where the wetting is due ends dry.
#[test]
fn a_wet_phase_between_rotations_keeps_the_rows_and_the_drum_angle() {
    let dir = Scratch::new("faults", "wet_phase_frames");
    let mut c = small();
    c.run.rotations = 1.0;
    c.run.frames_per_rotation = 8;
    let dt = drum::config::resolve(&c).unwrap().dt;
    c.time.wet_dt = Some(dt / 2.0);
    let out = dir.join("run");
    let rec = on_threads(2, || {
        let run = Run::prepare(Plan::pour(c.clone())).unwrap();
        let mut writer = RunDirWriter::create(&out, false, &run.config, &run.params).unwrap();
        let mut rec = Recorder::default();
        run.execute(&mut [&mut writer, &mut rec]).unwrap();
        rec
    });
    assert!(rec.wetted.is_some());
    let rotations: Vec<f64> = rec.rows.iter().map(|r| r.rotation).collect();
    assert!(
        rotations.len() == 1 && (rotations[0] - 1.0).abs() < 1e-3,
        "rows at {rotations:?}: one at the end only"
    );
    let file = hdf5_metno::File::open(out.join("trajectory.h5")).unwrap();
    let angle: Vec<f64> = file
        .dataset("drum/angle/value")
        .unwrap()
        .read_raw()
        .unwrap();
    assert!(angle.len() >= 7, "{} frames", angle.len());
    let per_frame = 2.0 * std::f64::consts::PI / 8.0;
    for w in angle.windows(2) {
        // Frame steps are whole steps: within a few steps of a turn.
        assert!(((w[1] - w[0]) - per_frame).abs() < 1e-3, "angles {angle:?}");
    }

    let mut rec = Recorder::default();
    let to_wetting = Plan {
        stop: drum::simulation::Stop::AtRotation(0.5),
        ..Plan::pour(small())
    };
    on_threads(2, || {
        Run::prepare(to_wetting)
            .unwrap()
            .execute(&mut [&mut rec])
            .unwrap()
    });
    assert!(
        rec.wetted.is_none(),
        "a run that ends at the wetting rotation stays dry"
    );
    assert_logged(&rec, |m| m.contains("it stays dry"));
}

/// Asserts that some message `rec` received satisfies `what`; shows them all
/// when none does.
#[track_caller]
fn assert_logged(rec: &Recorder, what: impl Fn(&str) -> bool) {
    assert!(rec.messages.iter().any(|m| what(m)), "{:?}", rec.messages);
}
