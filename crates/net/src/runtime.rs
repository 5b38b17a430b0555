//! What the robot and controller runtimes share: the handshake of a scenario, the time grid,
//! option checks and errors.

use std::net::SocketAddr;

use ppc_sim::Config;

use crate::codec::{Hello, Role};
use crate::session::scenario_hash;

/// A bad option value: which option, the value, what is wrong (and how to fix it).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OptionError {
    /// The option's name without the dashes (`timeout`, `state-period`, ...).
    pub option: &'static str,
    /// The value given.
    pub value: String,
    /// What is wrong with it.
    pub problem: String,
}

impl OptionError {
    /// A problem with `--option`.
    pub fn new(
        option: &'static str,
        value: impl std::fmt::Display,
        problem: impl Into<String>,
    ) -> OptionError {
        // A long value is shown short: 1e300, not its 301 digits.
        OptionError {
            option,
            value: ppc_link::shown(value),
            problem: problem.into(),
        }
    }
}

impl std::fmt::Display for OptionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "--{} = {}: {}", self.option, self.value, self.problem)
    }
}

/// Why a runtime could not start or finish its session.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    /// Options with bad values (every problem).
    #[error("{}", .0.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))]
    Options(Vec<OptionError>),
    /// A socket could not be bound or set up.
    #[error("cannot {what} {addr}: {source}")]
    Socket {
        /// What was tried.
        what: &'static str,
        /// The address.
        addr: SocketAddr,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A component refused the scenario's configuration (a bug: the scenario was validated).
    #[error("cannot configure the {what}: {message}")]
    Build {
        /// Which component.
        what: &'static str,
        /// Its errors.
        message: String,
    },
    /// No controller opened a session within the wait.
    #[error("no controller connected within {waited_s} s{}", .refusal.as_ref().map(|r| format!(" (last: {r})")).unwrap_or_default())]
    NoController {
        /// The wait \[s\].
        waited_s: f64,
        /// The last refusal, if a handshake was refused.
        refusal: Option<String>,
    },
    /// The robot did not answer the handshake.
    #[error(
        "no answer from the robot at {addr} within {waited_s} s: is `ppc robot` running there (and the link, if any)?"
    )]
    NoRobot {
        /// The robot's address.
        addr: SocketAddr,
        /// The wait \[s\].
        waited_s: f64,
    },
    /// The peer refused the handshake, or its reply did not match.
    #[error("handshake refused: {0}")]
    Refused(String),
    /// The peer speaks another protocol version.
    #[error(
        "the robot at {addr} speaks wire protocol version {found}, this build speaks {ours}: use the same ppc build on both ends"
    )]
    Version {
        /// The robot's address.
        addr: SocketAddr,
        /// Its version.
        found: u8,
        /// Ours.
        ours: u8,
    },
}

impl RuntimeError {
    /// A component's configuration errors.
    pub(crate) fn build(what: &'static str, e: impl std::fmt::Display) -> RuntimeError {
        RuntimeError::Build {
            what,
            message: e.to_string(),
        }
    }

    /// Whether the error is the user's input (exit code 2: options, addresses, mismatched
    /// ends) rather than an internal failure (exit code 1).
    pub fn is_input(&self) -> bool {
        !matches!(self, RuntimeError::Build { .. })
    }
}

/// The longest wait for the other end (`--wait`, `--connect-timeout`) \[s\]: a day.
pub const MAX_WAIT: f64 = 86_400.0;

/// Pushes a problem if `v` is not finite and `> 0`.
pub(crate) fn check_positive(e: &mut Vec<OptionError>, option: &'static str, v: f64) {
    if !(v.is_finite() && v > 0.0) {
        e.push(OptionError::new(
            option,
            v,
            "must be a finite number of seconds > 0",
        ));
    }
}

/// Whether a real-time loop (robot ticks, controller periods) goes on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// More ticks or periods to do.
    Continue,
    /// The run is over (`t_end`, a stop, divergence or cancel).
    Done,
}

/// The simulator's time of tick `k`, bit for bit `ppc_sim::Simulator::time_of`: the
/// simulator's own clock.
pub use ppc_sim::packets::Clock as TimeGrid;

/// The handshake of one end for a scenario: its joints, periods and scenario hash (the
/// FNV-1a hash of the resolved scenario's TOML text), origin 0.
pub fn scenario_hello(cfg: &Config, role: Role, state_every: u64) -> Result<Hello, RuntimeError> {
    let text = toml::to_string(cfg.scenario()).map_err(|e| RuntimeError::build("handshake", e))?;
    let ns = |s: f64| (s * 1e9).round() as u64;
    Ok(Hello {
        role,
        joints: u16::try_from(cfg.dof()).unwrap_or(u16::MAX),
        state_period_ns: ns(state_every as f64 * cfg.dt()),
        control_period_ns: ns(cfg.control_period()),
        scenario_hash: scenario_hash(text.as_bytes()),
        origin_ns: 0,
        nonce_c: [0; crate::auth::NONCE_LEN],
        nonce_r: [0; crate::auth::NONCE_LEN],
    })
}

/// The plant steps of a state period given in seconds, if it is a whole, positive number of
/// steps (within 1e-9 relative).
pub fn steps_of_period(period: f64, dt: f64) -> Option<u64> {
    if !(period.is_finite() && period > 0.0) {
        return None;
    }
    let k = (period / dt).round();
    ((k >= 1.0) && ((k * dt - period).abs() <= 1e-9 * period)).then_some(k as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_is_the_simulators() {
        let cfg = Config::load(
            &ppc_sim::Source::builtin().with_overrides(&["sim.t_end=0.01".to_string()]),
        )
        .unwrap();
        let sim = ppc_sim::Simulator::new(&cfg).unwrap();
        let g = TimeGrid::new(cfg.dt());
        for k in [0u64, 1, 3, 7, 99, 100] {
            assert_eq!(g.time(k as i64).to_bits(), sim.time_of(k).to_bits());
        }
        assert_eq!(g.time(-3), -3e-4);
        let odd = TimeGrid::new(0.3e-3);
        assert_eq!(odd.time(2), 2.0 * 0.3e-3);
    }

    #[test]
    fn periods_in_steps() {
        assert_eq!(steps_of_period(1e-3, 1e-4), Some(10));
        assert_eq!(steps_of_period(1e-4, 1e-4), Some(1));
        assert_eq!(steps_of_period(1.5e-4, 1e-4), None);
        assert_eq!(steps_of_period(0.0, 1e-4), None);
        assert_eq!(steps_of_period(f64::NAN, 1e-4), None);
    }

    #[test]
    fn both_ends_hello_alike_and_differ_by_scenario() {
        let load = |set: &[&str]| {
            let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
            Config::load(&ppc_sim::Source::builtin().with_overrides(&set)).unwrap()
        };
        let a = load(&[]);
        let r = scenario_hello(&a, Role::Robot, a.control_every()).unwrap();
        let c = scenario_hello(&a, Role::Controller, a.control_every()).unwrap();
        assert_eq!(crate::check_hello(&r, &c), Ok(()));
        assert_eq!(r.state_period_ns, 100_000);
        let b = load(&["sim.t_end=2"]);
        let c2 = scenario_hello(&b, Role::Controller, b.control_every()).unwrap();
        assert_eq!(
            crate::check_hello(&r, &c2),
            Err(crate::RefuseReason::ScenarioHash)
        );
    }
}
