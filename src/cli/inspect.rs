//! `drum inspect FILE.h5 [--verify]`: what a file is; with `--verify`, the
//! checkpoint's hash recomputed from its stored state.

use super::Failure;
use crate::io::checkpoint;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct InspectArgs {
    pub file: PathBuf,
    /// Recompute state_blake3 from the stored state and fail on a mismatch.
    #[arg(long)]
    pub verify: bool,
}

pub fn run(args: InspectArgs) -> Result<(), Failure> {
    if let Some(text) = crate::io::trajectory::describe(&args.file) {
        if args.verify {
            return Err(Failure::runtime(format!(
                "{} is a trajectory: --verify applies to checkpoints",
                args.file.display()
            )));
        }
        println!("{text}");
        return Ok(());
    }
    let ckpt = checkpoint::read(&args.file).map_err(Failure::runtime)?;
    let s = &ckpt.snapshot;
    println!("file: {}", args.file.display());
    println!(
        "kind: {} (schema version {})",
        checkpoint::KIND,
        checkpoint::CHECKPOINT_SCHEMA_VERSION
    );
    println!("written by: {}", ckpt.program_version);
    println!(
        "step: {}  time: {:.9e} s  rotation: {:.6}",
        ckpt.step, ckpt.time, ckpt.rotation
    );
    println!(
        "particles: {}  active contacts: {}  facet contacts: {}",
        s.particles.len(),
        s.contact_ids.len(),
        s.wall_particle.len()
    );
    match s.wetting {
        Some(w) => println!(
            "wetted at step {}: granule {} (initial {}, N+ {}, N- {}), bridges {}",
            w.step,
            w.initial_size + w.n_plus - w.n_minus,
            w.initial_size,
            w.n_plus,
            w.n_minus,
            s.contact_bridge.iter().filter(|&&b| b).count()
        ),
        None => println!("dry (not wetted)"),
    }
    match crate::config::parse(&ckpt.config_toml, "config_toml") {
        Ok(c) => println!(
            "config: name {:?}, N = {}, d_min_um = {:?}, d_mean_um = {:?}, alpha = {}, Fr = {}, seed {}",
            c.name, c.particles.count, c.particles.d_min_um, c.particles.d_mean_um, c.particles.size_ratio, c.drum.froude, c.seed
        ),
        Err(e) => println!("config: unreadable ({e})"),
    }
    println!(
        "summary rows: {}  events: {}",
        ckpt.summary.len(),
        ckpt.events.len()
    );
    println!("state_blake3: {}", ckpt.state_blake3);
    if args.verify {
        checkpoint::verified_state(&ckpt).map_err(Failure::runtime)?;
        println!("verified: the stored state hashes to state_blake3");
        match &ckpt.config_blake3 {
            Some(_) => println!("verified: the stored config_toml hashes to config_blake3"),
            None => println!(
                "note: schema version 1 stores no config_blake3; the configuration is not covered"
            ),
        }
    }
    Ok(())
}
