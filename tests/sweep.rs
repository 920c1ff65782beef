//! `drum sweep`: a study is planned and refused before anything runs; a local
//! pool killed at any moment finishes when run again, and every point's result
//! is bitwise that of running the point alone; status and collect list every
//! point, done or not.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{drum, Scratch};

/// Two points (two seeds) of a 200-particle wet drum (shared with tests/slurm/sweep.sh).
const TINY: &str = include_str!("sweeps/tiny.toml");

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

fn text(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn done_hash(point_dir: &Path) -> String {
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(point_dir.join("done.json")).unwrap())
            .unwrap();
    j["state_blake3"].as_str().unwrap().to_string()
}

fn final_hash(out: &std::process::Output) -> String {
    let t = String::from_utf8_lossy(&out.stdout).to_string();
    t.lines()
        .rev()
        .find_map(|l| l.strip_prefix("state_blake3="))
        .unwrap_or_else(|| panic!("no final hash: {t}"))
        .to_string()
}

#[test]
fn plan_refuses_bad_points_naming_point_key_value_and_range() {
    let dir = Scratch::new("sweep", "plan");
    let bad = TINY.replace("values = [0.6]", "values = [0.6, -0.2]");
    let f = write(&dir, "bad.toml", &bad);
    let o = drum(&["sweep", "plan", &f]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("point 2 (contact.friction = -0.2, seed 1)"),
        "{t}"
    );
    assert!(
        t.contains("`contact.friction`") && t.contains("-0.2"),
        "{t}"
    );
    assert!(!t.contains("panicked"), "{t}");
    let typo = TINY.replace("key = \"contact.friction\"", "key = \"contact.frictoin\"");
    let f = write(&dir, "typo.toml", &typo);
    let t = text(&drum(&["sweep", "plan", &f]));
    assert!(t.contains("point 0") && t.contains("frictoin"), "{t}");
    let unknown = format!("{TINY}\nbogus = 1\n");
    let f = write(&dir, "unknown.toml", &unknown);
    let t = text(&drum(&["sweep", "plan", &f]));
    assert!(t.contains("bogus"), "{t}");

    let f = write(&dir, "good.toml", TINY);
    let o = drum(&[
        "sweep",
        "plan",
        &f,
        "--out",
        dir.join("root").to_str().unwrap(),
    ]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("0000-friction0.6-seed1") && t.contains("0001-friction0.6-seed2"),
        "{t}"
    );
    assert!(t.contains("particle-steps") && t.contains("total:"), "{t}");
    assert!(
        !dir.join("root").exists(),
        "plan wrote the study's directory"
    );
}

/// Kill the pool with SIGKILL mid-run (its points get SIGTERM through
/// PR_SET_PDEATHSIG and checkpoint), then SIGTERM a second pool; a third run
/// finishes. Each point's final hash equals a plain `drum run point.toml`, and
/// collect lists both points.
#[test]
fn an_interrupted_sweep_finishes_bitwise_when_run_again() {
    let dir = Scratch::new("sweep", "pool");
    let f = write(&dir, "tiny.toml", TINY);
    let root = dir.join("root");
    let root_s = root.to_str().unwrap();
    let exe = env!("CARGO_BIN_EXE_drum");
    let pool = |kill_after: Option<(f64, i32)>| -> Option<i32> {
        let mut child = Command::new(exe)
            .args(["sweep", "run", &f, "--out", root_s, "--jobs", "2"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        if let Some((after, sig)) = kill_after {
            std::thread::sleep(Duration::from_secs_f64(after));
            // SAFETY: signalling our own child.
            unsafe { libc::kill(child.id() as i32, sig) };
        }
        child.wait().unwrap().code()
    };
    // Wait for the points' processes to release their locks.
    let wait_unlocked = || {
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(60) {
            let o = drum(&["sweep", "status", &f, "--out", root_s]);
            if !String::from_utf8_lossy(&o.stdout).contains(" running ") {
                return;
            }
            std::thread::sleep(Duration::from_millis(200));
        }
        panic!("points still running after 60 s");
    };
    assert_eq!(pool(Some((1.5, libc::SIGKILL))), None, "killed by a signal");
    wait_unlocked();
    let status = text(&drum(&["sweep", "status", &f, "--out", root_s]));
    assert!(
        status.contains("stopped") || status.contains("done"),
        "{status}"
    );
    let second = pool(Some((1.5, libc::SIGTERM)));
    assert!(
        second == Some(75) || second == Some(0),
        "second pool: {second:?}"
    );
    wait_unlocked();
    assert_eq!(pool(None), Some(0));
    let status = text(&drum(&["sweep", "status", &f, "--out", root_s]));
    assert!(status.contains("2 points: 2 done"), "{status}");

    for (id, seed) in [("0000-friction0.6-seed1", 1), ("0001-friction0.6-seed2", 2)] {
        let point_dir = root.join(id);
        let attempts = std::fs::read_dir(&point_dir)
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .starts_with("run-")
            })
            .count();
        assert!(
            attempts >= 2,
            "{id}: {attempts} attempts, the kills did not interrupt it"
        );
        let alone = dir.join(format!("alone-{seed}"));
        let o = drum(&[
            "run",
            point_dir.join("point.toml").to_str().unwrap(),
            "--out",
            alone.to_str().unwrap(),
            "--threads",
            "1",
        ]);
        assert!(o.status.success(), "{}", text(&o));
        assert_eq!(done_hash(&point_dir), final_hash(&o), "{id}");
        let done: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(point_dir.join("done.json")).unwrap())
                .unwrap();
        let attempt = point_dir.join(done["attempt"].as_str().unwrap());
        assert_eq!(
            std::fs::read_to_string(attempt.join("summary.csv")).unwrap(),
            std::fs::read_to_string(alone.join("summary.csv")).unwrap(),
            "{id}: summary.csv"
        );
    }

    let o = drum(&["sweep", "collect", &f, "--out", root_s]);
    assert!(o.status.success(), "{}", text(&o));
    let csv = std::fs::read_to_string(root.join("sweep.csv")).unwrap();
    assert_eq!(
        csv.lines().filter(|l| l.contains(",done,")).count(),
        2,
        "{csv}"
    );
    for name in [
        "sweep_summary.csv",
        "growth.png",
        "growth.svg",
        "accretion_erosion.svg",
        "rates.png",
    ] {
        assert!(root.join(name).exists(), "{name}");
    }
}

/// Points not done are listed by status and collect, never dropped.
#[test]
fn collect_lists_points_not_done() {
    let dir = Scratch::new("sweep", "missing");
    let two = TINY.replace("values = [0.6]", "values = [0.6, 0.3]");
    let f = write(&dir, "two.toml", &two);
    let root = dir.join("root");
    let root_s = root.to_str().unwrap();
    let o = drum(&["sweep", "point", &f, "--out", root_s, "--index", "0"]);
    assert!(o.status.success(), "{}", text(&o));
    let o = drum(&["sweep", "point", &f, "--out", root_s, "--index", "0"]);
    assert!(
        text(&o).contains("done"),
        "a done point runs again: {}",
        text(&o)
    );
    let status = text(&drum(&["sweep", "status", &f, "--out", root_s]));
    assert!(
        status.contains("4 points: 1 done, 3 not started"),
        "{status}"
    );
    let o = drum(&["sweep", "collect", &f, "--out", root_s]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("3 points without results"), "{t}");
    let missing = std::fs::read_to_string(root.join("missing.txt")).unwrap();
    for id in [
        "0001-friction0.6-seed2",
        "0002-friction0.3-seed1",
        "0003-friction0.3-seed2",
    ] {
        assert!(missing.contains(id), "{missing}");
    }
    let csv = std::fs::read_to_string(root.join("sweep.csv")).unwrap();
    assert_eq!(
        csv.lines().filter(|l| l.contains(",not started,")).count(),
        3,
        "{csv}"
    );
    let o = drum(&["sweep", "point", &f, "--out", root_s, "--index", "9"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("`--index`: value 9 is out of the allowed range [0, 3]"));
}
