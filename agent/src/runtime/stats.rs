//! Loop-period statistics: a fixed-size histogram (5 µs bins up to 40 ms, then one overflow bin) filled every tick
//! without allocation, summarised as p50 / p99 / max and missed deadlines.

use std::time::Duration;

const BIN_NS: u64 = 5_000;
const BINS: usize = 8_000;

/// Summary of the loop periods so far (µs). Percentiles are bin centres: ±2.5 µs.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct LoopStats {
    /// Periods measured (ticks − 1).
    pub samples: u64,
    pub nominal_us: f32,
    pub p50_us: f32,
    pub p99_us: f32,
    pub max_us: f32,
    /// Periods longer than 1.5 × nominal: the loop ran late by at least half a period. Counted only for backends
    /// paced to wall-clock time.
    pub missed_deadlines: u64,
}

/// The histogram behind [`LoopStats`]; allocate once, then `record` allocates nothing.
pub struct PeriodHistogram {
    bins: Box<[u32; BINS]>,
    overflow: u64,
    samples: u64,
    max_ns: u64,
    nominal_ns: u64,
    missed: u64,
    count_missed: bool,
}

impl PeriodHistogram {
    pub fn new(nominal: Duration, count_missed: bool) -> PeriodHistogram {
        PeriodHistogram {
            bins: Box::new([0; BINS]),
            overflow: 0,
            samples: 0,
            max_ns: 0,
            nominal_ns: nominal.as_nanos() as u64,
            missed: 0,
            count_missed,
        }
    }

    #[inline]
    pub fn record(&mut self, period: Duration) {
        let ns = period.as_nanos().min(u64::MAX as u128) as u64;
        match self.bins.get_mut((ns / BIN_NS) as usize) {
            Some(b) => *b = b.saturating_add(1),
            None => self.overflow += 1,
        }
        self.samples += 1;
        self.max_ns = self.max_ns.max(ns);
        if self.count_missed && 2 * ns > 3 * self.nominal_ns {
            self.missed += 1;
        }
    }

    /// The period at quantile `q` in (0, 1], in ns (bin centre; the maximum when it falls in the overflow bin).
    fn quantile_ns(&self, q: f64) -> u64 {
        if self.samples == 0 {
            return 0;
        }
        let rank = ((q * self.samples as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (i, &n) in self.bins.iter().enumerate() {
            seen += n as u64;
            if seen >= rank {
                return i as u64 * BIN_NS + BIN_NS / 2;
            }
        }
        self.max_ns
    }

    /// Costs a pass over the bins (≈ µs): call it every few ticks, not every tick.
    pub fn summary(&self) -> LoopStats {
        let us = |ns: u64| ns as f32 / 1000.0;
        LoopStats {
            samples: self.samples,
            nominal_us: us(self.nominal_ns),
            p50_us: us(self.quantile_ns(0.5)),
            p99_us: us(self.quantile_ns(0.99)),
            max_us: us(self.max_ns),
            missed_deadlines: self.missed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_max_and_missed_deadlines() {
        let mut h = PeriodHistogram::new(Duration::from_micros(2500), true);
        for _ in 0..98 {
            h.record(Duration::from_micros(2500));
        }
        h.record(Duration::from_micros(3000)); // late but within half a period
        h.record(Duration::from_micros(60_000)); // beyond the histogram: overflow bin
        let s = h.summary();
        assert_eq!(s.samples, 100);
        assert!((s.p50_us - 2502.5).abs() < 1e-3, "{s:?}");
        assert!((s.p99_us - 3002.5).abs() < 1e-3, "{s:?}");
        assert_eq!(s.max_us, 60_000.0);
        assert_eq!(s.missed_deadlines, 1);
        let mut unpaced = PeriodHistogram::new(Duration::from_micros(2500), false);
        unpaced.record(Duration::from_millis(10));
        assert_eq!(unpaced.summary().missed_deadlines, 0);
    }
}
