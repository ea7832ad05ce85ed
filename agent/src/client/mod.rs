//! The client library the console and trainer use: discover robots (liveliness), subscribe to state and events, send
//! commands with lease, sequence number and expiry handled, deploy a policy in checksummed chunks with progress, and
//! list and pull logs with resume and checksum verification; roll a (signed) policy out behind a canary that must
//! recover from K falls first.

mod canary;
mod rollout;
mod transfer;

use std::collections::HashMap;
use std::marker::PhantomData;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde::de::DeserializeOwned;
use serde::Serialize;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};

use crate::net_config::{NetConfig, NetError};
use crate::node::unix_ms;
use crate::protocol::keys::ALIVE_ALL;
use crate::protocol::{
    Auth, CommandReply, CommandRequest, CommandResult, ErrorReply, EventMsg, LeaseGrant,
    RefusalCode, RobotId, StateMsg, WireCommand, VERSION,
};

pub use canary::{is_hardware_refusal, CanaryError, CanaryPlan, CanaryReport, FallSource};
pub use rollout::{Outcome, RobotOutcome, Rollout};
pub use transfer::{PullReport, Staged};

/// What can go wrong on the client side.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    #[error(transparent)]
    Net(#[from] NetError),
    #[error("zenoh: {0}")]
    Zenoh(String),
    #[error("no reply on {key} within {timeout:?} (is the robot running?)")]
    NoReply { key: String, timeout: Duration },
    /// The node could not decode the request.
    #[error("robot rejected the payload: {0:?}")]
    Remote(ErrorReply),
    /// The node understood and refused.
    #[error("refused ({code:?}): {reason}")]
    Refused { code: RefusalCode, reason: String },
    #[error("undecodable reply: {0}")]
    Decode(String),
    #[error("checksum mismatch: {0}")]
    Checksum(String),
    #[error("protocol: {0}")]
    Protocol(String),
    #[error("io: {0}")]
    Io(#[from] std::io::Error),
}

/// A robot appearing or disappearing (its liveliness token).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Presence {
    Appeared(RobotId),
    Gone(RobotId),
}

/// A stream of decoded messages from one key.
pub struct Subscription<T> {
    sub: Subscriber<FifoChannelHandler<Sample>>,
    _t: PhantomData<T>,
}

impl<T: DeserializeOwned> Subscription<T> {
    /// The next message (`Err` for one that does not decode); `None` once the session is closed.
    pub async fn next(&mut self) -> Option<Result<T, ClientError>> {
        let sample = self.sub.recv_async().await.ok()?;
        Some(
            serde_json::from_slice(&sample.payload().to_bytes())
                .map_err(|e| ClientError::Decode(e.to_string())),
        )
    }
}

/// Robots coming and going.
pub struct RobotWatch {
    sub: Subscriber<FifoChannelHandler<Sample>>,
}

impl RobotWatch {
    /// The next appearance or disappearance; `None` once the session is closed.
    pub async fn next(&mut self) -> Option<Presence> {
        loop {
            let sample = self.sub.recv_async().await.ok()?;
            let Ok(id) = RobotId::from_alive_key(sample.key_expr().as_str()) else {
                continue;
            };
            return Some(match sample.kind() {
                SampleKind::Put => Presence::Appeared(id),
                SampleKind::Delete => Presence::Gone(id),
            });
        }
    }
}

/// One operator's connection to the fleet.
pub struct Client {
    session: zenoh::Session,
    operator: String,
    seq: AtomicU64,
    leases: Mutex<HashMap<RobotId, LeaseGrant>>,
    /// How long to wait for a reply.
    pub timeout: Duration,
    /// How long a request stays valid after it is sent.
    pub expiry: Duration,
}

/// One query on `key` through `session`: the first reply's bytes, an error reply as [`ClientError::Remote`].
pub(crate) async fn query(
    session: &zenoh::Session,
    key: &str,
    payload: Vec<u8>,
    timeout: Duration,
) -> Result<Vec<u8>, ClientError> {
    let replies = session
        .get(key)
        .payload(payload)
        .timeout(timeout)
        .await
        .map_err(zerr)?;
    let no_reply = || ClientError::NoReply {
        key: key.to_string(),
        timeout,
    };
    let reply = replies.recv_async().await.map_err(|_| no_reply())?;
    match reply.result() {
        Ok(sample) => Ok(sample.payload().to_bytes().into_owned()),
        Err(err) => {
            let bytes = err.payload().to_bytes();
            match serde_json::from_slice::<ErrorReply>(&bytes) {
                Ok(e) => Err(ClientError::Remote(e)),
                // Zenoh's own error replies (e.g. a timeout) are plain text.
                Err(_) => Err(ClientError::Zenoh(
                    String::from_utf8_lossy(&bytes).into_owned(),
                )),
            }
        }
    }
}

impl Client {
    pub async fn connect(net: &NetConfig, operator: &str) -> Result<Client, ClientError> {
        Ok(Client {
            session: net.open().await?,
            operator: operator.to_string(),
            // Unix µs as the first sequence number keeps it increasing across client restarts.
            seq: AtomicU64::new(unix_ms() * 1000),
            leases: Mutex::new(HashMap::new()),
            timeout: Duration::from_secs(5),
            expiry: Duration::from_secs(5),
        })
    }

    pub fn session(&self) -> &zenoh::Session {
        &self.session
    }

    pub fn operator(&self) -> &str {
        &self.operator
    }

    /// Robots alive now.
    pub async fn robots(&self) -> Result<Vec<RobotId>, ClientError> {
        let replies = self
            .session
            .liveliness()
            .get(ALIVE_ALL)
            .timeout(self.timeout)
            .await
            .map_err(zerr)?;
        let mut ids = Vec::new();
        while let Ok(reply) = replies.recv_async().await {
            if let Ok(sample) = reply.result() {
                if let Ok(id) = RobotId::from_alive_key(sample.key_expr().as_str()) {
                    ids.push(id);
                }
            }
        }
        ids.sort();
        ids.dedup();
        Ok(ids)
    }

    /// Robots alive now, once the answer has settled. With `wanted` robots: as soon as all of them are seen (or at
    /// `within`). Without: once two looks 500 ms apart agree on a non-empty set, or at `within` — a session that has
    /// just connected (through a router above all) may see the fleet's tokens one at a time, and "every robot" must
    /// not mean "the first to answer".
    ///
    /// A query that fails is retried until `within`; if none succeeded the last error is returned, so an empty
    /// answer always means that nobody is alive, never that nobody could be asked.
    pub async fn discover_robots(
        &self,
        within: Duration,
        wanted: &[RobotId],
    ) -> Result<Vec<RobotId>, ClientError> {
        let deadline = tokio::time::Instant::now() + within;
        let mut last: Option<Vec<RobotId>> = None;
        let mut error = None;
        loop {
            match self.robots().await {
                Ok(alive) => {
                    let done = if wanted.is_empty() {
                        !alive.is_empty() && last.as_ref() == Some(&alive)
                    } else {
                        wanted.iter().all(|w| alive.contains(w))
                    };
                    if done {
                        return Ok(alive);
                    }
                    last = Some(alive);
                }
                Err(e) => error = Some(e),
            }
            if tokio::time::Instant::now() >= deadline {
                return match (last, error) {
                    (Some(alive), _) => Ok(alive),
                    (None, Some(e)) => Err(e),
                    (None, None) => Ok(Vec::new()),
                };
            }
            let pause = if wanted.is_empty() { 500 } else { 100 };
            tokio::time::sleep(Duration::from_millis(pause)).await;
        }
    }

    /// Robots appearing and disappearing from now on, starting with those alive now.
    pub async fn watch_robots(&self) -> Result<RobotWatch, ClientError> {
        let sub = self
            .session
            .liveliness()
            .declare_subscriber(ALIVE_ALL)
            .history(true)
            .await
            .map_err(zerr)?;
        Ok(RobotWatch { sub })
    }

    async fn subscribe<T>(&self, key: String) -> Result<Subscription<T>, ClientError> {
        let sub = self.session.declare_subscriber(key).await.map_err(zerr)?;
        Ok(Subscription {
            sub,
            _t: PhantomData,
        })
    }

    pub async fn subscribe_state(
        &self,
        robot: &RobotId,
    ) -> Result<Subscription<StateMsg>, ClientError> {
        self.subscribe(robot.state_key()).await
    }

    pub async fn subscribe_events(
        &self,
        robot: &RobotId,
    ) -> Result<Subscription<EventMsg>, ClientError> {
        self.subscribe(robot.event_key()).await
    }

    /// Sends `payload` as a query on `key` and returns the first reply's bytes; an error reply is [`ClientError::Remote`].
    pub async fn request_raw(&self, key: &str, payload: Vec<u8>) -> Result<Vec<u8>, ClientError> {
        query(&self.session, key, payload, self.timeout).await
    }

    pub(crate) async fn request<Q: Serialize, R: DeserializeOwned>(
        &self,
        key: &str,
        req: &Q,
    ) -> Result<R, ClientError> {
        let payload = serde_json::to_vec(req).map_err(|e| ClientError::Protocol(e.to_string()))?;
        let bytes = self.request_raw(key, payload).await?;
        serde_json::from_slice(&bytes).map_err(|e| ClientError::Decode(e.to_string()))
    }

    /// A fresh auth block for `robot`: next sequence number, expiry, and the lease token held for it.
    pub fn auth(&self, robot: &RobotId) -> Auth {
        Auth {
            seq: self.seq.fetch_add(1, Ordering::Relaxed) + 1,
            expires_at_ms: unix_ms() + self.expiry.as_millis() as u64,
            operator: self.operator.clone(),
            lease: self.lease(robot).map(|g| g.token),
        }
    }

    /// The lease this client holds on `robot`, as last granted.
    pub fn lease(&self, robot: &RobotId) -> Option<LeaseGrant> {
        self.leases
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(robot)
            .cloned()
    }

    /// Sends a command with a fresh auth block; remembers lease grants and releases. A refusal is `Ok` with
    /// [`CommandResult::Refused`]; use [`Client::command_ok`] to turn it into an error.
    pub async fn command(
        &self,
        robot: &RobotId,
        command: WireCommand,
    ) -> Result<CommandReply, ClientError> {
        let releasing = matches!(command, WireCommand::LeaseRelease);
        let req = CommandRequest {
            v: VERSION,
            auth: self.auth(robot),
            command,
        };
        let reply: CommandReply = self.request(&robot.cmd_key(), &req).await?;
        if reply.seq != req.auth.seq {
            return Err(ClientError::Protocol(format!(
                "reply for seq {} to request {}",
                reply.seq, req.auth.seq
            )));
        }
        let mut leases = self.leases.lock().unwrap_or_else(|e| e.into_inner());
        match &reply.result {
            CommandResult::Ack { lease: Some(g), .. } => {
                leases.insert(robot.clone(), g.clone());
            }
            CommandResult::Ack { .. } if releasing => {
                leases.remove(robot);
            }
            CommandResult::Refused {
                code: RefusalCode::BadLease | RefusalCode::LeaseHeld | RefusalCode::LeaseRequired,
                ..
            } => {
                leases.remove(robot);
            }
            _ => {}
        }
        Ok(reply)
    }

    /// [`Client::command`], with a refusal as [`ClientError::Refused`].
    pub async fn command_ok(
        &self,
        robot: &RobotId,
        command: WireCommand,
    ) -> Result<CommandResult, ClientError> {
        match self.command(robot, command).await?.result {
            CommandResult::Refused { code, reason } => Err(ClientError::Refused { code, reason }),
            ack => Ok(ack),
        }
    }

    async fn lease_op(
        &self,
        robot: &RobotId,
        command: WireCommand,
    ) -> Result<LeaseGrant, ClientError> {
        self.command_ok(robot, command).await?;
        self.lease(robot)
            .ok_or_else(|| ClientError::Protocol("lease ack without a lease".into()))
    }

    pub async fn acquire_lease(
        &self,
        robot: &RobotId,
        ttl: Duration,
    ) -> Result<LeaseGrant, ClientError> {
        let ttl_ms = ttl.as_millis() as u64;
        self.lease_op(robot, WireCommand::LeaseAcquire { ttl_ms })
            .await
    }

    pub async fn renew_lease(
        &self,
        robot: &RobotId,
        ttl: Duration,
    ) -> Result<LeaseGrant, ClientError> {
        let ttl_ms = ttl.as_millis() as u64;
        self.lease_op(robot, WireCommand::LeaseRenew { ttl_ms })
            .await
    }

    pub async fn take_over_lease(
        &self,
        robot: &RobotId,
        ttl: Duration,
    ) -> Result<LeaseGrant, ClientError> {
        let ttl_ms = ttl.as_millis() as u64;
        self.lease_op(robot, WireCommand::LeaseTakeOver { ttl_ms })
            .await
    }

    pub async fn release_lease(&self, robot: &RobotId) -> Result<(), ClientError> {
        self.command_ok(robot, WireCommand::LeaseRelease)
            .await
            .map(|_| ())
    }

    /// Renews the lease on `robot` every `every` for `ttl` until the task is aborted or a renewal is refused.
    pub fn spawn_heartbeat(
        self: &Arc<Self>,
        robot: RobotId,
        ttl: Duration,
        every: Duration,
    ) -> tokio::task::JoinHandle<Result<(), ClientError>> {
        let me = self.clone();
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(every);
            tick.tick().await;
            loop {
                tick.tick().await;
                me.renew_lease(&robot, ttl).await?;
            }
        })
    }

    /// Closes the session.
    pub async fn close(self) -> Result<(), ClientError> {
        self.session.close().await.map_err(zerr)
    }
}

fn zerr(e: zenoh::Error) -> ClientError {
    ClientError::Zenoh(e.to_string())
}
