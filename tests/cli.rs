//! The command line: bad input gives a clear error naming key, value and
//! allowed range, a non-zero exit and no panic; run directories are protected.

use std::path::PathBuf;
use std::process::Output;

mod common;
use common::drum;

fn scratch(name: &str) -> PathBuf {
    common::scratch("cli", name)
}

/// The quick preset with one line replaced.
fn config_with(dir: &std::path::Path, from: &str, to: &str) -> PathBuf {
    let text = drum::config::PRESETS
        .iter()
        .find(|(n, _)| *n == "quick")
        .unwrap()
        .1;
    assert!(text.contains(from), "preset has {from:?}");
    let path = dir.join("bad.toml");
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    path
}

fn assert_clean_error(out: &Output, code: i32, needles: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "stderr: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr lacks {n:?}: {err}");
    }
    assert!(
        !err.contains("panicked") && !err.contains("backtrace"),
        "{err}"
    );
}

#[test]
fn out_of_range_values_name_key_value_and_range() {
    let dir = scratch("range");
    let cases = [
        (
            "count = 1000",
            "count = 1",
            vec!["particles.count", "value 1 ", "[2, 10000000]"],
        ),
        (
            "size_ratio = 3.0",
            "size_ratio = 40.0",
            vec!["particles.size_ratio", "value 40.0 ", "[1, 20]"],
        ),
        (
            "froude = 0.5",
            "froude = -1.0",
            vec!["drum.froude", "value -1.0 ", "[0.0001, 10]"],
        ),
        (
            "restitution = 0.1",
            "restitution = 1.5",
            vec!["contact.restitution", "value 1.5 ", "(0, 1]"],
        ),
        (
            "friction = 0.5",
            "friction = -0.2",
            vec!["contact.friction", "value -0.2 ", "[0, 10]"],
        ),
        (
            "rotations = 3.0",
            "rotations = 0.0",
            vec!["run.rotations", "value 0.0 ", "(0, 1000000]"],
        ),
        // Denormal values no run can honour (a rotation period of 1e162 s,
        // NaN forces) are outside the ranges.
        (
            "froude = 0.5",
            "froude = 5e-324",
            vec!["drum.froude", "value 5e-324 ", "[0.0001, 10]"],
        ),
        (
            "density = 3500.0",
            "density = 5e-324",
            vec!["particles.density", "value 5e-324 ", "[1, 100000]"],
        ),
        // Metres typed into the micrometre key.
        (
            "d_min_um = 1000.0",
            "d_min_um = 1e-3",
            vec!["particles.d_min_um", "value 0.001 ", "[0.1, 100000]"],
        ),
    ];
    for (from, to, needles) in cases {
        let path = config_with(&dir, from, to);
        let out = drum(&["config", path.to_str().unwrap()]);
        assert_clean_error(&out, 2, &needles);
    }
}

#[test]
fn unknown_and_missing_keys_are_refused() {
    let dir = scratch("keys");
    let path = config_with(&dir, "friction = 0.5", "friction = 0.5\nfriktion = 0.4");
    assert_clean_error(
        &drum(&["config", path.to_str().unwrap()]),
        2,
        &["friktion", "unknown field"],
    );
    let path = config_with(&dir, "restitution = 0.1", "");
    assert_clean_error(
        &drum(&["config", path.to_str().unwrap()]),
        2,
        &["contact.restitution", "required"],
    );
    assert_clean_error(
        &drum(&["config", "/nonexistent/x.toml"]),
        2,
        &["cannot read", "/nonexistent/x.toml"],
    );
    assert_clean_error(
        &drum(&["run", "--preset", "nope"]),
        2,
        &["--preset", "nope", "paper"],
    );
}

#[test]
fn a_time_step_the_integrator_cannot_hold_is_refused() {
    let dir = scratch("dt");
    let path = config_with(&dir, "dt_per_collision_time = 0.05", "dt = 1e-4");
    assert_clean_error(
        &drum(&["config", path.to_str().unwrap()]),
        2,
        &["time.dt", "limit 2"],
    );
}

#[test]
fn an_existing_run_directory_is_not_overwritten_without_force() {
    let dir = scratch("force");
    let out_dir = dir.join("run");
    std::fs::create_dir_all(&out_dir).unwrap();
    std::fs::write(out_dir.join("summary.csv"), "precious").unwrap();
    let out = drum(&[
        "run",
        "--preset",
        "quick",
        "--out",
        out_dir.to_str().unwrap(),
        "--rotations",
        "0.01",
    ]);
    assert_clean_error(&out, 1, &["already exists", "--force"]);
    assert_eq!(
        std::fs::read_to_string(out_dir.join("summary.csv")).unwrap(),
        "precious"
    );
}

#[test]
fn config_prints_every_derived_value() {
    let out = drum(&["config", "--preset", "paper"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for key in [
        "[derived.drum]",
        "omega",
        "steps_per_rotation",
        "collision_time_min",
        "damping_guard",
        "d_mean",
    ] {
        assert!(text.contains(key), "missing {key}");
    }
}

#[test]
fn bad_checkpoint_cadence_and_missing_checkpoint_are_refused() {
    let dir = scratch("cadence");
    let out = dir.join("run");
    for bad in ["0rot", "3", "2days", "1.5rot"] {
        let o = drum(&[
            "run",
            "--preset",
            "quick",
            "--out",
            out.to_str().unwrap(),
            "--checkpoint-every",
            bad,
        ]);
        assert_clean_error(&o, 2, &["--checkpoint-every", bad, "<N>rot or <N>steps"]);
        assert!(!out.exists(), "a refused run created {}", out.display());
    }
    assert_clean_error(
        &drum(&["resume", "/nonexistent/rot_0001.h5"]),
        1,
        &["/nonexistent/rot_0001.h5", "no such checkpoint file"],
    );
}

/// `--set` overrides are applied and recorded; a run estimated at over 24 h
/// needs `--yes` and creates nothing without it; few steps per collision are
/// pointed out; an unknown flag gets no inapplicable clap tip; a too-large
/// `wetting.free_wet` names that key.
#[test]
fn set_cost_estimate_and_messages() {
    let dir = scratch("set");
    let out = dir.join("run");
    let o = drum(&[
        "run",
        "--preset",
        "quick",
        "--set",
        "particles.count=300",
        "--set",
        "run.rotations=0.05",
        "--set",
        "wetting.seed_granule=20",
        "--set",
        "wetting.free_wet=30",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let recorded = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(recorded.contains("count = 300") && recorded.contains("rotations = 0.05"));
    let log = std::fs::read_to_string(out.join("log.txt")).unwrap();
    assert!(
        log.contains("cost: ") && log.contains("particle-steps"),
        "{log}"
    );

    let long = dir.join("long");
    let o = drum(&[
        "run",
        "--preset",
        "quick",
        "--set",
        "particles.d_min_um=0.1",
        "--out",
        long.to_str().unwrap(),
    ]);
    assert_clean_error(&o, 2, &["cost: ", "--yes"]);
    assert!(!long.exists(), "a refused run created its directory");

    let text = String::from_utf8_lossy(&drum(&["config", "--preset", "paper"]).stdout).to_string();
    assert!(
        text.contains("# cost: ") && text.contains("fewer than 10 steps"),
        "{text}"
    );

    let o = drum(&["run", "--np", "3"]);
    assert_clean_error(&o, 2, &["unknown option `--np`"]);
    assert!(!String::from_utf8_lossy(&o.stderr).contains("-- --np"));

    let o = drum(&[
        "config",
        "--preset",
        "quick",
        "--set",
        "wetting.free_wet=2000",
    ]);
    assert_clean_error(&o, 2, &["`wetting.free_wet`", "value 2000 ", "[0, 900]"]);
}

/// `drum config` prints shortest round-trip numbers (no 30-digit decimals),
/// labels each pair and wall table with its classes, still parses as TOML,
/// and a reader that closes the pipe early (`drum config | head`) gets no panic.
#[test]
fn config_is_readable_and_survives_a_closed_pipe() {
    let o = drum(&["config", "--preset", "paper"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(text.contains("m_eff = 9.162978572970227e-13\n"), "{text}");
    assert!(text.contains("gamma_n = 5e-5\n"), "{text}");
    assert!(text.contains("# pair class 0 (10 um) - class 2 (50 um)\n[[derived.pairs]]"));
    assert!(text.contains("# wall - class 1 (30 um)\n[[derived.walls]]"));
    assert!(
        !text.lines().any(|l| l.contains("0.0000000")),
        "a positional float of many zeros is left"
    );
    let parsed: toml::Value = toml::from_str(&text).expect("drum config prints valid TOML");
    let drum_table = &parsed["derived"]["drum"];
    assert_eq!(drum_table["sides"].as_integer(), Some(48));

    // The read end is closed before drum writes, so its first write fails.
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_drum"))
        .args(["config", "--preset", "paper"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_ne!(out.status.code(), Some(101), "exit status of a Rust panic");
}
