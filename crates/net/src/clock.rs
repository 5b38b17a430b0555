//! Clocks and pacing of the real-time loops: `CLOCK_MONOTONIC` in nanoseconds (the stamp of
//! every datagram; on one host its values compare across processes), the time base of a
//! session, absolute-deadline waits, and the thread's timer slack.
//!
//! # The time base
//!
//! The task time `t` (seconds; `t = 0` is the start of the task: the funnels `lambda(t)`, the
//! reference `x_d(t)` and the plant's `t = k dt` are functions of it) is defined by the robot:
//! its accepting handshake reply carries `origin_ns`, the robot's `CLOCK_MONOTONIC` at
//! `t = 0`. A reading `c` of the controller's clock is the task time
//!
//! ```text
//! t = (c + offset - origin_ns) 1e-9        offset = robot clock - controller clock
//! ```
//!
//! On one host both read the same clock and `offset = 0` ([`ClockMode::Shared`]). Across
//! hosts the offset is estimated NTP-style from round trips ([`ClockMode::Estimated`],
//! [`OffsetEstimator`]): the sample with the smallest round trip, which assumes equal one-way
//! delays and is off by `(d_out - d_back) / 2` otherwise. With the paper's `tau_s != tau_u`
//! that error is real: a one-way delay measured with the estimate is biased by as much (see
//! `docs/wire-protocol.md`).

use std::num::NonZeroU64;

use rustix::time::{ClockId, Timespec};
use serde::Serialize;

use crate::session::RoundTrip;

/// `CLOCK_MONOTONIC` now \[ns\]: the clock of every stamp. Never allocates; a vDSO read.
#[inline]
pub fn now_ns() -> u64 {
    let t = rustix::time::clock_gettime(ClockId::Monotonic);
    (t.tv_sec as u64)
        .wrapping_mul(1_000_000_000)
        .wrapping_add(t.tv_nsec as u64)
}

fn timespec(ns: u64) -> Timespec {
    Timespec {
        tv_sec: (ns / 1_000_000_000) as _,
        tv_nsec: (ns % 1_000_000_000) as _,
    }
}

/// Sleeps until the absolute `CLOCK_MONOTONIC` instant `ns` (`clock_nanosleep` with
/// `TIMER_ABSTIME`: no drift from the time spent computing). Returns at once if it has passed.
pub fn sleep_until(ns: u64) {
    let ts = timespec(ns);
    // EINTR: sleep again until the same instant.
    while let Err(rustix::io::Errno::INTR) =
        rustix::thread::clock_nanosleep_absolute(ClockId::Monotonic, &ts)
    {}
}

/// `a - b` in seconds (signed).
#[inline]
pub fn secs_between(a: u64, b: u64) -> f64 {
    (a as i128 - b as i128) as f64 * 1e-9
}

/// Sets this thread's timer slack to 1 ns (Linux rounds sleeps up by the slack, 50 us by
/// default: a tenth of a 10 kHz period). Best effort: returns whether it was set.
pub fn tighten_timer_slack() -> bool {
    rustix::thread::set_current_timer_slack(NonZeroU64::new(1)).is_ok()
}

/// Sets this thread's nice value (Linux: `setpriority` of the thread id): a negative value
/// lets a sleeping real-time loop preempt the busy processes beside it when it wakes (the
/// loops use little CPU). Lowering the nice value needs root or `CAP_SYS_NICE`.
pub fn set_thread_nice(nice: i32) -> std::io::Result<()> {
    rustix::process::setpriority_process(Some(rustix::thread::gettid()), nice)
        .map_err(std::io::Error::from)
}

/// Prepares the calling thread for a real-time loop: the tightest timer slack, then the nice
/// value (a refusal is noted in `events`, and the loop runs at the default priority).
pub fn prepare_thread(nice: Option<i32>, events: &crate::events::EventLog) {
    tighten_timer_slack();
    if let Some(why) = apply_nice(nice) {
        events.note(format_args!("{why}"));
    }
}

/// Applies `nice` to this thread if given; on failure, a sentence for the log.
pub fn apply_nice(nice: Option<i32>) -> Option<String> {
    let n = nice?;
    set_thread_nice(n).err().map(|e| {
        format!(
            "cannot set the loop thread's nice value to {n} ({e}): it runs at the default priority; run as root or with CAP_SYS_NICE, or pass --nice 0"
        )
    })
}

/// How the controller relates its clock to the robot's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ClockMode {
    /// Both ends read one `CLOCK_MONOTONIC` (one host): offset 0.
    Shared,
    /// Different hosts: the offset is estimated from round trips before the start and then
    /// frozen (a moving offset would make `t` jump).
    Estimated,
}

impl ClockMode {
    /// `shared` or `estimated`.
    pub fn as_str(self) -> &'static str {
        match self {
            ClockMode::Shared => "shared",
            ClockMode::Estimated => "estimated",
        }
    }
}

impl std::str::FromStr for ClockMode {
    type Err = String;
    fn from_str(s: &str) -> Result<ClockMode, String> {
        match s {
            "shared" => Ok(ClockMode::Shared),
            "estimated" => Ok(ClockMode::Estimated),
            _ => Err(format!(
                "unknown clock mode '{s}': use shared (one host) or estimated (across hosts)"
            )),
        }
    }
}

/// The task-time mapping of one end: `t = (local + offset_ns - origin_ns) 1e-9`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct TimeBase {
    /// The robot's clock at `t = 0` \[ns\].
    pub origin_ns: u64,
    /// The robot's clock minus this end's clock \[ns\] (0 at the robot and on one host).
    pub offset_ns: i64,
}

impl TimeBase {
    /// The task time \[s\] of a reading `local_ns` of this end's clock.
    #[inline]
    pub fn task_time(&self, local_ns: u64) -> f64 {
        (local_ns as i128 + self.offset_ns as i128 - self.origin_ns as i128) as f64 * 1e-9
    }

    /// The task time \[s\] of a reading `robot_ns` of the robot's clock.
    #[inline]
    pub fn robot_task_time(&self, robot_ns: u64) -> f64 {
        secs_between(robot_ns, self.origin_ns)
    }

    /// This end's clock reading \[ns\] at task time `t` \[s\] (saturating at 0).
    #[inline]
    pub fn local_at(&self, t: f64) -> u64 {
        let ns = self.origin_ns as i128 - self.offset_ns as i128 + (t * 1e9).round() as i128;
        ns.clamp(0, u64::MAX as i128) as u64
    }
}

/// The NTP-style offset estimate: of every round trip seen, the one with the smallest `rtt`
/// (the least queueing, so the least asymmetric), its offset. Allocation-free.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct OffsetEstimator {
    /// Round trips seen.
    pub samples: u64,
    /// The smallest round trip \[s\] (0 before any sample).
    pub rtt_min_s: f64,
    /// The offset (the other clock minus ours) of that sample \[s\]. On one host the true
    /// offset is 0, so this is the estimate's error: `(d_out - d_back) / 2`.
    pub offset_s: f64,
    /// The largest round trip \[s\].
    pub rtt_max_s: f64,
}

impl OffsetEstimator {
    /// Adds one round trip.
    pub fn add(&mut self, rt: RoundTrip) {
        if !(rt.rtt.is_finite() && rt.offset.is_finite()) {
            return;
        }
        if self.samples == 0 || rt.rtt < self.rtt_min_s {
            self.rtt_min_s = rt.rtt;
            self.offset_s = rt.offset;
        }
        self.rtt_max_s = if self.samples == 0 {
            rt.rtt
        } else {
            self.rtt_max_s.max(rt.rtt)
        };
        self.samples += 1;
    }

    /// The estimate in ns, if there is one.
    pub fn offset_ns(&self) -> Option<i64> {
        (self.samples > 0).then(|| (self.offset_s * 1e9).round() as i64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Echo;

    #[test]
    fn the_clock_moves_forward_and_sleeps_reach_their_deadline() {
        let a = now_ns();
        let target = a + 2_000_000;
        sleep_until(target);
        let b = now_ns();
        assert!(b >= target, "woke {} ns early", target - b);
        // A deadline in the past returns at once.
        sleep_until(a);
        assert!(now_ns() >= b);
        assert_eq!(secs_between(b, a), (b - a) as f64 * 1e-9);
        assert!(secs_between(a, b) < 0.0);
    }

    #[test]
    fn time_base_maps_both_ways() {
        let tb = TimeBase {
            origin_ns: 10_000_000_000,
            offset_ns: -3_000_000,
        };
        // Our clock reads 3 ms more than the robot's: t = 0 at our 10.003 s.
        assert_eq!(tb.task_time(10_003_000_000), 0.0);
        assert!((tb.task_time(10_004_000_000) - 1e-3).abs() < 1e-15);
        assert_eq!(tb.local_at(0.0), 10_003_000_000);
        assert_eq!(tb.local_at(-0.5), 9_503_000_000);
        assert!((tb.robot_task_time(9_990_000_000) + 0.01).abs() < 1e-15);
    }

    #[test]
    fn the_estimate_keeps_the_smallest_round_trip() {
        // True offset theta = 1 s; out delay d1, back delay d2: offset estimate theta +
        // (d1 - d2) / 2, exact when d1 = d2.
        let theta = 1_000_000_000i64;
        let mut est = OffsetEstimator::default();
        for (d1, d2) in [
            (8_000_000i64, 2_000_000i64),
            (1_000_000, 1_000_000),
            (5_000_000, 0),
        ] {
            let t1 = 50_000_000_000i64;
            let t2 = t1 + d1 + theta;
            let t3 = t2 + 100_000;
            let t4 = t3 - theta + d2;
            let echo = Echo {
                seq: 1,
                stamp_ns: t1 as u64,
                recv_ns: t2 as u64,
            };
            est.add(RoundTrip::from_echo(&echo, t3 as u64, t4 as u64).unwrap());
        }
        assert_eq!(est.samples, 3);
        assert!((est.rtt_min_s - 0.002).abs() < 1e-12, "{est:?}");
        assert!((est.offset_s - 1.0).abs() < 1e-12, "{est:?}");
        assert!((est.rtt_max_s - 0.010).abs() < 1e-12, "{est:?}");
        assert_eq!(est.offset_ns(), Some(theta));
        assert_eq!(OffsetEstimator::default().offset_ns(), None);
    }
}
