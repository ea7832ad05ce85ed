//! Fixed-capacity time series for the detail charts: the newest `capacity` points, oldest dropped first.

use std::collections::VecDeque;

/// `(t seconds, value)` points, at most `capacity` of them; memory does not grow with uptime.
#[derive(Clone, Debug)]
pub struct History {
    points: VecDeque<(f64, f64)>,
    capacity: usize,
}

impl History {
    /// `capacity` is clamped to at least 1.
    pub fn new(capacity: usize) -> History {
        let capacity = capacity.max(1);
        History {
            points: VecDeque::with_capacity(capacity),
            capacity,
        }
    }

    pub fn push(&mut self, t: f64, value: f64) {
        if self.points.len() == self.capacity {
            self.points.pop_front();
        }
        self.points.push_back((t, value));
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    pub fn last(&self) -> Option<(f64, f64)> {
        self.points.back().copied()
    }

    /// Copies the points, oldest first, into `out` (reused between frames) in the shape ratatui's `Chart` takes.
    pub fn copy_into(&self, out: &mut Vec<(f64, f64)>) {
        out.clear();
        out.extend(self.points.iter().copied());
    }

    /// Smallest and largest value, or `None` when empty.
    pub fn value_range(&self) -> Option<(f64, f64)> {
        self.points.iter().fold(None, |acc, &(_, v)| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
    }

    /// Time of the oldest and the newest point.
    pub fn time_range(&self) -> Option<(f64, f64)> {
        Some((self.points.front()?.0, self.points.back()?.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drops_oldest_at_capacity() {
        let mut h = History::new(3);
        for i in 0..5 {
            h.push(i as f64, 10.0 * i as f64);
        }
        let mut out = Vec::new();
        h.copy_into(&mut out);
        assert_eq!(out, vec![(2.0, 20.0), (3.0, 30.0), (4.0, 40.0)]);
        assert_eq!(h.time_range(), Some((2.0, 4.0)));
        assert_eq!(h.value_range(), Some((20.0, 40.0)));
    }

    #[test]
    fn zero_capacity_keeps_one_point() {
        let mut h = History::new(0);
        h.push(0.0, 1.0);
        h.push(1.0, 2.0);
        assert_eq!((h.len(), h.last()), (1, Some((1.0, 2.0))));
    }
}
