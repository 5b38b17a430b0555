//! The controller runtime behind `ppc controller`: the scenario's controller component run in
//! real time against a robot, at absolute deadlines of the control period.
//!
//! # One period
//!
//! Update `j` is due at task time `t_j = j T_c` (the simulator's control instants), i.e. at
//! this end's clock `origin - offset + t_j`. The loop sleeps until it in `poll` (every state
//! is stamped as it arrives and the newest kept: newest wins), then:
//!
//! ```text
//! deadlines passed while late are skipped (counted as misses: no catch-up burst)
//! t      = (clock + offset - origin) 1e-9                   the wake-up's task time
//! stamp  = the newest state's measurement instant on the robot's clock, as task time
//! tau_s  = t - stamp                                          measured, not modelled
//! tau_s > state timeout  -> stop commanding (stop "watchdog"), report why
//! the robot flags its safe state, or stops  -> report it and end
//! u = ControllerComponent::update(t, {stamp, q, qd})         the scenario's law, unchanged
//! Ok / Clamped -> send the command (echoing the state it used)
//! FunnelLeft   -> report (t, joint, stage), send stop "funnel left": the robot goes safe
//! ```
//!
//! Without a fresh state the law keeps using the newest one: `tau_s` grows, which the law
//! allows (its integral window follows the stamp), up to the state timeout. Updates closer than
//! a quarter period (after a late wake) are skipped and counted.

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::AtomicBool;

use ppc_control::{ControllerComponent, EndCause, Measurement, Stage, UpdateStatus, Verdict};
use ppc_sim::{Config, RunStatus, ViolationRecord};
use serde::Serialize;

use crate::auth::{AuthReport, Key, MacKey, NONCE_LEN, SessionKeys, fresh_nonce};
use crate::clock::{ClockMode, OffsetEstimator, TimeBase, now_ns};
use crate::codec::{
    Arrays, Body, Decoded, Echo, HandshakeStatus, Hello, MAX_DATAGRAM, Message, Payload,
    RefuseReason, Reject, Role, StateFlags, StopReason, VERSION, decode, encode_tagged, verify_tag,
};
use crate::events::{Event, EventKind, EventLog};
use crate::histogram::Histogram;
use crate::packets::{Arrival, Inbound, PacketLog};
use crate::port::{Port, Waited};
use crate::receiver::in_window;
use crate::robot::stop_name;
use crate::runtime::{OptionError, RuntimeError, TimeGrid, check_positive, scenario_hello};
use crate::session::{RoundTrip, check_hello, describe_refusal};

/// Handshakes are repeated this often until answered \[ns\].
const HANDSHAKE_EVERY_NS: u64 = 20_000_000;
/// Round-trip probes (handshakes) during the lead-in with an estimated clock \[ns\].
const PROBE_EVERY_NS: u64 = 10_000_000;
/// Copies of a final stop (each its own datagram, against loss).
const STOP_COPIES: usize = 3;
/// Handshakes remembered (sequence number and stamp): an untagged refusal is believed only
/// when it echoes one of them exactly.
const HELLOS_KEPT: usize = 8;
/// With a key, while a challenge is being answered, the first handshake is sent again this
/// often \[ns\] (a fresh challenge, should the robot have dropped the first).
const REHELLO_EVERY_NS: u64 = 100_000_000;

/// The controller's options (the scenario gives the rest).
#[derive(Debug, Clone)]
pub struct ControllerOptions {
    /// The robot's address (or the link's, `ppc link --listen`).
    pub robot: SocketAddr,
    /// The local address to bind (default: port 0 on the robot's interface kind).
    pub bind: Option<SocketAddr>,
    /// Plant steps between two states (must match the robot's).
    pub state_every: u64,
    /// The largest `tau_s` the law is given \[s\]: without a fresher state for longer the
    /// controller stops commanding (also when no state at all has arrived by `t =
    /// state_timeout`).
    pub state_timeout: f64,
    /// How long to wait for the robot's handshake reply \[s\].
    pub connect_timeout: f64,
    /// One clock (one host) or an estimated offset (across hosts).
    pub clock: ClockMode,
    /// Spin this long before each deadline \[s\].
    pub spin: f64,
    /// Print events to stderr.
    pub print: bool,
    /// The loop thread's nice value (`None`: leave it).
    pub nice: Option<i32>,
    /// The key of an authenticated link (`None`: unauthenticated).
    pub key: Option<Key>,
}

impl ControllerOptions {
    /// The defaults: a state every control period, a state timeout 20 ms beyond the
    /// scenario's largest `tau_s`, 5 s to connect, one clock, no spin.
    pub fn new(cfg: &Config, robot: SocketAddr) -> ControllerOptions {
        ControllerOptions {
            robot,
            bind: None,
            state_every: cfg.control_every(),
            state_timeout: cfg.controller().max_state_delay + 0.02,
            connect_timeout: 5.0,
            clock: ClockMode::Shared,
            spin: 0.0,
            print: true,
            nice: None,
            key: None,
        }
    }

    /// Checks the options; every problem names its option.
    pub fn check(&self) -> Result<(), Vec<OptionError>> {
        let mut e = Vec::new();
        if self.state_every == 0 {
            e.push(OptionError::new(
                "state-period",
                "0",
                "must be a whole, positive number of plant steps",
            ));
        }
        check_positive(&mut e, "state-timeout", self.state_timeout);
        if self.state_timeout > 10.0 {
            e.push(OptionError::new(
                "state-timeout",
                self.state_timeout,
                "must be at most 10 s",
            ));
        }
        check_positive(&mut e, "connect-timeout", self.connect_timeout);
        if self.connect_timeout > crate::runtime::MAX_WAIT {
            e.push(OptionError::new(
                "connect-timeout",
                self.connect_timeout,
                "must be at most 86400 s (a day)",
            ));
        }
        if !(self.spin.is_finite() && (0.0..=0.01).contains(&self.spin)) {
            e.push(OptionError::new(
                "spin-us",
                self.spin * 1e6,
                "must be between 0 and 10000 microseconds",
            ));
        }
        if e.is_empty() { Ok(()) } else { Err(e) }
    }
}

/// How the controller's run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerEnd {
    /// It ran to `t_end` (or the robot finished).
    Completed,
    /// A normalised error reached its funnel.
    FunnelViolated,
    /// A measurement or an intermediate value became non-finite (the loop diverged).
    Diverged,
    /// A user's law failed (its own error, or a NaN or infinite command).
    ControllerFailed,
    /// The newest measurement was older than the controller's `max_state_delay`.
    LinkLost,
    /// No fresh state within the state timeout.
    StateTimeout,
    /// The robot reported its safe state.
    RobotSafe,
    /// The robot ended the session early.
    RobotStopped,
    /// Stopped by the operator.
    Interrupted,
}

impl ControllerEnd {
    /// The `status` of `metrics.json`: `completed`, `funnel_violated`, `diverged`,
    /// `controller_failed`, `link_lost` (the link failed: a stale measurement, the state
    /// timeout, the robot's safe state or early stop) or `interrupted`.
    pub fn status(self) -> RunStatus {
        match self {
            ControllerEnd::Completed => RunStatus::Completed,
            ControllerEnd::FunnelViolated => RunStatus::FunnelViolated,
            ControllerEnd::Diverged => RunStatus::Diverged,
            ControllerEnd::ControllerFailed => RunStatus::ControllerFailed,
            ControllerEnd::LinkLost
            | ControllerEnd::StateTimeout
            | ControllerEnd::RobotSafe
            | ControllerEnd::RobotStopped => RunStatus::LinkLost,
            ControllerEnd::Interrupted => RunStatus::Interrupted,
        }
    }
}

/// Everything the controller measured and recorded.
#[derive(Debug, Clone)]
pub struct ControllerReport {
    /// How it ended.
    pub end: ControllerEnd,
    /// Why, in a sentence (for any end but `Completed`).
    pub message: Option<String>,
    /// The first funnel violation (0-based joint).
    pub violation: Option<ViolationRecord>,
    /// Whether the law clamped a normalised error (policy clamp).
    pub clamped: bool,
    /// The time base.
    pub time_base: TimeBase,
    /// The clock mode.
    pub clock: ClockMode,
    /// The NTP-style estimate (robot clock minus ours) from the reply and the states'
    /// echoes: on one host the true offset is 0 and this is its error, `(d_out - d_back) / 2`.
    pub offset: OffsetEstimator,
    /// The estimate frozen at the start (estimated mode) \[s\].
    pub offset_used_s: f64,
    /// Handshakes sent.
    pub handshakes_sent: u64,
    /// Time from the first handshake to the accepted reply \[s\].
    pub connect_s: f64,
    /// Updates done.
    pub updates: u64,
    /// Deadlines passed while the loop was late (periods skipped).
    pub deadline_misses: u64,
    /// Periods skipped because the previous update was less than a quarter period before.
    pub skipped_close: u64,
    /// Periods without any state yet.
    pub skipped_no_state: u64,
    /// Updates refused by the component for the measurement's stamp (e.g. an estimated
    /// clock's stamp in the future).
    pub skipped_stamp: u64,
    /// The task time of the last update \[s\].
    pub t_last: f64,
    /// The per-update rows ([`ControllerReport::columns`]).
    pub rows: Vec<f64>,
    /// Values per row.
    pub width: usize,
    /// The states received (by sequence number).
    pub states_received: PacketLog,
    /// The commands sent (by sequence number).
    pub commands_sent: PacketLog,
    /// Everything the socket read.
    pub inbound: Inbound,
    /// Datagrams sent (all types).
    pub datagrams_sent: u64,
    /// Sends that failed.
    pub send_errors: u64,
    /// Sequence numbers skipped by the accepted states, after the first.
    pub sequence_gaps: u64,
    /// Wake-up lateness against the deadlines.
    pub lateness: Histogram,
    /// Time spent in `ControllerComponent::update`.
    pub compute: Histogram,
    /// Time from the deadline to the command's send.
    pub cycle: Histogram,
    /// `tau_s = t - stamp` of each update.
    pub tau_s: Histogram,
    /// One-way delay of each state that arrived (arrival, as robot time, minus its
    /// measurement instant).
    pub state_delay: Histogram,
    /// The largest command sent per joint \[N m\].
    pub max_abs_command: Vec<f64>,
    /// The events.
    pub events: EventLog,
    /// The authentication: its mode and the first sources of rejected datagrams.
    pub auth: AuthReport,
}

impl ControllerReport {
    /// The row layout: `t`, `stamp`, `tau_s`, `code` (the status code), then per joint
    /// `u`, `z`, `sigma`, `ev`, `bound2`.
    pub fn columns(n: usize) -> Vec<String> {
        let mut c: Vec<String> = ["t", "stamp", "tau_s", "code"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        for name in ["u", "z", "sigma", "ev", "bound2"] {
            for i in 1..=n {
                c.push(format!("{name}_{i}"));
            }
        }
        c
    }

    /// The rows, one slice per update.
    pub fn row_slices(&self) -> impl Iterator<Item = &[f64]> {
        self.rows.chunks_exact(self.width.max(1))
    }
}

/// The controller: a socket connected to the robot and everything one run needs.
#[derive(Debug)]
pub struct Controller {
    port: Port,
    core: Core,
}

#[derive(Debug)]
struct Core {
    robot: SocketAddr,
    grid: TimeGrid,
    control_every: u64,
    updates_due: u64,
    state_timeout: f64,
    connect_timeout: f64,
    spin_ns: u64,
    nice: Option<i32>,
    grace_ns: u64,
    min_spacing: f64,
    component_config: ppc_control::ControllerComponentConfig,
    component: ControllerComponent,
    hello: Hello,

    out: Vec<u8>,
    scratch: Arrays,
    state_q: Vec<f64>,
    state_qd: Vec<f64>,
    state_measured: u64,
    state_flags: StateFlags,
    have_state: bool,
    seq_out: u64,
    echo: Echo,
    robot_stop: Option<StopReason>,
    reply: Option<Result<Hello, RuntimeError>>,
    version_found: Option<u8>,
    first_handshake_ns: u64,
    first_state_seq: u64,
    last_t: Option<f64>,
    /// With a key: the long-term key and the session's keys.
    auth: Option<ControllerAuth>,
    /// The handshakes sent (sequence number, stamp), the newest [`HELLOS_KEPT`].
    hellos: [(u64, u64); HELLOS_KEPT],
    /// A verified challenge arrived: answer it now.
    challenged: bool,

    report: ControllerReport,
}

/// The controller's side of an authenticated link.
#[derive(Debug)]
struct ControllerAuth {
    key: Key,
    hello: MacKey,
    session: Option<SessionKeys>,
}

impl Controller {
    /// Configures the scenario's controller component and binds a socket connected to the
    /// robot. Everything the loop needs is allocated here.
    pub fn bind(cfg: &Config, opts: &ControllerOptions) -> Result<Controller, RuntimeError> {
        opts.check().map_err(RuntimeError::Options)?;
        let n = cfg.dof();
        let mut cc = cfg.controller().clone();
        cc.max_state_delay = opts.state_timeout;
        cc.min_period = cfg.control_period() / 4.0;
        cc.stamp_tolerance = 0.0;
        let component = ControllerComponent::configure(cc.clone())
            .map_err(|e| RuntimeError::build("controller", e))?;
        let bind = opts.bind.unwrap_or_else(|| {
            let ip: std::net::IpAddr = if opts.robot.ip().is_loopback() {
                opts.robot.ip()
            } else if opts.robot.is_ipv4() {
                std::net::Ipv4Addr::UNSPECIFIED.into()
            } else {
                std::net::Ipv6Addr::UNSPECIFIED.into()
            };
            SocketAddr::new(ip, 0)
        });
        let port = Port::bind(bind).map_err(|source| RuntimeError::Socket {
            what: "bind",
            addr: bind,
            source,
        })?;
        port.sock
            .connect(opts.robot)
            .map_err(|source| RuntimeError::Socket {
                what: "connect to",
                addr: opts.robot,
                source,
            })?;
        let updates_due = cfg.steps() / cfg.control_every();
        let states = (cfg.steps() / opts.state_every.max(1)) as usize + 4096;
        let width = 4 + 5 * n;
        let taubar_u = cfg.ppc().map_or(0.0, |p| p.input_delay_bound);
        let report = ControllerReport {
            end: ControllerEnd::Completed,
            message: None,
            violation: None,
            clamped: false,
            time_base: TimeBase::default(),
            clock: opts.clock,
            offset: OffsetEstimator::default(),
            offset_used_s: 0.0,
            handshakes_sent: 0,
            connect_s: 0.0,
            updates: 0,
            deadline_misses: 0,
            skipped_close: 0,
            skipped_no_state: 0,
            skipped_stamp: 0,
            t_last: 0.0,
            rows: Vec::with_capacity((updates_due as usize + 2) * width),
            width,
            states_received: PacketLog::new(states + (1.0 / cfg.dt()) as usize),
            commands_sent: PacketLog::new(updates_due as usize + 4096),
            inbound: Inbound::default(),
            datagrams_sent: 0,
            send_errors: 0,
            sequence_gaps: 0,
            lateness: Histogram::timing(),
            compute: Histogram::timing(),
            cycle: Histogram::timing(),
            tau_s: Histogram::delays(),
            state_delay: Histogram::delays(),
            max_abs_command: vec![0.0; n],
            events: EventLog::new("controller", opts.print),
            auth: AuthReport::new(opts.key.is_some()),
        };
        let mut hello = scenario_hello(cfg, Role::Controller, opts.state_every)?;
        if opts.key.is_some() {
            hello.nonce_c = fresh_nonce().map_err(|e| RuntimeError::build("handshake nonce", e))?;
        }
        let core = Core {
            robot: opts.robot,
            grid: TimeGrid::new(cfg.dt()),
            control_every: cfg.control_every(),
            updates_due,
            state_timeout: opts.state_timeout,
            connect_timeout: opts.connect_timeout,
            nice: opts.nice,
            spin_ns: (opts.spin * 1e9).round() as u64,
            grace_ns: ((0.1 + 2.0 * (cfg.controller().max_state_delay + taubar_u)) * 1e9) as u64,
            min_spacing: cfg.control_period() / 4.0,
            component_config: cc,
            component,
            hello,
            out: vec![0; MAX_DATAGRAM],
            scratch: Arrays::new(n),
            state_q: vec![0.0; n],
            state_qd: vec![0.0; n],
            state_measured: 0,
            state_flags: StateFlags(0),
            have_state: false,
            seq_out: 0,
            echo: Echo::default(),
            robot_stop: None,
            reply: None,
            version_found: None,
            first_handshake_ns: 0,
            first_state_seq: 0,
            last_t: None,
            auth: opts.key.as_ref().map(|k| ControllerAuth {
                key: k.clone(),
                hello: k.mac(),
                session: None,
            }),
            hellos: [(0, 0); HELLOS_KEPT],
            challenged: false,
            report,
        };
        Ok(Controller { port, core })
    }

    /// The local address.
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.port.sock.local_addr()
    }

    /// Runs a whole session: handshake, the loop to `t_end` (or an earlier end), the final
    /// stop, late packets. Handshake failures are errors; every end after it is in the report.
    pub fn run(mut self, cancel: &AtomicBool) -> Result<ControllerReport, RuntimeError> {
        crate::clock::prepare_thread(self.core.nice, &self.core.report.events);
        if !self.connect(cancel)? {
            return Ok(self.finish());
        }
        while let Step::Continue = self.step(cancel) {}
        self.drain_grace(cancel);
        Ok(self.finish())
    }

    /// Hand-shakes with the robot and waits for `t = 0`. `Ok(false)`: cancelled first.
    pub fn connect(&mut self, cancel: &AtomicBool) -> Result<bool, RuntimeError> {
        let Controller { port, core } = self;
        let start = now_ns();
        core.first_handshake_ns = start;
        let give_up = start + (core.connect_timeout * 1e9) as u64;
        if core.auth.is_some() {
            core.report.events.note(format_args!(
                "authenticated link: wire protocol {VERSION}, HMAC-SHA256 tags, a challenge-response handshake"
            ));
        } else {
            core.report.events.note(format_args!(
                "the link is UNAUTHENTICATED (no --key-file): anyone on the path can read and forge its datagrams; use it on a dedicated network only"
            ));
        }
        let mut next = start;
        let mut rehello = start + REHELLO_EVERY_NS;
        loop {
            let now = now_ns();
            if core.challenged {
                core.challenged = false;
                next = now;
            }
            if now >= next {
                if core.hello.nonce_r != [0; NONCE_LEN] && now >= rehello {
                    let first = Hello {
                        nonce_r: [0; NONCE_LEN],
                        ..core.hello
                    };
                    core.send_hello(&port.sock, first, now);
                    rehello = now + REHELLO_EVERY_NS;
                }
                core.send_hello(&port.sock, core.hello, now);
                next = now + HANDSHAKE_EVERY_NS;
            }
            let waited = port.wait_until(next.min(give_up), 0, cancel, &mut |b, from, at, s| {
                core.ingest(b, from, at, s);
                core.reply.is_some() || core.version_found.is_some() || core.challenged
            });
            if let Some(found) = core.version_found {
                return Err(RuntimeError::Version {
                    addr: core.robot,
                    found,
                    ours: VERSION,
                });
            }
            match core.reply.take() {
                Some(Ok(robot)) => {
                    core.report.time_base.origin_ns = robot.origin_ns;
                    core.report.connect_s = (now_ns() - start) as f64 * 1e-9;
                    break;
                }
                Some(Err(e)) => return Err(e),
                None => {}
            }
            if waited == Waited::Cancelled {
                core.report.end = ControllerEnd::Interrupted;
                return Ok(false);
            }
            if now_ns() >= give_up {
                return Err(RuntimeError::NoRobot {
                    addr: core.robot,
                    waited_s: core.connect_timeout,
                });
            }
        }
        let origin = core.report.time_base.origin_ns;
        core.report.events.push(
            Event {
                t: core.report.time_base.task_time(now_ns()),
                wall_ns: now_ns(),
                kind: EventKind::Connected,
                value: core.report.connect_s,
                code: 0,
            },
            format_args!(
                "connected to the robot at {} ({} handshake(s), {:.2} ms); t = 0 at the robot's CLOCK_MONOTONIC {origin} ns",
                core.robot,
                core.report.handshakes_sent,
                core.report.connect_s * 1e3
            ),
        );
        // The clock: one clock, or the estimate of the lead-in frozen 20 ms before t = 0. The
        // lead-in's states all echo one handshake (a handshake that waited in the robot's
        // socket biases every such sample alike): probe with a handshake every 10 ms, each
        // answered by a reply and echoed by the states after it.
        if core.report.clock == ClockMode::Estimated {
            let guess = TimeBase {
                origin_ns: origin,
                offset_ns: core.report.offset.offset_ns().unwrap_or(0),
            };
            let freeze = guess.local_at(-0.02);
            loop {
                let now = now_ns();
                if now >= freeze {
                    break;
                }
                core.send_hello(&port.sock, core.hello, now);
                let until = (now + PROBE_EVERY_NS).min(freeze);
                if port.wait_until(until, 0, cancel, &mut |b, from, at, s| {
                    core.ingest(b, from, at, s);
                    false
                }) == Waited::Cancelled
                {
                    core.report.end = ControllerEnd::Interrupted;
                    return Ok(false);
                }
            }
            let offset_ns = core.report.offset.offset_ns().unwrap_or(0);
            core.report.time_base.offset_ns = offset_ns;
            core.report.offset_used_s = offset_ns as f64 * 1e-9;
            let mut cc = core.component_config.clone();
            cc.stamp_tolerance = core.report.offset.rtt_min_s / 2.0 + 1e-4;
            core.component = ControllerComponent::configure(cc)
                .map_err(|e| RuntimeError::build("controller", e))?;
            core.report.events.note(format_args!(
                "estimated clock offset {:.3} ms (robot minus controller; round trip {:.3} ms over {} samples); frozen for the run",
                core.report.offset.offset_s * 1e3,
                core.report.offset.rtt_min_s * 1e3,
                core.report.offset.samples
            ));
        }
        core.component.activate();
        Ok(true)
    }

    /// Waits for the next update's deadline and does the update.
    pub fn step(&mut self, cancel: &AtomicBool) -> Step {
        let Controller { port, core } = self;
        let j = core.report.updates + core.report.deadline_misses + core.skips();
        if j > core.updates_due {
            return core.end(&port.sock, ControllerEnd::Completed, None);
        }
        let tb = core.report.time_base;
        let deadline = tb.local_at(core.grid.time((j * core.control_every) as i64));
        let waited = port.wait_until(deadline, core.spin_ns, cancel, &mut |b, from, at, s| {
            core.ingest(b, from, at, s);
            false
        });
        core.report.inbound.receive_errors = port.errors;
        if waited == Waited::Cancelled {
            core.event(
                EventKind::Interrupted,
                0.0,
                0,
                format_args!("interrupted: stopping"),
            );
            return core.end(
                &port.sock,
                ControllerEnd::Interrupted,
                Some("interrupted by the operator".into()),
            );
        }
        let now = now_ns();
        // Deadlines that passed while late are skipped.
        let mut j = j;
        while j < core.updates_due
            && tb.local_at(core.grid.time(((j + 1) * core.control_every) as i64)) <= now
        {
            j += 1;
            core.report.deadline_misses += 1;
        }
        let deadline = tb.local_at(core.grid.time((j * core.control_every) as i64));
        core.report
            .lateness
            .add(now.saturating_sub(deadline) as i64);
        core.period(&port.sock, now, deadline)
    }

    /// After the end: keeps reading for a grace period (late states are recorded).
    pub fn drain_grace(&mut self, cancel: &AtomicBool) {
        let Controller { port, core } = self;
        core.report.inbound.receive_errors =
            port.drain_grace(core.grace_ns, cancel, &mut |b, from, at, s| {
                core.ingest(b, from, at, s)
            });
    }

    /// The report.
    pub fn finish(self) -> ControllerReport {
        let mut r = self.core.report;
        r.inbound.receive_errors = self.port.errors;
        r.inbound.kernel_drops = crate::port::kernel_drops(&self.port.sock).unwrap_or(0);
        r
    }

    /// The report so far.
    pub fn report(&self) -> &ControllerReport {
        &self.core.report
    }
}

pub use crate::runtime::Step;

impl Core {
    fn skips(&self) -> u64 {
        self.report.skipped_close + self.report.skipped_no_state + self.report.skipped_stamp
    }

    fn event(&mut self, kind: EventKind, value: f64, code: i64, msg: std::fmt::Arguments<'_>) {
        let tb = self.report.time_base;
        let t = if tb.origin_ns == 0 {
            f64::NAN
        } else {
            tb.task_time(now_ns())
        };
        self.report.events.push(
            Event {
                t,
                wall_ns: now_ns(),
                kind,
                value,
                code,
            },
            msg,
        );
    }

    /// Sends a handshake, remembering its sequence number and stamp.
    fn send_hello(&mut self, sock: &UdpSocket, hello: Hello, now: u64) {
        let seq = self.send(sock, Body::Handshake(hello), now);
        self.hellos[(seq as usize) % HELLOS_KEPT] = (seq, now);
        self.report.handshakes_sent += 1;
    }

    /// Sends `body`, tagged with a key: a first handshake (no robot nonce) with the
    /// long-term key, everything else with the session's.
    fn send(&mut self, sock: &UdpSocket, body: Body<'_>, stamp_ns: u64) -> u64 {
        self.seq_out += 1;
        let key = self.auth.as_ref().and_then(|a| match body {
            Body::Handshake(h) if h.nonce_r == [0; NONCE_LEN] => Some(&a.hello),
            _ => a.session.as_ref().map(|k| &k.controller),
        });
        let msg = Message {
            seq: self.seq_out,
            stamp_ns,
            echo: self.echo,
            body,
        };
        match encode_tagged(&msg, key, &mut self.out) {
            Ok(len) => {
                self.report.datagrams_sent += 1;
                if sock.send(&self.out[..len]).is_err() {
                    self.report.send_errors += 1;
                }
            }
            Err(_) => self.report.send_errors += 1,
        }
        self.seq_out
    }

    fn ingest(&mut self, bytes: &[u8], from: SocketAddr, at: u64, _sock: &UdpSocket) {
        self.report.inbound.datagrams += 1;
        let d = match decode(bytes, &mut self.scratch) {
            Ok(d) => d,
            Err(r) => {
                self.report.inbound.rejects.add(r);
                if let Reject::BadVersion { found } = r
                    && from == self.robot
                    && self.report.time_base.origin_ns == 0
                {
                    self.version_found = Some(found);
                }
                return;
            }
        };
        if from != self.robot {
            self.report.inbound.foreign += 1;
            return;
        }
        if let Err(r) = self.authenticate(&d, bytes) {
            self.report.inbound.rejects.add(r);
            self.report.auth.note(from);
            if self.report.inbound.rejects.get(r) <= 3 {
                self.event(
                    EventKind::AuthRejected,
                    0.0,
                    0,
                    format_args!("rejected a datagram from {from}: {r}"),
                );
            }
            return;
        }
        match d.payload {
            Payload::HandshakeReply { hello, status } => {
                self.report.inbound.session += 1;
                if let Some(rt) = RoundTrip::from_echo(&d.echo, d.stamp_ns, at) {
                    self.report.offset.add(rt);
                }
                if self.report.time_base.origin_ns != 0
                    || self.reply.is_some()
                    || status == HandshakeStatus::Challenge
                {
                    // An answer to a retransmission or a probe, or a challenge (answered
                    // by the authentication).
                    return;
                }
                self.reply = Some(match status {
                    HandshakeStatus::Challenge => return,
                    HandshakeStatus::Refused(reason) => Err(RuntimeError::Refused(format!(
                        "the robot at {} refused this controller: {}",
                        self.robot,
                        describe_refusal(reason, &self.hello, &hello)
                    ))),
                    HandshakeStatus::Accepted => match check_hello(&self.hello, &hello) {
                        Err(reason) => Err(RuntimeError::Refused(format!(
                            "the robot at {} accepted, but {}",
                            self.robot,
                            describe_refusal(reason, &self.hello, &hello)
                        ))),
                        Ok(()) if hello.origin_ns == 0 => Err(RuntimeError::Refused(
                            "the robot's reply has no time base (origin 0)".into(),
                        )),
                        Ok(()) => Ok(hello),
                    },
                });
            }
            Payload::State { flags, measured_ns } => {
                if self
                    .report
                    .states_received
                    .record_arrival(d.seq, d.stamp_ns, measured_ns, at)
                    == Arrival::First
                {
                    // The link's delays, of every state that arrived (late ones too).
                    let at_robot = at as i128 + self.report.time_base.offset_ns as i128;
                    self.report
                        .state_delay
                        .add((at_robot - measured_ns as i128) as i64);
                }
                if d.seq == self.echo.seq {
                    self.report.inbound.rejects.add(Reject::Duplicate);
                    return;
                }
                if d.seq < self.echo.seq {
                    self.report.inbound.rejects.add(Reject::Stale);
                    return;
                }
                if !in_window(self.echo.seq, d.seq) {
                    self.report.inbound.rejects.add(Reject::OutOfWindow);
                    self.report.auth.note(from);
                    return;
                }
                self.report.inbound.accepted += 1;
                if self.first_state_seq == 0 {
                    self.first_state_seq = d.seq;
                } else {
                    self.report.sequence_gaps += d.seq - self.echo.seq - 1;
                }
                if let Some(rt) = RoundTrip::from_echo(&d.echo, d.stamp_ns, at) {
                    self.report.offset.add(rt);
                }
                self.echo = Echo {
                    seq: d.seq,
                    stamp_ns: d.stamp_ns,
                    recv_ns: at,
                };
                std::mem::swap(&mut self.state_q, &mut self.scratch.q);
                std::mem::swap(&mut self.state_qd, &mut self.scratch.qd);
                self.state_measured = measured_ns;
                self.state_flags = flags;
                self.have_state = true;
            }
            Payload::Stop(reason) => {
                if !in_window(self.echo.seq, d.seq) {
                    self.report.inbound.rejects.add(Reject::OutOfWindow);
                    self.report.auth.note(from);
                    return;
                }
                self.report.inbound.session += 1;
                if d.seq > self.echo.seq {
                    self.echo = Echo {
                        seq: d.seq,
                        stamp_ns: d.stamp_ns,
                        recv_ns: at,
                    };
                    self.robot_stop.get_or_insert(reason);
                }
            }
            Payload::Handshake(_) | Payload::Command { .. } => {
                self.report.inbound.unexpected += 1;
            }
        }
    }

    /// The authentication of a datagram from the robot (see `docs/wire-protocol.md`).
    /// Without a key only a tag is refused. With one, every datagram must be tagged: the
    /// challenge under the keys of its nonces (ours and the robot's: it then becomes the
    /// session's), everything after it under the session's robot key, a refusal of our
    /// first handshake under the long-term key. An untagged refusal saying the robot could
    /// not verify us passes only before the session and when it echoes one of our
    /// handshakes exactly.
    fn authenticate(&mut self, d: &Decoded, bytes: &[u8]) -> Result<(), Reject> {
        let connecting = self.report.time_base.origin_ns == 0;
        let Some(auth) = self.auth.as_mut() else {
            return if d.tagged {
                Err(Reject::UnexpectedMac)
            } else {
                Ok(())
            };
        };
        if !d.tagged {
            let told = matches!(
                d.payload,
                Payload::HandshakeReply {
                    status: HandshakeStatus::Refused(
                        RefuseReason::KeyMismatch | RefuseReason::KeyRequired | RefuseReason::NoKey
                    ),
                    ..
                }
            );
            let echoes_ours = d.echo.seq != 0
                && self.hellos[(d.echo.seq as usize) % HELLOS_KEPT]
                    == (d.echo.seq, d.echo.stamp_ns);
            return if told && connecting && echoes_ours {
                Ok(())
            } else {
                Err(Reject::Unauthenticated)
            };
        }
        let session_ok = |auth: &ControllerAuth| {
            auth.session
                .as_ref()
                .is_some_and(|k| verify_tag(bytes, &k.robot))
        };
        let Payload::HandshakeReply { hello, status } = d.payload else {
            return if session_ok(auth) {
                Ok(())
            } else {
                Err(Reject::BadMac)
            };
        };
        if hello.nonce_c != self.hello.nonce_c {
            return Err(Reject::Replay);
        }
        match status {
            HandshakeStatus::Challenge => {
                if auth
                    .session
                    .as_ref()
                    .is_some_and(|k| k.nonce_r == hello.nonce_r)
                {
                    return if session_ok(auth) {
                        Ok(())
                    } else {
                        Err(Reject::BadMac)
                    };
                }
                let keys = SessionKeys::derive(&auth.key, &self.hello.nonce_c, &hello.nonce_r);
                if !verify_tag(bytes, &keys.robot) {
                    return Err(Reject::BadMac);
                }
                if connecting && self.reply.is_none() {
                    // The newest challenge is the one answered.
                    auth.session = Some(keys);
                    self.hello.nonce_r = hello.nonce_r;
                    self.challenged = true;
                }
                Ok(())
            }
            HandshakeStatus::Accepted => {
                if auth
                    .session
                    .as_ref()
                    .is_some_and(|k| k.nonce_r == hello.nonce_r)
                    && session_ok(auth)
                {
                    Ok(())
                } else {
                    Err(Reject::BadMac)
                }
            }
            HandshakeStatus::Refused(_) => {
                if session_ok(auth) || verify_tag(bytes, &auth.hello) {
                    Ok(())
                } else {
                    Err(Reject::BadMac)
                }
            }
        }
    }

    /// Ends the run: the final stop (in copies), the report's end.
    fn end(&mut self, sock: &UdpSocket, end: ControllerEnd, message: Option<String>) -> Step {
        let reason = match end {
            ControllerEnd::Completed => StopReason::Finished,
            ControllerEnd::FunnelViolated => StopReason::FunnelLeft,
            ControllerEnd::Diverged | ControllerEnd::ControllerFailed => StopReason::InternalError,
            ControllerEnd::LinkLost => StopReason::Watchdog,
            ControllerEnd::StateTimeout => StopReason::Watchdog,
            ControllerEnd::RobotSafe => StopReason::SafeState,
            ControllerEnd::RobotStopped => StopReason::Finished,
            ControllerEnd::Interrupted => StopReason::Operator,
        };
        for _ in 0..STOP_COPIES {
            self.send(sock, Body::Stop(reason), now_ns());
        }
        self.event(
            EventKind::StopSent,
            0.0,
            i64::from(reason.code()),
            format_args!("sent stop ({}, {STOP_COPIES} copies)", stop_name(reason)),
        );
        self.report.end = end;
        if message.is_some() {
            self.report.message = message;
        }
        Step::Done
    }

    /// One update at wake-up time `now` (deadline `deadline`).
    fn period(&mut self, sock: &UdpSocket, now: u64, deadline: u64) -> Step {
        let tb = self.report.time_base;
        let t = tb.task_time(now);
        if let Some(reason) = self.robot_stop {
            self.event(
                EventKind::StopReceived,
                0.0,
                i64::from(reason.code()),
                format_args!("the robot ended the session ({})", stop_name(reason)),
            );
            return if reason == StopReason::Finished {
                self.end(sock, ControllerEnd::Completed, None)
            } else {
                self.end(
                    sock,
                    ControllerEnd::RobotStopped,
                    Some(format!("the robot stopped ({})", stop_name(reason))),
                )
            };
        }
        if !self.have_state {
            // No state at all since the handshake (the lead-in's included): the timeout runs
            // from t = 0, as if the newest state were measured then, so a robot that answers
            // the handshake and sends nothing is a lost link, not a completed run.
            if t > self.state_timeout {
                self.event(
                    EventKind::StateTimeout,
                    t,
                    0,
                    format_args!(
                        "no state at all since the handshake by t = {t:.4} s (timeout {:.1} ms); stopped",
                        self.state_timeout * 1e3
                    ),
                );
                return self.end(
                    sock,
                    ControllerEnd::StateTimeout,
                    Some(format!(
                        "no state from the robot: it answered the handshake, but none arrived by t = {t:.4} s (--state-timeout {:.1} ms); is the state direction of the link passing?",
                        self.state_timeout * 1e3
                    )),
                );
            }
            self.report.skipped_no_state += 1;
            return Step::Continue;
        }
        if self.state_flags.safe_state() {
            self.event(
                EventKind::RobotSafe,
                0.0,
                0,
                format_args!("the robot reports its safe state: no longer commanding"),
            );
            return self.end(
                sock,
                ControllerEnd::RobotSafe,
                Some(format!(
                    "the robot reported its safe state at t = {t:.4} s (its watchdog or a stop latched it)"
                )),
            );
        }
        let stamp = tb.robot_task_time(self.state_measured);
        let tau_s = t - stamp;
        if tau_s > self.state_timeout {
            self.event(
                EventKind::StateTimeout,
                tau_s,
                0,
                format_args!(
                    "no fresh state: the newest is {:.1} ms old (timeout {:.1} ms); stopped commanding",
                    tau_s * 1e3,
                    self.state_timeout * 1e3
                ),
            );
            return self.end(
                sock,
                ControllerEnd::StateTimeout,
                Some(format!(
                    "no fresh state from the robot: at t = {t:.4} s the newest was {:.1} ms old (--state-timeout {:.1} ms)",
                    tau_s * 1e3,
                    self.state_timeout * 1e3
                )),
            );
        }
        if self.last_t.is_some_and(|last| t - last < self.min_spacing) {
            self.report.skipped_close += 1;
            return Step::Continue;
        }
        let m = Measurement {
            stamp,
            q: &self.state_q,
            qd: &self.state_qd,
        };
        let c0 = now_ns();
        let status = self.component.update(t, &m);
        let c1 = now_ns();
        self.report.compute.add(c1.saturating_sub(c0) as i64);
        // The one status policy: out-of-order or early measurements are skipped (counted).
        if status.verdict() == Verdict::Skipped {
            self.report.skipped_stamp += 1;
            return Step::Continue;
        }
        self.last_t = Some(t);
        self.report.updates += 1;
        self.report.t_last = t;
        self.report.tau_s.add_secs(tau_s);
        self.record(t, stamp, tau_s, status.record().code);
        match status {
            UpdateStatus::Ok | UpdateStatus::Clamped(_) => {
                if let UpdateStatus::Clamped(v) = status {
                    self.report.clamped = true;
                    // A clamp between clamp_at and 1 is not a funnel exit.
                    if v.left_funnel() {
                        self.report.violation.get_or_insert(ViolationRecord {
                            t,
                            joint: v.joint,
                            stage: v.stage,
                            value: v.value,
                        });
                    }
                }
                let sent = now_ns();
                let seq = self.seq_out + 1;
                let u = self.component.command();
                for (m, x) in self.report.max_abs_command.iter_mut().zip(u) {
                    *m = m.max(x.abs());
                }
                self.seq_out = seq;
                let msg = Message {
                    seq,
                    stamp_ns: sent,
                    echo: self.echo,
                    body: Body::Command {
                        state_seq: self.echo.seq,
                        state_stamp_ns: self.state_measured,
                        u,
                    },
                };
                let key = self
                    .auth
                    .as_ref()
                    .and_then(|a| a.session.as_ref())
                    .map(|k| &k.controller);
                match encode_tagged(&msg, key, &mut self.out) {
                    Ok(len) => {
                        self.report.datagrams_sent += 1;
                        self.report
                            .commands_sent
                            .record_sent(seq, sent, self.state_measured);
                        if sock.send(&self.out[..len]).is_err() {
                            self.report.send_errors += 1;
                        }
                    }
                    Err(_) => self.report.send_errors += 1,
                }
                self.report
                    .cycle
                    .add(now_ns().saturating_sub(deadline) as i64);
                Step::Continue
            }
            UpdateStatus::FunnelLeft(v) => {
                self.report.violation = Some(ViolationRecord {
                    t,
                    joint: v.joint,
                    stage: v.stage,
                    value: v.value,
                });
                let stage = match v.stage {
                    Stage::Position => 1,
                    Stage::Velocity => 2,
                };
                self.event(
                    EventKind::FunnelLeft,
                    v.value,
                    (v.joint as i64 + 1) * 10 + stage,
                    format_args!(
                        "FUNNEL LEFT: joint {}, {} stage, normalised error {:.6}; stopping the robot",
                        v.joint + 1,
                        v.stage.as_str(),
                        v.value
                    ),
                );
                self.end(
                    sock,
                    ControllerEnd::FunnelViolated,
                    Some(format!(
                        "the controller's normalised error reached +-1 at t = {t:.4} s (joint {}, {} stage, value {:.6})",
                        v.joint + 1,
                        v.stage.as_str(),
                        v.value
                    )),
                )
            }
            other => {
                // What happened, with its numbers, and what to do about it.
                let hint = ppc_control::status::code::hint(other.record().code)
                    .to_str()
                    .unwrap_or("");
                let what = match hint {
                    "" => other.describe("delay.state.tolerance"),
                    h => format!("{}; {h}", other.describe("delay.state.tolerance")),
                };
                let (end, message) = match other.verdict() {
                    Verdict::Ends(EndCause::ControllerFailed) => {
                        let law = self.component.law().name();
                        let why = self
                            .component
                            .failure()
                            .map_or(String::new(), |w| format!(": {w}"));
                        (
                            ControllerEnd::ControllerFailed,
                            format!("the law {law} failed at t = {t:.4} s: {what}{why}"),
                        )
                    }
                    Verdict::Ends(EndCause::LinkLost) => (
                        ControllerEnd::LinkLost,
                        format!("link lost at t = {t:.4} s: {what}"),
                    ),
                    _ => (
                        ControllerEnd::Diverged,
                        format!("controller failure at t = {t:.4} s: {what}"),
                    ),
                };
                self.event(
                    EventKind::Diverged,
                    0.0,
                    i64::from(other.record().code),
                    format_args!("{message}"),
                );
                self.end(sock, end, Some(message))
            }
        }
    }

    fn record(&mut self, t: f64, stamp: f64, tau_s: f64, code: u32) {
        let rows = &mut self.report.rows;
        if rows.len() + self.report.width > rows.capacity() {
            return;
        }
        rows.push(t);
        rows.push(stamp);
        rows.push(tau_s);
        rows.push(f64::from(code));
        let d = self.component.diagnostics();
        for g in [
            self.component.command(),
            &d.z,
            &d.sigma,
            &d.velocity_error,
            &d.velocity_bound,
        ] {
            rows.extend_from_slice(g);
        }
    }
}
