//! Session helpers: the handshake check, the scenario hash and the round trip from an echo.

use crate::codec::{Echo, Hello, RefuseReason, VERSION};

/// The 64-bit FNV-1a hash of `bytes` (offset basis `0xcbf29ce484222325`, prime
/// `0x100000001b3`): `h = (h ^ byte) * prime` for each byte. Stable across builds and
/// platforms; used on the resolved scenario's TOML text so that both ends can check they run
/// the same scenario.
pub fn scenario_hash(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Checks a peer's handshake against ours: the first mismatch, in the order role (the peer
/// must have the other role), joint count, state period, control period, scenario hash. The
/// protocol version is checked by the decoder on every datagram.
pub fn check_hello(ours: &Hello, theirs: &Hello) -> Result<(), RefuseReason> {
    if theirs.role != ours.role.peer() {
        Err(RefuseReason::Role)
    } else if theirs.joints != ours.joints {
        Err(RefuseReason::JointCount)
    } else if theirs.state_period_ns != ours.state_period_ns {
        Err(RefuseReason::StatePeriod)
    } else if theirs.control_period_ns != ours.control_period_ns {
        Err(RefuseReason::ControlPeriod)
    } else if theirs.scenario_hash != ours.scenario_hash {
        Err(RefuseReason::ScenarioHash)
    } else {
        Ok(())
    }
}

/// A sentence for a refusal, naming both values, for the logs of either end (`ours` is the
/// end printing it).
pub fn describe_refusal(reason: RefuseReason, ours: &Hello, theirs: &Hello) -> String {
    let (me, peer) = (ours.role.as_str(), theirs.role.as_str());
    match reason {
        RefuseReason::ProtocolVersion => format!(
            "wire protocol versions differ (this {me} speaks {VERSION}): use the same ppc build on both ends"
        ),
        RefuseReason::JointCount => format!(
            "joint counts differ: this {me} has {}, the {peer} {}",
            ours.joints, theirs.joints
        ),
        RefuseReason::StatePeriod => format!(
            "state periods differ: {} ns here, {} ns at the {peer}",
            ours.state_period_ns, theirs.state_period_ns
        ),
        RefuseReason::ControlPeriod => format!(
            "control periods differ: {} ns here, {} ns at the {peer}",
            ours.control_period_ns, theirs.control_period_ns
        ),
        RefuseReason::ScenarioHash => format!(
            "scenarios differ (hash {:016x} here, {:016x} at the {peer}): start both ends from the same scenario file and overrides",
            ours.scenario_hash, theirs.scenario_hash
        ),
        RefuseReason::Role => format!("both ends are a {me}: start one robot and one controller"),
        RefuseReason::Busy => "the peer is in a session with another client".to_string(),
        RefuseReason::KeyRequired => format!(
            "the robot requires an authenticated link and the {} has no key: give both ends the same --key-file",
            if me == "robot" { peer } else { me }
        ),
        RefuseReason::KeyMismatch => "the keys differ: the handshake's tag does not verify under the robot's key; give both ends the same --key-file".to_string(),
        RefuseReason::NoKey => format!(
            "the {} sent an authenticated handshake but the robot has no key: give both ends the same --key-file, or neither",
            if me == "robot" { peer } else { me }
        ),
        RefuseReason::Other(c) => format!("refused with an unknown reason code {c}"),
    }
}

/// The round trip and clock offset from one echo, NTP-style: this side sent at `t1`
/// (`echo.stamp_ns`, our clock), the other side received it at `t2` (`echo.recv_ns`, its
/// clock) and sent its answer at `t3` (the answer's stamp, its clock), which arrived here at
/// `t4` (our clock).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoundTrip {
    /// `(t4 - t1) - (t3 - t2)` \[s\]: the time in flight both ways.
    pub rtt: f64,
    /// `((t2 - t1) + (t3 - t4)) / 2` \[s\]: the other clock minus ours, exact when the two
    /// one-way delays are equal; otherwise off by half their difference `(d_out - d_back) / 2`
    /// (with delays `tau_s != tau_u` this biases a one-way delay computed from it by as much).
    pub offset: f64,
}

impl RoundTrip {
    /// From the echo in a datagram stamped `stamp_ns` (the other side's clock) that arrived
    /// at `recv_ns` (ours); `None` if the echo is empty (`seq == 0`).
    pub fn from_echo(echo: &Echo, stamp_ns: u64, recv_ns: u64) -> Option<RoundTrip> {
        if echo.seq == 0 {
            return None;
        }
        let ns = |a: u64, b: u64| (a as i128 - b as i128) as f64 * 1e-9;
        let (t1, t2, t3, t4) = (echo.stamp_ns, echo.recv_ns, stamp_ns, recv_ns);
        Some(RoundTrip {
            rtt: ns(t4, t1) - ns(t3, t2),
            offset: (ns(t2, t1) + ns(t3, t4)) / 2.0,
        })
    }
}
