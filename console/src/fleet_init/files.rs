//! Writing the fleet's files without ever losing one: a file is written under a temporary name, flushed, and only
//! then put in place — linked when it must be new (which fails rather than replace a file that appeared meanwhile),
//! renamed over the old one when it is a generated file that changed. Keys and passwords are created 0600, their
//! folders 0700.

use std::fs::{File, OpenOptions};
use std::io::{ErrorKind, Write};
use std::path::{Path, PathBuf};

use super::FleetError;

/// Mode of private keys and password files.
pub const SECRET: u32 = 0o600;
/// Mode of certificates and configs.
pub const PUBLIC: u32 = 0o644;
/// Mode of `certs/` and `credentials/`.
pub const PRIVATE_DIR: u32 = 0o700;

fn io<'a>(action: &'static str, path: &'a Path) -> impl FnOnce(std::io::Error) -> FleetError + 'a {
    move |source| FleetError::Io {
        action,
        path: path.to_path_buf(),
        source,
    }
}

/// Pretty JSON and a newline, so that the same content always gives the same bytes.
pub fn json_text<T: serde::Serialize>(value: &T) -> String {
    // The fleet's types are strings, numbers, booleans and lists of them: they always serialise.
    let mut text = serde_json::to_string_pretty(value).expect("plain data serialises");
    text.push('\n');
    text
}

/// The file's bytes, `None` when there is none.
pub fn read(path: &Path) -> Result<Option<Vec<u8>>, FleetError> {
    match std::fs::read(path) {
        Ok(b) => Ok(Some(b)),
        Err(e) if e.kind() == ErrorKind::NotFound => Ok(None),
        Err(e) => Err(io("read", path)(e)),
    }
}

/// Whether `path` exists (as anything).
pub fn exists(path: &Path) -> Result<bool, FleetError> {
    match std::fs::symlink_metadata(path) {
        Ok(_) => Ok(true),
        Err(e) if e.kind() == ErrorKind::NotFound => Ok(false),
        Err(e) => Err(io("look at", path)(e)),
    }
}

/// Creates directory `path` (and its parents) with `mode` unless it exists.
pub fn make_dir(path: &Path, mode: u32) -> Result<(), FleetError> {
    let mut b = std::fs::DirBuilder::new();
    b.recursive(true);
    #[cfg(unix)]
    std::os::unix::fs::DirBuilderExt::mode(&mut b, mode);
    #[cfg(not(unix))]
    let _ = mode;
    b.create(path).map_err(io("create directory", path))
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp"))
}

/// `bytes` in a fresh temporary file beside `path`, created with `mode` and flushed to the disk.
fn write_temp(path: &Path, bytes: &[u8], mode: u32) -> Result<PathBuf, FleetError> {
    let tmp = temp_path(path);
    // A temporary left by an interrupted run is ours to replace.
    match std::fs::remove_file(&tmp) {
        Err(e) if e.kind() != ErrorKind::NotFound => Err(io("remove", &tmp)(e)),
        _ => Ok(()),
    }?;
    let mut o = OpenOptions::new();
    o.write(true).create_new(true);
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::mode(&mut o, mode);
    #[cfg(not(unix))]
    let _ = mode;
    let mut f = o.open(&tmp).map_err(io("create", &tmp))?;
    f.write_all(bytes).map_err(io("write", &tmp))?;
    f.sync_all().map_err(io("flush", &tmp))?;
    Ok(tmp)
}

/// Creates `path` holding `bytes` (mode `mode`); an existing file is an error, never replaced.
pub fn create_new(path: &Path, bytes: &[u8], mode: u32) -> Result<(), FleetError> {
    let tmp = write_temp(path, bytes, mode)?;
    let linked = match std::fs::hard_link(&tmp, path) {
        // A file system without hard links: a rename, after a look that nothing is there.
        Err(e) if e.kind() != ErrorKind::AlreadyExists && !exists(path)? => {
            std::fs::rename(&tmp, path)
        }
        r => r,
    };
    let removed = match std::fs::remove_file(&tmp) {
        Err(e) if e.kind() == ErrorKind::NotFound => Ok(()),
        r => r,
    };
    linked.map_err(io("create", path))?;
    removed.map_err(io("remove", &tmp))?;
    sync_dir(path)
}

/// Puts `bytes` at `path` (mode `mode`) unless it holds them already; `true` when it wrote.
pub fn replace(path: &Path, bytes: &[u8], mode: u32) -> Result<bool, FleetError> {
    if read(path)?.as_deref() == Some(bytes) {
        return Ok(false);
    }
    let tmp = write_temp(path, bytes, mode)?;
    std::fs::rename(&tmp, path).map_err(io("replace", path))?;
    sync_dir(path)?;
    Ok(true)
}

/// Takes group and other access away from an existing secret; `true` when it had some.
pub fn tighten(path: &Path) -> Result<bool, FleetError> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(path)
            .map_err(io("look at", path))?
            .permissions()
            .mode();
        if mode & 0o077 != 0 {
            std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode & 0o700))
                .map_err(io("restrict the mode of", path))?;
            return Ok(true);
        }
    }
    #[cfg(not(unix))]
    let _ = path;
    Ok(false)
}

/// Flushes the directory holding `path`, so that its new entry survives a power loss.
fn sync_dir(path: &Path) -> Result<(), FleetError> {
    #[cfg(unix)]
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        File::open(dir)
            .and_then(|d| d.sync_all())
            .map_err(io("flush directory", dir))?;
    }
    #[cfg(not(unix))]
    let _ = path;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn create_new_never_replaces_and_replace_writes_only_changes() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("a.key");
        create_new(&p, b"one", SECRET).expect("created");
        assert!(create_new(&p, b"two", SECRET).is_err(), "never replaced");
        assert_eq!(std::fs::read(&p).expect("read"), b"one");
        assert!(!replace(&p, b"one", SECRET).expect("same"));
        assert!(replace(&p, b"three", SECRET).expect("changed"));
        assert_eq!(std::fs::read(&p).expect("read"), b"three");
        assert!(!dir.path().join(".a.key.tmp").exists());
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = |p: &Path| std::fs::metadata(p).expect("meta").permissions().mode() & 0o777;
            assert_eq!(mode(&p), 0o600);
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o644)).expect("chmod");
            assert!(tighten(&p).expect("tightened"));
            assert_eq!(mode(&p), 0o600);
            assert!(!tighten(&p).expect("already tight"));
        }
    }
}
