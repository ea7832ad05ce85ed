//! The console's state machine: it takes `Action`s (keys), `Update`s (the fleet) and `Outcome`s (finished
//! requests) and says which `Request` to run next. No network, terminal or clock here (`now` is given), so it
//! is tested directly; the panels' key handling is in `panel_keys.rs`.

use std::path::PathBuf;
use std::time::Duration;

use agent::policy::RobotSpec;

use crate::disturb_form::DisturbForm;
use crate::fleet::{Fleet, Sort};
use crate::keymap::{Action, KeyContext, RobotKey};
use crate::link::messages::{Mode, OperatorCommand, Reply, Update};
use crate::panels::{Confirm, DeployPanel, DeployStage, LogsPanel, Outcome, Panel, Request};

/// Fleet table or one robot's detail.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Screen {
    Fleet,
    Detail(String),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tone {
    Info,
    Ok,
    Refused,
    Error,
}

/// The feedback line: the latest command's ack or refusal, or an error.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Feedback {
    pub tone: Tone,
    pub text: String,
}

pub struct App {
    pub fleet: Fleet,
    pub screen: Screen,
    pub panel: Panel,
    pub filter: String,
    pub sort: Sort,
    /// Selected robot id in the fleet table (kept by id so re-sorting does not move it).
    pub selected: Option<String>,
    pub feedback: Option<Feedback>,
    pub quit: bool,
    pub now: Duration,
    /// The robot contract deploys are checked against.
    pub spec: RobotSpec,
    /// Where pulled logs go.
    pub log_dir: PathBuf,
    /// Pre-filled policy path in the deploy panel.
    pub default_policy: String,
}

impl App {
    pub fn new(spec: RobotSpec, log_dir: PathBuf) -> App {
        App {
            fleet: Fleet::new(),
            screen: Screen::Fleet,
            panel: Panel::None,
            filter: String::new(),
            sort: Sort::default(),
            selected: None,
            feedback: None,
            quit: false,
            now: Duration::ZERO,
            spec,
            log_dir,
            default_policy: String::new(),
        }
    }

    /// Which key map applies now.
    pub fn key_context(&self) -> KeyContext {
        match &self.panel {
            Panel::None => KeyContext::Screen,
            Panel::Help => KeyContext::Help,
            Panel::Filter | Panel::Disturb { .. } => KeyContext::Text,
            Panel::Deploy(d) if d.stage == DeployStage::Path => KeyContext::Text,
            Panel::Logs(_) | Panel::Deploy(_) => KeyContext::List,
            Panel::Confirm(_) => KeyContext::Confirm,
        }
    }

    pub fn on_update(&mut self, update: &Update, now: Duration) {
        self.now = now;
        self.fleet.apply(update, now);
        if self.selected.is_none() {
            self.selected = self.visible_ids().into_iter().next();
        }
    }

    /// Ids in table order.
    pub fn visible_ids(&self) -> Vec<String> {
        self.fleet
            .rows(&self.filter, self.sort)
            .into_iter()
            .map(|r| r.id.clone())
            .collect()
    }

    /// The robot commands go to: the detail screen's, else the table's selection.
    pub fn target(&self) -> Option<String> {
        match &self.screen {
            Screen::Detail(id) => Some(id.clone()),
            Screen::Fleet => self.selected.clone(),
        }
    }

    /// Puts a message on the feedback line.
    pub fn notify(&mut self, tone: Tone, text: impl Into<String>) {
        self.say(tone, text);
    }

    pub(crate) fn say(&mut self, tone: Tone, text: impl Into<String>) {
        self.feedback = Some(Feedback {
            tone,
            text: text.into(),
        });
    }

    /// Handles one action; returns the request to run, if any.
    pub fn handle(&mut self, action: Action) -> Option<Request> {
        if action == Action::Quit {
            self.quit = true;
            return None;
        }
        if action == Action::Robot(RobotKey::Estop) {
            // E-stop never waits behind a dialog or a field.
            return self.robot_command(RobotKey::Estop);
        }
        match std::mem::take(&mut self.panel) {
            Panel::None => self.on_screen(action),
            Panel::Help => None,
            Panel::Filter => {
                self.on_filter(action);
                None
            }
            Panel::Confirm(c) => match action {
                Action::Yes => {
                    self.panel = *c.back;
                    if let Panel::Deploy(d) = &mut self.panel {
                        d.busy = true;
                    }
                    Some(c.request)
                }
                Action::No => {
                    self.panel = *c.back;
                    self.say(Tone::Info, "cancelled");
                    None
                }
                _ => {
                    self.panel = Panel::Confirm(c);
                    None
                }
            },
            Panel::Disturb { robot, form } => self.on_disturb(robot, form, action),
            Panel::Logs(p) => self.on_logs(p, action),
            Panel::Deploy(p) => self.on_deploy(p, action),
        }
    }

    fn on_screen(&mut self, action: Action) -> Option<Request> {
        match action {
            Action::ToggleHelp => self.panel = Panel::Help,
            Action::Up | Action::Down => {
                self.move_selection(if action == Action::Up { -1 } else { 1 })
            }
            Action::Enter => {
                if let (Screen::Fleet, Some(id)) = (&self.screen, &self.selected) {
                    self.screen = Screen::Detail(id.clone());
                }
            }
            Action::Back => self.screen = Screen::Fleet,
            Action::NextSortColumn => self.sort.column = self.sort.column.next(),
            Action::ReverseSort => self.sort.descending = !self.sort.descending,
            Action::StartFilter => self.panel = Panel::Filter,
            Action::Robot(k) => return self.robot_command(k),
            Action::OpenDisturb => self.open_disturb(),
            Action::OpenLogs => {
                let robot = self.target()?;
                self.panel = Panel::Logs(LogsPanel::new(robot.clone()));
                return Some(Request::LogsList { robot });
            }
            Action::OpenDeploy => {
                self.panel =
                    Panel::Deploy(DeployPanel::new(self.target(), self.default_policy.clone()));
            }
            _ => {}
        }
        None
    }

    fn move_selection(&mut self, step: isize) {
        let ids = self.visible_ids();
        if ids.is_empty() {
            return;
        }
        let at = self
            .selected
            .as_ref()
            .and_then(|s| ids.iter().position(|i| i == s));
        let next = match at {
            Some(i) => (i as isize + step).clamp(0, ids.len() as isize - 1) as usize,
            None => 0,
        };
        self.selected = Some(ids[next].clone());
    }

    fn robot_command(&mut self, key: RobotKey) -> Option<Request> {
        let Some(robot) = self.target() else {
            self.say(Tone::Info, "no robot selected");
            return None;
        };
        let command = match key {
            RobotKey::Recover => OperatorCommand::Recover,
            RobotKey::Damp => OperatorCommand::Damp,
            RobotKey::Stand => OperatorCommand::Stand,
            RobotKey::Estop => OperatorCommand::Estop,
            RobotKey::Rearm => {
                let mode = self.fleet.get(&robot).and_then(|r| r.mode);
                let question = if mode == Some(Mode::Estop) {
                    format!("Re-arm {robot} from e-stop? It leaves the latch and goes to damp.")
                } else {
                    format!("Re-arm {robot}? (it does not report e-stop; the robot may refuse)")
                };
                self.panel = Panel::Confirm(Confirm {
                    question,
                    request: Request::Send {
                        robot,
                        command: OperatorCommand::Rearm,
                    },
                    back: Box::new(Panel::None),
                });
                return None;
            }
        };
        self.say(Tone::Info, format!("{} → {robot} …", command.label()));
        Some(Request::Send { robot, command })
    }

    fn open_disturb(&mut self) {
        let Some(robot) = self.target() else {
            self.say(Tone::Info, "no robot selected");
            return;
        };
        match self.fleet.get(&robot) {
            Some(r) if r.simulated => {
                self.panel = Panel::Disturb {
                    robot,
                    form: DisturbForm::new(),
                }
            }
            _ => self.say(
                Tone::Refused,
                format!("{robot} is not simulated: disturbances are sim-only"),
            ),
        }
    }

    fn on_filter(&mut self, action: Action) {
        match action {
            Action::Char(c) => self.filter.push(c),
            Action::Backspace => {
                self.filter.pop();
            }
            Action::Enter => return,
            Action::Back => {
                self.filter.clear();
                return;
            }
            _ => {}
        }
        self.panel = Panel::Filter;
        let ids = self.visible_ids();
        if !self.selected.as_ref().is_some_and(|s| ids.contains(s)) {
            self.selected = ids.into_iter().next();
        }
    }

    /// Takes the result of a request the runtime ran.
    pub fn on_outcome(&mut self, outcome: Outcome) {
        match outcome {
            Outcome::Replied {
                robot,
                command,
                result,
            } => match result {
                Ok(Reply::Ack) => self.say(Tone::Ok, format!("{command} → {robot}: ack")),
                Ok(Reply::Refused(why)) => self.say(
                    Tone::Refused,
                    format!("{command} → {robot}: refused: {why}"),
                ),
                Err(e) => self.say(Tone::Error, format!("{command} → {robot}: {e}")),
            },
            Outcome::LogsListed { robot, result } => {
                if let Panel::Logs(p) = &mut self.panel {
                    if p.robot == robot {
                        p.entries = Some(result);
                        p.selected = 0;
                    }
                }
            }
            Outcome::PullProgress { robot, progress } => {
                if let Panel::Logs(p) = &mut self.panel {
                    if let (true, Some((_, at))) = (p.robot == robot, &mut p.pulling) {
                        *at = progress;
                    }
                }
            }
            Outcome::Pulled { robot, result } => {
                match &result {
                    Ok(l) => self.say(
                        Tone::Ok,
                        format!("log from {robot} verified, saved to {}", l.path.display()),
                    ),
                    Err(e) => self.say(Tone::Error, format!("log pull from {robot}: {e}")),
                }
                if let Panel::Logs(p) = &mut self.panel {
                    p.pulling = None;
                    p.last = Some(result);
                }
            }
            Outcome::Deployed { rollback, result } => {
                let what = if rollback { "rollback" } else { "deploy" };
                match &result {
                    Ok(out) => {
                        let acks = out.iter().filter(|o| o.reply == Reply::Ack).count();
                        let tone = if acks == out.len() {
                            Tone::Ok
                        } else {
                            Tone::Refused
                        };
                        self.say(tone, format!("{what}: {acks}/{} acked", out.len()));
                    }
                    Err(e) => self.say(Tone::Error, format!("{what}: {e}")),
                }
                if let Panel::Deploy(p) = &mut self.panel {
                    p.busy = false;
                    p.results = result.unwrap_or_default();
                }
            }
        }
    }
}
