//! The official Python MCAP reader, as the logs' users open them.

use std::path::Path;
use std::process::Command;

/// Runs `tests/support/<script>` on `path`: its JSON, or its error. `install` names the packages it needs, which
/// `.ci/run` installs.
fn python_json(script: &str, path: &Path, install: &str) -> Result<serde_json::Value, String> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/support")
        .join(script);
    let out = Command::new("python3")
        .arg(&script)
        .arg(path)
        .output()
        .expect("python3 runs");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        !stderr.contains("No module named"),
        "the tests need python3 -m pip install {install}: {stderr}"
    );
    if out.status.success() {
        Ok(serde_json::from_slice(&out.stdout).expect("the script prints JSON"))
    } else {
        Err(stderr)
    }
}

/// What the official Python reader's `make_reader` makes of a file (`tests/support/read_mcap.py`): the messages it
/// iterates, or its error.
pub fn python_read(path: &Path) -> Result<serde_json::Value, String> {
    python_json("read_mcap.py", path, "mcap==1.6.0")
}

/// Every message of a log decoded as Foxglove would (`tests/support/read_foxglove.py`): per topic its count and,
/// for the Foxglove channels, frames and scene entities; or the decoder's error.
pub fn python_read_foxglove(path: &Path) -> Result<serde_json::Value, String> {
    python_json(
        "read_foxglove.py",
        path,
        "mcap==1.6.0 mcap-protobuf-support==0.6.0 foxglove-schemas-protobuf==0.4.0",
    )
}
