//! The whole fleet as the console sees it: robots keyed by id, updated from the link, sorted and filtered for
//! the fleet table.

use std::cmp::Ordering;
use std::collections::BTreeMap;
use std::time::Duration;

use crate::link::messages::Update;
use crate::model::RobotView;

/// Fleet table columns, in display order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Column {
    Id,
    Mode,
    Policy,
    Height,
    Upright,
    LastSeen,
    Latency,
    Lease,
}

impl Column {
    pub const ALL: [Column; 8] = [
        Column::Id,
        Column::Mode,
        Column::Policy,
        Column::Height,
        Column::Upright,
        Column::LastSeen,
        Column::Latency,
        Column::Lease,
    ];

    pub fn title(self) -> &'static str {
        match self {
            Column::Id => "robot",
            Column::Mode => "mode",
            Column::Policy => "policy",
            Column::Height => "height",
            Column::Upright => "upright",
            Column::LastSeen => "seen",
            Column::Latency => "latency",
            Column::Lease => "lease",
        }
    }

    /// The next column (wrapping), for the sort key.
    pub fn next(self) -> Column {
        let i = Column::ALL.iter().position(|&c| c == self).unwrap_or(0);
        Column::ALL[(i + 1) % Column::ALL.len()]
    }
}

/// How the table is ordered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sort {
    pub column: Column,
    pub descending: bool,
}

impl Default for Sort {
    fn default() -> Sort {
        Sort {
            column: Column::Id,
            descending: false,
        }
    }
}

/// All robots the console knows of.
#[derive(Clone, Debug, Default)]
pub struct Fleet {
    robots: BTreeMap<String, RobotView>,
}

impl Fleet {
    pub fn new() -> Fleet {
        Fleet::default()
    }

    pub fn len(&self) -> usize {
        self.robots.len()
    }

    pub fn is_empty(&self) -> bool {
        self.robots.is_empty()
    }

    pub fn get(&self, id: &str) -> Option<&RobotView> {
        self.robots.get(id)
    }

    pub fn iter(&self) -> impl Iterator<Item = &RobotView> {
        self.robots.values()
    }

    /// Takes one update from the link, received at `now`.
    pub fn apply(&mut self, update: &Update, now: Duration) {
        match update {
            Update::Appeared { robot } => {
                let view = self.entry(robot, now);
                view.online = true;
                view.last_seen = now;
            }
            Update::Gone { robot } => self.mark_gone(robot, now),
            Update::State(sample) => self.entry(&sample.robot, now).apply(sample, now),
            Update::Event(event) => self.entry(&event.robot, now).push_event(&event.text, now),
        }
    }

    fn entry(&mut self, id: &str, now: Duration) -> &mut RobotView {
        // Look up before inserting so the steady state (known robot) allocates no key.
        if !self.robots.contains_key(id) {
            self.robots.insert(id.to_string(), RobotView::new(id, now));
        }
        self.robots
            .get_mut(id)
            .unwrap_or_else(|| unreachable!("inserted above"))
    }

    /// The robot's liveliness token went away: it stays listed, shown offline, until it reappears or is forgotten.
    pub fn mark_gone(&mut self, id: &str, now: Duration) {
        if let Some(view) = self.robots.get_mut(id) {
            if view.online {
                view.online = false;
                view.push_event("liveliness lost", now);
            }
        }
    }

    /// Removes robots that have been offline; returns how many.
    pub fn forget_offline(&mut self) -> usize {
        let before = self.robots.len();
        self.robots.retain(|_, v| v.online);
        before - self.robots.len()
    }

    /// The table's rows: robots whose id, mode, policy or lease holder contains `filter` (case-insensitive),
    /// ordered by `sort` with the id as tie-break.
    pub fn rows(&self, filter: &str, sort: Sort) -> Vec<&RobotView> {
        let needle = filter.trim().to_lowercase();
        let mut rows: Vec<&RobotView> = self
            .robots
            .values()
            .filter(|r| needle.is_empty() || matches(r, &needle))
            .collect();
        rows.sort_by(|a, b| {
            let o = compare(a, b, sort.column);
            let o = if sort.descending { o.reverse() } else { o };
            o.then_with(|| a.id.cmp(&b.id))
        });
        rows
    }
}

fn matches(r: &RobotView, needle: &str) -> bool {
    let has = |s: &str| s.to_lowercase().contains(needle);
    has(&r.id)
        || has(r.mode_label())
        || has(&r.policy_id)
        || r.lease_holder.as_deref().is_some_and(has)
        || (!r.online && "offline".contains(needle))
}

fn compare(a: &RobotView, b: &RobotView, column: Column) -> Ordering {
    match column {
        Column::Id => a.id.cmp(&b.id),
        Column::Mode => a.mode.cmp(&b.mode),
        Column::Policy => a.policy_id.cmp(&b.policy_id),
        Column::Height => a.base_height.total_cmp(&b.base_height),
        Column::Upright => a.upright.cmp(&b.upright),
        // Most recently seen first when ascending.
        Column::LastSeen => b.last_seen.cmp(&a.last_seen),
        Column::Latency => a.latency.cmp(&b.latency),
        Column::Lease => a.lease_holder.cmp(&b.lease_holder),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::messages::{Mode, RobotEvent};
    use crate::model::tests::sample;

    fn fleet() -> Fleet {
        let mut f = Fleet::new();
        let t = Duration::from_secs(1);
        for (id, mode, h) in [
            ("r2", Mode::Damp, 0.10),
            ("r1", Mode::Recover, 0.45),
            ("r3", Mode::Estop, 0.30),
        ] {
            f.apply(&Update::State(Box::new(sample(id, mode, h))), t);
        }
        f
    }

    fn ids(rows: &[&RobotView]) -> Vec<String> {
        rows.iter().map(|r| r.id.clone()).collect()
    }

    #[test]
    fn sorts_by_column_both_ways() {
        let f = fleet();
        assert_eq!(ids(&f.rows("", Sort::default())), ["r1", "r2", "r3"]);
        let by_height = Sort {
            column: Column::Height,
            descending: true,
        };
        assert_eq!(ids(&f.rows("", by_height)), ["r1", "r3", "r2"]);
        let by_mode = Sort {
            column: Column::Mode,
            descending: false,
        };
        assert_eq!(ids(&f.rows("", by_mode)), ["r2", "r1", "r3"]);
    }

    #[test]
    fn filters_on_id_mode_and_offline() {
        let mut f = fleet();
        assert_eq!(ids(&f.rows("R3", Sort::default())), ["r3"]);
        assert_eq!(ids(&f.rows("estop", Sort::default())), ["r3"]);
        assert!(f.rows("nothing-matches", Sort::default()).is_empty());
        f.apply(&Update::Gone { robot: "r2".into() }, Duration::from_secs(2));
        assert_eq!(ids(&f.rows("offline", Sort::default())), ["r2"]);
        assert_eq!(f.forget_offline(), 1);
        assert_eq!(f.len(), 2);
    }

    #[test]
    fn liveliness_and_events_create_entries() {
        let mut f = Fleet::new();
        f.apply(&Update::Appeared { robot: "r9".into() }, Duration::ZERO);
        let ev = RobotEvent {
            robot: "r9".into(),
            text: "fall detected".into(),
        };
        f.apply(&Update::Event(ev), Duration::from_secs(1));
        let r = f.get("r9").map(|r| (r.mode, r.events.len()));
        assert_eq!(r, Some((None, 1)));
        f.apply(&Update::Gone { robot: "r9".into() }, Duration::from_secs(2));
        assert_eq!(f.get("r9").map(|r| r.online), Some(false));
    }
}
