//! How the disturbance, logs and deploy panels react to actions: field editing, list picking, and the
//! confirmation a deploy or rollback needs. Part of the `App` state machine (see `app.rs`).

use std::path::PathBuf;

use crate::app::{App, Tone};
use crate::disturb_form::DisturbForm;
use crate::keymap::Action;
use crate::link::messages::{DeployTargets, OperatorCommand};
use crate::panels::{Confirm, DeployPanel, DeployStage, LogsPanel, Panel, Request};
use crate::policy_info::PolicySummary;

impl App {
    pub(crate) fn on_disturb(
        &mut self,
        robot: String,
        mut form: DisturbForm,
        action: Action,
    ) -> Option<Request> {
        match action {
            Action::Back => return None,
            Action::Enter => {
                if let Ok(d) = form.submit() {
                    let command = OperatorCommand::Disturb(d);
                    self.say(Tone::Info, format!("{} → {robot} …", command.label()));
                    return Some(Request::Send { robot, command });
                }
            }
            Action::Char(c) => form.type_char(c),
            Action::Backspace => form.backspace(),
            Action::NextField => form.cycle_focus(1),
            Action::PrevField => form.cycle_focus(-1),
            Action::Left => form.cycle_kind(-1),
            Action::Right => form.cycle_kind(1),
            Action::NextPreset => form.next_preset(),
            _ => {}
        }
        self.panel = Panel::Disturb { robot, form };
        None
    }

    pub(crate) fn on_logs(&mut self, mut p: LogsPanel, action: Action) -> Option<Request> {
        let n = p
            .entries
            .as_ref()
            .and_then(|e| e.as_ref().ok())
            .map_or(0, Vec::len);
        let mut request = None;
        match action {
            Action::Back => return None,
            Action::Up => p.selected = p.selected.saturating_sub(1),
            Action::Down => p.selected = (p.selected + 1).min(n.saturating_sub(1)),
            Action::Enter if p.pulling.is_none() => {
                let name = p
                    .entries
                    .as_ref()
                    .and_then(|e| e.as_ref().ok())
                    .and_then(|e| e.get(p.selected));
                if let Some(entry) = name {
                    let progress = crate::link::messages::PullProgress {
                        done: 0,
                        total: entry.bytes,
                    };
                    p.pulling = Some((entry.name.clone(), progress));
                    request = Some(Request::LogsPull {
                        robot: p.robot.clone(),
                        name: entry.name.clone(),
                    });
                }
            }
            _ => {}
        }
        self.panel = Panel::Logs(p);
        request
    }

    pub(crate) fn on_deploy(&mut self, mut p: DeployPanel, action: Action) -> Option<Request> {
        match (p.stage, action) {
            (_, Action::Back) => return None,
            (DeployStage::Path, Action::Char(c)) => p.path.push(c),
            (DeployStage::Path, Action::Backspace) => {
                p.path.pop();
            }
            (DeployStage::Path, Action::Enter) => {
                let path = PathBuf::from(p.path.trim());
                let loaded = PolicySummary::load(&path, &self.spec).map_err(|e| e.to_string());
                if loaded.is_ok() {
                    p.stage = DeployStage::Choose;
                }
                p.summary = Some(loaded);
            }
            (DeployStage::Choose, Action::Char(c)) if !p.busy => {
                if let Some(confirm) = deploy_choice(&p, c) {
                    self.panel = Panel::Confirm(Confirm {
                        back: Box::new(Panel::Deploy(p)),
                        ..confirm
                    });
                    return None;
                }
                if c == 'e' {
                    p.stage = DeployStage::Path;
                }
            }
            _ => {}
        }
        self.panel = Panel::Deploy(p);
        None
    }
}

/// The confirmation for a key in the deploy panel's choose stage: `1` selected robot, `a` all, `c` canary
/// (selected robot first, the rest only if it acks), `b` / `B` roll back the selected robot / all.
fn deploy_choice(p: &DeployPanel, c: char) -> Option<Confirm> {
    let policy = p.summary.as_ref()?.as_ref().ok()?;
    let one = p.robot.clone();
    let (question, request) = match c {
        '1' => {
            let robot = one?;
            (
                format!("Deploy {} to {robot}?", policy.policy_id),
                Request::Deploy {
                    targets: DeployTargets::One(robot),
                    policy: policy.path.clone(),
                    canary: None,
                },
            )
        }
        'a' => (
            format!("Deploy {} to ALL robots?", policy.policy_id),
            Request::Deploy {
                targets: DeployTargets::All,
                policy: policy.path.clone(),
                canary: None,
            },
        ),
        'c' => {
            let robot = one?;
            (
                format!(
                    "Deploy {} to canary {robot}, then to all if it acks?",
                    policy.policy_id
                ),
                Request::Deploy {
                    targets: DeployTargets::All,
                    policy: policy.path.clone(),
                    canary: Some(robot),
                },
            )
        }
        'b' => {
            let robot = one?;
            (
                format!("Roll {robot} back to its previous policy?"),
                Request::Rollback {
                    targets: DeployTargets::One(robot),
                },
            )
        }
        'B' => (
            "Roll ALL robots back to their previous policy?".to_string(),
            Request::Rollback {
                targets: DeployTargets::All,
            },
        ),
        _ => return None,
    };
    Some(Confirm {
        question,
        request,
        back: Box::new(Panel::None),
    })
}
