//! `trainer pipeline` killed (SIGKILL, no chance to write anything) between stages, then run again with the same
//! command: it skips the stages that finished, keeps their files as they were, and completes.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn pipeline(out: &Path) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_trainer"));
    cmd.args(["pipeline", "--preset", "tiny", "--out"]).arg(out);
    cmd
}

#[test]
fn a_pipeline_killed_between_stages_resumes_with_the_same_command() {
    let out = std::env::temp_dir().join(format!("ars-pipeline-kill-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let first = out.join("standup").join("summary.json");

    let mut child = pipeline(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !first.exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the pipeline ended before its first stage was written"
        );
        assert!(t0.elapsed() < Duration::from_secs(300), "no first stage");
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let record = std::fs::read_to_string(out.join("pipeline.json")).ok();
    assert!(
        !record.is_some_and(|r| r.contains("\"complete\": true")),
        "killed before the end"
    );
    let done_before: Vec<(String, Vec<u8>)> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| {
            let dir = e.ok()?.path();
            let summary = std::fs::read(dir.join("summary.json")).ok()?;
            Some((dir.file_name()?.to_string_lossy().into_owned(), summary))
        })
        .collect();
    assert!(!done_before.is_empty());

    let again = pipeline(&out).output().unwrap();
    let stdout = String::from_utf8_lossy(&again.stdout);
    assert!(
        again.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&again.stderr)
    );
    for (stage, summary) in &done_before {
        assert!(
            stdout.contains(&format!("{stage}: done earlier, skipped")),
            "{stage} is skipped: {stdout}"
        );
        let now = std::fs::read(out.join(stage).join("summary.json")).unwrap();
        assert_eq!(&now, summary, "{stage}'s summary is kept as it was");
    }
    let record = std::fs::read_to_string(out.join("pipeline.json")).unwrap();
    assert!(record.contains("\"complete\": true"));
    for stage in ["standup", "selector", "ars-s3", "ablation-nohip"] {
        assert!(out.join(stage).join("policy.arspol").exists(), "{stage}");
    }
    let _ = std::fs::remove_dir_all(&out);
}
