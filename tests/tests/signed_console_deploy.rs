//! `console deploy` to an agent started with `--trusted-keys` (the built binaries, fake backend, loopback peers): the
//! console sends `<policy>.sig` along, so a policy signed by the trusted key is acked and runs; the same bytes without
//! their `.sig` are refused `signature_required`, and signed by another key `bad_signature` (exit 3, the robot keeps its
//! policy); a `.sig` that does not parse is exit 5 before anything is sent. The deploy header says signed or unsigned.
//! An agent with trusted keys and no `--policy` skips the unsigned shipped default and starts without a policy.

use std::path::{Path, PathBuf};
use std::time::Duration;

use agent::policy::signature::signature_path;
use agent::policy::SecretKey;

use tests::agents::{AgentSpec, Fleet};
use tests::console_cli::{row, Console};
use tests::policies::write_policy;
use tests::topology::Topology;

const WITHIN: Duration = Duration::from_secs(60);

fn runs(console: &Console, policy: &str) {
    console
        .fleet_until(&format!("r1 on {policy}"), WITHIN, |rows| {
            row(rows, "r1").is_some_and(|r| r["online"] == true && r["policy_id"] == policy)
        })
        .expect("r1 reports the policy");
}

/// `dir/sub/<name of policy>` holding a copy of `policy`'s bytes (the same policy id), and nothing else.
fn copy_into(dir: &Path, sub: &str, policy: &Path) -> PathBuf {
    let to = dir.join(sub);
    std::fs::create_dir_all(&to).expect("mkdir");
    let name = policy.file_name().expect("a file name");
    let copy = to.join(name);
    std::fs::copy(policy, &copy).expect("copy");
    copy
}

fn sign(key: &SecretKey, policy: &Path) {
    let bytes = std::fs::read(policy).expect("policy bytes");
    key.sign(&bytes)
        .save(&signature_path(policy))
        .expect("signature saved");
}

/// The operators' key from `seed`, its public half saved as `dir/ops.pub` (the agent's `--trusted-keys`).
fn operator_key(dir: &Path, seed: u8) -> (SecretKey, PathBuf) {
    let ops = SecretKey::from_seed([seed; 32]);
    let keys = dir.join("ops.pub");
    ops.public().save(&keys).expect("public key saved");
    (ops, keys)
}

/// A test policy `dir/<name>.arspol` with its signature by `key` beside it.
fn signed_policy(dir: &Path, key: &SecretKey, name: &str, seed: u64) -> PathBuf {
    let p = write_policy(dir, name, seed, 64).expect("policy");
    sign(key, &p);
    p
}

#[test]
fn console_deploy_sends_the_signature_and_unsigned_policies_are_refused() {
    let scratch = tempfile::tempdir().expect("tempdir");
    let dir = scratch.path();
    let (ops, keys) = operator_key(dir, 41);
    // A `--policy` must be signed too: the agent refuses to start otherwise.
    let p0 = signed_policy(dir, &ops, "p0", 1);
    let p1 = signed_policy(dir, &ops, "p1", 2);

    let spec = AgentSpec::fake("r1")
        .with_policy(&p0)
        .with_trusted_keys(&keys);
    let fleet = Fleet::start(Topology::Peers, &[spec]).expect("agent starts");
    let console = fleet.console().expect("console binary");
    runs(&console, "p0");

    // The same bytes without a .sig: refused by the robot, which keeps p0.
    let unsigned = copy_into(dir, "unsigned", &p1);
    let run = console
        .run(&["deploy", "r1", &unsigned.display().to_string()])
        .expect("runs");
    run.expect_code(3);
    assert!(
        run.stdout.starts_with("r1\trefused: signature_required: "),
        "{}",
        run.describe()
    );
    assert!(
        run.stderr.contains("unsigned"),
        "the header says so: {}",
        run.describe()
    );
    runs(&console, "p0");

    // Signed by a key the robot does not trust.
    let stranger = copy_into(dir, "stranger", &p1);
    sign(&SecretKey::from_seed([42; 32]), &stranger);
    let run = console
        .run(&["deploy", "r1", &stranger.display().to_string()])
        .expect("runs");
    run.expect_code(3);
    assert!(
        run.stdout.starts_with("r1\trefused: bad_signature: "),
        "{}",
        run.describe()
    );

    // A .sig that does not parse is bad data, never dropped for an unsigned upload: nothing is sent.
    let garbled = copy_into(dir, "garbled", &p1);
    std::fs::write(signature_path(&garbled), "not a signature\n").expect("write");
    let run = console
        .run(&["deploy", "r1", &garbled.display().to_string()])
        .expect("runs");
    run.expect_code(5);
    assert!(
        run.stdout.is_empty() && run.stderr.contains("p1.arspol.sig"),
        "{}",
        run.describe()
    );
    runs(&console, "p0");

    // Signed by the trusted key: acked, and the robot runs it.
    let run = console
        .run(&["deploy", "r1", &p1.display().to_string()])
        .expect("runs");
    run.expect_code(0);
    assert_eq!(run.stdout.trim(), "r1\tack", "{}", run.describe());
    let header = format!("signed (key {})", ops.public().key_id());
    assert!(run.stderr.contains(&header), "{}", run.describe());
    runs(&console, "p1");
    drop(fleet);
}

/// The id of the policy an agent runs without `--policy`: the stem of the first shipped file that is there.
fn shipped_default() -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    agent::policy::SHIPPED_POLICIES
        .iter()
        .map(|p| root.join(p))
        .find(|p| p.exists())
        .and_then(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .expect("a shipped policy under policies/")
}

/// Without `--policy` an agent runs the shipped default (`policies/ars.arspol`, unsigned); with `--trusted-keys` it
/// skips that default instead of refusing to start, runs no policy, and takes a signed deploy.
#[test]
fn with_trusted_keys_the_unsigned_shipped_default_is_skipped() {
    let scratch = tempfile::tempdir().expect("tempdir");
    let dir = scratch.path();
    let (ops, keys) = operator_key(dir, 43);
    let p1 = signed_policy(dir, &ops, "p1", 2);

    let open = Fleet::start(Topology::Peers, &[AgentSpec::fake("r1")]).expect("agent starts");
    runs(&open.console().expect("console binary"), &shipped_default());
    drop(open);

    let spec = AgentSpec::fake("r1").with_trusted_keys(&keys);
    let fleet = Fleet::start(Topology::Peers, &[spec]).expect("agent starts without a policy");
    let console = fleet.console().expect("console binary");
    runs(&console, "none");
    let run = console
        .run(&["deploy", "r1", &p1.display().to_string()])
        .expect("runs");
    run.expect_code(0);
    runs(&console, "p1");
    drop(fleet);
}
