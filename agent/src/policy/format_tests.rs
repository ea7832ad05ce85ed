//! Policy file tests: exact round trips, and every malformed file refused with its own error.

use serde_json::{json, Value};

use super::format::seal;
use super::synth::{random_hierarchical, random_mlp};
use super::*;

const OBS: usize = 45;
const ACT: usize = 12;

fn spec() -> RobotSpec {
    RobotSpec {
        name: "aidin8".into(),
        obs_dim: OBS,
        act_dim: ACT,
    }
}

fn joints() -> Vec<String> {
    ["FL", "FR", "HL", "HR"]
        .iter()
        .flat_map(|leg| ["scap", "hip", "knee"].map(|j| format!("{leg}_{j}")))
        .collect()
}

fn meta() -> TrainingMeta {
    let mut extra = serde_json::Map::new();
    extra.insert("preset".into(), json!("cpu"));
    extra.insert("notes".into(), json!({"curriculum": [1, 2, 3]}));
    TrainingMeta {
        run_name: Some("ars-cpu-001".into()),
        task: Some("ars".into()),
        seed: Some(7),
        iterations: Some(3000),
        samples: Some(1_600_000_000),
        eval_success: Some(0.9),
        created_at: Some("2025-01-02T03:04:05Z".into()),
        extra,
    }
}

fn single_file() -> PolicyFile {
    let actor = random_mlp("actor", &[OBS, 16, 8, ACT], true, 1).expect("valid synthetic network");
    PolicyFile::new("aidin8", joints(), 0.1, Controller::single(actor), meta())
        .expect("valid policy")
}

fn hierarchical_file() -> PolicyFile {
    let controller =
        random_hierarchical(OBS, &[16, 8], ACT, 2, 3).expect("valid synthetic controller");
    PolicyFile::new("aidin8", joints(), 0.1, controller, TrainingMeta::default())
        .expect("valid policy")
}

fn good_bytes() -> Vec<u8> {
    single_file().to_bytes().expect("encodes")
}

fn header_len(bytes: &[u8]) -> usize {
    u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]) as usize
}

/// (header as JSON, blob) of a well-formed file.
fn split(bytes: &[u8]) -> (Value, Vec<u8>) {
    let h = header_len(bytes);
    let header = serde_json::from_slice(&bytes[16..16 + h]).expect("header of a good file parses");
    (header, bytes[16 + h..bytes.len() - 32].to_vec())
}

/// A correctly framed and checksummed file around arbitrary header bytes and blob.
fn frame(header: &[u8], blob: &[u8]) -> Vec<u8> {
    let mut body = MAGIC.to_vec();
    body.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    body.extend_from_slice(&(header.len() as u32).to_le_bytes());
    body.extend_from_slice(header);
    body.extend_from_slice(blob);
    seal(body)
}

fn rebuild(header: &Value, blob: &[u8]) -> Vec<u8> {
    frame(&serde_json::to_vec(header).expect("serialises"), blob)
}

fn load(bytes: &[u8]) -> Result<PolicyFile, PolicyError> {
    PolicyFile::from_bytes(bytes, &spec())
}

fn assert_same(a: &PolicyFile, b: &PolicyFile) {
    assert_eq!(a.robot(), b.robot());
    assert_eq!(a.joint_names(), b.joint_names());
    assert_eq!(a.action_scale(), b.action_scale());
    assert_eq!(a.training(), b.training());
    assert_eq!(a.controller().kind(), b.controller().kind());
    let (na, nb): (Vec<_>, Vec<_>) = (
        a.controller().networks().collect(),
        b.controller().networks().collect(),
    );
    assert_eq!(na.len(), nb.len());
    for (x, y) in na.iter().zip(&nb) {
        assert_eq!(x.name(), y.name());
        assert_eq!(x.widths(), y.widths());
        assert_eq!(x.normaliser(), y.normaliser());
        for l in 0..x.depth() {
            assert_eq!(x.layer(l), y.layer(l), "network {} layer {l}", x.name());
        }
    }
}

#[test]
fn round_trip_is_byte_identical_for_both_kinds() {
    for file in [single_file(), hierarchical_file()] {
        let bytes = file.to_bytes().expect("encodes");
        let loaded = load(&bytes).expect("own output loads");
        assert_same(&file, &loaded);
        assert_eq!(loaded.to_bytes().expect("encodes"), bytes);
        let obs: Vec<f32> = (0..OBS).map(|i| (i as f32 * 0.3).cos()).collect();
        let (mut a, mut b) = (vec![0.0; ACT], vec![0.0; ACT]);
        let ca = file
            .controller()
            .act(&obs, &mut file.controller().scratch(), &mut a);
        let cb = loaded
            .controller()
            .act(&obs, &mut loaded.controller().scratch(), &mut b);
        assert_eq!((ca, a), (cb, b));
    }
}

#[test]
fn save_then_load_gives_the_same_policy_and_io_errors_name_the_path() {
    let dir = std::env::temp_dir().join(format!("agent-policy-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("hier.policy");
    let file = hierarchical_file();
    file.save(&path).expect("saves");
    let loaded = PolicyFile::load(&path, &spec()).expect("loads");
    assert_same(&file, &loaded);
    assert!(
        !dir.join("hier.policy.tmp").exists(),
        "temporary file left behind"
    );
    let missing = dir.join("missing.policy");
    match PolicyFile::load(&missing, &spec()) {
        Err(e @ PolicyError::Io { .. }) => assert!(e.to_string().contains("missing.policy"), "{e}"),
        other => panic!("expected Io error, got {other:?}"),
    }
    std::fs::remove_dir_all(&dir).expect("cleanup");
}

#[test]
fn header_is_padded_so_the_blob_is_8_byte_aligned() {
    let bytes = good_bytes();
    assert_eq!((16 + header_len(&bytes)) % 8, 0);
}

#[test]
fn truncation_anywhere_is_reported_as_truncated() {
    let bytes = good_bytes();
    let h = header_len(&bytes);
    let n = bytes.len();
    for cut in [
        0,
        1,
        7,
        8,
        15,
        16,
        16 + h / 2,
        16 + h,
        16 + h + 4,
        (16 + h + n) / 2,
        n - 32,
        n - 1,
    ] {
        match load(&bytes[..cut]) {
            Err(PolicyError::Truncated {
                found, expected, ..
            }) => {
                assert_eq!(found, cut as u64);
                assert!(expected > found, "cut {cut}: expected {expected}");
            }
            other => panic!("cut at {cut}: expected Truncated, got {other:?}"),
        }
    }
}

#[test]
fn wrong_magic_is_refused() {
    let mut bytes = good_bytes();
    bytes[0] ^= 0x20;
    match load(&bytes) {
        Err(e @ PolicyError::BadMagic { .. }) => assert!(e.to_string().contains("ARSPOLCY"), "{e}"),
        other => panic!("expected BadMagic, got {other:?}"),
    }
}

#[test]
fn other_format_version_is_refused() {
    let mut bytes = good_bytes();
    bytes[8..12].copy_from_slice(&2u32.to_le_bytes());
    assert!(matches!(
        load(&bytes),
        Err(PolicyError::UnsupportedVersion {
            supported: 1,
            found: 2
        })
    ));
}

#[test]
fn oversize_file_and_header_are_refused_before_parsing() {
    let huge = vec![0u8; MAX_FILE_BYTES as usize + 1];
    assert!(
        matches!(load(&huge), Err(PolicyError::FileTooLarge { found, .. }) if found == MAX_FILE_BYTES + 1)
    );
    let mut bytes = good_bytes();
    bytes[12..16].copy_from_slice(&(2u32 << 20).to_le_bytes());
    assert!(
        matches!(load(&bytes), Err(PolicyError::HeaderTooLarge { found, .. }) if found == 2 << 20)
    );
    let (mut header, blob) = split(&good_bytes());
    header["blob_bytes"] = json!(u64::MAX);
    assert!(matches!(
        load(&rebuild(&header, &blob)),
        Err(PolicyError::FileTooLarge { .. })
    ));
}

#[test]
fn trailing_bytes_are_refused() {
    let mut bytes = good_bytes();
    bytes.push(0);
    assert!(matches!(
        load(&bytes),
        Err(PolicyError::TrailingBytes { .. })
    ));
}

#[test]
fn flipped_byte_in_blob_or_checksum_fails_the_checksum() {
    let good = good_bytes();
    let h = header_len(&good);
    for at in [16 + h, 16 + h + 101, good.len() - 33, good.len() - 1] {
        let mut bytes = good.clone();
        bytes[at] ^= 0x01;
        match load(&bytes) {
            Err(PolicyError::ChecksumMismatch { stored, computed }) => {
                assert_ne!(stored, computed);
                assert_eq!(stored.len(), 64);
            }
            other => panic!("flip at {at}: expected ChecksumMismatch, got {other:?}"),
        }
    }
}

#[test]
fn garbage_header_is_refused_as_json_or_utf8_error() {
    let (_, blob) = split(&good_bytes());
    assert!(matches!(
        load(&frame(b"{not json", &blob)),
        Err(PolicyError::HeaderJson { .. })
    ));
    assert!(matches!(
        load(&frame(b"[1,2,3]", &blob)),
        Err(PolicyError::HeaderJson { .. })
    ));
    assert!(matches!(
        load(&frame(b"{\"robot\": \"\xff\"}", &blob)),
        Err(PolicyError::HeaderNotUtf8 { valid_up_to: 11 })
    ));
    let (mut header, blob) = split(&good_bytes());
    header["extra_field"] = json!(1);
    match load(&rebuild(&header, &blob)) {
        Err(e @ PolicyError::HeaderJson { .. }) => {
            assert!(e.to_string().contains("extra_field"), "{e}")
        }
        other => panic!("expected HeaderJson, got {other:?}"),
    }
    let (mut header, blob) = split(&good_bytes());
    header["networks"][0]["activation"] = json!("relu");
    assert!(matches!(
        load(&rebuild(&header, &blob)),
        Err(PolicyError::HeaderJson { .. })
    ));
}

#[test]
fn robot_name_and_dimensions_must_match_the_robot() {
    let bytes = good_bytes();
    let mut other = spec();
    other.name = "spot".into();
    assert!(matches!(
        PolicyFile::from_bytes(&bytes, &other),
        Err(PolicyError::RobotMismatch { .. })
    ));
    let mut other = spec();
    other.obs_dim = 48;
    match PolicyFile::from_bytes(&bytes, &other) {
        Err(
            e @ PolicyError::ObsDimMismatch {
                expected: 48,
                found: 45,
            },
        ) => {
            assert!(
                e.to_string().contains("48") && e.to_string().contains("45"),
                "{e}"
            )
        }
        other => panic!("expected ObsDimMismatch, got {other:?}"),
    }
    let mut other = spec();
    other.act_dim = 8;
    assert!(matches!(
        PolicyFile::from_bytes(&bytes, &other),
        Err(PolicyError::ActDimMismatch {
            expected: 8,
            found: 12
        })
    ));
}

#[test]
fn network_widths_must_match_the_header_dimensions() {
    // Header says obs_dim 45 (matching the robot) but the network's input is 44: lengths made consistent.
    let (mut header, blob) = split(&good_bytes());
    header["networks"][0]["widths"][0] = json!(44);
    let shrink = 4 * (2 + 16); // one mean, one std, one weight per first-layer unit
    header["networks"][0]["length"] =
        json!(header["networks"][0]["length"].as_u64().unwrap_or(0) - shrink);
    header["blob_bytes"] = json!(blob.len() as u64 - shrink);
    let blob = &blob[..blob.len() - shrink as usize];
    assert!(matches!(
        load(&rebuild(&header, blob)),
        Err(PolicyError::InvalidNetwork { .. })
    ));
}

#[test]
fn non_finite_weights_are_refused_with_their_location() {
    let (header, blob) = split(&good_bytes());
    // Actor tensors: mean (45), std (45), then layers[0].weights.
    for (float_index, bad, tensor, index) in [
        (2 * OBS + 3, f32::NAN, "layers[0].weights", 3),
        (OBS + 1, f32::INFINITY, "normaliser.std", 1),
        (
            2 * OBS + OBS * 16 + 2,
            f32::NEG_INFINITY,
            "layers[0].bias",
            2,
        ),
    ] {
        let mut blob = blob.clone();
        blob[4 * float_index..4 * float_index + 4].copy_from_slice(&bad.to_le_bytes());
        match load(&rebuild(&header, &blob)) {
            Err(PolicyError::NonFinite {
                network,
                tensor: t,
                index: i,
                ..
            }) => {
                assert_eq!((network.as_str(), t.as_str(), i), ("actor", tensor, index))
            }
            other => panic!("expected NonFinite in {tensor}, got {other:?}"),
        }
    }
}

#[test]
fn non_positive_std_is_refused() {
    let (header, mut blob) = split(&good_bytes());
    blob[4 * OBS..4 * OBS + 4].copy_from_slice(&0.0f32.to_le_bytes());
    assert!(matches!(
        load(&rebuild(&header, &blob)),
        Err(PolicyError::InvalidNetwork { .. })
    ));
}

#[test]
fn widths_inconsistent_with_blob_are_refused() {
    let (mut header, blob) = split(&good_bytes());
    header["networks"][0]["widths"][2] = json!(9);
    match load(&rebuild(&header, &blob)) {
        Err(PolicyError::BlobLayout { network, reason }) => {
            assert_eq!(network, "actor");
            assert!(reason.contains("need"), "{reason}");
        }
        other => panic!("expected BlobLayout, got {other:?}"),
    }
    // Extra bytes in the blob that no network claims.
    let (mut header, mut blob) = split(&good_bytes());
    blob.extend_from_slice(&[0; 8]);
    header["blob_bytes"] = json!(blob.len());
    assert!(matches!(
        load(&rebuild(&header, &blob)),
        Err(PolicyError::BlobLength { .. })
    ));
    // A network range reaching past the blob.
    let (mut header, blob) = split(&good_bytes());
    header["networks"][0]["offset"] = json!(4);
    assert!(matches!(
        load(&rebuild(&header, &blob)),
        Err(PolicyError::BlobLayout { .. })
    ));
    // Misaligned offset.
    let (mut header, blob) = split(&good_bytes());
    header["networks"][0]["offset"] = json!(2);
    assert!(matches!(
        load(&rebuild(&header, &blob)),
        Err(PolicyError::BlobLayout { .. })
    ));
}

#[test]
fn overlapping_networks_are_refused() {
    let (mut header, blob) = split(&hierarchical_file().to_bytes().expect("encodes"));
    let first = header["networks"][1]["offset"].clone();
    header["networks"][2]["offset"] = first;
    assert!(matches!(
        load(&rebuild(&header, &blob)),
        Err(PolicyError::BlobLayout { .. })
    ));
}

#[test]
fn roles_must_fit_the_kind() {
    let (mut header, blob) = split(&good_bytes());
    header["kind"] = json!("hierarchical");
    assert!(matches!(
        load(&rebuild(&header, &blob)),
        Err(PolicyError::InvalidController { .. })
    ));
    let (mut header, blob) = split(&hierarchical_file().to_bytes().expect("encodes"));
    header["networks"][0]["role"] = json!("skill");
    assert!(matches!(
        load(&rebuild(&header, &blob)),
        Err(PolicyError::InvalidController { .. })
    ));
    let (mut header, blob) = split(&hierarchical_file().to_bytes().expect("encodes"));
    header["networks"][2]["name"] = header["networks"][1]["name"].clone();
    assert!(matches!(
        load(&rebuild(&header, &blob)),
        Err(PolicyError::InvalidController { .. })
    ));
}

#[test]
fn robot_description_is_validated() {
    let (mut header, blob) = split(&good_bytes());
    header["joint_names"] = json!(["a", "b"]);
    assert!(matches!(
        load(&rebuild(&header, &blob)),
        Err(PolicyError::InvalidRobot { .. })
    ));
    let (mut header, blob) = split(&good_bytes());
    header["action_scale"] = json!(-0.1);
    assert!(matches!(
        load(&rebuild(&header, &blob)),
        Err(PolicyError::InvalidRobot { .. })
    ));
}

#[test]
fn unknown_training_keys_survive_a_round_trip() {
    let (mut header, blob) = split(&good_bytes());
    header["training"]["reward_weights"] = json!([1.0, -5.0]);
    let loaded = load(&rebuild(&header, &blob)).expect("free-form metadata is accepted");
    assert_eq!(
        loaded.training().extra["reward_weights"],
        json!([1.0, -5.0])
    );
    assert_eq!(loaded.training().iterations, Some(3000));
    let (again, _) = split(&loaded.to_bytes().expect("encodes"));
    assert_eq!(again["training"], header["training"]);
}
