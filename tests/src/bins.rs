//! Where the agent, console and router binaries are.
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
    if let Some(dir) = std::env::var_os("ARS_BIN_DIR") {
        return in_dir(Path::new(&dir));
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
    in_dir(dir)
}

fn in_dir(dir: &Path) -> Result<Binaries, HarnessError> {
    let find = |name: &str| {
        let p = dir.join(name);
        if p.is_file() {
            Ok(p)
        } else {
            Err(HarnessError::MissingBinary(p))
        }
    };
    Ok(Binaries {
        agent: find("ars-agent")?,
        console: find("ars-console")?,
        router: find("ars-router")?,
    })
}
