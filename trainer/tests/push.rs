//! `trainer push` against in-process agents on loopback Zenoh: the eval gate (missing, stale, below threshold), a
//! canary that passes (a fake runtime that reports recoveries) and rolls out to the rest, a canary that fails (the
//! real runtime on the simulated robot with a zero-output policy, which cannot get up) and is rolled back while the
//! rest get nothing, a hardware canary with no real recoveries, and signatures sent to a robot with trusted keys.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, SystemTime};

use agent::client::{CanaryPlan, FallSource, Outcome};
use agent::fake_link::FakeLink;
use agent::link::{Applied, Command, Event, EventKind, Refusal, RobotLink, Snapshot};
use agent::net_config::NetConfig;
use agent::node::{Node, NodeConfig};
use agent::policy::signature::signature_path;
use agent::policy::synth::SplitMix64;
use agent::policy::{
    Activation, Controller, Layer, Mlp, PolicyFile, RobotSpec, SecretKey, TrainingMeta, TrustedKeys,
};
use agent::protocol::{RefusalCode, RobotId};
use agent::robot::{Clock, SimBackend, SimBackendConfig};
use agent::runtime::{Runtime, RuntimeConfig};
use trainer::deploy::push::{check_eval, push, PushArgs, PushError, Targets};

fn robot() -> Arc<sim::Robot> {
    Arc::new(sim::Robot::aidin8().expect("shipped robot"))
}

fn spec() -> RobotSpec {
    RobotSpec {
        name: "aidin8".into(),
        obs_dim: sim::OBS_DIM,
        act_dim: sim::ACTION_DIM,
    }
}

fn meta(eval_success: Option<f64>) -> TrainingMeta {
    TrainingMeta {
        eval_success,
        ..TrainingMeta::default()
    }
}

fn file(controller: Controller, eval_success: Option<f64>) -> PolicyFile {
    PolicyFile::new(
        "aidin8",
        robot().config.joints.clone(),
        sim::action::ACTION_SCALE,
        controller,
        meta(eval_success),
    )
    .expect("valid policy")
}

/// Small random weights: small, finite actions.
fn tame(seed: u64, eval_success: Option<f64>) -> PolicyFile {
    let mut rng = SplitMix64::new(seed);
    let widths = [45usize, 16, 12];
    let layers = widths
        .windows(2)
        .map(|w| Layer {
            weights: (0..w[0] * w[1]).map(|_| 0.01 * rng.next_signed()).collect(),
            bias: vec![0.0; w[1]],
        })
        .collect();
    let actor = Mlp::new("actor", widths.to_vec(), Activation::Elu, None, layers).expect("net");
    file(Controller::single(actor), eval_success)
}

/// Every output zero: q_des = q, the robot goes limp and can never get up.
fn zero_output(eval_success: Option<f64>) -> PolicyFile {
    let actor = agent::policy::synth::zero_mlp("actor", &[45, 16, 12]).expect("net");
    file(Controller::single(actor), eval_success)
}

fn endpoint() -> String {
    agent::loopback::free_endpoint().expect("a free port")
}

fn id(s: &str) -> RobotId {
    RobotId::new(s).expect("valid id")
}

async fn node(name: &str, ep: &str, link: Arc<dyn RobotLink>, keys: Option<TrustedKeys>) -> Node {
    let mut cfg = NodeConfig::new(id(name), spec(), NetConfig::loopback(&[ep], &[]));
    cfg.trusted_keys = keys.map(Arc::new);
    Node::start(cfg, link).await.expect("node starts")
}

fn args(policy: &Path, to: &str, canary: Option<(&str, u32, f64)>, eps: &[&String]) -> PushArgs {
    let eps: Vec<&str> = eps.iter().map(|e| e.as_str()).collect();
    PushArgs {
        policy: policy.to_path_buf(),
        to: Targets::parse(to).expect("targets"),
        canary: canary.map(|(c, falls, timeout)| {
            (
                id(c),
                CanaryPlan {
                    falls,
                    recover_timeout: Duration::from_secs_f64(timeout),
                    settle: Duration::from_millis(50),
                    ..CanaryPlan::for_robot(&robot())
                },
            )
        }),
        min_success: 0.5,
        second_engine: None,
        spec: spec(),
        net: NetConfig::loopback(&[], &eps),
        operator: "trainer".into(),
        discovery: Duration::from_secs(5),
        timeout: Duration::from_secs(5),
    }
}

fn save(dir: &Path, name: &str, f: &PolicyFile) -> PathBuf {
    let p = dir.join(name);
    f.save(&p).expect("policy saved");
    p
}

/// A fake runtime that falls when dropped and gets up when told to recover, as a good policy would.
struct Recovering(FakeLink);

impl RobotLink for Recovering {
    fn command(&self, cmd: Command, timeout: Duration) -> Result<Applied, Refusal> {
        let recover = matches!(cmd, Command::Recover);
        let dropped = matches!(cmd, Command::Disturb(sim::Disturbance::Drop { .. }));
        let r = self.0.command(cmd, timeout)?;
        if dropped {
            self.0.push_event(EventKind::FallDetected);
        }
        if recover {
            self.0.push_event(EventKind::Recovered { duration_s: 1.5 });
        }
        Ok(r)
    }
    fn snapshot(&self) -> Snapshot {
        self.0.snapshot()
    }
    fn drain_events(&self, out: &mut Vec<Event>) {
        self.0.drain_events(out)
    }
    fn stage_policy(&self, id: String, p: PolicyFile, t: Duration) -> Result<Applied, Refusal> {
        self.0.stage_policy(id, p, t)
    }
    fn rollback_policy(&self, t: Duration) -> Result<Applied, Refusal> {
        self.0.rollback_policy(t)
    }
    fn policy_id(&self) -> String {
        self.0.policy_id()
    }
}

fn outcome<'a>(r: &'a trainer::deploy::push::PushReport, robot: &str) -> &'a Outcome {
    &r.outcomes
        .iter()
        .find(|o| o.robot.as_str() == robot)
        .unwrap_or_else(|| panic!("no outcome for {robot}: {:?}", r.outcomes))
        .outcome
}

#[test]
fn the_eval_gate_needs_a_current_report_at_the_threshold() {
    let dir = tempfile::tempdir().expect("tempdir");
    let f = tame(1, None);
    let p = save(dir.path(), "policy.arspol", &f);
    let e = check_eval(&p, &f, 0.5).expect_err("no evidence");
    assert!(
        matches!(e, PushError::NoEval { .. }) && e.to_string().contains("trainer eval"),
        "{e}"
    );

    // eval.json as `trainer eval --json` writes it (only the fields the gate reads matter).
    let eval = dir.path().join("eval.json");
    std::fs::write(
        &eval,
        r#"{"success_rate": 0.4, "config": {"episodes": 50}}"#,
    )
    .expect("eval");
    let e = check_eval(&p, &f, 0.5).expect_err("below");
    assert!(
        e.to_string().contains("40.0 %") && e.to_string().contains("50.0 %"),
        "{e}"
    );
    std::fs::write(
        &eval,
        r#"{"success_rate": 0.9, "config": {"episodes": 50}}"#,
    )
    .expect("eval");
    let ok = check_eval(&p, &f, 0.5).expect("passes");
    assert_eq!((ok.success_rate, ok.episodes), (0.9, Some(50)));

    // A report older than the policy is about other bytes.
    let old = SystemTime::now() - Duration::from_secs(3600);
    std::fs::File::options()
        .write(true)
        .open(&eval)
        .and_then(|f| f.set_modified(old))
        .expect("backdate");
    let e = check_eval(&p, &f, 0.5).expect_err("stale");
    assert!(e.to_string().contains("older than the policy"), "{e}");

    // summary.json from `trainer train`.
    std::fs::write(
        dir.path().join("summary.json"),
        r#"{"eval": {"success_rate": 0.75, "config": {"episodes": 200}}}"#,
    )
    .expect("summary");
    assert_eq!(
        check_eval(&p, &f, 0.5).expect("summary").episodes,
        Some(200)
    );

    // The policy's own metadata wins over the files, and is held to the threshold.
    let low = tame(1, Some(0.2));
    assert!(matches!(
        check_eval(&p, &low, 0.5),
        Err(PushError::BelowThreshold { .. })
    ));
    assert!(matches!(
        check_eval(&p, &f, 1.5),
        Err(PushError::BadThreshold(_))
    ));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_passing_canary_is_followed_by_the_rest_of_the_fleet() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = save(dir.path(), "good.arspol", &tame(2, Some(0.95)));
    let (e1, e2) = (endpoint(), endpoint());
    let l1 = Arc::new(Recovering(FakeLink::new("p0")));
    let l2 = Arc::new(FakeLink::new("p0"));
    let n1 = node("r1", &e1, l1.clone(), None).await;
    let n2 = node("r2", &e2, l2.clone(), None).await;
    let report = push(&args(&p, "all", Some(("r1", 3, 5.0)), &[&e1, &e2]))
        .await
        .expect("push runs");
    assert!(report.ok(), "{:#?}", report.lines());
    match outcome(&report, "r1") {
        Outcome::Deployed {
            previous,
            canary: Some(c),
        } => {
            assert_eq!(previous, "p0");
            assert_eq!((c.source, c.recoveries.len()), (FallSource::Simulated, 3));
        }
        other => panic!("canary: {other:?}"),
    }
    assert!(outcome(&report, "r2").ok());
    assert_eq!(
        (l1.policy_id(), l2.policy_id()),
        ("good".into(), "good".into())
    );
    // Three drops and three recovers reached the canary, in that order.
    let cmds: Vec<String> =
        l1.0.applied_commands()
            .iter()
            .map(|c| format!("{c:?}"))
            .collect();
    assert_eq!(cmds.len(), 6, "{cmds:?}");
    assert!(
        cmds[0].starts_with("Disturb(Drop") && cmds[1] == "Recover",
        "{cmds:?}"
    );
    assert_eq!(
        report.lines()[0].split(':').next(),
        Some("r1"),
        "canary first"
    );
    n1.close().await.expect("close");
    n2.close().await.expect("close");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_policy_that_cannot_get_up_fails_the_canary_and_is_rolled_back() {
    let dir = tempfile::tempdir().expect("tempdir");
    // The metadata claims a good evaluation; only the canary can tell.
    let p = save(dir.path(), "limp.arspol", &zero_output(Some(0.9)));
    let backend = SimBackend::new(
        robot(),
        SimBackendConfig {
            clock: Clock::Wall,
            ..SimBackendConfig::default()
        },
    )
    .expect("sim backend");
    let (runtime, handle) = Runtime::spawn(
        Box::new(backend),
        Some(("p0".into(), tame(3, None))),
        RuntimeConfig::default(),
    )
    .expect("runtime");
    let handle = Arc::new(handle);
    let (e1, e2) = (endpoint(), endpoint());
    let n1 = node("r1", &e1, handle.clone(), None).await;
    let l2 = Arc::new(FakeLink::new("p0"));
    let n2 = node("r2", &e2, l2.clone(), None).await;
    let report = push(&args(&p, "all", Some(("r1", 2, 4.0)), &[&e1, &e2]))
        .await
        .expect("push runs");
    assert!(!report.ok());
    match outcome(&report, "r1") {
        Outcome::RolledBack { reason, restored } => {
            assert_eq!(restored, "p0");
            assert!(
                reason.contains("fall 1 of 2") && reason.contains("no recovery"),
                "{reason}"
            );
        }
        other => panic!("canary: {other:?}"),
    }
    assert!(matches!(outcome(&report, "r2"), Outcome::NotSent { .. }));
    assert_eq!(handle.policy_id(), "p0");
    assert_eq!(l2.policy_id(), "p0", "the rest never got it");
    n1.close().await.expect("close");
    n2.close().await.expect("close");
    drop(handle);
    runtime.shutdown().expect("control thread stops");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_hardware_canary_without_real_recoveries_fails_clearly() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = save(dir.path(), "hw.arspol", &tame(4, Some(0.9)));
    let ep = endpoint();
    let link = Arc::new(FakeLink::hardware("p0"));
    let n = node("r1", &ep, link.clone(), None).await;
    let report = push(&args(&p, "r1", Some(("r1", 1, 1.0)), &[&ep]))
        .await
        .expect("push runs");
    match outcome(&report, "r1") {
        Outcome::RolledBack { reason, .. } => {
            assert!(
                reason.contains("hardware robot") && reason.contains("recovery 1 of 1"),
                "{reason}"
            )
        }
        other => panic!("canary: {other:?}"),
    }
    assert_eq!(link.policy_id(), "p0");
    n.close().await.expect("close");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_robot_with_trusted_keys_takes_the_signed_policy_and_refuses_the_unsigned_one() {
    let dir = tempfile::tempdir().expect("tempdir");
    let key = SecretKey::from_seed([42; 32]);
    let trusted = TrustedKeys::new(vec![key.public()], dir.path()).expect("key");
    let ep = endpoint();
    let link = Arc::new(FakeLink::new("p0"));
    let n = node("r1", &ep, link.clone(), Some(trusted)).await;
    let unsigned = save(dir.path(), "plain.arspol", &tame(5, Some(0.9)));
    let report = push(&args(&unsigned, "r1", None, &[&ep]))
        .await
        .expect("push runs");
    assert!(
        matches!(
            outcome(&report, "r1"),
            Outcome::Refused {
                code: RefusalCode::SignatureRequired,
                ..
            }
        ),
        "{:?}",
        report.lines()
    );
    assert_eq!(link.policy_id(), "p0");
    let signed = save(dir.path(), "signed.arspol", &tame(6, Some(0.9)));
    let bytes = std::fs::read(&signed).expect("read");
    key.sign(&bytes)
        .save(&signature_path(&signed))
        .expect("sig");
    let report = push(&args(&signed, "r1", None, &[&ep]))
        .await
        .expect("push runs");
    assert!(report.ok(), "{:?}", report.lines());
    assert_eq!(report.signed_by, Some(key.public().key_id()));
    assert_eq!(link.policy_id(), "signed");
    // A robot that is not there is reported, not waited on forever.
    let report = push(&PushArgs {
        discovery: Duration::from_millis(300),
        ..args(&signed, "r9", None, &[&ep])
    })
    .await
    .expect("push runs");
    assert!(matches!(
        outcome(&report, "r9"),
        Outcome::Unreachable { .. }
    ));
    n.close().await.expect("close");
}
