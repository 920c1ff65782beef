//! `drum bench`: settle and spin up untimed, warm the flow, then time N steps
//! of established flow for each requested thread count.

use super::{thread_pool, Failure};
use crate::config::{self, resolve};
use crate::scenario::run::Simulation;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct BenchArgs {
    /// Configuration file (default: the `bench-liggghts` preset, the drum of benches/peers/liggghts/).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Preset instead of a file.
    #[arg(long)]
    pub preset: Option<String>,
    /// Thread counts to time, comma separated (e.g. 1,2); default all cores.
    #[arg(long, value_delimiter = ',')]
    pub threads: Vec<usize>,
    /// Timed steps per thread count.
    #[arg(long, default_value_t = 20000)]
    pub steps: u64,
    /// Untimed rotations after spin-up, so that the timed flow is established.
    #[arg(long, default_value_t = 1.0)]
    pub warm_rotations: f64,
    /// Override one config key, `section.key=value`, repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Also write the figures and per-phase times as JSON to FILE.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Time from this checkpoint (its configuration and state, e.g. a wetted
    /// `paper` run) instead of pouring, settling and warming a new drum.
    #[arg(long, value_name = "CKPT", conflicts_with_all = ["config", "preset", "set", "warm_rotations"])]
    pub from: Option<PathBuf>,
    /// With --from: time with this Verlet skin / d_min (`run.skin_per_d_min`)
    /// instead of the checkpoint's. The neighbour list is a cache, so the
    /// steps give the same bits; only their cost changes.
    #[arg(long, value_name = "X", requires = "from")]
    pub skin_per_d_min: Option<f64>,
    /// Time with this near skin / Verlet skin (pass 3's near lists,
    /// `physics::step::NEAR_SKIN_PER_SKIN` by default; 0 makes them every
    /// step). A cache too: the same bits, another cost.
    #[arg(long, value_name = "X")]
    pub near_skin_per_skin: Option<f64>,
}

pub fn run(args: BenchArgs) -> Result<(), Failure> {
    let threads = if args.threads.is_empty() {
        vec![std::thread::available_parallelism().map_or(1, |n| n.get())]
    } else {
        args.threads.clone()
    };
    let near_skin_per_skin = args
        .near_skin_per_skin
        .unwrap_or(crate::physics::step::NEAR_SKIN_PER_SKIN);
    if !(0.0..=10.0).contains(&near_skin_per_skin) {
        return Err(config::ConfigError::new(
            "--near-skin-per-skin",
            format!("value {near_skin_per_skin} is out of the allowed range [0, 10]"),
        )
        .into());
    }
    if args.steps == 0 {
        return Err(config::ConfigError::new(
            "--steps",
            "value 0 is out of the allowed range [1, 2^64)",
        )
        .into());
    }
    if !(args.warm_rotations >= 0.0 && args.warm_rotations.is_finite()) {
        return Err(config::ConfigError::new(
            "--warm-rotations",
            format!(
                "value {} is out of the allowed range [0, inf)",
                args.warm_rotations
            ),
        )
        .into());
    }
    let (config, params, mut sim) = match &args.from {
        Some(path) => {
            let ckpt = crate::io::checkpoint::read(path).map_err(Failure::runtime)?;
            // Where the run would end does not matter: bench times its own steps.
            let mut plan = crate::simulation::Plan::resume(ckpt);
            plan.stop = crate::simulation::Stop::MoreRotations(1.0);
            let mut run = crate::simulation::Run::prepare(plan).map_err(Failure::from)?;
            if let Some(skin) = args.skin_per_d_min {
                run.config.run.skin_per_d_min = skin;
                run.params = resolve(&run.config)?;
                let (state, guard, seed) = (run.sim.state.clone(), run.sim.guard, run.sim.seed);
                run.sim = Simulation::from_state(run.params.clone(), state, seed);
                run.sim.guard = guard;
            }
            println!("{}", crate::simulation::describe(&run.params));
            println!(
                "timing from {} (step {}, rotation {:.3}{})",
                path.display(),
                run.sim.state.step,
                run.sim.state.rotations(run.params.steps_per_rotation),
                if run.sim.state.wetting.is_some() {
                    ", wetted"
                } else {
                    ""
                }
            );
            (run.config, run.params, run.sim)
        }
        None => {
            let config = super::ConfigSource {
                config: args.config.clone(),
                preset: args.preset.clone(),
                set: args.set.clone(),
            }
            .load("bench-liggghts")?;
            let params = resolve(&config)?;
            println!("{}", crate::simulation::describe(&params));
            let warm_pool = thread_pool(threads.iter().copied().max())?;
            let sim = warm_pool
                .install(|| -> Result<Simulation, crate::scenario::run::RunError> {
                    let mut sim = Simulation::new(params.clone(), config.seed)?;
                    let settle = sim.settle(|_| {})?;
                    println!(
                        "settled in {} steps; warming {} rotations",
                        settle.steps, args.warm_rotations
                    );
                    sim.spin_up();
                    sim.rotate(args.warm_rotations, |_, _| Ok(()), |_| {}, |_| {})?;
                    Ok(sim)
                })
                .map_err(|e| Failure::runtime(e.0))?;
            (config, params, sim)
        }
    };
    sim.engine.near_skin = near_skin_per_skin * params.skin;
    let n = params.n_particles();
    let mut last = 0.0;
    let mut measured: Vec<(usize, f64)> = Vec::new();
    let mut results: Vec<serde_json::Value> = Vec::new();
    // Every thread count starts from the same state: a copy is kept only
    // when there is a next one to restore it for (so that the peak memory
    // of a single timing is the simulation's own).
    let mut start = (threads.len() > 1).then(|| (sim.state.clone(), sim.engine.clone()));
    for (k, &t) in threads.iter().enumerate() {
        let pool = thread_pool(Some(t))?;
        // (Moved out for the last thread count, cloned for the others.)
        let restore = match k {
            0 => None,
            k if k + 1 == threads.len() => start.take(),
            _ => start.clone(),
        };
        if let Some((state, engine)) = restore {
            (sim.state, sim.engine) = (state, engine);
        }
        sim.totals = Default::default();
        // The guard's tally counts the interacting pair-steps (see below).
        sim.guard = Default::default();
        let wall = pool.install(|| -> Result<f64, crate::scenario::run::RunError> {
            let clock = Instant::now();
            sim.run_steps(args.steps)?;
            Ok(clock.elapsed().as_secs_f64())
        });
        let wall = wall.map_err(|e| Failure::runtime(e.0))?;
        last = n as f64 * args.steps as f64 / wall;
        measured.push((t, last));
        println!(
            "threads={t} particles={n} steps={} wall_s={wall:.3} neighbour_builds={} particle_steps_per_s={last:.4e}",
            args.steps, sim.totals.rebuilds
        );
        // Per particle, so that drums of different sizes or flows compare:
        // the pair pass's work grows with the candidates and the contacts.
        let candidates = sim.state.contacts.pairs.len() as f64 / n as f64;
        let contacts = sim.guard.contact_steps as f64 / (args.steps as f64 * n as f64);
        println!(
            "  per particle: {candidates:.3} candidate pairs (at the end), {contacts:.3} interacting pairs (mean over the timed steps)"
        );
        let tm = sim.totals.times;
        results.push(serde_json::json!({
            "threads": t,
            "wall_s": wall,
            "particle_steps_per_s": last,
            "neighbour_builds": sim.totals.rebuilds,
            "candidate_pairs_per_particle": candidates,
            "interacting_pairs_per_particle": contacts,
            "phases_s": {
                "kick_and_drift": tm.kick_and_drift,
                "neighbours": tm.neighbours,
                "pair_forces": tm.pair_forces,
                "walls_and_sums": tm.walls_and_sums,
                "rescale_and_commit": tm.rescale_and_commit,
                "gather_and_kick": tm.gather_and_kick,
                "gather_kick_drift": tm.gather_kick_drift,
                "dashpot_sweep": tm.dashpot_sweep,
            },
        }));
        println!(
            "  phases [s]: kick+drift {:.3}, neighbours {:.3}, pair forces {:.3}, walls+sums {:.3}, rescale+commit {:.3}, gather+kick {:.3}, gather+kick+drift {:.3}, dashpot sweep {:.3}",
            tm.kick_and_drift, tm.neighbours, tm.pair_forces, tm.walls_and_sums, tm.rescale_and_commit, tm.gather_and_kick, tm.gather_kick_drift, tm.dashpot_sweep
        );
    }
    if let Some(path) = super::speed_file() {
        let mut t = std::fs::read_to_string(&path)
            .ok()
            .and_then(|x| x.parse::<toml::Table>().ok())
            .unwrap_or_default();
        for (threads, speed) in &measured {
            t.insert(format!("threads_{threads}"), toml::Value::Float(*speed));
        }
        t.insert("deck".into(), toml::Value::String(config.name.clone()));
        let written = path
            .parent()
            .map(std::fs::create_dir_all)
            .transpose()
            .ok()
            .and_then(|_| {
                crate::io::write_atomic(&path, toml::to_string(&t).ok()?.as_bytes()).ok()
            });
        if written.is_some() {
            println!("speed kept in {} for cost estimates", path.display());
        }
    }
    let peak = peak_resident_bytes();
    if let Some(b) = peak {
        println!(
            "peak resident memory {:.1} MB, {:.0} bytes per particle (VmHWM, whole process{})",
            b as f64 / 1e6,
            b as f64 / n as f64,
            if threads.len() > 1 {
                ", with a copy of the start state for the next thread count"
            } else {
                ""
            }
        );
    }
    if let Some(path) = &args.json {
        let unix_s = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        let doc = serde_json::json!({
            "schema_version": 1,
            "program": crate::simulation::checkpoint::program_version(),
            "deck": config.name,
            "particles": n,
            "steps": args.steps,
            "warm_rotations": if args.from.is_some() { serde_json::Value::Null } else { args.warm_rotations.into() },
            "from_checkpoint": args.from.as_ref().map(|p| p.display().to_string()),
            "dt_s": params.dt,
            "skin_per_d_min": config.run.skin_per_d_min,
            "near_skin_per_skin": near_skin_per_skin,
            "cores_available": std::thread::available_parallelism().map_or(1, |c| c.get()),
            "peak_resident_bytes": peak,
            "unix_time_s": unix_s,
            "results": results,
        });
        let text =
            serde_json::to_string_pretty(&doc).map_err(|e| Failure::runtime(e.to_string()))?;
        crate::io::write_atomic(path, text.as_bytes())
            .map_err(|e| Failure::runtime(format!("cannot write {}: {e}", path.display())))?;
        println!("figures written to {}", path.display());
    }
    println!("particle_steps_per_s={last:.4e}");
    Ok(())
}

/// The process's peak resident set size (`VmHWM` of /proc/self/status) [bytes].
fn peak_resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kb * 1024)
}
