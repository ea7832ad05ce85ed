//! TestBackend render tests: the fleet table, the detail view, the empty state and the panels, from fixture
//! states, asserted on the text in the buffer.

use std::path::PathBuf;
use std::time::Duration;

use console::app::App;
use console::keymap::{Action, RobotKey};
use console::link::fixture::FixtureFleet;
use console::link::messages::{LoopStats, Mode, StateSample, Update, NUM_JOINTS};
use console::panels::Outcome;
use console::policy_info::default_spec;
use console::views;
use ratatui::backend::TestBackend;
use ratatui::Terminal;

fn render(app: &App, w: u16, h: u16) -> String {
    let mut t = match Terminal::new(TestBackend::new(w, h)) {
        Ok(t) => t,
        Err(e) => panic!("test backend: {e}"),
    };
    if let Err(e) = t.draw(|f| views::draw(f, app)) {
        panic!("draw: {e}");
    }
    let buf = t.backend().buffer();
    let mut s = String::new();
    for y in 0..buf.area.height {
        for x in 0..buf.area.width {
            s.push_str(buf[(x, y)].symbol());
        }
        s.push('\n');
    }
    s
}

fn sample(robot: &str, mode: Mode, height: f32, upright: bool) -> StateSample {
    StateSample {
        robot: robot.into(),
        mode,
        policy_id: "ars-aidin8-v3".into(),
        base_height: height,
        roll: if upright { 0.0 } else { 3.1 },
        pitch: 0.0,
        projected_gravity: [0.0, 0.0, if upright { -1.0 } else { 1.0 }],
        q: [0.0; NUM_JOINTS],
        tau: [2.0; NUM_JOINTS],
        tau_limit: [20.0; NUM_JOINTS],
        loop_stats: LoopStats {
            p50_us: 2500.0,
            p99_us: 2541.0,
            max_us: 2733.0,
            missed: 2,
        },
        lease_holder: Some("ops-anna".into()),
        simulated: true,
        latency: Some(Duration::from_micros(1500)),
    }
}

fn app_with(samples: &[StateSample]) -> App {
    let mut app = App::new(default_spec(), PathBuf::from("/tmp/unused"));
    for (k, s) in samples.iter().enumerate() {
        app.on_update(
            &Update::State(Box::new(s.clone())),
            Duration::from_millis(20 * k as u64),
        );
    }
    app.now = Duration::from_millis(20 * samples.len() as u64);
    app
}

#[test]
fn empty_fleet_shows_the_waiting_message() {
    let app = app_with(&[]);
    let text = render(&app, 100, 20);
    assert!(text.contains("No robots on the network yet"), "{text}");
    assert!(text.contains("0/0 online"), "{text}");
}

#[test]
fn fleet_table_shows_ids_modes_heights_and_uprightness() {
    let app = app_with(&[
        sample("r01", Mode::Recover, 0.42, true),
        sample("r02", Mode::Estop, 0.11, false),
        sample("r03", Mode::Damp, 0.16, true),
    ]);
    let text = render(&app, 110, 12);
    for needle in [
        "r01",
        "r02",
        "r03",
        "recover",
        "ESTOP",
        "damp",
        "0.42m",
        "0.11m",
        "NO",
        "ops-anna",
        "1.5ms",
        "3/3 online",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    // Ordered by id by default.
    let (p1, p3) = (text.find("r01"), text.find("r03"));
    assert!(p1 < p3, "{text}");
}

#[test]
fn filter_that_matches_nothing_says_so() {
    let mut app = app_with(&[sample("r01", Mode::Recover, 0.42, true)]);
    app.filter = "zzz".into();
    let text = render(&app, 100, 10);
    assert!(
        text.contains("No robot matches the filter \"zzz\""),
        "{text}"
    );
}

#[test]
fn sort_column_is_marked_in_the_header() {
    let mut app = app_with(&[sample("r01", Mode::Recover, 0.42, true)]);
    app.handle(Action::NextSortColumn);
    app.handle(Action::ReverseSort);
    let text = render(&app, 110, 8);
    assert!(text.contains("mode ▼"), "{text}");
}

#[test]
fn offline_robots_are_shown_offline() {
    let mut app = app_with(&[sample("r01", Mode::Recover, 0.42, true)]);
    app.on_update(
        &Update::Gone {
            robot: "r01".into(),
        },
        Duration::from_secs(1),
    );
    let text = render(&app, 110, 8);
    assert!(
        text.contains("offline") && text.contains("0/1 online"),
        "{text}"
    );
}

#[test]
fn detail_view_shows_charts_events_and_loop_stats() {
    let mut fleet = FixtureFleet::new(2);
    let mut app = App::new(default_spec(), PathBuf::from("/tmp/unused"));
    let mut out = Vec::new();
    // 4 s at 50 Hz: r01 starts falling at t = 3 s, is down at 3.6 s and still mostly on its side at 4 s.
    for k in 0..200 {
        let t = k as f64 * 0.02;
        fleet.tick(t, &mut out);
        for u in out.drain(..) {
            app.on_update(&u, Duration::from_secs_f64(t));
        }
    }
    app.handle(Action::Enter);
    let text = render(&app, 140, 44);
    for needle in [
        "r01",
        "recover",
        "base height (m)",
        "roll / pitch (rad)",
        "joint torque (N·m)",
        "hip − knee torque",
        "±20",
        "fall detected",
        "control loop",
        "period p99",
        "2540 µs",
        "NOT UPRIGHT",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    // Braille chart dots are drawn.
    assert!(
        text.chars().any(|c| ('\u{2801}'..='\u{28FF}').contains(&c)),
        "{text}"
    );
}

#[test]
fn detail_of_a_robot_without_samples_says_so() {
    let mut app = App::new(default_spec(), PathBuf::from("/tmp/unused"));
    app.on_update(
        &Update::Appeared {
            robot: "r09".into(),
        },
        Duration::ZERO,
    );
    app.handle(Action::Enter);
    let text = render(&app, 120, 40);
    assert!(
        text.contains("no samples yet") && text.contains("no events yet"),
        "{text}"
    );
}

#[test]
fn help_overlay_lists_the_keys() {
    let mut app = app_with(&[]);
    app.handle(Action::ToggleHelp);
    let text = render(&app, 120, 40);
    assert!(
        text.contains("E-STOP") && text.contains("re-arm from e-stop"),
        "{text}"
    );
}

#[test]
fn confirmation_dialog_and_feedback_line_render() {
    let mut app = app_with(&[sample("r02", Mode::Estop, 0.11, false)]);
    app.handle(Action::Robot(RobotKey::Rearm));
    let text = render(&app, 110, 14);
    assert!(
        text.contains("Re-arm r02 from e-stop?") && text.contains("[y] yes"),
        "{text}"
    );
    app.handle(Action::No);
    app.on_outcome(Outcome::Replied {
        robot: "r02".into(),
        command: "recover",
        result: Ok(console::link::messages::Reply::Refused(
            "e-stop latched; rearm first".into(),
        )),
    });
    let text = render(&app, 110, 14);
    assert!(
        text.contains("recover → r02: refused: e-stop latched; rearm first"),
        "{text}"
    );
}

#[test]
fn disturb_panel_shows_the_validation_message() {
    let mut app = app_with(&[sample("r01", Mode::Recover, 0.42, true)]);
    app.handle(Action::OpenDisturb);
    app.handle(Action::Right); // push
    for _ in 0..7 {
        app.handle(Action::Backspace);
    }
    for c in "40,0,0".chars() {
        app.handle(Action::Char(c));
    }
    app.handle(Action::Enter);
    let text = render(&app, 120, 30);
    assert!(
        text.contains("[push]") && text.contains("push Δv must be at most 10 m/s"),
        "{text}"
    );
}

#[test]
fn logs_panel_shows_files_progress_and_saved_path() {
    let mut app = app_with(&[sample("r01", Mode::Recover, 0.42, true)]);
    app.handle(Action::OpenLogs);
    let entries = FixtureFleet::new(1).logs("r01").unwrap_or_default();
    let name = entries[0].name.clone();
    app.on_outcome(Outcome::LogsListed {
        robot: "r01".into(),
        result: Ok(entries),
    });
    app.handle(Action::Enter);
    app.on_outcome(Outcome::PullProgress {
        robot: "r01".into(),
        progress: console::link::messages::PullProgress {
            done: 150_000,
            total: 300_000,
        },
    });
    let text = render(&app, 120, 30);
    assert!(
        text.contains(&name) && text.contains("292 KiB") && text.contains("146 / 292 KiB"),
        "{text}"
    );
    assert!(text.contains("50%"), "gauge shows the ratio:\n{text}");
    app.on_outcome(Outcome::Pulled {
        robot: "r01".into(),
        result: Ok(console::link::messages::PulledLog {
            path: PathBuf::from("/data/r01_x.mcap"),
            bytes: 300_000,
            resumed_from: 131_072,
            sha256: "ab".into(),
        }),
    });
    let text = render(&app, 120, 30);
    assert!(
        text.contains("checksum verified (resumed at 128 KiB); saved to /data/r01_x.mcap"),
        "{text}"
    );
}

#[test]
fn deploy_panel_shows_policy_metadata_and_choices() {
    let dir = std::env::temp_dir().join(format!("console-render-deploy-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join("p.arsp");
    assert!(console::policy_info::write_test_policy(&path, &default_spec(), "run-2026-12").is_ok());
    let mut app = app_with(&[sample("r01", Mode::Recover, 0.42, true)]);
    app.default_policy = path.display().to_string();
    app.handle(Action::OpenDeploy);
    app.handle(Action::Enter);
    let text = render(&app, 130, 40);
    for needle in [
        "run-2026-12",
        "aidin8",
        "obs 45 → act 12",
        "actor: 45-16-12",
        "success 93.0 %",
        "signature unsigned",
        "c → canary r01",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
