//! State of the app's panels that sit over the fleet/detail screen: help, filter, confirmation, disturbance,
//! logs and deploy. Pure data; `app.rs` moves between them.

use std::path::PathBuf;

use crate::disturb_form::DisturbForm;
use crate::link::messages::{
    DeployOutcome, DeployTargets, LogEntry, OperatorCommand, PullProgress, PulledLog,
};
use crate::policy_info::PolicySummary;

/// Something the app asks the link to do; the runtime runs it as a task and reports an `Outcome`.
#[derive(Clone, Debug, PartialEq)]
pub enum Request {
    Send {
        robot: String,
        command: OperatorCommand,
    },
    LogsList {
        robot: String,
    },
    LogsPull {
        robot: String,
        name: String,
    },
    Deploy {
        targets: DeployTargets,
        policy: PathBuf,
        canary: Option<String>,
    },
    Rollback {
        targets: DeployTargets,
    },
}

/// A finished (or progressing) request. Link errors arrive as their message.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    Replied {
        robot: String,
        command: &'static str,
        result: Result<crate::link::messages::Reply, String>,
    },
    LogsListed {
        robot: String,
        result: Result<Vec<LogEntry>, String>,
    },
    PullProgress {
        robot: String,
        progress: PullProgress,
    },
    Pulled {
        robot: String,
        result: Result<PulledLog, String>,
    },
    Deployed {
        rollback: bool,
        result: Result<Vec<DeployOutcome>, String>,
    },
}

/// A question that must be answered `y` before `request` goes out.
#[derive(Clone, Debug, PartialEq)]
pub struct Confirm {
    pub question: String,
    pub request: Request,
    /// The panel to show again afterwards.
    pub back: Box<Panel>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct LogsPanel {
    pub robot: String,
    /// `None` while the list is on its way.
    pub entries: Option<Result<Vec<LogEntry>, String>>,
    pub selected: usize,
    pub pulling: Option<(String, PullProgress)>,
    pub last: Option<Result<PulledLog, String>>,
}

impl LogsPanel {
    pub fn new(robot: String) -> LogsPanel {
        LogsPanel {
            robot,
            entries: None,
            selected: 0,
            pulling: None,
            last: None,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DeployStage {
    /// Typing the policy path.
    Path,
    /// Policy loaded: choose one / all / canary, or roll back.
    Choose,
}

#[derive(Clone, Debug, PartialEq)]
pub struct DeployPanel {
    /// The robot selected when the panel opened: the "one" target and the canary.
    pub robot: Option<String>,
    pub path: String,
    pub stage: DeployStage,
    pub summary: Option<Result<PolicySummary, String>>,
    pub busy: bool,
    pub results: Vec<DeployOutcome>,
}

impl DeployPanel {
    pub fn new(robot: Option<String>, path: String) -> DeployPanel {
        DeployPanel {
            robot,
            path,
            stage: DeployStage::Path,
            summary: None,
            busy: false,
            results: Vec::new(),
        }
    }
}

/// What is over the main screen.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum Panel {
    #[default]
    None,
    Help,
    Filter,
    Confirm(Confirm),
    Disturb {
        robot: String,
        form: DisturbForm,
    },
    Logs(LogsPanel),
    Deploy(DeployPanel),
}
