//! The scriptable subcommands against the fixture link: output and exit codes as documented in `exit_code`.

use std::sync::Arc;
use std::time::Duration;

use console::cli;
use console::exit_code::Exit;
use console::link::fixture_link::FixtureLink;

/// Runs `console --fixture 5 <args>` in-process; returns (exit, stdout, stderr).
async fn run(args: &[&str]) -> (Exit, String, String) {
    let argv = ["console", "--fixture", "5"].iter().chain(args).copied();
    let cli = match cli::parse(argv) {
        Ok(c) => c,
        Err((e, msg)) => return (e, String::new(), msg),
    };
    let spec = match cli.robot_spec() {
        Ok(s) => s,
        Err(e) => return (Exit::BadData, String::new(), e.to_string()),
    };
    let link = Arc::new(FixtureLink::new(5, 100.0).with_delay(Duration::from_millis(1)));
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let exit = console::commands::run(
        &cli.command,
        link,
        &spec,
        Duration::from_millis(500),
        &mut out,
        &mut err,
    )
    .await;
    (
        exit,
        String::from_utf8_lossy(&out).into(),
        String::from_utf8_lossy(&err).into(),
    )
}

#[tokio::test]
async fn mode_commands_ack_refuse_or_are_unreachable() {
    let (e, out, _) = run(&["cmd", "r01", "estop"]).await;
    assert_eq!((e, out.trim()), (Exit::Ok, "estop → r01: ack"));
    let (e, _, err) = run(&["cmd", "r01", "rearm"]).await;
    assert_eq!(e, Exit::Refused, "a fresh robot is not e-stopped: {err}");
    assert!(err.contains("not in e-stop"), "{err}");
    let (e, _, err) = run(&["cmd", "ghost", "damp"]).await;
    assert_eq!(e, Exit::Unreachable, "{err}");
}

#[tokio::test]
async fn disturbances_validate_and_respect_hardware() {
    assert_eq!(run(&["push", "r01", "1,0,0"]).await.0, Exit::Ok);
    let (e, _, err) = run(&["push", "r01", "30,0,0"]).await;
    assert_eq!(
        e,
        Exit::Usage,
        "out of range is a usage error, nothing sent"
    );
    assert!(err.contains("at most 10 m/s"), "{err}");
    assert_eq!(
        run(&["flip", "r05", "--height", "0.5"]).await.0,
        Exit::Refused,
        "r05 is hardware"
    );
    assert_eq!(
        run(&["drop", "r02", "--height", "0.8", "--rpy", "90,0,0"])
            .await
            .0,
        Exit::Ok
    );
    assert_eq!(
        run(&["kick", "r03", "--impulse", "9000"]).await.0,
        Exit::Usage
    );
}

#[tokio::test]
async fn fleet_lists_every_robot_as_json() {
    let (e, out, _) = run(&["fleet", "--json"]).await;
    assert_eq!(e, Exit::Ok);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_default();
    let ids: Vec<&str> = v
        .as_array()
        .map(|a| a.iter().filter_map(|r| r["id"].as_str()).collect())
        .unwrap_or_default();
    assert_eq!(ids, ["r01", "r02", "r03", "r04", "r05"]);
    assert_eq!(v[0]["mode"], "recover");
}

#[tokio::test]
async fn logs_list_and_pull_with_checksum() {
    let (e, out, _) = run(&["logs", "list", "r02"]).await;
    assert_eq!(e, Exit::Ok);
    let name = out
        .lines()
        .next()
        .and_then(|l| l.split('\t').next())
        .unwrap_or_default()
        .to_string();
    assert!(name.ends_with(".mcap"), "{out}");
    let dir = std::env::temp_dir().join(format!("console-cli-pull-{}", std::process::id()));
    let dest = dir.display().to_string();
    let (e, out, err) = run(&["logs", "pull", "r02", &name, "--dest", &dest]).await;
    assert_eq!(e, Exit::Ok, "{err}");
    assert!(
        out.contains("verified") && err.contains("100%"),
        "{out} {err}"
    );
    let (e, _, _) = run(&["logs", "pull", "r02", "nope.mcap", "--dest", &dest]).await;
    assert_eq!(e, Exit::Usage);
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test]
async fn deploy_checks_the_file_and_reports_refusals() {
    let dir = std::env::temp_dir().join(format!("console-cli-deploy-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let bad = dir.join("bad.arsp");
    let _ = std::fs::write(&bad, b"not a policy");
    let (e, _, err) = run(&["deploy", "all", &bad.display().to_string()]).await;
    assert_eq!(e, Exit::BadData, "{err}");
    let good = dir.join("good.arsp");
    assert!(console::policy_info::write_test_policy(
        &good,
        &console::policy_info::default_spec(),
        "run-1"
    )
    .is_ok());
    let (e, out, err) = run(&["deploy", "r01", &good.display().to_string()]).await;
    assert_eq!((e, out.trim()), (Exit::Ok, "r01\tack"), "{err}");
    let (e, _, _) = run(&["rollback", "all"]).await;
    assert_eq!(e, Exit::Ok);
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test]
async fn deploy_checks_the_policy_against_the_robot_the_fleet_runs() {
    let dir = std::env::temp_dir().join(format!("console-cli-robot-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let a1 = sim::Robot::shipped_dir().join("a1.toml");
    let spec = console::policy_info::spec_of(&sim::Robot::load(&a1).unwrap());
    assert_eq!(spec.name, "a1");
    let policy = dir.join("a1.arspol");
    assert!(console::policy_info::write_test_policy(&policy, &spec, "a1-run").is_ok());
    let (p, a1) = (policy.display().to_string(), a1.display().to_string());
    // The default fleet runs aidin8: an A1 policy is refused before anything is sent.
    let (e, _, err) = run(&["deploy", "r01", &p]).await;
    assert_eq!(e, Exit::BadData, "{err}");
    assert!(
        err.contains("\"a1\"") && !err.contains("deploying"),
        "{err}"
    );
    // Told the fleet runs A1s, the console sends it; the fixture's robots are aidin8s and refuse it themselves.
    let (_, _, err) = run(&["--robot", &a1, "deploy", "r01", &p]).await;
    assert!(err.contains("deploying a1-run"), "{err}");
    assert!(err.contains("this robot is \"aidin8\""), "{err}");
    // A robot description that does not load is bad data, named.
    let missing = dir.join("missing.toml").display().to_string();
    let (e, _, err) = run(&["deploy", "r01", &p, "--robot", &missing]).await;
    assert_eq!(e, Exit::BadData);
    assert!(err.contains("missing.toml"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test]
async fn watch_prints_samples_and_times_out_on_silence() {
    let (e, out, _) = run(&["watch", "r01", "--count", "3"]).await;
    assert_eq!(e, Exit::Ok);
    assert_eq!(
        out.lines().filter(|l| l.starts_with("r01 mode=")).count(),
        3,
        "{out}"
    );
    let (e, _, _) = run(&["watch", "ghost"]).await;
    assert_eq!(e, Exit::Unreachable);
}

#[tokio::test]
async fn usage_errors_exit_2() {
    assert_eq!(run(&["cmd", "r01", "fly"]).await.0, Exit::Usage);
    assert_eq!(run(&["push", "r01"]).await.0, Exit::Usage);
}
