//! Output paths checked before any work starts: a file's folder exists and takes a new
//! file, the file is not a folder, and an existing file is kept unless `--force` is
//! given; an output folder is created (or is a writable folder) and the files it
//! will hold are checked the same way.
//!
//! Without this, a command would simulate for minutes and then fail to write, or
//! silently overwrite a picture someone kept. This module writes nothing but the
//! folders it is asked to create and a probe file it removes at once.

use super::CliError;
use std::path::{Path, PathBuf};

/// `path` (given by `option`) can be written as a new file: its folder exists and
/// takes files, it is not a folder, and it does not exist unless `force`.
pub fn file(option: &str, path: &Path, force: bool) -> Result<(), CliError> {
    if path.is_dir() {
        return Err(CliError::Usage(format!(
            "{option} '{}' is a folder: give a file name",
            path.display()
        )));
    }
    let folder = folder_of(path);
    if !folder.is_dir() {
        return Err(CliError::Usage(format!(
            "{option} '{}': the folder '{}' does not exist (create it first)",
            path.display(),
            folder.display()
        )));
    }
    writable(option, path, &folder)?;
    if path.exists() && !force {
        return Err(CliError::Usage(format!(
            "{option} '{}' already exists: give --force to overwrite it, or another name",
            path.display()
        )));
    }
    Ok(())
}

/// `dir` (given by `option`) is a folder that takes files, created if missing (with
/// its parents), and none of `names` in it exists unless `force`.
pub fn folder(option: &str, dir: &Path, names: &[&str], force: bool) -> Result<(), CliError> {
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::Usage(format!(
            "{option} '{}' is a file, not a folder",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir).map_err(|e| {
        CliError::Usage(format!(
            "{option} '{}': cannot create the folder: {e}",
            dir.display()
        ))
    })?;
    writable(option, dir, dir)?;
    for name in names {
        let p = dir.join(name);
        if p.exists() && !force {
            return Err(CliError::Usage(format!(
                "{option} '{}' already holds {name}: give --force to overwrite it, or another folder",
                dir.display()
            )));
        }
    }
    Ok(())
}

/// The folder a file goes into (`.` for a bare name).
fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// `folder` takes a new file: a probe is created there and removed at once (the
/// permission bits do not say it, e.g. for root or a read-only file system).
fn writable(option: &str, path: &Path, folder: &Path) -> Result<(), CliError> {
    let probe = folder.join(format!(".grains-write-probe-{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(CliError::Usage(format!(
            "{option} '{}': the folder '{}' does not take new files: {e}",
            path.display(),
            folder.display()
        ))),
    }
}
