//! Checkpoints and `drum resume` through the command line: resuming from
//! rotation 1 and running to rotation 2 gives byte-identical summary, events
//! and checkpoint files; `inspect --verify` catches corruption; damaged files
//! give clear errors, never a panic.

use std::path::{Path, PathBuf};
use std::process::Output;

mod common;
use common::drum;

fn scratch(name: &str) -> PathBuf {
    common::scratch("ckpt", name)
}

/// A small wet drum: the quick preset with 400 particles, wetted at 0.5 rotations.
fn small_config(dir: &Path) -> PathBuf {
    let mut c = drum::config::preset("quick").unwrap();
    c.name = "ckpt-test".into();
    c.particles.count = 400;
    c.run.rotations = 2.0;
    let w = c.wetting.as_mut().unwrap();
    w.after_rotations = 0.5;
    w.seed_granule = 30;
    w.free_wet = 60;
    let path = dir.join("small.toml");
    std::fs::write(&path, toml::to_string(&c).unwrap()).unwrap();
    path
}

fn ok(out: &Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "stderr: {err}");
    String::from_utf8_lossy(&out.stdout).to_string()
}

fn final_hash(stdout: &str) -> String {
    stdout
        .lines()
        .find_map(|l| l.strip_prefix("state_blake3="))
        .expect("final hash printed")
        .to_string()
}

fn clean_error(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr: {err}");
    assert!(err.contains(needle), "stderr lacks {needle:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn resume_is_bitwise_the_uninterrupted_run_and_corruption_is_caught() {
    let dir = scratch("resume");
    let config = small_config(&dir);
    let run = dir.join("run");
    let full = ok(&drum(&[
        "run",
        config.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--checkpoint-every",
        "1rot",
        "--threads",
        "2",
    ]));
    let ckpt1 = run.join("checkpoints/rot_0001.h5");
    let ckpt2 = run.join("checkpoints/rot_0002.h5");
    assert!(ckpt1.exists() && ckpt2.exists());

    // Resume from rotation 1 on one thread, to rotation 2.
    let resumed = ok(&drum(&[
        "resume",
        ckpt1.to_str().unwrap(),
        "--until-rotation",
        "2",
        "--checkpoint-every",
        "1rot",
        "--threads",
        "1",
    ]));
    let out = run.join("resumed-from-rot_0001");
    assert_eq!(final_hash(&full), final_hash(&resumed));
    for file in ["summary.csv", "events.csv", "checkpoints/rot_0002.h5"] {
        let a = std::fs::read(run.join(file)).unwrap();
        let b = std::fs::read(out.join(file)).unwrap();
        assert!(
            a == b,
            "{file} differs between the uninterrupted and the resumed run"
        );
    }
    let events = std::fs::read_to_string(out.join("events.csv")).unwrap();
    assert!(
        events.lines().count() > 10,
        "too few events for a meaningful comparison"
    );

    // A second resume into the same directory is refused without --force.
    clean_error(
        &drum(&["resume", ckpt1.to_str().unwrap(), "--until-rotation", "2"]),
        "--force",
    );

    // inspect --verify passes on a good file ...
    let text = ok(&drum(&["inspect", "--verify", ckpt2.to_str().unwrap()]));
    assert!(text.contains("verified") && text.contains(&final_hash(&full)));

    // ... and fails on a flipped byte in the particle data (a velocity), ...
    let bytes = std::fs::read(&ckpt2).unwrap();
    let damaged = dir.join("damaged.h5");
    let mut flipped = bytes.clone();
    let at = bytes.len() / 3;
    flipped[at] ^= 0x40;
    std::fs::write(&damaged, &flipped).unwrap();
    clean_error(
        &drum(&["inspect", "--verify", damaged.to_str().unwrap()]),
        "do not match its seal",
    );
    // ... and, behind the seal, the state hash catches the same damage in a
    // file whose seal was rewritten after it (a tool that edited the data).
    let resealed = dir.join("resealed.h5");
    flipped[..drum::io::checkpoint::SEAL_LEN].fill(0);
    std::fs::write(&resealed, &flipped).unwrap();
    drum::io::checkpoint::seal(&resealed).unwrap();
    let out = drum(&["inspect", "--verify", resealed.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("state_blake3 mismatch") || err.contains("dataset"),
        "{err}"
    );

    // ... and a truncated file is a clear error.
    let truncated = dir.join("cut.h5");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    clean_error(
        &drum(&["inspect", truncated.to_str().unwrap()]),
        "truncated: ",
    );
    clean_error(
        &drum(&["resume", truncated.to_str().unwrap()]),
        "truncated: ",
    );
    // A missing file is named as missing, not as damaged.
    let missing = dir.join("missing.h5");
    clean_error(
        &drum(&["resume", missing.to_str().unwrap()]),
        "no such checkpoint file",
    );
    // Not an HDF5 file at all.
    let junk = dir.join("junk.h5");
    std::fs::write(&junk, b"not hdf5").unwrap();
    clean_error(
        &drum(&["inspect", junk.to_str().unwrap()]),
        "not a readable HDF5 file",
    );
}

#[test]
fn identical_states_give_identical_checkpoint_bytes() {
    let dir = scratch("bytes");
    let config = small_config(&dir);
    let a = dir.join("a");
    let b = dir.join("b");
    for (out, threads) in [(&a, "1"), (&b, "2")] {
        ok(&drum(&[
            "run",
            config.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--rotations",
            "0.3",
            "--checkpoint-every",
            "5000steps",
            "--threads",
            threads,
        ]));
    }
    let names: Vec<_> = std::fs::read_dir(a.join("checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(!names.is_empty());
    for n in names {
        let x = std::fs::read(a.join("checkpoints").join(&n)).unwrap();
        let y = std::fs::read(b.join("checkpoints").join(&n)).unwrap();
        assert!(x == y, "{n:?} differs between 1 and 2 threads");
    }
}
