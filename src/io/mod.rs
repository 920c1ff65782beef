//! Writers. Physics never touches a file; writers never change the state.
//! Every file is written to a temporary name in the same directory and renamed.

pub mod checkpoint;
pub mod events_mcap;
pub mod run_dir;
pub mod run_writer;
pub mod summary;
pub mod toml_text;
pub mod trajectory;

use std::path::Path;

/// Writes `bytes` to `path` via `path.tmp` + rename, so a crash never leaves a
/// half-written file under the final name.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    {
        use std::io::Write;
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}
