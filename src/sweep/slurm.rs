//! Slurm job scripts for a sweep: job arrays of points and a collect job.
//!
//! One array task runs one point (`drum sweep point FILE --index I`). The task
//! is requeueable: Slurm sends USR1 `lead` seconds before the time limit
//! (`--signal=B:USR1@lead`, to the batch shell only); the script forwards it
//! to drum, which writes a checkpoint and exits with status 75, then requeues
//! the task (`scontrol requeue`), whose next run resumes from that
//! checkpoint. `--open-mode=append` keeps every run's output in one file.
//!
//! Slurm's `MaxArraySize` caps the largest task index (not the count), so a
//! study with more points than that is split into several arrays, each with
//! an index offset. The collect job depends on all of them with `afterany`
//! (it runs when every task has ended, whatever the outcome; `afterok` would
//! leave it pending forever after one failed task).

use std::path::Path;

/// What `drum sweep submit --slurm` was asked for.
#[derive(Debug, Clone)]
pub struct SlurmOptions {
    pub partition: Option<String>,
    /// `HH:MM:SS` (or any Slurm time string) per task.
    pub time: String,
    pub cpus_per_task: usize,
    /// Most tasks of one array running at once (`%M`).
    pub max_running: Option<usize>,
    /// Seconds before the time limit at which USR1 asks drum to checkpoint.
    pub signal_lead_s: u32,
    /// The site's MaxArraySize (task indices 0..MaxArraySize-1).
    pub max_array_size: usize,
}

/// One job array: points `offset .. offset + count`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ArrayChunk {
    pub offset: usize,
    pub count: usize,
}

/// Splits `indices` point indices (all points to submit, ascending) into arrays
/// of consecutive points, each within MaxArraySize task ids. Returns
/// (offset, task ids) per array: a task id plus the offset is the point index.
pub fn chunks(n_points: usize, max_array_size: usize) -> Vec<ArrayChunk> {
    let per = max_array_size.max(1);
    (0..n_points)
        .step_by(per)
        .map(|offset| ArrayChunk {
            offset,
            count: per.min(n_points - offset),
        })
        .collect()
}

fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// The array job script for `chunk`. `tasks` lists the task ids to run (the
/// points not yet done, minus the offset), written as Slurm's `--array` list.
pub fn array_script(
    name: &str,
    drum: &Path,
    sweep_file: &Path,
    root: &Path,
    chunk: &ArrayChunk,
    tasks: &[usize],
    opt: &SlurmOptions,
) -> String {
    let list = compress(tasks);
    let throttle = opt.max_running.map_or(String::new(), |m| format!("%{m}"));
    let partition = opt
        .partition
        .as_ref()
        .map_or(String::new(), |p| format!("#SBATCH --partition={p}\n"));
    let log_dir = root.join("slurm");
    format!(
        r#"#!/bin/bash
# drum sweep {name}: points {first}..{last} (task id + {offset}); written by `drum sweep submit`.
#SBATCH --job-name=drum-{name}
#SBATCH --array={list}{throttle}
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --signal=B:USR1@{lead}
#SBATCH --cpus-per-task={cpus}
#SBATCH --ntasks=1
#SBATCH --time={time}
{partition}#SBATCH --output={log}/%A_%a.out
set -u
INDEX=$((SLURM_ARRAY_TASK_ID + {offset}))
echo "$(date -u +%FT%TZ) task ${{SLURM_ARRAY_JOB_ID}}_${{SLURM_ARRAY_TASK_ID}} point $INDEX restart ${{SLURM_RESTART_COUNT:-0}} on $(hostname)"
{drum} sweep point {file} --index "$INDEX" --out {root} --threads "${{SLURM_CPUS_PER_TASK:-1}}" &
pid=$!
on_usr1() {{
    echo "$(date -u +%FT%TZ) USR1: asking drum to checkpoint"
    kill -USR1 "$pid" 2>/dev/null
    wait "$pid"; rc=$?
    if [ "$rc" -eq 75 ]; then
        echo "$(date -u +%FT%TZ) checkpointed; requeueing"
        scontrol requeue "${{SLURM_ARRAY_JOB_ID}}_${{SLURM_ARRAY_TASK_ID}}"
        exit 0
    fi
    exit "$rc"
}}
trap on_usr1 USR1
wait "$pid"; rc=$?
# `wait` returns early (status > 128) when USR1 arrives; the trap then runs.
while [ "$rc" -gt 128 ] && kill -0 "$pid" 2>/dev/null; do wait "$pid"; rc=$?; done
echo "$(date -u +%FT%TZ) drum exited with $rc"
exit "$rc"
"#,
        first = chunk.offset,
        last = chunk.offset + chunk.count - 1,
        offset = chunk.offset,
        lead = opt.signal_lead_s,
        cpus = opt.cpus_per_task,
        time = opt.time,
        log = log_dir.display(),
        drum = quote(&drum.display().to_string()),
        file = quote(&sweep_file.display().to_string()),
        root = quote(&root.display().to_string()),
    )
}

/// The collect job: runs `drum sweep collect` when every array task has ended.
pub fn collect_script(
    name: &str,
    drum: &Path,
    sweep_file: &Path,
    root: &Path,
    opt: &SlurmOptions,
) -> String {
    let partition = opt
        .partition
        .as_ref()
        .map_or(String::new(), |p| format!("#SBATCH --partition={p}\n"));
    format!(
        r#"#!/bin/bash
# drum sweep {name}: collect (submitted with --dependency=afterany on every array).
#SBATCH --job-name=drum-{name}-collect
#SBATCH --cpus-per-task=1
#SBATCH --ntasks=1
#SBATCH --time=00:30:00
{partition}#SBATCH --output={log}/collect_%j.out
{drum} sweep collect {file} --out {root}
"#,
        log = root.join("slurm").display(),
        drum = quote(&drum.display().to_string()),
        file = quote(&sweep_file.display().to_string()),
        root = quote(&root.display().to_string()),
    )
}

/// Slurm's array syntax for sorted ids: `0-3,5,7-9`.
pub fn compress(ids: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < ids.len() {
        let mut j = i;
        while j + 1 < ids.len() && ids[j + 1] == ids[j] + 1 {
            j += 1;
        }
        parts.push(if i == j {
            ids[i].to_string()
        } else {
            format!("{}-{}", ids[i], ids[j])
        });
        i = j + 1;
    }
    parts.join(",")
}

/// `MaxArraySize` from `scontrol show config` text (default 1001).
pub fn max_array_size(scontrol_config: &str) -> usize {
    scontrol_config
        .lines()
        .find_map(|l| {
            let (k, v) = l.split_once('=')?;
            (k.trim() == "MaxArraySize").then(|| v.trim().parse().ok())?
        })
        .unwrap_or(1001)
}

/// Job id from `sbatch --parsable` output (`123` or `123;cluster`).
pub fn parse_job_id(out: &str) -> Option<u64> {
    out.trim().split(';').next()?.trim().parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_respect_max_array_size_and_cover_every_point() {
        assert_eq!(
            chunks(2500, 1001),
            vec![
                ArrayChunk {
                    offset: 0,
                    count: 1001
                },
                ArrayChunk {
                    offset: 1001,
                    count: 1001
                },
                ArrayChunk {
                    offset: 2002,
                    count: 498
                },
            ]
        );
        assert_eq!(
            chunks(3, 1001),
            vec![ArrayChunk {
                offset: 0,
                count: 3
            }]
        );
        assert!(chunks(0, 1001).is_empty());
    }

    #[test]
    fn array_lists_and_config_parsing() {
        assert_eq!(compress(&[0, 1, 2, 3, 5, 7, 8, 9]), "0-3,5,7-9");
        assert_eq!(compress(&[4]), "4");
        assert_eq!(
            max_array_size("Foo = 1\nMaxArraySize            = 40\n"),
            40
        );
        assert_eq!(max_array_size("nothing"), 1001);
        assert_eq!(parse_job_id("123;cl\n"), Some(123));
    }

    #[test]
    fn array_script_has_the_directives_a_requeueable_task_needs() {
        let opt = SlurmOptions {
            partition: Some("debug".into()),
            time: "01:00:00".into(),
            cpus_per_task: 2,
            max_running: Some(4),
            signal_lead_s: 120,
            max_array_size: 1001,
        };
        let s = array_script(
            "a",
            Path::new("/bin/drum"),
            Path::new("/s/a.toml"),
            Path::new("/r"),
            &ArrayChunk {
                offset: 10,
                count: 5,
            },
            &[0, 1, 3],
            &opt,
        );
        for needle in [
            "#SBATCH --array=0-1,3%4\n",
            "#SBATCH --requeue\n",
            "#SBATCH --open-mode=append\n",
            "#SBATCH --signal=B:USR1@120\n",
            "#SBATCH --partition=debug\n",
            "INDEX=$((SLURM_ARRAY_TASK_ID + 10))",
            "scontrol requeue",
            "trap on_usr1 USR1",
        ] {
            assert!(s.contains(needle), "{needle}: {s}");
        }
    }
}
