//! `drum sweep`: plan, run (a local pool of processes), submit (Slurm),
//! status and collect a parameter study. The study itself is `crate::sweep`;
//! this file parses arguments, prints, and starts processes.

use super::run::{interrupt_flag, EXIT_INTERRUPTED};
use super::{measured_speed, thread_pool, Failure};
use crate::sweep::point::{self, Outcome, PointState};
use crate::sweep::slurm::{self, SlurmOptions};
use crate::sweep::{collect, Sweep};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::Ordering;
use std::time::Duration;

#[derive(clap::Args)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub command: SweepCommand,
}

#[derive(clap::Args, Clone)]
pub struct SweepFileArgs {
    /// The sweep file (TOML; see runs/sweeps/).
    pub file: PathBuf,
    /// Root directory of the points (default runs/<name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(clap::Subcommand)]
pub enum SweepCommand {
    /// Every point with its id, directory and cost, before anything runs.
    Plan {
        #[command(flatten)]
        sweep: SweepFileArgs,
        /// Threads each point would run on (for the time estimate).
        #[arg(long, default_value_t = 1)]
        threads_per_job: usize,
    },
    /// Run the points not done on this machine, N processes at a time; done
    /// points are skipped, stopped ones resume from their newest checkpoint.
    Run {
        #[command(flatten)]
        sweep: SweepFileArgs,
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        #[arg(long, default_value_t = 1)]
        threads_per_job: usize,
        /// Also retry points whose last attempt failed.
        #[arg(long)]
        retry_failed: bool,
    },
    /// Run one point (what `run` and each Slurm task start).
    #[command(hide = true)]
    Point {
        #[command(flatten)]
        sweep: SweepFileArgs,
        #[arg(long)]
        index: usize,
        #[arg(long, default_value_t = 1)]
        threads: usize,
    },
    /// Write and submit Slurm job arrays (one task per point) and a collect job.
    Submit {
        #[command(flatten)]
        sweep: SweepFileArgs,
        /// Submit to Slurm (the only scheduler so far).
        #[arg(long)]
        slurm: bool,
        #[arg(long)]
        partition: Option<String>,
        /// Time limit per task (Slurm syntax, e.g. 04:00:00).
        #[arg(long, default_value = "04:00:00")]
        time: String,
        #[arg(long, default_value_t = 1)]
        cpus_per_task: usize,
        /// Most tasks running at once (the array's %M throttle).
        #[arg(long)]
        max_running: Option<usize>,
        /// Seconds before the time limit at which drum is asked to checkpoint.
        #[arg(long, default_value_t = 300)]
        signal_lead: u32,
        /// The site's MaxArraySize (default: read from `scontrol show config`).
        #[arg(long)]
        max_array_size: Option<usize>,
        /// Write the scripts and print the sbatch commands without submitting.
        #[arg(long)]
        dry_run: bool,
    },
    /// Each point done, running, stopped, failed or not started.
    Status {
        #[command(flatten)]
        sweep: SweepFileArgs,
    },
    /// sweep.csv, sweep_summary.csv and the figures.
    Collect {
        #[command(flatten)]
        sweep: SweepFileArgs,
    },
}

fn load(args: &SweepFileArgs) -> Result<Sweep, Failure> {
    Ok(Sweep::load(&args.file, args.out.as_deref())?)
}

fn hours_text(h: f64) -> String {
    if h < 1.0 {
        format!("{:.0} min", h * 60.0)
    } else {
        format!("{h:.1} h")
    }
}

/// Writes `points.csv` and a copy of the sweep file into the root.
fn record_plan(sweep: &Sweep) -> Result<(), Failure> {
    std::fs::create_dir_all(&sweep.root)
        .map_err(|e| Failure::runtime(format!("cannot create {}: {e}", sweep.root.display())))?;
    let text = std::fs::read(&sweep.path)
        .map_err(|e| Failure::runtime(format!("cannot read {}: {e}", sweep.path.display())))?;
    for (name, bytes) in [
        ("points.csv", sweep.points_csv().into_bytes()),
        ("sweep.toml", text),
    ] {
        crate::io::write_atomic(&sweep.root.join(name), &bytes)
            .map_err(|e| Failure::runtime(format!("cannot write {name}: {e}")))?;
    }
    Ok(())
}

pub fn run(args: SweepArgs) -> Result<(), Failure> {
    match args.command {
        SweepCommand::Plan {
            sweep,
            threads_per_job,
        } => plan(&load(&sweep)?, threads_per_job),
        SweepCommand::Run {
            sweep,
            jobs,
            threads_per_job,
            retry_failed,
        } => run_pool(&sweep, jobs, threads_per_job, retry_failed),
        SweepCommand::Point {
            sweep,
            index,
            threads,
        } => run_point(&load(&sweep)?, index, threads),
        SweepCommand::Submit {
            sweep,
            slurm,
            partition,
            time,
            cpus_per_task,
            max_running,
            signal_lead,
            max_array_size,
            dry_run,
        } => {
            if !slurm {
                return Err(Failure {
                    message: "`drum sweep submit`: pass --slurm (the only scheduler so far)".into(),
                    code: 2,
                });
            }
            let s = load(&sweep)?;
            let opt = SlurmOptions {
                partition,
                time,
                cpus_per_task: cpus_per_task.max(1),
                max_running,
                signal_lead_s: signal_lead,
                max_array_size: max_array_size.unwrap_or(0),
            };
            submit(&s, opt, dry_run)
        }
        SweepCommand::Status { sweep } => status(&load(&sweep)?),
        SweepCommand::Collect { sweep } => {
            let s = load(&sweep)?;
            let c = collect::collect(&s).map_err(Failure::runtime)?;
            println!(
                "collected {} of {} points into {}",
                c.done,
                s.points.len(),
                s.root.display()
            );
            for f in &c.files {
                println!("  {}", f.display());
            }
            if !c.missing.is_empty() {
                println!(
                    "{} points without results (listed in missing.txt and sweep.csv):",
                    c.missing.len()
                );
                for m in &c.missing {
                    println!("  {m}");
                }
            }
            Ok(())
        }
    }
}

fn plan(s: &Sweep, threads: usize) -> Result<(), Failure> {
    let (speed, source) = measured_speed(threads);
    println!(
        "sweep {} ({}): {} points, {} seeds each, root {}",
        s.file.name,
        s.path.display(),
        s.points.len(),
        s.file.seeds.len(),
        s.root.display()
    );
    println!("index  id  dir  steps_per_rotation  particle_steps  hours");
    let mut total = 0.0;
    for p in &s.points {
        let h = p.particle_steps / speed / 3600.0;
        total += p.particle_steps;
        println!(
            "{:>5}  {}  {}  {:.0}  {:.3e}  {}",
            p.index,
            p.id,
            s.point_dir(p).display(),
            p.steps_per_rotation,
            p.particle_steps,
            hours_text(h)
        );
    }
    let h = total / speed / 3600.0;
    println!(
        "total: {:.3e} particle-steps, about {} of one {threads}-thread job at {speed:.3e} particle-steps/s ({source}); with --jobs J, about {}/J",
        total,
        hours_text(h),
        hours_text(h)
    );
    Ok(())
}

fn run_point(s: &Sweep, index: usize, threads: usize) -> Result<(), Failure> {
    let p = s.points.get(index).ok_or_else(|| Failure {
        message: format!(
            "`--index`: value {index} is out of the allowed range [0, {}]",
            s.points.len().saturating_sub(1)
        ),
        code: 2,
    })?;
    let pool = thread_pool(Some(threads))?;
    let flag = interrupt_flag()?;
    let echo: crate::io::run_writer::Echo = Box::new(|line: &str| println!("{line}"));
    match pool.install(|| point::run(s, p, Some(flag), Some(echo))) {
        Ok(Outcome::Done(d)) => {
            println!("point {} {} done: state_blake3={}", p.index, p.id, d.state_blake3);
            Ok(())
        }
        Ok(Outcome::Interrupted { checkpoint }) => Err(Failure {
            message: format!(
                "point {} {} interrupted; checkpoint {}; the next `drum sweep run` (or the requeued task) resumes it",
                p.index,
                p.id,
                checkpoint.map_or("(none)".into(), |c| c.display().to_string())
            ),
            code: EXIT_INTERRUPTED,
        }),
        Err(e) => Err(Failure::runtime(e)),
    }
}

/// Starts `drum sweep point` for point `index` in its own process group (so
/// a terminal's Ctrl-C reaches only the pool, which forwards one SIGTERM),
/// killed with SIGTERM should the pool die.
fn spawn_point(s: &Sweep, file: &Path, index: usize, threads: usize) -> Result<Child, String> {
    let dir = s.point_dir(&s.points[index]);
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let log_path = dir.join("point.log");
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path)
        .map_err(|e| format!("cannot open {}: {e}", log_path.display()))?;
    let err = log.try_clone().map_err(|e| e.to_string())?;
    let exe = std::env::current_exe().map_err(|e| format!("cannot find drum's binary: {e}"))?;
    let mut cmd = Command::new(exe);
    cmd.arg("sweep")
        .arg("point")
        .arg(file)
        .arg("--index")
        .arg(index.to_string())
        .arg("--threads")
        .arg(threads.to_string())
        .arg("--out")
        .arg(&s.root)
        .stdin(Stdio::null())
        .stdout(log)
        .stderr(err);
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::process::CommandExt;
        // SAFETY: only async-signal-safe calls between fork and exec.
        unsafe {
            cmd.pre_exec(|| {
                libc::setpgid(0, 0);
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                Ok(())
            });
        }
    }
    cmd.spawn()
        .map_err(|e| format!("cannot start point {index}: {e}"))
}

fn run_pool(
    args: &SweepFileArgs,
    jobs: usize,
    threads: usize,
    retry_failed: bool,
) -> Result<(), Failure> {
    let s = load(args)?;
    if jobs == 0 || jobs > 1024 {
        return Err(Failure {
            message: format!("`--jobs`: value {jobs} is out of the allowed range [1, 1024]"),
            code: 2,
        });
    }
    thread_pool(Some(threads))?; // checks the range
    record_plan(&s)?;
    let mut todo: Vec<usize> = Vec::new();
    let (mut done, mut skipped) = (0, Vec::new());
    for p in &s.points {
        match point::state(&s, p) {
            PointState::Done(_) => done += 1,
            PointState::Running { .. } => {
                skipped.push(format!("{} {} (running elsewhere)", p.index, p.id))
            }
            PointState::Failed { message, .. } if !retry_failed => skipped.push(format!(
                "{} {} (failed: {message}; --retry-failed retries it)",
                p.index, p.id
            )),
            _ => todo.push(p.index),
        }
    }
    println!(
        "sweep {}: {} points, {done} done, {} to run on {jobs} jobs x {threads} threads, {} skipped",
        s.file.name,
        s.points.len(),
        todo.len(),
        skipped.len()
    );
    for line in &skipped {
        println!("  skipped {line}");
    }
    let flag = interrupt_flag()?;
    let mut running: Vec<(usize, Child)> = Vec::new();
    let mut next = 0;
    let (mut failed, mut interrupted, mut forwarded) = (Vec::new(), 0usize, false);
    loop {
        let stop = flag.load(Ordering::Relaxed);
        if stop && !forwarded {
            println!(
                "signal: asking {} running points to checkpoint",
                running.len()
            );
            for (_, c) in &running {
                // SAFETY: signalling our own child by its pid.
                unsafe {
                    libc::kill(c.id() as i32, libc::SIGTERM);
                }
            }
            forwarded = true;
        }
        while !stop && running.len() < jobs && next < todo.len() {
            let i = todo[next];
            next += 1;
            match spawn_point(&s, &args.file, i, threads) {
                Ok(c) => {
                    println!("start point {} {}", i, s.points[i].id);
                    running.push((i, c));
                }
                Err(e) => failed.push(format!("{i}: {e}")),
            }
        }
        if running.is_empty() && (stop || next >= todo.len()) {
            break;
        }
        std::thread::sleep(Duration::from_millis(200));
        let mut k = 0;
        while k < running.len() {
            match running[k].1.try_wait() {
                Ok(Some(status)) => {
                    let (i, _) = running.remove(k);
                    let id = &s.points[i].id;
                    let log = s.point_dir(&s.points[i]).join("point.log");
                    match status.code() {
                        Some(0) => {
                            done += 1;
                            println!("done point {i} {id} ({done}/{})", s.points.len());
                        }
                        Some(c) if c == EXIT_INTERRUPTED as i32 => {
                            interrupted += 1;
                            println!("stopped point {i} {id} with a checkpoint");
                        }
                        other => {
                            println!(
                                "FAILED point {i} {id} (exit {other:?}); see {}",
                                log.display()
                            );
                            failed.push(format!("{i} {id}: exit {other:?}, see {}", log.display()));
                        }
                    }
                }
                Ok(None) => k += 1,
                Err(e) => {
                    let (i, _) = running.remove(k);
                    failed.push(format!("{i}: cannot wait: {e}"));
                }
            }
        }
    }
    let left = todo.len() - next.min(todo.len());
    println!(
        "sweep {}: {done} of {} done, {} failed, {interrupted} stopped, {left} not started",
        s.file.name,
        s.points.len(),
        failed.len()
    );
    if flag.load(Ordering::Relaxed) || interrupted > 0 {
        return Err(Failure {
            message: "sweep interrupted; run the same command again to finish it".into(),
            code: EXIT_INTERRUPTED,
        });
    }
    if !failed.is_empty() {
        return Err(Failure::runtime(format!(
            "{} points failed: {}",
            failed.len(),
            failed.join("; ")
        )));
    }
    Ok(())
}

fn status(s: &Sweep) -> Result<(), Failure> {
    let mut counts = std::collections::BTreeMap::new();
    println!("index  id  state  rotation  detail");
    for p in &s.points {
        let st = point::state(s, p);
        *counts.entry(st.label()).or_insert(0usize) += 1;
        let rot = |r: &Option<f64>| r.map_or("-".to_string(), |r| format!("{r:.3}"));
        let (rotation, detail) = match &st {
            PointState::NotStarted => ("-".to_string(), String::new()),
            PointState::Running { rotation } => (rot(rotation), String::new()),
            PointState::Stopped {
                rotation,
                checkpoint,
            } => (
                rot(rotation),
                checkpoint
                    .as_ref()
                    .map_or("no checkpoint: restarts".into(), |c| {
                        format!("resumes from {}", c.display())
                    }),
            ),
            PointState::Failed { rotation, message } => (rot(rotation), message.clone()),
            PointState::Done(d) => (
                format!("{:.3}", d.rotation),
                format!("state_blake3={}", d.state_blake3),
            ),
        };
        println!(
            "{:>5}  {}  {}  {rotation}  {detail}",
            p.index,
            p.id,
            st.label()
        );
    }
    let summary: Vec<String> = counts.iter().map(|(k, v)| format!("{v} {k}")).collect();
    println!("{} points: {}", s.points.len(), summary.join(", "));
    Ok(())
}

fn absolute(p: &Path) -> Result<PathBuf, Failure> {
    std::fs::canonicalize(p)
        .map_err(|e| Failure::runtime(format!("cannot resolve {}: {e}", p.display())))
}

fn submit(s: &Sweep, mut opt: SlurmOptions, dry_run: bool) -> Result<(), Failure> {
    record_plan(s)?;
    let root = absolute(&s.root)?;
    let file = absolute(&s.path)?;
    let drum = std::env::current_exe()
        .map_err(|e| Failure::runtime(format!("cannot find drum's binary: {e}")))?;
    let slurm_dir = root.join("slurm");
    std::fs::create_dir_all(&slurm_dir)
        .map_err(|e| Failure::runtime(format!("cannot create {}: {e}", slurm_dir.display())))?;
    if opt.max_array_size == 0 {
        opt.max_array_size = match Command::new("scontrol").args(["show", "config"]).output() {
            Ok(o) if o.status.success() => {
                slurm::max_array_size(&String::from_utf8_lossy(&o.stdout))
            }
            _ if dry_run => 1001,
            Ok(o) => {
                return Err(Failure::runtime(format!(
                    "`scontrol show config` failed: {}",
                    String::from_utf8_lossy(&o.stderr).trim()
                )))
            }
            Err(e) => {
                return Err(Failure::runtime(format!(
                    "cannot run scontrol (is Slurm installed?): {e}"
                )))
            }
        };
    }
    let todo: Vec<usize> = s
        .points
        .iter()
        .filter(|p| !matches!(point::state(s, p), PointState::Done(_)))
        .map(|p| p.index)
        .collect();
    println!(
        "sweep {}: {} points, {} not done; MaxArraySize {}",
        s.file.name,
        s.points.len(),
        todo.len(),
        opt.max_array_size
    );
    let sbatch = |args: &[&str]| -> Result<u64, Failure> {
        let o = Command::new("sbatch")
            .arg("--parsable")
            .args(args)
            .output()
            .map_err(|e| Failure::runtime(format!("cannot run sbatch: {e}")))?;
        if !o.status.success() {
            return Err(Failure::runtime(format!(
                "sbatch {} failed: {}",
                args.join(" "),
                String::from_utf8_lossy(&o.stderr).trim()
            )));
        }
        slurm::parse_job_id(&String::from_utf8_lossy(&o.stdout))
            .ok_or_else(|| Failure::runtime("sbatch printed no job id"))
    };
    let mut ids = Vec::new();
    for chunk in slurm::chunks(s.points.len(), opt.max_array_size) {
        let tasks: Vec<usize> = todo
            .iter()
            .filter(|&&i| i >= chunk.offset && i < chunk.offset + chunk.count)
            .map(|i| i - chunk.offset)
            .collect();
        if tasks.is_empty() {
            continue;
        }
        let script = slurm::array_script(&s.file.name, &drum, &file, &root, &chunk, &tasks, &opt);
        let path = slurm_dir.join(format!("array_{:06}.sh", chunk.offset));
        crate::io::write_atomic(&path, script.as_bytes())
            .map_err(|e| Failure::runtime(format!("cannot write {}: {e}", path.display())))?;
        if dry_run {
            println!("would run: sbatch --parsable {}", path.display());
        } else {
            let id = sbatch(&[path.to_str().unwrap_or_default()])?;
            println!(
                "submitted array job {id}: points {}.. ({} tasks), {}",
                chunk.offset,
                tasks.len(),
                path.display()
            );
            ids.push(id);
        }
    }
    let collect = slurm::collect_script(&s.file.name, &drum, &file, &root, &opt);
    let path = slurm_dir.join("collect.sh");
    crate::io::write_atomic(&path, collect.as_bytes())
        .map_err(|e| Failure::runtime(format!("cannot write {}: {e}", path.display())))?;
    if dry_run {
        println!(
            "would run: sbatch --parsable --dependency=afterany:<array ids> {}",
            path.display()
        );
        return Ok(());
    }
    let dep = if ids.is_empty() {
        Vec::new()
    } else {
        vec![format!(
            "--dependency=afterany:{}",
            ids.iter()
                .map(|i| i.to_string())
                .collect::<Vec<_>>()
                .join(":")
        )]
    };
    let mut args: Vec<&str> = dep.iter().map(String::as_str).collect();
    let p = path.to_string_lossy().into_owned();
    args.push(&p);
    let id = sbatch(&args)?;
    println!("submitted collect job {id} (afterany on {ids:?}); `drum sweep status {}` follows the points", s.path.display());
    Ok(())
}
