//! Files that a reader, or a process restarted after a kill or a power loss, must never see half-written: the
//! bytes go to `<path>.tmp` and are flushed to the disk, the file is renamed over `path` (a rename within one
//! directory is atomic), and the directory is flushed so that the rename itself survives a power loss.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Which step failed, on which file.
#[derive(Debug, thiserror::Error)]
#[error("cannot {action} {}: {source}", path.display())]
pub struct WriteError {
    pub action: &'static str,
    pub path: PathBuf,
    #[source]
    pub source: std::io::Error,
}

fn step<T>(action: &'static str, path: &Path, r: std::io::Result<T>) -> Result<T, WriteError> {
    r.map_err(|source| WriteError {
        action,
        path: path.to_path_buf(),
        source,
    })
}

/// Writes `bytes` to `path` atomically and durably.
pub fn write(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let mut file = step("create", &tmp, File::create(&tmp))?;
    step("write", &tmp, file.write_all(bytes))?;
    // Without this a power loss after the rename can leave `path` empty: the rename reaches the disk first.
    step("flush to disk", &tmp, file.sync_all())?;
    drop(file);
    step("rename into place", path, std::fs::rename(&tmp, path))?;
    sync_dir(path)
}

/// Flushes the directory holding `path`, so that its new entry is on the disk.
#[cfg(unix)]
fn sync_dir(path: &Path) -> Result<(), WriteError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let d = step("open directory", dir, File::open(dir))?;
    step("flush directory", dir, d.sync_all())
}

/// Directories cannot be opened as files here; the rename is as durable as the platform makes it.
#[cfg(not(unix))]
fn sync_dir(_path: &Path) -> Result<(), WriteError> {
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_the_file_whole_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("atomic-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("state.json");
        write(&path, b"first").unwrap();
        write(&path, b"second, longer").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second, longer");
        assert!(!dir.join("state.json.tmp").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_missing_directory_is_named_in_the_error() {
        let path = std::env::temp_dir()
            .join(format!("atomic-file-missing-{}", std::process::id()))
            .join("x");
        let e = write(&path, b"x").unwrap_err();
        assert_eq!(e.action, "create");
        assert!(e.to_string().contains("x.tmp"), "{e}");
    }
}
