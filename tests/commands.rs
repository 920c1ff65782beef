//! Smoke tests of what each command promises: `drum run` writes the files of
//! the README's output table, `drum analyze` its fits and plots, `drum bench`
//! its figures; `--seed` and `liquid.bridge_volume = "mean"` take effect.

mod common;
use common::Scratch;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// `common::drum` that must succeed.
fn drum(args: &[&str]) -> Output {
    let out = common::drum(args);
    assert!(
        out.status.success(),
        "drum {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// `drum bench ARGS` that must succeed, with the speed file in the scratch
/// directory `dir` rather than the user's cache.
fn bench_in(dir: &Path, args: &[&str]) -> Output {
    let o = Command::new(env!("CARGO_BIN_EXE_drum"))
        .arg("bench")
        .args(args)
        .env("XDG_CACHE_HOME", dir.join("cache"))
        .output()
        .expect("drum runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

/// The JSON document `drum bench --json` wrote.
fn json_of(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn small(dir: &Path, file: &str, edit: impl FnOnce(&mut drum::config::Config)) -> PathBuf {
    let mut c = drum::config::preset("quick").unwrap();
    c.name = "smoke".into();
    c.particles.count = 400;
    c.run.rotations = 2.6;
    let w = c.wetting.as_mut().unwrap();
    w.after_rotations = 0.5;
    w.seed_granule = 30;
    w.free_wet = 60;
    edit(&mut c);
    let path = dir.join(file);
    std::fs::write(&path, toml::to_string(&c).unwrap()).unwrap();
    path
}

fn final_hash(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .find_map(|l| l.strip_prefix("state_blake3=").map(str::to_string))
        .expect("a final hash")
}

#[test]
fn run_and_analyze_write_every_promised_file() {
    let dir = Scratch::new("cmd", "files");
    let cfg = small(&dir, "small.toml", |_| {});
    let out = dir.join("run");
    let o = drum(&[
        "run",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "2",
    ]);
    let hash = final_hash(&o);
    for f in [
        "config.toml",
        "resolved.toml",
        "log.txt",
        "summary.csv",
        "events.csv",
        "events.mcap",
        "trajectory.h5",
        "trajectory.xdmf",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let log = std::fs::read_to_string(out.join("log.txt")).unwrap();
    assert!(log.starts_with("drum "), "{log}");
    assert!(log.contains("settled after") && log.contains("wetted at rotation"));
    assert!(
        log.contains(&format!("state_blake3={hash}")),
        "the log lacks the final hash"
    );
    let resolved = std::fs::read_to_string(out.join("resolved.toml")).unwrap();
    for section in [
        "[derived]",
        "[stability]",
        "steps_per_rotation",
        "damping_guard_bound",
    ] {
        assert!(resolved.contains(section), "resolved.toml lacks {section}");
    }
    // config.toml re-runs to the same hash.
    let again = drum(&[
        "run",
        out.join("config.toml").to_str().unwrap(),
        "--out",
        dir.join("again").to_str().unwrap(),
    ]);
    assert_eq!(final_hash(&again), hash);
    drum(&["analyze", out.to_str().unwrap()]);
    for f in ["fit.json", "granule_size.png", "accretion_erosion.png"] {
        assert!(out.join(f).is_file(), "analyze wrote no {f}");
    }
    let fit: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    for key in ["growth_eq16", "erosion_eq17", "accretion_eq18", "model"] {
        assert!(fit.get(key).is_some(), "fit.json lacks {key}");
    }
    // The sampling scan: one row per interval of the ladder that fits in a
    // rotation, the raw count first; --resample is refused with per-event points.
    let o = drum(&["analyze", out.to_str().unwrap(), "--sampling-scan"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let scan = std::fs::read_to_string(out.join("sampling.csv")).unwrap();
    let rows: Vec<&str> = scan.lines().collect();
    assert!(rows[0].starts_with("samples_per_rotation,interval_steps,n_plus,n_minus"));
    assert!(rows[1].starts_with("0,1,"), "{}", rows[1]);
    assert_eq!(
        rows.len(),
        1 + drum::analysis::sampling::SCAN_SAMPLES_PER_ROTATION.len()
    );
    let o = common::drum(&[
        "analyze",
        out.to_str().unwrap(),
        "--resample",
        "100",
        "--points",
        "events",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resample"));
    let fit: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    let o = drum(&["analyze", out.to_str().unwrap(), "--resample", "100"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let resampled: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    assert!(resampled["data"]
        .as_str()
        .unwrap()
        .contains("sampled 100 times per rotation"));
    // A run counted with sampled membership cannot be resampled: the same
    // files with `run.granule_samples_per_rotation = 100` in config.toml.
    let sampled = dir.join("sampled");
    std::fs::create_dir(&sampled).unwrap();
    for f in ["summary.csv", "events.csv"] {
        std::fs::copy(out.join(f), sampled.join(f)).unwrap();
    }
    let mut c = drum::config::load_file(&out.join("config.toml")).unwrap();
    c.run.granule_samples_per_rotation = 100;
    std::fs::write(sampled.join("config.toml"), toml::to_string(&c).unwrap()).unwrap();
    let o = common::drum(&["analyze", sampled.to_str().unwrap(), "--sampling-scan"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("granule_samples_per_rotation = 100"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_ne!(fit["data"], resampled["data"]);

    // drum render: the last frame by default, the nearest frame to a rotation,
    // every frame and a GIF with --all; a PNG with the drum, a missing
    // trajectory named.
    let o = drum(&["render", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let frames = std::fs::read_dir(out.join("render")).unwrap().count();
    assert_eq!(
        frames, 1,
        "render without options draws the last frame only"
    );
    let o = drum(&["render", out.to_str().unwrap(), "--rotation", "1.0"]);
    let printed = String::from_utf8_lossy(&o.stdout).to_string();
    // Frames fall every 1/frames_per_rotation rotation from spin-up: rotation 1.0
    // is frame frames_per_rotation - 1.
    let per_rotation = drum::config::preset("quick")
        .unwrap()
        .run
        .frames_per_rotation;
    assert!(
        printed.contains(&format!("frame_{:04}.png", per_rotation - 1)),
        "{printed}"
    );
    let o = drum(&[
        "render",
        out.to_str().unwrap(),
        "--all",
        "--out",
        dir.join("pics").to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let gif = std::fs::read(dir.join("pics").join("animation.gif")).unwrap();
    assert!(gif.starts_with(b"GIF89a"), "not a GIF");
    let png = std::fs::read(dir.join("pics").join("frame_0000.png")).unwrap();
    assert!(
        png.starts_with(b"\x89PNG") && png.len() > 5000,
        "an empty picture"
    );
    let o = common::drum(&["render", dir.join("nowhere").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no trajectory file"));
}

#[test]
fn seed_and_bridge_volume_take_effect() {
    let dir = Scratch::new("cmd", "seed");
    let cfg = small(&dir, "small.toml", |c| c.run.rotations = 0.7);
    let c = cfg.to_str().unwrap();
    let run = |name: &str, extra: &[&str]| {
        let mut args = vec!["run", c, "--out"];
        let out = dir.join(name);
        let o = out.to_str().unwrap().to_string();
        args.push(&o);
        args.extend_from_slice(extra);
        (final_hash(&drum(&args)), out)
    };
    let (a, _) = run("a", &[]);
    let (b, out_b) = run("b", &["--seed", "7"]);
    assert_ne!(a, b, "--seed changed nothing");
    let recorded = std::fs::read_to_string(out_b.join("config.toml")).unwrap();
    assert!(
        recorded.contains("seed = 7"),
        "config.toml does not record the seed"
    );
    let mean = small(&dir, "mean.toml", |c| {
        c.run.rotations = 0.7;
        c.liquid.as_mut().unwrap().bridge_volume = drum::config::schema::BridgeVolume::Mean;
    });
    let out = dir.join("mean");
    let o = drum(&[
        "run",
        mean.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_ne!(
        final_hash(&o),
        a,
        "bridge_volume = \"mean\" changed nothing"
    );
    let smaller = drum::config::resolve(&drum::config::load_file(&cfg).unwrap()).unwrap();
    let meaned = drum::config::resolve(&drum::config::load_file(&mean).unwrap()).unwrap();
    let (vs, vm) = (
        &smaller.liquid.as_ref().unwrap().bridge_volumes,
        &meaned.liquid.as_ref().unwrap().bridge_volumes,
    );
    assert_eq!(vs[0], vm[0], "equal classes: the same volume either way");
    assert!(
        vm[2] > vs[2],
        "an unequal pair: mean volume above the smaller one"
    );
}

#[test]
fn bench_reports_speed_and_phases() {
    let dir = Scratch::new("cmd", "bench");
    let cfg = small(&dir, "small.toml", |c| c.wetting = None);
    let json = dir.join("bench.json");
    let o = bench_in(
        &dir,
        &[
            "--config",
            cfg.to_str().unwrap(),
            // (Three timings, so that the start state is restored from a
            // kept copy twice: once cloned, once moved.)
            "--threads",
            "1,2,1",
            "--steps",
            "300",
            "--warm-rotations",
            "0.02",
            "--json",
            json.to_str().unwrap(),
        ],
    );
    let doc = json_of(&json);
    let results = doc["results"].as_array().unwrap();
    assert_eq!(results.len(), 3);
    assert_eq!(results[1]["threads"], 2);
    assert!(results[0]["particle_steps_per_s"].as_f64().unwrap() > 0.0);
    assert!(results[0]["phases_s"]["pair_forces"].as_f64().unwrap() >= 0.0);
    // The pair counts come from the state, the same on any thread count.
    let per_particle = |r: &serde_json::Value, key: &str| r[key].as_f64().unwrap();
    for key in [
        "candidate_pairs_per_particle",
        "interacting_pairs_per_particle",
    ] {
        for later in &results[1..] {
            assert_eq!(
                per_particle(&results[0], key),
                per_particle(later, key),
                "{key}"
            );
        }
    }
    let candidates = per_particle(&results[0], "candidate_pairs_per_particle");
    let interacting = per_particle(&results[0], "interacting_pairs_per_particle");
    assert!(
        candidates > interacting && interacting > 0.0,
        "{candidates} {interacting}"
    );
    assert_eq!(doc["particles"], 400);
    assert!(doc["peak_resident_bytes"].as_u64().unwrap() > 1_000_000);
    assert!(dir.join("cache/drum/speed.toml").is_file());
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(text.matches("threads=").count(), 3, "{text}");
    assert!(text.contains("phases [s]: kick+drift"), "{text}");
    let last = text
        .lines()
        .find_map(|l| l.strip_prefix("particle_steps_per_s="))
        .expect("a final speed line");
    assert!(last.parse::<f64>().unwrap() > 0.0);
}

/// `drum bench --from CKPT` times a checkpointed state (a wetted run's, for
/// the paper-scale figures) instead of pouring a new drum; it refuses to be
/// combined with a configuration.
#[test]
fn bench_times_from_a_checkpoint() {
    let dir = Scratch::new("cmd", "bench-from");
    let cfg = small(&dir, "small.toml", |c| c.run.rotations = 1.0);
    let out = dir.join("run");
    drum(&[
        "run",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--checkpoint-every",
        "1rot",
    ]);
    let ckpt = out.join("checkpoints/rot_0001.h5");
    assert!(ckpt.is_file());
    let json = dir.join("bench.json");
    let o = bench_in(
        &dir,
        &[
            "--from",
            ckpt.to_str().unwrap(),
            "--threads",
            "1",
            "--steps",
            "50",
            "--json",
            json.to_str().unwrap(),
        ],
    );
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("timing from") && text.contains("wetted"),
        "{text}"
    );
    let doc = json_of(&json);
    assert!(doc["from_checkpoint"]
        .as_str()
        .unwrap()
        .ends_with("rot_0001.h5"));
    assert!(doc["warm_rotations"].is_null());
    let o = common::drum(&[
        "bench",
        "--from",
        ckpt.to_str().unwrap(),
        "--preset",
        "quick",
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // Another skin for the timed steps (a cache: the physics is the
    // checkpoint's), recorded in the JSON; out of range is a config error.
    bench_in(
        &dir,
        &[
            "--from",
            ckpt.to_str().unwrap(),
            "--threads",
            "1",
            "--steps",
            "20",
            "--skin-per-d-min",
            "0.15",
            "--json",
            json.to_str().unwrap(),
        ],
    );
    let doc = json_of(&json);
    assert_eq!(doc["skin_per_d_min"].as_f64(), Some(0.15));
    assert_eq!(doc["near_skin_per_skin"].as_f64(), Some(0.15));
    let o = common::drum(&[
        "bench",
        "--from",
        ckpt.to_str().unwrap(),
        "--skin-per-d-min",
        "9",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("run.skin_per_d_min") && err.contains("9"),
        "{err}"
    );
    let o = common::drum(&["bench", "--skin-per-d-min", "0.15"]);
    assert_eq!(o.status.code(), Some(2), "--skin-per-d-min needs --from");
    // The near skin too, refused before any drum is made.
    let o = common::drum(&["bench", "--near-skin-per-skin=-1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--near-skin-per-skin") && err.contains("-1") && err.contains("[0, 10]"),
        "{err}"
    );
}
