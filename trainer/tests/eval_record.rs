//! `trainer eval --record`: the episodes that did not recover are written as logs Foxglove draws, and only those.

use std::collections::BTreeMap;
use std::sync::Arc;
use trainer::ars::eval::{evaluate, evaluate_recording, EvalConfig, Recording, RECORD_HZ};

fn topics(path: &std::path::Path) -> BTreeMap<String, usize> {
    let bytes = std::fs::read(path).unwrap();
    let mut counts = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        *counts.entry(m.unwrap().channel.topic.clone()).or_insert(0) += 1;
    }
    counts
}

#[test]
fn the_episodes_that_did_not_recover_are_recorded_and_read_back() {
    let robot = Arc::new(sim::Robot::aidin8().unwrap());
    let cfg = EvalConfig {
        episodes: 6,
        ..Default::default()
    };
    let dir = tempfile::tempdir().unwrap();
    let rec = Recording {
        dir: dir.path().join("failed"),
        all: false,
    };
    // The shipped ARS: the files are exactly the failures, and recording changes no outcome.
    let ars = agent::policy::PolicyFile::load(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../policies/ars.arspol"),
        &trainer::ars::policy_io::robot_spec(&robot),
    )
    .unwrap()
    .controller()
    .clone();
    let plain = evaluate(&ars, robot.clone(), &cfg);
    let (report, files) = evaluate_recording(&ars, robot.clone(), &cfg, Some(&rec)).unwrap();
    assert_eq!(report.successes, plain.successes);
    assert_eq!(files.len(), cfg.episodes - report.successes);

    // A limp robot never gets up: every episode is written, a sample every 1/50 s of the 5.5 s.
    let limp = trainer::reference::scripted::limp();
    let rec = Recording {
        dir: dir.path().join("limp"),
        all: false,
    };
    let (report, files) = evaluate_recording(&limp, robot.clone(), &cfg, Some(&rec)).unwrap();
    assert_eq!((report.successes, files.len()), (0, cfg.episodes));
    let samples = ((cfg.window + cfg.hold) * RECORD_HZ).round() as usize;
    for f in &files {
        let t = topics(f);
        assert_eq!(t["ars/sim/eval/scene"], 1, "{t:?}");
        for topic in [
            "ars/sim/eval/tf",
            "ars/sim/eval/state",
            "ars/sim/eval/contacts",
        ] {
            assert!(t[topic].abs_diff(samples) <= 1, "{topic}: {t:?}");
        }
    }

    // With `all`, every episode.
    let rec = Recording {
        dir: dir.path().join("all"),
        all: true,
    };
    let (_, files) = evaluate_recording(&ars, robot, &cfg, Some(&rec)).unwrap();
    assert_eq!(files.len(), cfg.episodes);
}
