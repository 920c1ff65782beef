//! The run directory `runs/<name>/`: created fresh, never overwritten without `--force`.

use std::path::{Path, PathBuf};

#[derive(Debug)]
pub struct RunDirError(pub String);

/// Creates `dir` for a new run. An existing, non-empty directory is refused
/// unless `force`, in which case its previous run files are removed first.
pub fn create(dir: &Path, force: bool) -> Result<PathBuf, RunDirError> {
    if dir.exists() {
        let non_empty = std::fs::read_dir(dir)
            .map_err(|e| RunDirError(format!("cannot read {}: {e}", dir.display())))?
            .next()
            .is_some();
        if non_empty && !force {
            return Err(RunDirError(format!(
                "run directory {} already exists and is not empty; pass --force to overwrite it or --out to choose another",
                dir.display()
            )));
        }
        if non_empty {
            std::fs::remove_dir_all(dir)
                .map_err(|e| RunDirError(format!("cannot clear {}: {e}", dir.display())))?;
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
