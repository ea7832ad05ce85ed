//! Where the agent, console, router and trainer binaries are.
//!
//! They are this package's own binaries (`ars-agent` and `ars-console` are `agent/src/bin/agent.rs` and
//! `console/src/main.rs` compiled here; see `tests/Cargo.toml`), so `cargo test -p tests` builds them, with the same
//! features, before it runs any integration test. Cargo tells integration tests their paths (`CARGO_BIN_EXE_*`), but not
//! this library or the benchmark binary, so the harness looks beside its own executable: `<target>/<profile>/deps/<test>`
//! or `<target>/<profile>/<bench>`. `ARS_BIN_DIR=<dir>` points elsewhere.

use std::path::{Path, PathBuf};

use crate::HarnessError;

/// Paths of the binaries the cross-process tests run.
#[derive(Clone, Debug)]
pub struct Binaries {
    pub agent: PathBuf,
    pub console: PathBuf,
    pub router: PathBuf,
}

/// The binaries (they must exist: `cargo test -p tests` builds them; for the benchmark, `cargo build -p tests --bins`).
pub fn binaries() -> Result<Binaries, HarnessError> {
    in_dir(&bin_dir()?)
}

/// The trainer binary, `ars-trainer` (built with this package's default feature `net`; apart from [`Binaries`] so that
/// a `--no-default-features` build, which has none, still finds the others).
pub fn trainer_binary() -> Result<PathBuf, HarnessError> {
    find(&bin_dir()?, "ars-trainer")
}

fn bin_dir() -> Result<PathBuf, HarnessError> {
    if let Some(dir) = std::env::var_os("ARS_BIN_DIR") {
        return Ok(PathBuf::from(dir));
    }
    let exe = std::env::current_exe()?;
    let mut dir = exe
        .parent()
        .ok_or_else(|| HarnessError::Build(format!("{} has no parent", exe.display())))?;
    if dir.file_name().is_some_and(|n| n == "deps") {
        dir = dir
            .parent()
            .ok_or_else(|| HarnessError::Build("deps has no parent".into()))?;
    }
    Ok(dir.to_path_buf())
}

fn find(dir: &Path, name: &str) -> Result<PathBuf, HarnessError> {
    let p = dir.join(name);
    if p.is_file() {
        Ok(p)
    } else {
        Err(HarnessError::MissingBinary(p))
    }
}

fn in_dir(dir: &Path) -> Result<Binaries, HarnessError> {
    Ok(Binaries {
        agent: find(dir, "ars-agent")?,
        console: find(dir, "ars-console")?,
        router: find(dir, "ars-router")?,
    })
}
