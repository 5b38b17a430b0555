//! The limits a scenario is checked against before anything runs. Each bounds what its name
//! says; the messages quote the estimate and the limit.

/// Most plant steps a run may take (`t_end / dt`).
pub const MAX_STEPS: u64 = 100_000_000;
/// Most joint-steps (`steps x joints`) a run may take: about a minute and a half of
/// simulation for the two-link arm on one core (0.6-1 µs a tick), several minutes for a
/// 7-joint URDF arm.
pub const MAX_JOINT_STEPS: u64 = 200_000_000;
/// Most memory the delay histories of one run may take \[bytes\].
pub const MAX_HISTORY_BYTES: f64 = 256.0 * 1024.0 * 1024.0;
/// Most bytes `trajectory.csv` may take, estimated at [`CSV_BYTES_PER_VALUE`] per value.
pub const MAX_TRAJECTORY_BYTES: f64 = 2.0 * 1024.0 * 1024.0 * 1024.0;
/// The estimate of one value in `trajectory.csv`: the longest shortest-round-trip form of an
/// `f64` (24 characters, e.g. `-1.2345678901234567e-100`) and its separator.
pub const CSV_BYTES_PER_VALUE: f64 = 25.0;
/// Recorded columns per joint in `trajectory.csv`, and columns independent of joints.
pub const RECORD_COLUMNS: (usize, usize) = (14, 3);
/// Largest scenario file read \[bytes\].
pub const MAX_SCENARIO_BYTES: u64 = 1024 * 1024;
/// Longest `--set KEY=VALUE` argument \[bytes\].
pub const MAX_OVERRIDE_BYTES: usize = 64 * 1024;
/// Longest scenario `name` (it becomes a directory name).
pub const MAX_NAME_LEN: usize = 100;
/// Most packets one direction of a packetised link may hold in flight at once (a million:
/// a 1000 s delay at a 1 kHz control rate); the validator's dry run stops there.
pub const MAX_IN_FLIGHT: usize = 1_000_000;
