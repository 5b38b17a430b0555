//! The memory and disk a run needs, estimated before it runs: the delay histories (held in
//! memory) and `trajectory.csv` (streamed to disk).

use super::check::{Validator, fmt};
use super::delays::Delays;
use super::grid::Grid;
use super::limits::{CSV_BYTES_PER_VALUE, MAX_HISTORY_BYTES, MAX_TRAJECTORY_BYTES, RECORD_COLUMNS};
use crate::error::Problem;

/// Capacities of the delay histories \[samples\].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Histories {
    /// The measurement history.
    pub state: usize,
    /// The command history.
    pub command: usize,
}

/// Rows of `trajectory.csv` for `steps` plant steps recorded every `every`-th step (and the
/// last): `floor(steps / every) + 1`, plus one when `steps` is not a multiple of `every`.
pub fn trajectory_rows(steps: u64, every: u64) -> u64 {
    let every = every.max(1);
    steps / every + 1 + u64::from(!steps.is_multiple_of(every))
}

/// The upper estimate of `trajectory.csv` in bytes for `n` joints: rows x columns x
/// [`CSV_BYTES_PER_VALUE`] (the header is negligible).
pub fn trajectory_bytes(steps: u64, every: u64, n: usize) -> f64 {
    let columns = (RECORD_COLUMNS.0 * n + RECORD_COLUMNS.1) as f64;
    trajectory_rows(steps, every) as f64 * columns * CSV_BYTES_PER_VALUE
}

impl Validator<'_> {
    /// The history capacities, refused above [`MAX_HISTORY_BYTES`]; the trajectory's
    /// estimated size, refused above [`MAX_TRAJECTORY_BYTES`].
    pub(crate) fn sizes(
        &mut self,
        grid: &Grid,
        delays: &Delays,
        record_every: u64,
        n: usize,
    ) -> Histories {
        let dt = grid.dt;
        // A packetised direction has no history of the signal (its line covers no delay).
        let state = ppc_control::DelayLine::capacity_for(delays.state_line, dt);
        let command = ppc_control::DelayLine::capacity_for(delays.input_line, dt);
        let integral = ppc_control::DelayLine::capacity_for(
            delays.max_state + delays.bound,
            dt * grid.control_every as f64,
        );
        let bytes = 8.0
            * (state as f64 * (1.0 + 2.0 * n as f64)
                + (command as f64 + integral as f64) * (1.0 + n as f64))
            + delays.link_bytes;
        if bytes > MAX_HISTORY_BYTES {
            self.push(
                Problem::new(
                    "sim.dt",
                    fmt(dt),
                    format!(
                        "with delays up to {} s the histories would need {:.0} MiB (limit {:.0} MiB)",
                        fmt(delays.max_state.max(delays.bound).max(delays.input_line)),
                        bytes / 1048576.0,
                        MAX_HISTORY_BYTES / 1048576.0
                    ),
                )
                .fix("enlarge sim.dt or shorten the delays"),
            );
        }
        if record_every > 0 {
            let rows = trajectory_rows(grid.steps, record_every);
            let tb = trajectory_bytes(grid.steps, record_every, n);
            if tb > MAX_TRAJECTORY_BYTES {
                let needed = (record_every as f64 * tb / MAX_TRAJECTORY_BYTES).ceil();
                self.push(
                    Problem::new(
                        "sim.record_every",
                        record_every,
                        format!(
                            "records {rows} rows, up to {:.2} GiB of trajectory.csv (limit {:.0} GiB)",
                            tb / 1073741824.0,
                            MAX_TRAJECTORY_BYTES / 1073741824.0
                        ),
                    )
                    .fix(format!("raise sim.record_every to at least {needed}, or shorten sim.t_end")),
                );
            }
        }
        Histories { state, command }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_count_the_first_every_kth_and_the_last() {
        // 10 s at 1e-4, every 10th: t = 0, 1 ms, ..., 10 s.
        assert_eq!(trajectory_rows(100_000, 10), 10_001);
        // 7 steps every 3rd: k = 0, 3, 6 and the last, 7.
        assert_eq!(trajectory_rows(7, 3), 4);
        assert_eq!(trajectory_rows(7, 1), 8);
        assert_eq!(trajectory_rows(7, 100), 2);
    }
}
