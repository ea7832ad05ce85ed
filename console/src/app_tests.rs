//! The app state machine driven by actions, updates and outcomes: the right request for each key, and
//! confirmation before the actions that need it (rearm, deploy, rollback).

use std::path::PathBuf;
use std::time::Duration;

use crate::app::{App, Screen, Tone};
use crate::keymap::{Action, KeyContext, RobotKey};
use crate::link::fixture::FixtureFleet;
use crate::link::messages::{
    DeployOutcome, DeployTargets, Disturbance, OperatorCommand, Reply, Update,
};
use crate::panels::{Outcome, Panel, Request};
use crate::policy_info::{default_spec, write_test_policy};

/// An app that has seen two rounds of a 5-robot fixture (r05 is the "hardware" one).
fn app() -> App {
    let mut app = App::new(default_spec(), PathBuf::from("/tmp/unused"));
    let mut fleet = FixtureFleet::new(5);
    let mut out = Vec::new();
    for k in 0..2 {
        fleet.tick(f64::from(k) * 0.02, &mut out);
    }
    for u in &out {
        app.on_update(u, Duration::from_millis(40));
    }
    app
}

fn send(robot: &str, command: OperatorCommand) -> Option<Request> {
    Some(Request::Send {
        robot: robot.into(),
        command,
    })
}

#[test]
fn first_robot_is_selected_and_keys_command_it() {
    let mut a = app();
    assert_eq!(a.selected.as_deref(), Some("r01"));
    assert_eq!(
        a.handle(Action::Robot(RobotKey::Recover)),
        send("r01", OperatorCommand::Recover)
    );
    a.handle(Action::Down);
    assert_eq!(
        a.handle(Action::Robot(RobotKey::Damp)),
        send("r02", OperatorCommand::Damp)
    );
    a.handle(Action::Enter);
    assert_eq!(a.screen, Screen::Detail("r02".into()));
    assert_eq!(
        a.handle(Action::Robot(RobotKey::Stand)),
        send("r02", OperatorCommand::Stand)
    );
    a.handle(Action::Back);
    assert_eq!(a.screen, Screen::Fleet);
}

#[test]
fn rearm_waits_for_confirmation() {
    let mut a = app();
    assert_eq!(a.handle(Action::Robot(RobotKey::Rearm)), None);
    assert_eq!(a.key_context(), KeyContext::Confirm);
    assert!(matches!(&a.panel, Panel::Confirm(c) if c.question.contains("r01")));
    // Anything but y/n leaves the dialog up and sends nothing.
    assert_eq!(a.handle(Action::Robot(RobotKey::Recover)), None);
    assert_eq!(a.key_context(), KeyContext::Confirm);
    assert_eq!(a.handle(Action::No), None);
    assert_eq!(a.panel, Panel::None);
    a.handle(Action::Robot(RobotKey::Rearm));
    assert_eq!(a.handle(Action::Yes), send("r01", OperatorCommand::Rearm));
    assert_eq!(a.panel, Panel::None);
}

#[test]
fn estop_goes_out_from_any_panel_without_asking() {
    let mut a = app();
    a.handle(Action::Robot(RobotKey::Rearm));
    assert_eq!(
        a.handle(Action::Robot(RobotKey::Estop)),
        send("r01", OperatorCommand::Estop)
    );
    a.handle(Action::OpenDisturb);
    assert_eq!(
        a.handle(Action::Robot(RobotKey::Estop)),
        send("r01", OperatorCommand::Estop)
    );
}

#[test]
fn replies_show_on_the_feedback_line() {
    let mut a = app();
    a.on_outcome(Outcome::Replied {
        robot: "r01".into(),
        command: "stand",
        result: Ok(Reply::Refused("robot is not upright".into())),
    });
    let f = a.feedback.clone().map(|f| (f.tone, f.text));
    assert_eq!(
        f,
        Some((
            Tone::Refused,
            "stand → r01: refused: robot is not upright".into()
        ))
    );
    a.on_outcome(Outcome::Replied {
        robot: "r01".into(),
        command: "stand",
        result: Ok(Reply::Ack),
    });
    assert_eq!(a.feedback.map(|f| f.tone), Some(Tone::Ok));
}

#[test]
fn disturb_panel_validates_before_sending() {
    let mut a = app();
    a.handle(Action::OpenDisturb);
    assert_eq!(a.key_context(), KeyContext::Text);
    a.handle(Action::NextField);
    for _ in 0..3 {
        a.handle(Action::Char('9'));
    }
    assert_eq!(
        a.handle(Action::Enter),
        None,
        "impulse 80999 is out of range"
    );
    assert!(
        matches!(&a.panel, Panel::Disturb { form, .. } if form.error.as_deref().is_some_and(|e| e.contains("500")))
    );
    for _ in 0..3 {
        a.handle(Action::Backspace);
    }
    let r = a.handle(Action::Enter);
    assert!(
        matches!(&r, Some(Request::Send { robot, command: OperatorCommand::Disturb(Disturbance::Kick { .. }) }) if robot == "r01"),
        "{r:?}"
    );
    assert_eq!(a.panel, Panel::None);
}

#[test]
fn disturb_panel_is_refused_for_hardware_robots() {
    let mut a = app();
    for _ in 0..4 {
        a.handle(Action::Down);
    }
    assert_eq!(a.selected.as_deref(), Some("r05"));
    a.handle(Action::OpenDisturb);
    assert_eq!(a.panel, Panel::None);
    assert!(a.feedback.is_some_and(|f| f.text.contains("sim-only")));
}

#[test]
fn sort_and_filter_change_the_selection_order() {
    let mut a = app();
    a.handle(Action::StartFilter);
    a.handle(Action::Char('0'));
    a.handle(Action::Char('3'));
    assert_eq!(a.visible_ids(), ["r03"]);
    assert_eq!(
        a.selected.as_deref(),
        Some("r03"),
        "selection follows the filter"
    );
    a.handle(Action::Back);
    assert_eq!(a.filter, "");
    a.handle(Action::ReverseSort);
    assert_eq!(a.visible_ids().first().map(String::as_str), Some("r05"));
}

#[test]
fn deploy_loads_metadata_then_confirms() {
    let dir = std::env::temp_dir().join(format!("console-app-deploy-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join("run9.arsp");
    assert!(write_test_policy(&path, &default_spec(), "run-9").is_ok());
    let mut a = app();
    a.handle(Action::OpenDeploy);
    assert_eq!(a.key_context(), KeyContext::Text);
    for c in "/nonexistent.arsp".chars() {
        a.handle(Action::Char(c));
    }
    a.handle(Action::Enter);
    assert!(
        matches!(&a.panel, Panel::Deploy(p) if matches!(p.summary, Some(Err(_)))),
        "bad path is shown as rejected"
    );
    if let Panel::Deploy(p) = &mut a.panel {
        p.path = path.display().to_string();
    }
    a.handle(Action::Enter);
    assert_eq!(a.key_context(), KeyContext::List);
    assert_eq!(a.handle(Action::Char('a')), None);
    assert!(
        matches!(&a.panel, Panel::Confirm(c) if c.question.contains("ALL") && c.question.contains("run-9"))
    );
    let r = a.handle(Action::Yes);
    assert_eq!(
        r,
        Some(Request::Deploy {
            targets: DeployTargets::All,
            policy: path.clone(),
            canary: None
        })
    );
    a.on_outcome(Outcome::Deployed {
        rollback: false,
        result: Ok(vec![
            DeployOutcome {
                robot: "r01".into(),
                reply: Reply::Ack,
            },
            DeployOutcome {
                robot: "r02".into(),
                reply: Reply::Refused("e-stop".into()),
            },
        ]),
    });
    assert_eq!(
        a.feedback.map(|f| (f.tone, f.text)),
        Some((Tone::Refused, "deploy: 1/2 acked".into()))
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn logs_list_then_pull() {
    let mut a = app();
    assert_eq!(
        a.handle(Action::OpenLogs),
        Some(Request::LogsList {
            robot: "r01".into()
        })
    );
    let entries = FixtureFleet::new(1).logs("r01").unwrap_or_default();
    a.on_outcome(Outcome::LogsListed {
        robot: "r01".into(),
        result: Ok(entries.clone()),
    });
    a.handle(Action::Down);
    let r = a.handle(Action::Enter);
    assert_eq!(
        r,
        Some(Request::LogsPull {
            robot: "r01".into(),
            name: entries[1].name.clone()
        })
    );
    assert_eq!(a.handle(Action::Enter), None, "one pull at a time");
}

#[test]
fn updates_for_new_robots_extend_the_fleet() {
    let mut a = app();
    a.on_update(
        &Update::Appeared {
            robot: "r77".into(),
        },
        Duration::from_secs(1),
    );
    assert_eq!(a.fleet.len(), 6);
    a.on_update(
        &Update::Gone {
            robot: "r77".into(),
        },
        Duration::from_secs(2),
    );
    assert_eq!(a.fleet.get("r77").map(|r| r.online), Some(false));
}
