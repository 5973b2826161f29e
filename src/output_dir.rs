//! Output folders: the marker that says a folder holds granudem's own
//! output, the checks that never let a user's files be overwritten, and
//! files written whole or not at all.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};

/// Name of the marker file that says a folder holds granudem's own output.
pub const MARKER: &str = ".granudem-output";

/// Refuses, before any work, a folder `prepare_output_dir` would refuse.
pub fn check_output_dir(dir: &Path) -> Result<()> {
    if dir.exists() {
        if !dir.is_dir() {
            return Err(Error::input("--out", dir.display(), "exists and is not a folder"));
        }
        let marked = dir.join(MARKER).exists();
        let empty = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?.next().is_none();
        if !marked && !empty {
            return Err(Error::input(
                "--out",
                dir.display(),
                "the folder exists, is not empty and was not written by granudem; choose another --out or empty it",
            ));
        }
    }
    Ok(())
}

/// Makes `dir` ready for output. A folder that exists, is not empty and
/// does not hold granudem's marker is refused (the user's files are never
/// overwritten); one that holds earlier output of granudem is reused, and
/// the overwrite is announced.
pub fn prepare_output_dir(dir: &Path, quiet: bool) -> Result<()> {
    check_output_dir(dir)?;
    if dir.join(MARKER).exists() && !quiet {
        eprintln!("note: replacing earlier granudem output in {}", dir.display());
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    write_atomic(&dir.join(MARKER), b"granudem output folder\n")
}

/// Writes a file via a temporary name and a rename: never a partial file.
/// The temporary name is this process's and this call's own
/// (`NAME.PID.K.partial`), so writers of the same file at once never share it.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    static CALLS: AtomicU64 = AtomicU64::new(0);
    let k = CALLS.fetch_add(1, Ordering::Relaxed);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp: PathBuf = path.with_file_name(format!("{name}.{}.{k}.partial", std::process::id()));
    let mut f = std::fs::File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
    f.write_all(bytes).map_err(|e| Error::io(&tmp, e))?;
    f.sync_all().ok();
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}
