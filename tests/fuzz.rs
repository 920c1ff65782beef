//! Fuzzed inputs, 0 panics: seeded mutations of every reader's input —
//! configurations (parse + resolve), validation case files, checkpoint files
//! (bit flips in every dataset, truncation at many offsets, wrong schema
//! versions, swapped or missing datasets). Each must be refused with an
//! error (or accepted when the mutation left a valid input), never a panic.
//!
//! `FUZZ_CASES` sets the mutations per reader: 1000 by default (part of
//! `cargo test`), 100000 for the full count:
//! `FUZZ_CASES=100000 cargo test --release --test fuzz -- --nocapture`.

use drum::io::checkpoint;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

fn cases() -> usize {
    std::env::var("FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000)
}

/// xorshift64*: a tiny seeded generator, so that every run mutates the same way.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const NASTY: &[&str] = &[
    "0",
    "-0.0",
    "-1",
    "1e308",
    "-1e308",
    "5e-324",
    "nan",
    "inf",
    "-inf",
    "1e-320",
    "3.5e38",
    "18446744073709551615",
    "-9223372036854775808",
    "\"text\"",
    "[]",
    "{}",
    "true",
    "0.5",
    "1e6",
    "2",
    "1e-9",
    "100000000000",
];

/// One mutation of a TOML text: a value replaced, a line dropped or
/// duplicated, or bytes damaged.
fn mutate_toml(text: &str, rng: &mut Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let n = lines.len();
    match rng.below(6) {
        0..=2 => {
            // Replace the value of a random `key = value` line.
            for _ in 0..8 {
                let k = rng.below(n);
                if let Some((key, _)) = lines[k].split_once('=') {
                    let v = NASTY[rng.below(NASTY.len())];
                    lines[k] = format!("{}= {v}", key);
                    break;
                }
            }
        }
        3 => {
            lines.remove(rng.below(n));
        }
        4 => {
            let k = rng.below(n);
            let l = lines[k].clone();
            lines.insert(rng.below(n), l);
        }
        _ => {
            let mut bytes: Vec<u8> = lines.join("\n").into_bytes();
            for _ in 0..1 + rng.below(4) {
                let at = rng.below(bytes.len());
                bytes[at] = rng.next() as u8;
            }
            return String::from_utf8_lossy(&bytes).into_owned();
        }
    }
    lines.join("\n")
}

/// Runs `f` for `n` mutations; returns (accepted, refused) and fails on a panic.
fn tally(name: &str, n: usize, mut f: impl FnMut(usize) -> Result<(), String>) -> (usize, usize) {
    let (mut ok, mut refused) = (0, 0);
    for k in 0..n {
        match catch_unwind(AssertUnwindSafe(|| f(k))) {
            Ok(Ok(())) => ok += 1,
            Ok(Err(e)) => {
                assert!(!e.trim().is_empty(), "{name} #{k}: an empty error message");
                refused += 1;
            }
            Err(_) => panic!("{name}: mutation #{k} panicked"),
        }
    }
    println!("{name}: {n} mutated inputs, 0 panics, {ok} accepted, {refused} refused");
    (ok, refused)
}

#[test]
fn mutated_configs_never_panic() {
    let n = cases();
    let mut rng = Rng(0x5EED_0001);
    let texts: Vec<&str> = drum::config::PRESETS.iter().map(|(_, t)| *t).collect();
    let (_, refused) = tally("config", n, |k| {
        let text = mutate_toml(texts[k % texts.len()], &mut rng);
        let config = drum::config::parse(&text, "fuzz").map_err(|e| e.to_string())?;
        drum::config::resolve(&config).map_err(|e| e.to_string())?;
        Ok(())
    });
    assert!(
        refused > n / 10,
        "only {refused} of {n} mutations refused: the mutations are too mild"
    );
}

#[test]
fn mutated_case_files_never_panic() {
    let n = cases();
    let mut rng = Rng(0x5EED_0002);
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let files = drum::validation::case::discover(&root.join("validation/cases")).unwrap();
    let texts: Vec<String> = files
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    let dir = std::env::temp_dir().join(format!("drum-fuzz-cases-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("case.toml");
    tally("case", n, |k| {
        std::fs::write(&path, mutate_toml(&texts[k % texts.len()], &mut rng)).unwrap();
        let case = drum::validation::case::Case::read(&path)?;
        if let Some(spec) = case.pair {
            drum::scenario::pair::PairRun::new(spec).map_err(|e| e.to_string())?;
        }
        Ok(())
    });
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A real checkpoint of a small wet run, as bytes.
fn checkpoint_bytes(dir: &std::path::Path) -> Vec<u8> {
    use drum::simulation::{CheckpointEvery, Plan, Recorder, Run};
    let mut c = drum::config::preset("quick").unwrap();
    c.particles.count = 200;
    c.run.rotations = 0.3;
    c.run.frames_per_rotation = 0;
    let w = c.wetting.as_mut().unwrap();
    w.after_rotations = 0.1;
    w.seed_granule = 20;
    w.free_wet = 30;
    let mut rec = Recorder::default();
    let plan = Plan {
        checkpoint_every: Some(CheckpointEvery::Steps(10_000)),
        ..Plan::pour(c)
    };
    Run::prepare(plan)
        .unwrap()
        .execute(&mut [&mut rec])
        .unwrap();
    let ckpt = rec.checkpoints.last().expect("a checkpoint").clone();
    let path = dir.join("good.h5");
    checkpoint::write(&path, &ckpt).unwrap();
    std::fs::read(&path).unwrap()
}

fn read_and_verify(path: &std::path::Path) -> Result<(), String> {
    let c = checkpoint::read(path)?;
    checkpoint::verified_state(&c)?;
    Ok(())
}

#[test]
fn damaged_checkpoints_never_panic() {
    let n = cases();
    let dir = std::env::temp_dir().join(format!("drum-fuzz-ckpt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = checkpoint_bytes(&dir);
    assert!(read_and_verify(&dir.join("good.h5")).is_ok());
    let path = dir.join("damaged.h5");
    let mut rng = Rng(0x5EED_0003);
    // Bit flips anywhere, and truncations at many offsets.
    let (accepted, _) = tally("checkpoint bytes", n, |k| {
        let mut bytes = good.clone();
        if k % 4 == 3 {
            bytes.truncate(rng.below(bytes.len()));
        } else {
            for _ in 0..1 + rng.below(3) {
                let at = rng.below(bytes.len());
                bytes[at] ^= 1 << rng.below(8);
            }
        }
        std::fs::write(&path, &bytes).unwrap();
        read_and_verify(&path)
    });
    // The seal covers every byte but the rest of its own user block, so only
    // flips there (the zero padding after the hash) leave a valid file.
    assert!(
        accepted < n / 10 + 1,
        "{accepted} of {n} damaged checkpoints accepted"
    );
    // Structural damage: a dataset or attribute removed, two datasets
    // swapped, a wrong schema version; each must be refused.
    let datasets = [
        "particles/position",
        "particles/velocity",
        "particles/angular_velocity",
        "particles/force",
        "particles/torque",
        "particles/radius",
        "particles/mass",
        "particles/inertia",
        "particles/class",
        "particles/wet",
        "particles/granule",
        "contacts/ids",
        "contacts/spring",
        "contacts/bridge",
        "walls/particle",
        "walls/facet",
        "walls/spring",
        "writers/summary_csv",
        "writers/events_csv",
    ];
    let structural = |f: &dyn Fn(&hdf5_metno::File)| -> Result<(), String> {
        std::fs::write(&path, &good).unwrap();
        {
            let file = hdf5_metno::File::open_rw(&path).unwrap();
            f(&file);
        }
        // Re-sealed, so that the structure checks behind the seal are tested.
        let mut bytes = std::fs::read(&path).unwrap();
        bytes[..checkpoint::SEAL_LEN].fill(0);
        std::fs::write(&path, &bytes).unwrap();
        checkpoint::seal(&path).unwrap();
        read_and_verify(&path)
    };
    for name in datasets {
        let r = structural(&|f| f.unlink(name).unwrap());
        assert!(r.is_err(), "{name} removed, still accepted");
    }
    for pair in datasets.windows(2) {
        let r = structural(&|f| {
            f.relink(pair[0], "tmp_swap").unwrap();
            f.relink(pair[1], pair[0]).unwrap();
            f.relink("tmp_swap", pair[1]).unwrap();
        });
        assert!(
            r.is_err(),
            "{} and {} swapped, still accepted",
            pair[0],
            pair[1]
        );
    }
    for version in [0u32, 3, 99, u32::MAX] {
        let r = structural(&|f| {
            f.delete_attr("schema_version").unwrap();
            f.new_attr::<u32>()
                .create("schema_version")
                .unwrap()
                .write_scalar(&version)
                .unwrap();
        });
        let e = r.expect_err("a wrong schema version is refused");
        assert!(e.contains("schema version"), "{e}");
    }
    for attr in [
        "state_blake3",
        "config_toml",
        "config_blake3",
        "kind",
        "step",
    ] {
        let r = structural(&|f| f.delete_attr(attr).unwrap());
        assert!(r.is_err(), "attribute {attr} removed, still accepted");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
