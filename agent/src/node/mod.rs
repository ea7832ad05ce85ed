//! The agent's Zenoh node: publishes state (default 50 Hz) and events, answers the command, policy and log queryables,
//! holds the robot's liveliness token and feeds the MCAP recorder. It talks to the runtime only through a
//! [`RobotLink`]; handlers run on tokio's blocking pool so a slow runtime call never stalls the publishers.
//!
//! Key expressions and payloads: see [`crate::protocol`].

mod commands;
pub(crate) mod deploy;
pub(crate) mod logs;
mod shared;

#[cfg(test)]
mod tests;

use std::path::PathBuf;
use std::sync::atomic::AtomicU64;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::task::JoinHandle;
use zenoh::query::Query;

use crate::lease::LeaseTable;
use crate::link::{EventKind, RobotLink};
use crate::mcap_recorder::{now_ns, Recorder, RecorderConfig, Topic};
use crate::net_config::{NetConfig, NetError};
use crate::policy::{RobotSpec, TrustedKeys};
use crate::protocol::{
    encode, ErrorCode, ErrorReply, EventMsg, NetCounters, RobotId, StateMsg, VERSION,
};
use crate::replay::ReplayGuard;

pub use logs::safe_name;
pub use shared::unix_ms;
use shared::{lock, Shared};

/// How the node runs.
#[derive(Clone, Debug)]
pub struct NodeConfig {
    pub robot: RobotId,
    /// What uploaded policies must fit.
    pub spec: RobotSpec,
    /// Keys uploaded policies must be signed by; `None` (the default) accepts unsigned policies.
    pub trusted_keys: Option<Arc<TrustedKeys>>,
    pub net: NetConfig,
    /// State publication rate (Hz, 0.1..=1000).
    pub state_hz: f64,
    /// Where MCAP logs go; `None` records nothing and the log queryable says so.
    pub log_dir: Option<PathBuf>,
    /// Recorder rotation and flush settings (its `dir` and `prefix` are taken from `log_dir` and `robot`).
    pub recorder: Option<RecorderConfig>,
    /// The robot's description: with it the logs also carry the robot in 3D (Foxglove frame transforms from its
    /// kinematics, its collision shapes, the feet in contact); without it the JSON channels alone.
    pub description: Option<Arc<sim::Robot>>,
    /// Longest a runtime call may take.
    pub link_timeout: Duration,
    /// Furthest ahead a request's expiry may be (bounds how long a captured request stays replayable).
    pub max_expiry_ahead_ms: u64,
}

impl NodeConfig {
    pub fn new(robot: RobotId, spec: RobotSpec, net: NetConfig) -> NodeConfig {
        NodeConfig {
            robot,
            spec,
            trusted_keys: None,
            net,
            state_hz: 50.0,
            log_dir: None,
            recorder: None,
            description: None,
            link_timeout: Duration::from_millis(500),
            max_expiry_ahead_ms: 30_000,
        }
    }
}

/// Why the node could not start.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error(transparent)]
    Net(#[from] NetError),
    #[error("state rate {0} Hz is outside 0.1..=1000")]
    BadRate(f64),
    #[error("log directory {path}: {source}")]
    LogDir {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("declaring {what}: {message}")]
    Declare { what: String, message: String },
}

/// A running node; drop or [`Node::close`] it to leave the network (the liveliness token disappears).
pub struct Node {
    session: zenoh::Session,
    shared: Arc<Shared>,
    tasks: Vec<JoinHandle<()>>,
    token: Option<zenoh::liveliness::LivelinessToken>,
}

type Handler = fn(&Shared, &[u8]) -> Result<Vec<u8>, Vec<u8>>;

fn declare_err(what: &str) -> impl FnOnce(zenoh::Error) -> NodeError + '_ {
    move |e| NodeError::Declare {
        what: what.to_string(),
        message: e.to_string(),
    }
}

impl Node {
    pub async fn start(config: NodeConfig, link: Arc<dyn RobotLink>) -> Result<Node, NodeError> {
        if !(0.1..=1000.0).contains(&config.state_hz) {
            return Err(NodeError::BadRate(config.state_hz));
        }
        let robot = config.robot.clone();
        let node_events: Arc<Mutex<Vec<EventKind>>> = Arc::default();
        let recorder = match &config.log_dir {
            None => None,
            Some(dir) => {
                let mut rc = config
                    .recorder
                    .clone()
                    .unwrap_or_else(|| RecorderConfig::new(dir, robot.as_str()));
                rc.dir = dir.clone();
                rc.prefix = robot.as_str().to_string();
                // Logs left unfinished by a kill or a power loss are made readable before a new one starts.
                for (name, outcome) in
                    crate::mcap_recover::recover_dir(dir).map_err(|source| NodeError::LogDir {
                        path: dir.clone(),
                        source,
                    })?
                {
                    lock(&node_events).push(match outcome {
                        Ok(r) => EventKind::LogRecovered {
                            name,
                            messages: r.messages,
                            lost_bytes: r.lost_bytes,
                        },
                        Err(e) => EventKind::Error {
                            message: format!("unfinished log left as it was: {e}"),
                        },
                    });
                }
                let events = node_events.clone();
                let on_stop = Box::new(move |reason: String| {
                    lock(&events).push(EventKind::RecorderStopped { reason })
                });
                Some(
                    Recorder::start(rc, on_stop).map_err(|source| NodeError::LogDir {
                        path: dir.clone(),
                        source,
                    })?,
                )
            }
        };
        let session = config.net.open().await?;
        let shared = Arc::new(Shared {
            robot: robot.clone(),
            link,
            spec: config.spec.clone(),
            trusted_keys: config.trusted_keys.clone(),
            link_timeout: config.link_timeout,
            counters: Default::default(),
            lease: Mutex::new(LeaseTable::new()),
            guard: Mutex::new(ReplayGuard::new(config.max_expiry_ahead_ms, 256)),
            upload: Mutex::new(None),
            next_upload: AtomicU64::new(1),
            node_events,
            recorder,
            log_dir: config.log_dir.clone(),
        });
        let mut tasks = Vec::new();
        for (key, handler) in [
            (robot.cmd_key(), commands::handle as Handler),
            (robot.policy_key(), deploy::handle as Handler),
            (robot.log_key(), logs::handle as Handler),
        ] {
            let q = session
                .declare_queryable(key.clone())
                .await
                .map_err(declare_err(&key))?;
            let sh = shared.clone();
            tasks.push(tokio::spawn(async move {
                while let Ok(query) = q.recv_async().await {
                    answer(query, sh.clone(), handler).await;
                }
            }));
        }
        let state_pub = session
            .declare_publisher(robot.state_key())
            .await
            .map_err(declare_err("state publisher"))?;
        let event_pub = session
            .declare_publisher(robot.event_key())
            .await
            .map_err(declare_err("event publisher"))?;
        let period = Duration::from_secs_f64(1.0 / config.state_hz);
        let sh = shared.clone();
        let mut view = config
            .description
            .as_ref()
            .filter(|_| shared.recorder.is_some())
            .map(|d| sim::foxglove::RobotView::new(d, &robot.to_string()));
        if let (Some(v), Some(r)) = (&view, &shared.recorder) {
            r.latch(
                Topic::Scene,
                now_ns(),
                v.scene(now_ns(), &sim::Terrain::Flat),
            );
        }
        tasks.push(tokio::spawn(async move {
            let mut tick = tokio::time::interval(period);
            tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            let mut seq = 0u64;
            loop {
                tick.tick().await;
                let msg = StateMsg {
                    v: VERSION,
                    robot: sh.robot.to_string(),
                    seq,
                    policy_id: sh.link.policy_id(),
                    state: sh.link.snapshot(),
                    net: sh.counters(),
                };
                seq += 1;
                let bytes = encode(&msg);
                sh.record(Topic::State, &bytes);
                if let (Some(v), Some(r)) = (view.as_mut(), &sh.recorder) {
                    let (t, s) = (now_ns(), &msg.state);
                    let base = sim::foxglove::base_pose(s.base_pos, s.base_quat);
                    r.record(Topic::Transforms, t, v.transforms(t, &base, &s.q));
                    r.record(Topic::Contacts, t, v.contacts(t, &base, &s.q, &s.contacts));
                }
                // A failed put (session closing) is not the loop's business; the next tick tries again.
                let _ = state_pub.put(bytes).await;
            }
        }));
        let sh = shared.clone();
        tasks.push(tokio::spawn(async move {
            let mut tick = tokio::time::interval(Duration::from_millis(20));
            let mut events = Vec::new();
            let mut seq = 0u64;
            loop {
                tick.tick().await;
                sh.link.drain_events(&mut events);
                let (time, now_tick) = {
                    let s = sh.link.snapshot();
                    (s.time, s.tick)
                };
                let own: Vec<EventKind> = std::mem::take(&mut *lock(&sh.node_events));
                events.extend(own.into_iter().map(|kind| crate::link::Event {
                    time,
                    tick: now_tick,
                    kind,
                }));
                for e in events.drain(..) {
                    let bytes = encode(&EventMsg {
                        v: VERSION,
                        robot: sh.robot.to_string(),
                        seq,
                        time: e.time,
                        tick: e.tick,
                        event: e.kind,
                    });
                    seq += 1;
                    sh.record(Topic::Event, &bytes);
                    let _ = event_pub.put(bytes).await;
                }
            }
        }));
        let token = session
            .liveliness()
            .declare_token(robot.alive_key())
            .await
            .map_err(declare_err("liveliness token"))?;
        Ok(Node {
            session,
            shared,
            tasks,
            token: Some(token),
        })
    }

    /// Bad-input and outcome counters so far.
    pub fn counters(&self) -> NetCounters {
        self.shared.counters()
    }

    /// The Zenoh session (e.g. to learn its id or locators).
    pub fn session(&self) -> &zenoh::Session {
        &self.session
    }

    /// Withdraws the liveliness token, stops the tasks and closes the session.
    pub async fn close(mut self) -> Result<(), NetError> {
        for t in &self.tasks {
            t.abort();
        }
        if let Some(token) = self.token.take() {
            token
                .undeclare()
                .await
                .map_err(|e| NetError::Zenoh(e.to_string()))?;
        }
        self.session
            .close()
            .await
            .map_err(|e| NetError::Zenoh(e.to_string()))
    }
}

impl Drop for Node {
    fn drop(&mut self) {
        for t in &self.tasks {
            t.abort();
        }
    }
}

/// Runs a handler off the async threads and sends its reply (or error reply).
async fn answer(query: Query, sh: Arc<Shared>, handler: Handler) {
    let bytes = query
        .payload()
        .map(|p| p.to_bytes().into_owned())
        .unwrap_or_default();
    let out = tokio::task::spawn_blocking(move || handler(&sh, &bytes)).await;
    let sent = match out {
        Ok(Ok(reply)) => query.reply(query.key_expr().clone(), reply).await,
        Ok(Err(error)) => query.reply_err(error).await,
        Err(e) => {
            let reply = ErrorReply {
                v: VERSION,
                code: ErrorCode::Internal,
                message: format!("handler failed: {e}"),
            };
            query.reply_err(encode(&reply)).await
        }
    };
    // The querier may have timed out and gone; nothing to do about it here.
    let _ = sent;
}
