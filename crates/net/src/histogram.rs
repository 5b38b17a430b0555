//! Fixed-bin histograms of durations (wake-up lateness, compute time, delays), allocated once,
//! with percentiles: what the loops report as p50 / p99 / max.

use serde::Serialize;

/// A histogram of durations in `bins` bins of `resolution_ns` from 0; values beyond the last
/// bin are counted in it (the maximum is kept exactly), negative values in the first
/// (and counted). [`Histogram::add`] allocates nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct Histogram {
    resolution_ns: u64,
    bins: Vec<u32>,
    count: u64,
    sum_ns: f64,
    min_ns: i64,
    max_ns: i64,
    overflow: u64,
    negative: u64,
}

/// Percentiles of a [`Histogram`] in seconds. A percentile is the upper edge of the bin
/// where the cumulative count reaches it (a conservative value), at most the maximum.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Summary {
    /// Values added.
    pub count: u64,
    /// Their mean \[s\].
    pub mean_s: f64,
    /// The smallest \[s\].
    pub min_s: f64,
    /// The median \[s\].
    pub p50_s: f64,
    /// The 90th percentile \[s\].
    pub p90_s: f64,
    /// The 99th percentile \[s\].
    pub p99_s: f64,
    /// The 99.9th percentile \[s\].
    pub p999_s: f64,
    /// The largest \[s\].
    pub max_s: f64,
}

impl Histogram {
    /// `bins` bins of `resolution_ns` (both at least 1).
    pub fn new(resolution_ns: u64, bins: usize) -> Histogram {
        Histogram {
            resolution_ns: resolution_ns.max(1),
            bins: vec![0; bins.max(1)],
            count: 0,
            sum_ns: 0.0,
            min_ns: 0,
            max_ns: 0,
            overflow: 0,
            negative: 0,
        }
    }

    /// 1 us bins up to 100 ms: wake-up lateness and compute time.
    pub fn timing() -> Histogram {
        Histogram::new(1_000, 100_000)
    }

    /// 10 us bins up to 2 s: link delays.
    pub fn delays() -> Histogram {
        Histogram::new(10_000, 200_000)
    }

    /// Adds one value \[ns\].
    #[inline]
    pub fn add(&mut self, ns: i64) {
        let last = self.bins.len() - 1;
        let bin = if ns < 0 {
            self.negative += 1;
            0
        } else {
            let b = (ns as u64 / self.resolution_ns) as usize;
            if b > last {
                self.overflow += 1;
                last
            } else {
                b
            }
        };
        if let Some(c) = self.bins.get_mut(bin) {
            *c = c.saturating_add(1);
        }
        if self.count == 0 {
            self.min_ns = ns;
            self.max_ns = ns;
        } else {
            self.min_ns = self.min_ns.min(ns);
            self.max_ns = self.max_ns.max(ns);
        }
        self.count += 1;
        self.sum_ns += ns as f64;
    }

    /// Adds one value given in seconds.
    #[inline]
    pub fn add_secs(&mut self, s: f64) {
        if s.is_finite() {
            self.add((s * 1e9).round() as i64);
        }
    }

    /// Values added.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Values beyond the last bin.
    pub fn overflow(&self) -> u64 {
        self.overflow
    }

    /// Negative values (counted in the first bin).
    pub fn negative(&self) -> u64 {
        self.negative
    }

    /// The largest value \[ns\] (0 if empty).
    pub fn max_ns(&self) -> i64 {
        self.max_ns
    }

    /// The bin width \[ns\].
    pub fn resolution_ns(&self) -> u64 {
        self.resolution_ns
    }

    /// The bin counts.
    pub fn bins(&self) -> &[u32] {
        &self.bins
    }

    /// The `q`-quantile \[ns\], `q` in `[0, 1]` (0 if empty).
    pub fn quantile_ns(&self, q: f64) -> i64 {
        if self.count == 0 {
            return 0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.count as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (i, &c) in self.bins.iter().enumerate() {
            seen += u64::from(c);
            if seen >= rank {
                if i + 1 == self.bins.len() {
                    // The last bin is open above: its values reach the exact maximum.
                    return self.max_ns;
                }
                let edge = ((i as u64 + 1) * self.resolution_ns) as i64;
                return edge.min(self.max_ns).max(self.min_ns);
            }
        }
        self.max_ns
    }

    /// The summary in seconds.
    pub fn summary(&self) -> Summary {
        let s = |ns: i64| ns as f64 / 1e9;
        Summary {
            count: self.count,
            mean_s: if self.count > 0 {
                self.sum_ns / self.count as f64 / 1e9
            } else {
                0.0
            },
            min_s: s(self.min_ns),
            p50_s: s(self.quantile_ns(0.5)),
            p90_s: s(self.quantile_ns(0.9)),
            p99_s: s(self.quantile_ns(0.99)),
            p999_s: s(self.quantile_ns(0.999)),
            max_s: s(self.max_ns),
        }
    }

    /// Adds every value of `other` (same bins required; otherwise `false`, nothing changed).
    pub fn merge(&mut self, other: &Histogram) -> bool {
        if other.resolution_ns != self.resolution_ns || other.bins.len() != self.bins.len() {
            return false;
        }
        if other.count == 0 {
            return true;
        }
        for (a, b) in self.bins.iter_mut().zip(&other.bins) {
            *a = a.saturating_add(*b);
        }
        if self.count == 0 {
            self.min_ns = other.min_ns;
            self.max_ns = other.max_ns;
        } else {
            self.min_ns = self.min_ns.min(other.min_ns);
            self.max_ns = self.max_ns.max(other.max_ns);
        }
        self.count += other.count;
        self.sum_ns += other.sum_ns;
        self.overflow += other.overflow;
        self.negative += other.negative;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_against_a_sorted_list() {
        // 1000 values 0, 7, 14, ... ns in 10 ns bins: the q-quantile of the sorted list lies in
        // the bin whose upper edge is reported.
        let mut h = Histogram::new(10, 1000);
        let values: Vec<i64> = (0..1000).map(|i| i * 7).collect();
        for &v in values.iter().rev() {
            h.add(v);
        }
        for q in [0.5, 0.9, 0.99] {
            let exact = values[((q * 1000.0) as usize).saturating_sub(1)];
            let got = h.quantile_ns(q);
            assert!(got >= exact && got - exact <= 10, "q {q}: {got} vs {exact}");
        }
        let s = h.summary();
        assert_eq!(s.count, 1000);
        assert_eq!(s.max_s, 6993e-9);
        assert_eq!(s.min_s, 0.0);
        assert!((s.mean_s - 3496.5e-9).abs() < 1e-15);
        assert_eq!(h.overflow(), 0);
    }

    #[test]
    fn overflow_and_negatives_are_counted_and_bounded() {
        let mut h = Histogram::new(1_000, 10);
        h.add(-5);
        h.add(50_000);
        h.add(2_500);
        assert_eq!((h.negative(), h.overflow(), h.count()), (1, 1, 3));
        // The top percentile is the exact maximum, not the last bin's edge.
        assert_eq!(h.quantile_ns(1.0), 50_000);
        assert_eq!(h.quantile_ns(0.0), 1_000);
        assert_eq!(Histogram::timing().summary(), Summary::default());
        let mut g = Histogram::new(1_000, 10);
        g.add(3_000);
        assert!(h.merge(&g));
        assert_eq!((h.count(), h.max_ns()), (4, 50_000));
        assert!(!h.merge(&Histogram::new(2_000, 10)));
    }
}
