//! The run directory `runs/<name>/`: created fresh, never overwritten without `--force`.

use std::path::{Path, PathBuf};

#[derive(Debug)]
pub struct RunDirError(pub String);

/// Files drum writes at the top of a run directory.
const RUN_FILES: &[&str] = &[
    "config.toml",
    "resolved.toml",
    "log.txt",
    "summary.csv",
    "events.csv",
    "events.mcap",
    "trajectory.h5",
    "trajectory.xdmf",
    "trajectory.h5.partial",
    "fit.json",
    "granule_size.png",
    "accretion_erosion.png",
];

/// Whether drum writes a file of this name in a run directory (or its
/// `checkpoints/`), counting the `.tmp` names of atomic writes.
fn is_run_file(name: &str, in_checkpoints: bool) -> bool {
    let name = name.strip_suffix(".tmp").unwrap_or(name);
    if in_checkpoints {
        let stem = name.strip_suffix(".h5").unwrap_or("");
        let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
        return stem
            .strip_prefix("rot_")
            .or_else(|| stem.strip_prefix("stop_step_"))
            .or_else(|| stem.strip_prefix("step_"))
            .is_some_and(digits);
    }
    RUN_FILES.contains(&name)
}

/// Sorts what is under `dir` into drum's own files (and folders) and the rest.
fn classify(dir: &Path, own: &mut Vec<PathBuf>, foreign: &mut Vec<PathBuf>) -> std::io::Result<()> {
    let mut entries: Vec<_> = std::fs::read_dir(dir)?.collect::<Result<_, _>>()?;
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        let path = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        let kind = e.file_type()?;
        if kind.is_dir() && name == "checkpoints" {
            for c in std::fs::read_dir(&path)? {
                let c = c?;
                let cname = c.file_name().to_string_lossy().into_owned();
                if c.file_type()?.is_file() && is_run_file(&cname, true) {
                    own.push(c.path());
                } else {
                    foreign.push(c.path());
                }
            }
            own.push(path);
        } else if kind.is_dir() && name.starts_with("resumed-from-") {
            classify(&path, own, foreign)?;
            own.push(path);
        } else if kind.is_file() && is_run_file(&name, false) {
            own.push(path);
        } else {
            foreign.push(path);
        }
    }
    Ok(())
}

/// Creates `dir` for a new run. An existing, non-empty directory is refused
/// unless `force`; with `force`, drum removes only the files it writes
/// itself (the names of the README's output table, checkpoints, resumed
/// runs), and refuses, naming them, a directory that holds anything else:
/// drum never deletes a file it did not write.
pub fn create(dir: &Path, force: bool) -> Result<PathBuf, RunDirError> {
    if dir.exists() {
        let non_empty = std::fs::read_dir(dir)
            .map_err(|e| RunDirError(format!("cannot read {}: {e}", dir.display())))?
            .next()
            .is_some();
        if non_empty && !force {
            return Err(RunDirError(format!(
                "run directory {} already exists and is not empty; pass --force to replace drum's files in it or --out to choose another",
                dir.display()
            )));
        }
        if non_empty {
            let (mut own, mut foreign) = (Vec::new(), Vec::new());
            classify(dir, &mut own, &mut foreign)
                .map_err(|e| RunDirError(format!("cannot read {}: {e}", dir.display())))?;
            if !foreign.is_empty() {
                let names: Vec<String> = foreign
                    .iter()
                    .take(5)
                    .map(|p| p.display().to_string())
                    .collect();
                let more = if foreign.len() > 5 {
                    format!(" and {} more", foreign.len() - 5)
                } else {
                    String::new()
                };
                return Err(RunDirError(format!(
                    "`--force`: {} holds files drum did not write ({}{more}); --force removes only drum's own outputs, so move those or choose another --out",
                    dir.display(),
                    names.join(", ")
                )));
            }
            for path in &own {
                let r = if path.is_dir() {
                    std::fs::remove_dir(path)
                } else {
                    std::fs::remove_file(path)
                };
                r.map_err(|e| RunDirError(format!("cannot remove {}: {e}", path.display())))?;
            }
        }
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| RunDirError(format!("cannot create {}: {e}", dir.display())))?;
    Ok(dir.to_path_buf())
}

/// Appends one line to the run's log.
pub fn log_line(dir: &Path, line: &str) {
    use std::io::Write;
    if let Ok(mut f) = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(dir.join("log.txt"))
    {
        let _ = writeln!(f, "{line}");
    }
}

/// The run directory a checkpoint belongs to: `<run>` for
/// `<run>/checkpoints/<stem>.h5`, else the checkpoint's folder.
pub fn run_of(ckpt: &Path) -> PathBuf {
    let parent = ckpt.parent().unwrap_or(Path::new("."));
    if parent.file_name().is_some_and(|n| n == "checkpoints") {
        parent.parent().unwrap_or(Path::new(".")).to_path_buf()
    } else {
        parent.to_path_buf()
    }
}

/// Where a resume writes by default: `<run>/resumed-from-<stem>` for
/// `<run>/checkpoints/<stem>.h5`, else next to the file.
pub fn resumed_out(ckpt: &Path) -> PathBuf {
    let stem = ckpt
        .file_stem()
        .map_or("checkpoint".into(), |s| s.to_string_lossy().to_string());
    run_of(ckpt).join(format!("resumed-from-{stem}"))
}
