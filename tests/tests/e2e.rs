//! End to end: three simulated agents (`agent --backend sim`, real control threads) and the `console` binary's
//! scriptable subcommands and `trainer push` against them — through a router, and as peers. Every step asserts the
//! exit code (console: 0 ok, 2 usage, 3 refused, 4 unreachable, 5 bad data; trainer: 0 when every robot runs the
//! policy, else 1) and the JSON or lines the binary prints.
//!
//! The policy rollouts go through [`deploy_step`], by `console deploy` and by `trainer push`.

use std::path::Path;
use std::time::Duration;

use sha2::{Digest, Sha256};

use tests::agents::{AgentSpec, Fleet};
use tests::console_cli::{online_ids, row, Console};
use tests::mcap_read::read_log;
use tests::observer::{connect, rid, wait_robots};
use tests::policies::{tame_policy_bytes, truncated, write_policy};
use tests::router::Router;
use tests::topology::Topology;
use tests::trainer_cli::{write_eval_report, Canary, Trainer};

const IDS: [&str; 3] = ["r1", "r2", "r3"];
const WITHIN: Duration = Duration::from_secs(60);
/// The trainer's canary: one simulated fall (a drop onto the back), 3 s to get up.
const CANARY_FALLS: u32 = 1;
const RECOVER_TIMEOUT_S: f64 = 3.0;

/// How a policy reaches the robots in this test.
#[derive(Clone, Copy, Debug)]
enum DeployVia<'a> {
    /// `console deploy <target> <file> [--canary <id>]`.
    Console(&'a Console),
    /// `trainer push <file> --to <target> [--canary <id> --falls K]`.
    Trainer(&'a Trainer),
}

/// Deploys `policy` to `target` (`r1` or `all`), canary first if given; returns (exit code, stdout).
fn deploy_step(via: DeployVia, target: &str, policy: &Path, canary: Option<&str>) -> (i32, String) {
    match via {
        DeployVia::Console(console) => {
            let file = policy.display().to_string();
            let mut args = vec!["deploy", target, file.as_str()];
            if let Some(c) = canary {
                args.extend(["--canary", c]);
            }
            let run = console.run(&args).expect("console runs");
            (run.code, run.stdout)
        }
        DeployVia::Trainer(trainer) => {
            let canary = canary.map(|robot| Canary {
                robot,
                falls: CANARY_FALLS,
            });
            let run = trainer.push(policy, target, canary).expect("trainer runs");
            (run.code, run.stdout)
        }
    }
}

/// The policy each robot runs, once `console fleet` shows every robot online with `want` (robot, policy id).
fn policies_are(console: &Console, want: &[(&str, &str)]) {
    console
        .fleet_until(&format!("policies {want:?}"), WITHIN, |rows| {
            online_ids(rows) == ids()
                && want
                    .iter()
                    .all(|(id, p)| row(rows, id).is_some_and(|r| r["policy_id"] == *p))
        })
        .expect("fleet converges");
}

fn ids() -> Vec<String> {
    IDS.iter().map(|s| s.to_string()).collect()
}

fn policies_on(console: &Console, want: &str) -> Vec<serde_json::Value> {
    console
        .fleet_until(&format!("every robot on {want}"), WITHIN, |rows| {
            online_ids(rows) == ids() && rows.iter().all(|r| r["policy_id"] == want)
        })
        .expect("fleet converges")
}

/// The whole operator session against three agents on `topology`.
fn drive_three_agents(topology: Topology) {
    let scratch = tempfile::tempdir().expect("tempdir");
    let p0 = write_policy(scratch.path(), "p0", 1, 64).expect("policy");
    let p1 = write_policy(scratch.path(), "p1", 2, 64).expect("policy");
    let specs: Vec<AgentSpec> = IDS
        .iter()
        .map(|id| AgentSpec::sim(id).with_policy(&p0))
        .collect();
    let fleet = Fleet::start(topology, &specs).expect("agents start");
    let console = fleet.console().expect("console binary");

    // The fleet: three simulated robots online, running p0.
    let rows = policies_on(&console, "p0");
    for id in IDS {
        let r = row(&rows, id).expect("listed");
        assert_eq!(r["simulated"], true, "{r}");
        assert!(r["age_s"].as_f64().is_some_and(|a| a < 5.0), "{r}");
    }

    // Mode commands: acks, a refusal (e-stop is latched), and the re-arm.
    for (robot, verb) in [
        ("r1", "stand"),
        ("r1", "recover"),
        ("r1", "damp"),
        ("r2", "estop"),
    ] {
        let run = console.run(&["cmd", robot, verb]).expect("runs");
        run.expect_code(0);
        assert!(run.stdout.contains("ack"), "{}", run.describe());
    }
    let refused = console.run(&["cmd", "r2", "stand"]).expect("runs");
    refused.expect_code(3);
    assert!(refused.stderr.contains("refused"), "{}", refused.describe());
    console
        .run(&["cmd", "r2", "rearm"])
        .expect("runs")
        .expect_code(0);
    let rows = console.fleet().expect("fleet");
    assert_eq!(
        row(&rows, "r2").map(|r| r["mode"].clone()),
        Some("damp".into())
    );

    // Disturbances: a kick is acked; an absurd one is a usage error and is never sent.
    console
        .run(&["kick", "r3", "--dir", "45", "--impulse", "40"])
        .expect("runs")
        .expect_code(0);
    let absurd = console
        .run(&["kick", "r3", "--impulse", "1e9"])
        .expect("runs");
    absurd.expect_code(2);

    // A robot nobody runs is unreachable.
    let mut quick = console.clone();
    quick.timeout_s = 1.0;
    quick
        .run(&["cmd", "r9", "stand"])
        .expect("runs")
        .expect_code(4);

    // Someone else's lease: the console's command is refused (exit 3) until it is released.
    let rt = tokio::runtime::Runtime::new().expect("tokio");
    let ann = rt
        .block_on(connect(&fleet.net_config(), "ann", WITHIN))
        .expect("observer connects");
    rt.block_on(wait_robots(&ann, &ids(), WITHIN))
        .expect("observer sees the fleet");
    let r3 = rid("r3").expect("id");
    rt.block_on(ann.acquire_lease(&r3, Duration::from_secs(20)))
        .expect("ann takes r3's lease");
    let held = console.run(&["cmd", "r3", "stand"]).expect("runs");
    held.expect_code(3);
    assert!(
        held.stderr.contains("ann"),
        "the refusal names the holder: {}",
        held.describe()
    );
    rt.block_on(ann.release_lease(&r3)).expect("released");
    console
        .run(&["cmd", "r3", "stand"])
        .expect("runs")
        .expect_code(0);

    // Policies by the console: one robot, then all with a canary (the console's canary is the first to ack); a
    // truncated file is rejected before anything is sent (exit 5).
    let by_console = DeployVia::Console(&console);
    let (code, out) = deploy_step(by_console, "r1", &p1, None);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("r1\tack"), "{out}");
    let (code, out) = deploy_step(by_console, "all", &p1, Some("r2"));
    assert_eq!(code, 0, "{out}");
    let acked: Vec<&str> = out.lines().filter(|l| l.ends_with("\tack")).collect();
    if acked.len() != 3 {
        // Which robots a console saw right after: a robot gone from the network, or one the deploy missed.
        let fleet = console.run(&["fleet"]).map(|r| r.describe());
        panic!(
            "deploy all acked {} of 3:\n{out}\nthe fleet right after: {fleet:?}",
            acked.len()
        );
    }
    assert!(out.starts_with("r2\t"), "the canary goes first: {out}");
    policies_on(&console, "p1");
    let half = scratch.path().join("half.arspol");
    std::fs::write(&half, truncated(&tame_policy_bytes(3, 64).expect("bytes"))).expect("write");
    let (code, out) = deploy_step(by_console, "r1", &half, None);
    assert_eq!(code, 5, "{out}");
    policies_on(&console, "p1");

    // Policies by `trainer push`, behind its eval gate (an eval.json beside the policy, written after it).
    let pushed = scratch.path().join("push");
    std::fs::create_dir_all(&pushed).expect("mkdir");
    let p2 = write_policy(&pushed, "p2", 4, 64).expect("policy");
    write_eval_report(&p2, 0.9, 50).expect("eval report");
    let mut trainer = fleet.trainer().expect("trainer binary");
    trainer.recover_timeout_s = RECOVER_TIMEOUT_S;
    let by_trainer = DeployVia::Trainer(&trainer);
    let (code, out) = deploy_step(by_trainer, "r1", &p2, None);
    assert_eq!((code, out.trim()), (0, "r1: deployed (was p1)"), "{out}");
    policies_are(&console, &[("r1", "p2"), ("r2", "p1"), ("r3", "p1")]);
    // To all behind canary r2, which must get up after a drop onto its back. The tame test policy cannot (its
    // actions are near zero: the robot lies where it lands), so this is the failure path: the canary is rolled back
    // to what it ran, nobody else gets the policy, and the push fails (exit 1).
    let (code, out) = deploy_step(by_trainer, "all", &p2, Some("r2"));
    assert_eq!(code, 1, "{out}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 3, "one line per robot: {out}");
    assert!(
        lines[0].starts_with("r2: rolled back to p1: canary failed: ")
            && lines[0].contains("simulated fall 1 of 1: no recovery within 3s"),
        "the canary goes first and is rolled back: {out}"
    );
    let mut rest = lines[1..].to_vec();
    rest.sort_unstable();
    assert_eq!(
        rest,
        [
            "r1: not sent: canary r2 did not pass",
            "r3: not sent: canary r2 did not pass"
        ],
        "{out}"
    );
    policies_are(&console, &[("r1", "p2"), ("r2", "p1"), ("r3", "p1")]);

    // Logs: list, pull (verified), and the pulled file is an MCAP of this robot's states.
    let list = console
        .run(&["logs", "list", "r1", "--json"])
        .expect("runs");
    list.expect_code(0);
    let entries = list.json().expect("json");
    let first = entries
        .as_array()
        .and_then(|a| a.first())
        .unwrap_or_else(|| panic!("r1 lists a log: {}", list.describe()));
    let name = first["name"].as_str().expect("name").to_string();
    assert!(
        name.ends_with(".mcap") && first["bytes"].as_u64() > Some(0),
        "{first}"
    );
    let dest = scratch.path().join("pulled");
    let dest_s = dest.display().to_string();
    let pull = console
        .run(&["logs", "pull", "r1", &name, "--dest", &dest_s])
        .expect("runs");
    pull.expect_code(0);
    let line = pull.stdout.trim();
    let (path, rest) = line
        .split_once('\t')
        .unwrap_or_else(|| panic!("{}", pull.describe()));
    let printed = rest
        .strip_prefix("sha256 ")
        .and_then(|r| r.strip_suffix(" verified"))
        .unwrap_or_else(|| panic!("{}", pull.describe()));
    let bytes = std::fs::read(path).expect("pulled file");
    let local: String = Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(local, printed);
    let log = read_log(Path::new(path)).expect("readable MCAP");
    assert!(log.states.len() >= 5, "{} states", log.states.len());
    // Ticks never go back (two samples may share one when the loaded machine delays the control thread).
    assert!(log
        .states
        .windows(2)
        .all(|w| w[1].seq > w[0].seq && w[1].tick >= w[0].tick));
    console
        .run(&["logs", "pull", "r1", "nope.mcap", "--dest", &dest_s])
        .expect("runs")
        .expect_code(2);

    // Watch: three state lines of r1.
    let watch = console.run(&["watch", "r1", "--count", "3"]).expect("runs");
    watch.expect_code(0);
    let lines = watch
        .stdout
        .lines()
        .filter(|l| l.starts_with("r1 mode="))
        .count();
    assert_eq!(lines, 3, "{}", watch.describe());

    rt.block_on(async { ann.close().await.ok() });
    drop(fleet);
}

#[test]
fn console_drives_three_agents_through_a_router() {
    let router = Router::start().expect("router starts");
    drive_three_agents(Topology::ViaRouter {
        router: router.endpoint.clone(),
    });
}

#[test]
fn console_drives_three_agents_as_peers() {
    drive_three_agents(Topology::Peers);
}
