//! `ZenohLink`: the `FleetLink` over the agent's Zenoh client library — the console's connection to real (or
//! demo) robots.
//!
//! - Presence: one liveliness watch kept for the link's life (so a request can wait for a robot that is still
//!   being discovered), plus one per `updates()` stream, which subscribes to each robot's state and events as
//!   it appears and drops them when it goes.
//! - Leases: taken on a robot's first lease-needing command or deploy, kept alive by the client's heartbeat,
//!   re-taken once when the robot says ours is gone (it restarted, or the lease ran out), released on `close`.
//! - Latency: the robot's state messages carry no wall-clock stamp, so the link reports the round-trip of the
//!   latest request to that robot, with a cheap read-only probe (a log list) every few seconds.
//! - Deploys send the policy's `<policy>.sig` when there is one (robots with trusted keys refuse unsigned
//!   policies); a deploy or rollback refusal leads with its wire code (`signature_required: …`).

use std::collections::{BTreeSet, HashMap};
use std::path::Path;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use tokio::sync::{mpsc, watch};
use tokio::task::JoinHandle;
use tokio::time::Instant;

use agent::client::{Client, ClientError, Presence};
use agent::link::EventKind;
use agent::net_config::NetConfig;
use agent::node::unix_ms;
use agent::policy::{PolicySignature, RobotSpec};
use agent::protocol::{
    CommandResult, LogOp, LogReply, LogRequest, LogResult, RefusalCode, RobotId, WireCommand,
    VERSION,
};

use crate::link::log_pull;
use crate::link::messages::{
    DeployOutcome, DeployTargets, LogEntry, OperatorCommand, PullProgress, PulledLog, Reply, Update,
};
use crate::link::source::{FleetLink, LinkError};
use crate::link::wire_map::{self, StateExtras};
use crate::policy_info::{default_spec, PolicySummary};

/// Updates buffered per subscriber.
const UPDATE_QUEUE: usize = 8192;
/// Peak joint torque of the shipped robot (N·m), used when its description cannot be read.
const FALLBACK_TAU_LIMIT: f32 = 89.8;

/// How the link connects and behaves.
#[derive(Clone, Debug)]
pub struct LinkOptions {
    pub net: NetConfig,
    /// Operator name the robots see as lease holder (1..=64 printable characters).
    pub operator: String,
    /// How long to wait for a robot's reply, and for a robot to be discovered before a request.
    pub timeout: Duration,
    pub lease_ttl: Duration,
    pub heartbeat: Duration,
    /// What deployed policies must fit (the robot's observation and action sizes).
    pub spec: RobotSpec,
    /// Peak joint torque drawn on the torque chart (N·m).
    pub tau_limit: f32,
    /// Whether the console offers disturbances; the agent refuses them on hardware in any case.
    pub simulated: bool,
    /// Period of the latency probe; `None` measures only real requests.
    pub probe_every: Option<Duration>,
}

impl LinkOptions {
    /// Defaults for the shipped robot, connecting as `operator` with `net`.
    pub fn new(net: NetConfig, operator: &str) -> LinkOptions {
        let tau_limit = sim::Robot::aidin8()
            .map(|r| r.actuators().max_torque_limit())
            .unwrap_or(FALLBACK_TAU_LIMIT);
        LinkOptions {
            net,
            operator: operator.to_string(),
            timeout: Duration::from_secs(3),
            lease_ttl: Duration::from_secs(10),
            heartbeat: Duration::from_secs(3),
            spec: default_spec(),
            tau_limit,
            simulated: true,
            probe_every: Some(Duration::from_secs(2)),
        }
    }
}

/// What the link learns about a robot beyond its state messages.
#[derive(Clone, Debug, Default)]
struct Meta {
    latency: Option<Duration>,
    /// Someone else's lease, as announced by a take-over event.
    other_holder: Option<String>,
}

struct Inner {
    client: Arc<Client>,
    opts: LinkOptions,
    alive: watch::Sender<BTreeSet<String>>,
    meta: Mutex<HashMap<String, Meta>>,
    heartbeats: Mutex<HashMap<String, JoinHandle<Result<(), ClientError>>>>,
    tasks: Mutex<Vec<JoinHandle<()>>>,
}

/// The fleet over Zenoh. Cheap to clone; [`ZenohLink::close`] releases leases and leaves the network.
#[derive(Clone)]
pub struct ZenohLink {
    inner: Arc<Inner>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // Every critical section here is a single insert/remove: a panic cannot leave the map half-updated.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl ZenohLink {
    /// Opens the session and starts watching for robots.
    pub async fn connect(opts: LinkOptions) -> Result<ZenohLink, LinkError> {
        let mut client = Client::connect(&opts.net, &opts.operator)
            .await
            .map_err(|e| LinkError::Network(e.to_string()))?;
        client.timeout = opts.timeout;
        let client = Arc::new(client);
        let mut presence = client
            .watch_robots()
            .await
            .map_err(|e| LinkError::Network(e.to_string()))?;
        let (alive, _) = watch::channel(BTreeSet::new());
        let inner = Arc::new(Inner {
            client,
            opts,
            alive,
            meta: Mutex::default(),
            heartbeats: Mutex::default(),
            tasks: Mutex::default(),
        });
        let me = inner.clone();
        let watcher = tokio::spawn(async move {
            while let Some(p) = presence.next().await {
                me.alive.send_modify(|set| match p {
                    Presence::Appeared(id) => {
                        set.insert(id.to_string());
                    }
                    Presence::Gone(id) => {
                        set.remove(id.as_str());
                    }
                });
            }
        });
        lock(&inner.tasks).push(watcher);
        Ok(ZenohLink { inner })
    }

    /// Robots alive now, as the link's liveliness watch knows them.
    pub fn robots(&self) -> Vec<String> {
        self.inner.alive.borrow().iter().cloned().collect()
    }

    /// Waits until at least `n` robots are alive, up to `within`; returns how many are.
    pub async fn wait_for_robots(&self, n: usize, within: Duration) -> usize {
        let mut rx = self.inner.alive.subscribe();
        let _ = tokio::time::timeout(within, rx.wait_for(|s| s.len() >= n)).await;
        let count = rx.borrow().len();
        count
    }

    /// Stops the heartbeats, releases the leases held (best effort), stops the tasks and closes the session.
    pub async fn close(&self) {
        let inner = &self.inner;
        for t in lock(&inner.tasks).drain(..) {
            t.abort();
        }
        let beats: Vec<(String, JoinHandle<_>)> = lock(&inner.heartbeats).drain().collect();
        for (robot, beat) in beats {
            beat.abort();
            if let Ok(id) = RobotId::new(robot) {
                if inner.client.lease(&id).is_some() {
                    let release = inner.client.release_lease(&id);
                    let _ = tokio::time::timeout(Duration::from_millis(500), release).await;
                }
            }
        }
        let _ = inner.client.session().close().await;
    }
}

impl Inner {
    /// A valid id of a robot that is alive (waiting up to the timeout for it to be discovered).
    async fn alive_id(&self, robot: &str) -> Result<RobotId, LinkError> {
        let id =
            RobotId::new(robot.to_string()).map_err(|_| LinkError::UnknownRobot(robot.into()))?;
        let mut rx = self.alive.subscribe();
        let found =
            tokio::time::timeout(self.opts.timeout, rx.wait_for(|s| s.contains(robot))).await;
        match found {
            Ok(Ok(_)) => Ok(id),
            _ => Err(LinkError::UnknownRobot(robot.into())),
        }
    }

    fn note_latency(&self, robot: &str, since: Instant) {
        lock(&self.meta)
            .entry(robot.to_string())
            .or_default()
            .latency = Some(since.elapsed());
    }

    fn extras(&self, robot: &RobotId) -> StateExtras {
        let meta = lock(&self.meta)
            .get(robot.as_str())
            .cloned()
            .unwrap_or_default();
        let ours = self
            .client
            .lease(robot)
            .is_some_and(|g| g.expires_at_ms > unix_ms())
            && self.heartbeat_running(robot.as_str());
        StateExtras {
            tau_limit: [self.opts.tau_limit; crate::link::messages::NUM_JOINTS],
            simulated: self.opts.simulated,
            lease_holder: if ours {
                Some(self.opts.operator.clone())
            } else {
                meta.other_holder
            },
            latency: meta.latency,
        }
    }

    fn heartbeat_running(&self, robot: &str) -> bool {
        lock(&self.heartbeats)
            .get(robot)
            .is_some_and(|h| !h.is_finished())
    }

    fn drop_lease(&self, robot: &str) {
        if let Some(h) = lock(&self.heartbeats).remove(robot) {
            h.abort();
        }
    }

    /// Takes the lease on `robot` unless we hold a live one; `Some(reason)` if the robot refused it.
    async fn ensure_lease(&self, id: &RobotId) -> Result<Option<String>, LinkError> {
        let held = self
            .client
            .lease(id)
            .is_some_and(|g| g.expires_at_ms > unix_ms() + 200);
        if held && self.heartbeat_running(id.as_str()) {
            return Ok(None);
        }
        let start = Instant::now();
        match self.client.acquire_lease(id, self.opts.lease_ttl).await {
            Ok(_) => {
                self.note_latency(id.as_str(), start);
                let beat = self.client.spawn_heartbeat(
                    id.clone(),
                    self.opts.lease_ttl,
                    self.opts.heartbeat,
                );
                if let Some(old) = lock(&self.heartbeats).insert(id.to_string(), beat) {
                    old.abort();
                }
                if let Some(m) = lock(&self.meta).get_mut(id.as_str()) {
                    m.other_holder = None;
                }
                Ok(None)
            }
            Err(ClientError::Refused { reason, .. }) => Ok(Some(format!("lease: {reason}"))),
            Err(e) => Err(wire_map::link_error(id.as_str(), e)),
        }
    }

    async fn command_once(
        &self,
        id: &RobotId,
        wire: &WireCommand,
    ) -> Result<CommandResult, LinkError> {
        let start = Instant::now();
        let reply = self
            .client
            .command(id, wire.clone())
            .await
            .map_err(|e| wire_map::link_error(id.as_str(), e))?;
        self.note_latency(id.as_str(), start);
        Ok(reply.result)
    }

    async fn send(&self, robot: &str, command: &OperatorCommand) -> Result<Reply, LinkError> {
        let id = self.alive_id(robot).await?;
        let wire = wire_map::command(command);
        let needs_lease = !wire.lease_free();
        // Twice at most: the second time after re-taking a lease the robot no longer knows.
        for attempt in 0..2 {
            if needs_lease {
                if let Some(why) = self.ensure_lease(&id).await? {
                    return Ok(Reply::Refused(why));
                }
            }
            match self.command_once(&id, &wire).await? {
                CommandResult::Ack { .. } => return Ok(Reply::Ack),
                CommandResult::Refused {
                    code: RefusalCode::LeaseRequired | RefusalCode::BadLease,
                    ..
                } if needs_lease && attempt == 0 => self.drop_lease(id.as_str()),
                CommandResult::Refused { reason, .. } => return Ok(Reply::Refused(reason)),
            }
        }
        Ok(Reply::Refused("the robot keeps refusing our lease".into()))
    }

    async fn log(&self, id: &RobotId, op: LogOp) -> Result<LogResult, LinkError> {
        let payload = serde_json::to_vec(&LogRequest { v: VERSION, op }).map_err(|e| {
            LinkError::Protocol {
                robot: id.to_string(),
                message: e.to_string(),
            }
        })?;
        let start = Instant::now();
        let bytes = self
            .client
            .request_raw(&id.log_key(), payload)
            .await
            .map_err(|e| wire_map::link_error(id.as_str(), e))?;
        self.note_latency(id.as_str(), start);
        let reply: LogReply = agent::protocol::transfer::decode_log_reply(&bytes).map_err(|e| {
            LinkError::Protocol {
                robot: id.to_string(),
                message: format!("log reply: {e}"),
            }
        })?;
        Ok(reply.result)
    }

    async fn logs_list(&self, robot: &str) -> Result<Vec<LogEntry>, LinkError> {
        let id = self.alive_id(robot).await?;
        let files = match self.log(&id, LogOp::List).await? {
            LogResult::Files { files } => files,
            other => return Err(unexpected(robot, other)),
        };
        let mut out = Vec::with_capacity(files.len());
        for f in files {
            match self
                .log(
                    &id,
                    LogOp::Stat {
                        name: f.name.clone(),
                    },
                )
                .await?
            {
                LogResult::Stat { size, sha256, .. } => out.push(LogEntry {
                    name: f.name,
                    bytes: size,
                    sha256,
                }),
                // Rotated away between the list and the stat.
                LogResult::Refused {
                    code: RefusalCode::NotFound,
                    ..
                } => {}
                other => return Err(unexpected(robot, other)),
            }
        }
        Ok(out)
    }

    async fn logs_pull(
        &self,
        robot: &str,
        name: &str,
        dest_dir: &Path,
        progress: mpsc::Sender<PullProgress>,
    ) -> Result<PulledLog, LinkError> {
        let id = self.alive_id(robot).await?;
        std::fs::create_dir_all(dest_dir).map_err(|source| LinkError::Io {
            action: "create",
            path: dest_dir.to_path_buf(),
            source,
        })?;
        let entry = LogEntry {
            name: name.to_string(),
            bytes: 0,
            sha256: String::new(),
        };
        let (fin, part) = log_pull::paths(dest_dir, robot, &entry);
        let report = self
            .client
            .pull_log(&id, name, &part, |done, total| {
                // Best effort: a slow progress reader does not slow the pull.
                let _ = progress.try_send(PullProgress { done, total });
                true
            })
            .await;
        let report = match report {
            Ok(r) => r,
            Err(ClientError::Refused {
                code: RefusalCode::NotFound,
                ..
            }) => {
                return Err(LinkError::NoSuchLog {
                    robot: robot.into(),
                    name: name.into(),
                })
            }
            Err(ClientError::Checksum(reason)) => {
                // A bad prefix must not be resumed from.
                let _ = std::fs::remove_file(&part);
                return Err(LinkError::Corrupt { path: fin, reason });
            }
            Err(ClientError::Io(source)) => {
                return Err(LinkError::Io {
                    action: "write",
                    path: part,
                    source,
                })
            }
            Err(e) => return Err(wire_map::link_error(robot, e)),
        };
        let sha256 = report.sha256.clone().unwrap_or_default();
        std::fs::rename(&part, &fin).map_err(|source| LinkError::Io {
            action: "rename",
            path: fin.clone(),
            source,
        })?;
        Ok(PulledLog {
            path: fin,
            bytes: report.size,
            resumed_from: report.resumed_from,
            sha256,
        })
    }

    /// The robots a deploy or rollback goes to, canary first. "All" is an error when the fleet could not be asked
    /// at all, not the watch's possibly partial view.
    async fn targets(
        &self,
        targets: &DeployTargets,
        canary: Option<&str>,
    ) -> Result<Vec<String>, LinkError> {
        let mut order = match targets {
            DeployTargets::One(id) => vec![id.clone()],
            DeployTargets::All => {
                // Neither the watch (it fills one token at a time) nor one liveliness query (a session that has
                // just connected through a router may get a partial answer) is the fleet on its own: the settled
                // answer of repeated queries, united with what the watch knows by then.
                let mut ids: BTreeSet<String> = self
                    .client
                    .discover_robots(self.opts.timeout, &[])
                    .await
                    .map_err(|e| wire_map::link_error("every robot", e))?
                    .iter()
                    .map(|id| id.to_string())
                    .collect();
                ids.extend(self.alive.borrow().iter().cloned());
                ids.into_iter().collect()
            }
        };
        if let Some(c) = canary {
            order.retain(|id| id != c);
            order.insert(0, c.to_string());
        }
        Ok(order)
    }

    /// Uploads one policy to one robot, with its detached signature when it has one (robots with trusted keys
    /// refuse a policy without).
    async fn deploy_one(
        &self,
        robot: &str,
        policy_id: &str,
        bytes: &[u8],
        signature: Option<&PolicySignature>,
    ) -> Result<Reply, LinkError> {
        let id = self.alive_id(robot).await?;
        if let Some(why) = self.ensure_lease(&id).await? {
            return Ok(Reply::Refused(why));
        }
        match self
            .client
            .deploy_signed_policy(&id, policy_id, bytes, signature, |_, _| {})
            .await
        {
            Ok(_) => Ok(Reply::Ack),
            Err(ClientError::Refused { code, reason }) => {
                Ok(Reply::Refused(wire_map::refusal(code, &reason)))
            }
            Err(e) => Err(wire_map::link_error(robot, e)),
        }
    }

    async fn rollback_one(&self, robot: &str) -> Result<Reply, LinkError> {
        let id = self.alive_id(robot).await?;
        if let Some(why) = self.ensure_lease(&id).await? {
            return Ok(Reply::Refused(why));
        }
        match self.client.rollback_policy(&id).await {
            Ok(_) => Ok(Reply::Ack),
            Err(ClientError::Refused { code, reason }) => {
                Ok(Reply::Refused(wire_map::refusal(code, &reason)))
            }
            Err(e) => Err(wire_map::link_error(robot, e)),
        }
    }

    /// Forwards presence, state and events to `tx` until it is dropped or the session closes.
    async fn pump(self: Arc<Self>, tx: mpsc::Sender<Update>) {
        // Without a watch the stream ends at once; the UI says the table is no longer live.
        let Ok(mut presence) = self.client.watch_robots().await else {
            return;
        };
        let mut per_robot: HashMap<String, Vec<JoinHandle<()>>> = HashMap::new();
        loop {
            let p = tokio::select! {
                p = presence.next() => p,
                _ = tx.closed() => break,
            };
            match p {
                None => break,
                Some(Presence::Appeared(id)) => {
                    if per_robot.contains_key(id.as_str()) {
                        continue;
                    }
                    let tasks = self.clone().follow(id.clone(), tx.clone());
                    per_robot.insert(id.to_string(), tasks);
                    if tx
                        .send(Update::Appeared {
                            robot: id.to_string(),
                        })
                        .await
                        .is_err()
                    {
                        break;
                    }
                }
                Some(Presence::Gone(id)) => {
                    for t in per_robot.remove(id.as_str()).unwrap_or_default() {
                        t.abort();
                    }
                    if tx
                        .send(Update::Gone {
                            robot: id.to_string(),
                        })
                        .await
                        .is_err()
                    {
                        break;
                    }
                }
            }
        }
        for t in per_robot.into_values().flatten() {
            t.abort();
        }
    }

    /// The state and event forwarders (and the latency probe) of one robot.
    fn follow(self: Arc<Self>, id: RobotId, tx: mpsc::Sender<Update>) -> Vec<JoinHandle<()>> {
        let mut tasks = Vec::with_capacity(3);
        let (me, tx2, id2) = (self.clone(), tx.clone(), id.clone());
        tasks.push(tokio::spawn(async move {
            let Ok(mut sub) = me.client.subscribe_state(&id2).await else {
                return;
            };
            while let Some(msg) = sub.next().await {
                // An undecodable sample (another version) is skipped; the next one may decode.
                let Ok(mut msg) = msg else { continue };
                msg.robot = id2.to_string();
                let sample = wire_map::state(&msg, &me.extras(&id2));
                if tx2.send(Update::State(Box::new(sample))).await.is_err() {
                    return;
                }
            }
        }));
        let (me, id2) = (self.clone(), id.clone());
        tasks.push(tokio::spawn(async move {
            let Ok(mut sub) = me.client.subscribe_events(&id2).await else {
                return;
            };
            while let Some(msg) = sub.next().await {
                let Ok(mut msg) = msg else { continue };
                msg.robot = id2.to_string();
                if let EventKind::LeaseTakenOver { from, to } = &msg.event {
                    if *from == me.opts.operator {
                        me.drop_lease(id2.as_str());
                    }
                    let holder = (*to != me.opts.operator).then(|| to.clone());
                    lock(&me.meta)
                        .entry(id2.to_string())
                        .or_default()
                        .other_holder = holder;
                }
                if tx.send(Update::Event(wire_map::event(&msg))).await.is_err() {
                    return;
                }
            }
        }));
        if let Some(every) = self.opts.probe_every {
            tasks.push(tokio::spawn(async move {
                let mut tick = tokio::time::interval(every);
                loop {
                    tick.tick().await;
                    // Only the round-trip matters; a robot that records no logs answers with a refusal.
                    let _ = self.log(&id, LogOp::List).await;
                }
            }));
        }
        tasks
    }
}

fn unexpected(robot: &str, r: LogResult) -> LinkError {
    match r {
        LogResult::Refused { reason, .. } => LinkError::Refused {
            robot: robot.into(),
            reason,
        },
        other => LinkError::Protocol {
            robot: robot.into(),
            message: format!("unexpected log reply {other:?}"),
        },
    }
}

impl FleetLink for ZenohLink {
    fn updates(&self) -> mpsc::Receiver<Update> {
        let (tx, rx) = mpsc::channel(UPDATE_QUEUE);
        let task = tokio::spawn(self.inner.clone().pump(tx));
        lock(&self.inner.tasks).push(task);
        rx
    }

    async fn send(&self, robot: &str, command: OperatorCommand) -> Result<Reply, LinkError> {
        self.inner.send(robot, &command).await
    }

    async fn logs_list(&self, robot: &str) -> Result<Vec<LogEntry>, LinkError> {
        self.inner.logs_list(robot).await
    }

    async fn logs_pull(
        &self,
        robot: &str,
        name: &str,
        dest_dir: &Path,
        progress: mpsc::Sender<PullProgress>,
    ) -> Result<PulledLog, LinkError> {
        self.inner.logs_pull(robot, name, dest_dir, progress).await
    }

    async fn deploy(
        &self,
        targets: DeployTargets,
        policy: &Path,
        canary: Option<&str>,
    ) -> Result<Vec<DeployOutcome>, LinkError> {
        let inner = &self.inner;
        let bad = |reason: String| LinkError::BadPolicy {
            path: policy.to_path_buf(),
            reason,
        };
        // Validated here first, so a file every robot would reject is never sent; a `.sig` beside it that cannot be
        // read is an error too (never silently dropped: see `policy_info`).
        let summary =
            PolicySummary::load(policy, &inner.opts.spec).map_err(|e| bad(e.to_string()))?;
        let bytes = std::fs::read(policy).map_err(|e| bad(e.to_string()))?;
        let single = matches!(targets, DeployTargets::One(_)) && canary.is_none();
        let order = inner.targets(&targets, canary).await?;
        let mut out = Vec::with_capacity(order.len());
        for (i, robot) in order.iter().enumerate() {
            let reply = match inner
                .deploy_one(
                    robot,
                    &summary.policy_id,
                    &bytes,
                    summary.signature.as_deref(),
                )
                .await
            {
                Ok(r) => r,
                Err(e) if single => return Err(e),
                // In a rollout one unreachable robot is that robot's outcome, not the rollout's.
                Err(e) => Reply::Refused(e.to_string()),
            };
            let canary_failed = i == 0 && canary.is_some() && reply != Reply::Ack;
            out.push(DeployOutcome {
                robot: robot.clone(),
                reply,
            });
            if canary_failed {
                for rest in &order[1..] {
                    out.push(DeployOutcome {
                        robot: rest.clone(),
                        reply: Reply::Refused("not sent: canary refused".into()),
                    });
                }
                break;
            }
        }
        Ok(out)
    }

    async fn rollback(&self, targets: DeployTargets) -> Result<Vec<DeployOutcome>, LinkError> {
        let inner = &self.inner;
        let single = matches!(targets, DeployTargets::One(_));
        let mut out = Vec::new();
        for robot in inner.targets(&targets, None).await? {
            let reply = match inner.rollback_one(&robot).await {
                Ok(r) => r,
                Err(e) if single => return Err(e),
                Err(e) => Reply::Refused(e.to_string()),
            };
            out.push(DeployOutcome { robot, reply });
        }
        Ok(out)
    }
}
