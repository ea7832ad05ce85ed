//! The handle network tasks use to talk to the control thread: commands and policy deploys that wait for the tick
//! that applies them, the latest snapshot, and events. Cheap to clone; `Send + Sync`. Nothing here can block the
//! control thread: requests go through lock-free queues, and the mutexes are shared by handles only.

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::channels::Shared;
use super::command::{Applied, Command, Refusal, RtCommand, RtReply, RtRequest};
use super::events::Event;
use super::snapshot::Snapshot;
use super::swap::{LoadedPolicy, Staged};
use crate::policy::PolicyFile;

/// Replies nobody claimed (their waiter timed out) are forgotten after this long.
const MAILBOX_TTL: Duration = Duration::from_secs(10);
/// How often a waiter looks for its reply.
const POLL: Duration = Duration::from_micros(200);

#[derive(Clone)]
pub struct RuntimeHandle {
    shared: Arc<Shared>,
}

impl RuntimeHandle {
    pub(crate) fn new(shared: Arc<Shared>) -> RuntimeHandle {
        RuntimeHandle { shared }
    }

    /// Sends a command and waits up to `timeout` for the tick that applies or refuses it.
    pub fn command(&self, cmd: Command, timeout: Duration) -> Result<Applied, Refusal> {
        let req = cmd.to_request()?;
        // Disturbances go to the backend even on hardware, so that its own reason for refusing reaches the operator.
        let id = self.next_id();
        let deadline = Instant::now() + timeout;
        let mut msg = RtCommand { id, req };
        // A full queue (a flood of commands) is waited out like any other delay.
        while let Err(back) = self.shared.commands.push(msg) {
            msg = back;
            self.check_alive()?;
            if Instant::now() >= deadline {
                return Err(Refusal::Timeout);
            }
            std::thread::sleep(POLL);
        }
        self.wait_reply(id, deadline)
    }

    /// The latest published snapshot.
    pub fn snapshot(&self) -> Snapshot {
        self.shared.snapshot.latest()
    }

    /// Moves every pending event into `out` (appends).
    pub fn drain_events(&self, out: &mut Vec<Event>) {
        self.shared.events.drain_into(out);
    }

    /// Events dropped because nobody drained the queue in time.
    pub fn events_dropped(&self) -> u64 {
        self.shared.events.dropped()
    }

    /// Validates `policy` for this robot, then has the control thread swap it in at a tick boundary; the acting
    /// policy is kept for rollback. A refused policy changes nothing.
    pub fn stage_policy(
        &self,
        id: String,
        policy: PolicyFile,
        timeout: Duration,
    ) -> Result<Applied, Refusal> {
        self.check_alive()?;
        if id.is_empty() || id.len() > 256 {
            return Err(Refusal::Invalid(format!(
                "policy id must be 1 to 256 bytes, got {} bytes",
                id.len()
            )));
        }
        let slot = self.shared.next_slot.fetch_add(1, Ordering::Relaxed);
        let loaded = LoadedPolicy::prepare(slot, policy, &self.shared.spec)
            .map_err(|e| Refusal::Invalid(e.to_string()))?;
        self.ids().insert(slot, id);
        self.drain_retired();
        let req = self.next_id();
        let deadline = Instant::now() + timeout;
        let mut staged = Staged {
            id: req,
            policy: Box::new(loaded),
        };
        while let Err(back) = self.shared.staged.push(staged) {
            staged = back;
            self.drain_retired();
            if let Err(e) = self.check_alive() {
                self.ids().remove(&slot);
                return Err(e);
            }
            if Instant::now() >= deadline {
                self.ids().remove(&slot);
                return Err(Refusal::Timeout);
            }
            std::thread::sleep(POLL);
        }
        let applied = self.wait_reply(req, deadline)?;
        self.settle(&applied, deadline);
        Ok(applied)
    }

    /// Makes the previous policy the acting one again (at a tick boundary).
    pub fn rollback_policy(&self, timeout: Duration) -> Result<Applied, Refusal> {
        let id = self.next_id();
        let deadline = Instant::now() + timeout;
        self.shared
            .commands
            .push(RtCommand {
                id,
                req: RtRequest::Rollback,
            })
            .map_err(|_| Refusal::Timeout)?;
        let applied = self.wait_reply(id, deadline)?;
        self.settle(&applied, deadline);
        Ok(applied)
    }

    /// Waits for the snapshot of the tick that applied a swap: the control thread replies before it publishes
    /// that tick, and [`Self::policy_id`] reads the acting slot from the snapshot (without this, a caller that
    /// asks right after a rollback could be told the policy it just left). At most one tick; a stopped thread or
    /// the deadline end the wait, the swap itself stands.
    fn settle(&self, applied: &Applied, deadline: Instant) {
        while self.snapshot().tick < applied.tick && self.is_running() && Instant::now() < deadline
        {
            std::thread::sleep(POLL);
        }
    }

    /// Id of the acting policy ("" when none).
    pub fn policy_id(&self) -> String {
        let slot = self.snapshot().policy_slot;
        self.policy_id_of(slot).unwrap_or_default()
    }

    /// Id of the policy in `slot` (snapshots and events name policies by slot).
    pub fn policy_id_of(&self, slot: u32) -> Option<String> {
        self.ids().get(&slot).cloned()
    }

    /// True for a simulated robot (disturbances allowed).
    pub fn is_simulated(&self) -> bool {
        self.shared.simulated
    }

    pub fn pd_rate_hz(&self) -> f64 {
        self.shared.pd_rate_hz
    }

    /// False once the control thread has stopped.
    pub fn is_running(&self) -> bool {
        self.shared.running.load(Ordering::Acquire)
    }

    fn ids(&self) -> std::sync::MutexGuard<'_, std::collections::HashMap<u32, String>> {
        // The map holds owned strings only: a panic elsewhere cannot leave it half-updated.
        self.shared
            .policy_ids
            .lock()
            .unwrap_or_else(|p| p.into_inner())
    }

    fn next_id(&self) -> u64 {
        self.shared.next_id.fetch_add(1, Ordering::Relaxed)
    }

    fn check_alive(&self) -> Result<(), Refusal> {
        if self.is_running() {
            Ok(())
        } else {
            Err(Refusal::ShutDown)
        }
    }

    /// Frees, on this thread, the policies the control thread retired.
    fn drain_retired(&self) {
        let mut freed = Vec::new();
        while let Some(p) = self.shared.retired.pop() {
            freed.push(p.slot);
        }
        if !freed.is_empty() {
            let mut ids = self.ids();
            for slot in freed {
                ids.remove(&slot);
            }
        }
    }

    fn wait_reply(&self, id: u64, deadline: Instant) -> Result<Applied, Refusal> {
        loop {
            if let Some(r) = self.take_reply(id) {
                return r.result.map_err(Refusal::from);
            }
            self.drain_retired();
            if !self.is_running() {
                // The last replies may have landed just before the thread stopped.
                return match self.take_reply(id) {
                    Some(r) => r.result.map_err(Refusal::from),
                    None => Err(Refusal::ShutDown),
                };
            }
            if Instant::now() >= deadline {
                return Err(Refusal::Timeout);
            }
            std::thread::sleep(POLL);
        }
    }

    /// Our reply from the mailbox or the queue; others' replies are parked in the mailbox for their waiters.
    fn take_reply(&self, id: u64) -> Option<RtReply> {
        let mut mailbox = self
            .shared
            .mailbox
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        let now = Instant::now();
        while let Some(r) = self.shared.replies.pop() {
            mailbox.push((r, now));
        }
        mailbox.retain(|(_, at)| now.duration_since(*at) < MAILBOX_TTL);
        let i = mailbox.iter().position(|(r, _)| r.id == id)?;
        Some(mailbox.swap_remove(i).0)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn handles_cross_threads() {
        fn send_sync<T: Send + Sync + Clone>() {}
        send_sync::<super::RuntimeHandle>();
    }
}
