//! An in-process client of the fleet for what the console's output does not show (state ticks, raw protocol
//! requests): connect, wait for robots, take the next state message of a robot.

use std::time::{Duration, Instant};

use agent::client::Client;
use agent::net_config::NetConfig;
use agent::protocol::{RobotId, StateMsg};

use crate::HarnessError;

/// Connects as `operator` (retrying while the network is not up yet, e.g. a router that is starting).
pub async fn connect(
    net: &NetConfig,
    operator: &str,
    within: Duration,
) -> Result<Client, HarnessError> {
    let end = Instant::now() + within;
    loop {
        match Client::connect(net, operator).await {
            Ok(c) => return Ok(c),
            Err(e) if Instant::now() >= end => return Err(e.into()),
            Err(_) => tokio::time::sleep(Duration::from_millis(200)).await,
        }
    }
}

/// A robot id the tests know is valid.
pub fn rid(id: &str) -> Result<RobotId, HarnessError> {
    RobotId::new(id.to_string()).map_err(|e| HarnessError::Parse {
        what: format!("robot id {id:?}"),
        message: e.to_string(),
    })
}

/// Waits until every robot in `ids` is alive (liveliness) as `client` sees it.
pub async fn wait_robots(
    client: &Client,
    ids: &[String],
    within: Duration,
) -> Result<(), HarnessError> {
    let end = Instant::now() + within;
    let mut seen = Vec::new();
    loop {
        if let Ok(r) = client.robots().await {
            seen = r.iter().map(|id| id.to_string()).collect();
            if ids.iter().all(|id| seen.contains(id)) {
                return Ok(());
            }
        }
        if Instant::now() >= end {
            return Err(HarnessError::Timeout {
                what: "the observer".into(),
                until: format!("see robots {ids:?}"),
                within,
                output: format!("saw {seen:?}"),
            });
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// The next state message `robot` publishes (a fresh subscription).
pub async fn next_state(
    client: &Client,
    robot: &str,
    within: Duration,
) -> Result<StateMsg, HarnessError> {
    let id = rid(robot)?;
    let mut sub = client.subscribe_state(&id).await?;
    let timeout = || HarnessError::Timeout {
        what: format!("robot {robot}"),
        until: "publish a state message".into(),
        within,
        output: String::new(),
    };
    let end = tokio::time::Instant::now() + within;
    loop {
        match tokio::time::timeout_at(end, sub.next()).await {
            Ok(Some(Ok(msg))) => return Ok(msg),
            // Another version's message: wait for the next.
            Ok(Some(Err(_))) => continue,
            Ok(None) | Err(_) => return Err(timeout()),
        }
    }
}
