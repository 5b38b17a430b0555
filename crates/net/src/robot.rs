//! The robot runtime behind `ppc robot`: the scenario's plant integrated in real time, its
//! robot-side observer, the state published to the controller and the newest command
//! applied, with a watchdog.
//!
//! # One tick
//!
//! Tick `k` is the plant time `t = k dt` (the simulator's `time_of(k)`, bit for bit), due at
//! the absolute deadline `origin + t` on `CLOCK_MONOTONIC`. The loop sleeps until it (in
//! `poll`, so that a command is stamped when it arrives), then, in the simulator's order:
//!
//! ```text
//! 1. commands that arrived by the deadline become due; the newest is applied (u_applied)
//! 2. watchdog: age = deadline - arrival of the command in force
//!        age > hold     -> holding (flag in the states; the last command is kept)
//!        age > timeout  -> safe state, latched: F = -damping qd until a new handshake
//!                          and its first command (before a session's first command the
//!                          age counts from max(t = 0, the handshake) + taubar_u)
//! 3. observer.update(t, q, qd, F_prev)    the ObserverComponent of the scenario (every
//!                                          tick, or every control period when sampled)
//!    F = u_applied - d_hat(t)              (the safe state: F = -damping qd)
//!    F = clamp(F, -limit, limit)           with robot.torque_limit (the drives saturate)
//! 4. publish the state every state period: measured at the deadline (its stamp), q, qd
//!    (+ the scenario's measurement noise), F, the safe/holding flags
//! 5. plant.step(dt, F + d(t) + w_F)        RK4, the scenario's disturbance and torque noise
//! ```
//!
//! A tick processed after its deadline (the thread woke late) is still the plant at
//! `k dt`: commands are applied by their arrival stamp, not by when the loop saw them, so a
//! late wake delays the publication of a state but never changes the physics. Ticks
//! processed more than one period late are counted (`catch_up_steps`). Before `t = 0` (the
//! lead-in after the handshake) the plant is held at its initial state and published, as
//! the simulator's pre-history. The last tick (`t = t_end`) does 1-4 and does not
//! integrate; then the robot sends a stop and drains its socket for a grace period (late
//! packets are recorded, not applied).

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::AtomicBool;

use ppc_control::{Diagnostics, Funnel, Sinusoids};
use ppc_sim::{Config, Drive, MetricsProbe, Probe, RobotSide, TickView};
use serde::Serialize;

use crate::auth::{AuthReport, Key, MacKey, NONCE_LEN, Nonce, SessionKeys, fresh_nonce};
use crate::clock::{ClockMode, OffsetEstimator, now_ns, secs_between};
use crate::codec::{
    Arrays, Body, Decoded, Echo, HandshakeStatus, Hello, MAX_DATAGRAM, Message, Payload,
    RefuseReason, Reject, Role, StateFlags, StopReason, VERSION, decode, encode_tagged, verify_tag,
};
use crate::events::{Event, EventKind, EventLog};
use crate::histogram::{Histogram, Summary};
use crate::packets::{Arrival, Inbound, PacketLog};
use crate::port::{Port, Waited};
use crate::receiver::in_window;
use crate::runtime::{
    MAX_WAIT, OptionError, RuntimeError, TimeGrid, check_positive, scenario_hello,
};
use crate::session::{RoundTrip, check_hello, describe_refusal};

/// Commands waiting for their tick (arrived but not yet due).
const PENDING: usize = 64;
/// The shortest spacing of two version-mismatch replies \[ns\] (a flood is not answered in
/// kind).
const VERSION_REPLY_SPACING_NS: u64 = 10_000_000;
/// The shortest spacing of two untagged answers to handshakes the authentication refused
/// (no tag, a tag that does not verify, a tag at a robot without a key) \[ns\].
const AUTH_REPLY_SPACING_NS: u64 = 10_000_000;
/// The shortest spacing of two challenges \[ns\] (a controller repeats its handshake every
/// 20 ms; a flood of replayed handshakes is not answered in kind).
const CHALLENGE_SPACING_NS: u64 = 1_000_000;
/// Challenges outstanding at once (the oldest is replaced).
const CHALLENGE_SLOTS: usize = 4;
/// Controller nonces of opened sessions remembered (a handshake with one is a replay).
const USED_NONCES: usize = 16;

/// The robot's options (the scenario gives the rest).
#[derive(Debug, Clone)]
pub struct RobotOptions {
    /// The address to listen on.
    pub listen: SocketAddr,
    /// Plant steps between two published states (the state period is `state_every dt`).
    pub state_every: u64,
    /// No fresh command for this long: hold the last one (flagged) \[s\].
    pub hold: f64,
    /// No fresh command for this long: latch the safe state \[s\].
    pub timeout: f64,
    /// Joint damping of the safe state \[N m s/rad\]: `F = -damping qd`.
    pub damping: f64,
    /// How long before `t = 0` the session's time base starts after the handshake \[s\]
    /// (the plant is held and published as the pre-history meanwhile).
    pub lead: f64,
    /// How long to wait for a controller \[s\] (`None`: until stopped).
    pub wait: Option<f64>,
    /// How the controller's stamps relate to the robot's clock (for measuring `tau_u`).
    pub clock: ClockMode,
    /// A fixed `t = 0` on `CLOCK_MONOTONIC` \[ns\] (for `ppc net`, whose link models share
    /// it); used when the first handshake arrives at least half the lead before it.
    pub origin_ns: Option<u64>,
    /// Spin (poll without sleeping) this long before each deadline \[s\].
    pub spin: f64,
    /// Print events to stderr.
    pub print: bool,
    /// The loop thread's nice value (`None`: leave it).
    pub nice: Option<i32>,
    /// The key of an authenticated link (protocol version 3's tags; `None`: unauthenticated,
    /// anyone who can reach the port can command the robot).
    pub key: Option<Key>,
}

impl RobotOptions {
    /// The defaults for a scenario: a state every control period, hold after 3 control
    /// periods, safe state after 20 ms, damping 2 N m s/rad, 0.1 s lead, one clock, no spin.
    pub fn new(cfg: &Config, listen: SocketAddr) -> RobotOptions {
        RobotOptions {
            listen,
            state_every: cfg.control_every(),
            hold: 3.0 * cfg.control_period(),
            timeout: 0.02,
            damping: 2.0,
            lead: 0.1,
            wait: None,
            clock: ClockMode::Shared,
            origin_ns: None,
            spin: 0.0,
            print: true,
            nice: None,
            key: None,
        }
    }

    /// Checks the options against the scenario; every problem names its option.
    pub fn check(&self, cfg: &Config) -> Result<(), Vec<OptionError>> {
        let mut e = Vec::new();
        if self.state_every == 0 {
            e.push(OptionError::new(
                "state-period",
                "0",
                "must be a whole, positive number of plant steps",
            ));
        }
        check_positive(&mut e, "hold", self.hold);
        check_positive(&mut e, "timeout", self.timeout);
        if self.hold.is_finite() && self.timeout.is_finite() && self.hold >= self.timeout {
            e.push(OptionError::new(
                "hold",
                self.hold,
                format!(
                    "must be shorter than --timeout ({} s): the robot holds before it latches its safe state",
                    self.timeout
                ),
            ));
        }
        if !(self.damping.is_finite() && self.damping >= 0.0) {
            e.push(OptionError::new(
                "damping",
                self.damping,
                "must be a finite number >= 0 [N m s/rad]",
            ));
        }
        if !(self.lead.is_finite() && self.lead >= cfg.dt() && self.lead <= 60.0) {
            e.push(OptionError::new(
                "lead",
                self.lead,
                format!("must be between dt = {} s and 60 s", cfg.dt()),
            ));
        }
        if let Some(w) = self.wait {
            check_positive(&mut e, "wait", w);
            if w > MAX_WAIT {
                e.push(OptionError::new(
                    "wait",
                    w,
                    "must be at most 86400 s (a day)",
                ));
            }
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

/// How the robot's run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RobotEnd {
    /// It reached `t_end`.
    Completed,
    /// The plant or the observer became non-finite.
    Diverged,
    /// Stopped by the operator (or `ppc net`).
    Interrupted,
}

/// The watchdog's counters.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct WatchdogReport {
    /// The hold time \[s\].
    pub hold_s: f64,
    /// The timeout \[s\].
    pub timeout_s: f64,
    /// Holds begun.
    pub hold_entries: u64,
    /// Holds ended by a fresh command.
    pub hold_exits: u64,
    /// Time spent holding \[s\].
    pub hold_time_s: f64,
    /// Safe states latched.
    pub safe_entries: u64,
    /// Safe states released by a new session.
    pub safe_clears: u64,
    /// Time spent in the safe state \[s\].
    pub safe_time_s: f64,
    /// When each safe state was latched (task time, at most 64 kept) \[s\].
    pub safe_at: Vec<f64>,
    /// The age of the last command when the first safe state latched \[s\].
    pub first_safe_age_s: Option<f64>,
    /// Commands that arrived while the safe state was latched (ignored).
    pub ignored_in_safe_state: u64,
}

/// Everything the robot measured and recorded.
#[derive(Debug, Clone)]
pub struct RobotReport {
    /// How it ended.
    pub end: RobotEnd,
    /// Why it diverged.
    pub message: Option<String>,
    /// The session's time base: the robot's clock at `t = 0` \[ns\].
    pub origin_ns: u64,
    /// Ticks processed from `t = 0` (plant states `0..=steps` reached).
    pub ticks: u64,
    /// Ticks before `t = 0` (the lead-in).
    pub lead_ticks: u64,
    /// The last tick's time \[s\].
    pub t_last: f64,
    /// The metrics fold of the true state over the ticks under control (from `t = 0` until
    /// the safe state, if it latched).
    pub metrics: MetricsProbe,
    /// Ticks folded into `metrics`.
    pub controlled_ticks: u64,
    /// The time of the last tick folded \[s\].
    pub controlled_until: f64,
    /// The largest command received per joint \[N m\].
    pub max_abs_command: Vec<f64>,
    /// The recorded rows ([`ROBOT_COLUMNS`] layout per joint).
    pub rows: Vec<f64>,
    /// Values per row.
    pub width: usize,
    /// The states sent (by sequence number: send stamp, measurement instant).
    pub states_sent: PacketLog,
    /// The commands received (by sequence number: the controller's stamp, the state stamp,
    /// arrival).
    pub commands_received: PacketLog,
    /// Everything the socket read.
    pub inbound: Inbound,
    /// Datagrams sent (all types).
    pub datagrams_sent: u64,
    /// Sends that failed.
    pub send_errors: u64,
    /// Sequence numbers skipped by the accepted commands (lost or late).
    pub sequence_gaps: u64,
    /// Commands superseded by a newer one before their tick.
    pub superseded: u64,
    /// Commands dropped because the pending queue was full.
    pub pending_overflow: u64,
    /// Handshake refusals sent.
    pub refusals: u64,
    /// The last refusal, as a sentence.
    pub last_refusal: Option<String>,
    /// Sessions opened.
    pub sessions: u64,
    /// The watchdog.
    pub watchdog: WatchdogReport,
    /// Wake-up lateness of the ticks.
    pub lateness: Histogram,
    /// Ticks processed more than one period after their deadline.
    pub catch_up_steps: u64,
    /// Time from each tick's deadline to the end of its processing.
    pub tick_cost: Histogram,
    /// One-way delay of each command that arrived (arrival - the controller's send stamp).
    pub tau_u_packets: Histogram,
    /// The loop delay of each command that arrived (arrival - the stamp of the state it was
    /// computed from; the robot's clock only).
    pub loop_delay: Histogram,
    /// The input delay per controlled tick, `tau_u(t) = t - s` with `s` the send stamp of the
    /// command in force (on the robot's clock): the simulator's `tau_u` of a packetised input
    /// delay (the age of the command the robot applies).
    pub tau_u_effective: Histogram,
    /// The same `tau_u(t)` folded against `taubar_u` as the simulator folds it (the
    /// `input_delay` of `metrics.json`).
    pub input_delay: ppc_sim::InputDelayFold,
    /// The plant step \[s\].
    pub dt: f64,
    /// `taubar_u` \[s\].
    pub taubar_u: f64,
    /// The offset estimate from the commands' echoes (controller clock minus robot clock).
    pub offset: OffsetEstimator,
    /// The clock mode.
    pub clock: ClockMode,
    /// The events.
    pub events: EventLog,
    /// The authentication: its mode and the first sources of rejected datagrams.
    pub auth: AuthReport,
}

/// The per-joint quantities of a robot row, after `t`: true state, reference, funnel,
/// applied torque, disturbance, estimate, the command in force; then `tau_s`, `tau_u` of the
/// command in force (NaN before the first) and the watchdog mode (0 normal, 1 holding,
/// 2 safe).
pub const ROBOT_COLUMNS: [&str; 9] = [
    "q",
    "qdot",
    "q_ref",
    "qdot_ref",
    "bound",
    "f",
    "d",
    "d_hat",
    "u_in_force",
];

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Normal,
    Holding,
    Safe,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Link {
    /// No session yet.
    Waiting,
    /// In a session with `peer`.
    Active,
    /// The peer ended the session (`normal`: it finished).
    Ended { normal: bool },
}

/// The robot's side of an authenticated link: the long-term key, the session's keys (and
/// the previous session's, whose datagrams are replays), the challenges outstanding and the
/// controller nonces of opened sessions.
#[derive(Debug)]
struct RobotAuth {
    key: Key,
    hello: MacKey,
    session: Option<SessionKeys>,
    previous: Option<SessionKeys>,
    slots: [Option<(SocketAddr, SessionKeys)>; CHALLENGE_SLOTS],
    next_slot: usize,
    used: [Nonce; USED_NONCES],
    used_next: usize,
    last_challenge_ns: u64,
}

impl RobotAuth {
    fn new(key: &Key) -> RobotAuth {
        RobotAuth {
            key: key.clone(),
            hello: key.mac(),
            session: None,
            previous: None,
            slots: std::array::from_fn(|_| None),
            next_slot: 0,
            used: [[0; NONCE_LEN]; USED_NONCES],
            used_next: 0,
            last_challenge_ns: 0,
        }
    }
}

/// What the authentication decided about a datagram. (The keys stay inline: boxing them
/// would allocate on the receive path.)
#[allow(clippy::large_enum_variant)]
enum Gate {
    /// On to the session rules (with the keys of an answered challenge).
    Pass(Option<SessionKeys>),
    /// Answered here (a challenge, a refusal): counted as a session message.
    Handled,
    /// Rejected for this reason.
    Reject(Reject),
}

/// How a datagram the robot sends is tagged.
enum Tx<'a> {
    /// Not at all.
    Plain,
    /// With the long-term key.
    Hello,
    /// With the session's key (not at all without one).
    Session,
    /// With this key.
    Key(&'a MacKey),
}

/// How a refusal is tagged: not at all (the handshake could not be verified), with the
/// long-term key (a first handshake), or with a challenge's keys.
enum RefuseKey<'a> {
    Plain,
    Hello,
    Session(&'a SessionKeys),
}

/// Commands waiting for their tick: a ring of [`PENDING`] slots.
#[derive(Debug, Clone)]
struct Pending {
    n: usize,
    arrival: [u64; PENDING],
    seq: [u64; PENDING],
    stamp: [u64; PENDING],
    state_stamp: [u64; PENDING],
    u: Vec<f64>,
    head: usize,
    len: usize,
}

impl Pending {
    fn new(n: usize) -> Pending {
        Pending {
            n,
            arrival: [0; PENDING],
            seq: [0; PENDING],
            stamp: [0; PENDING],
            state_stamp: [0; PENDING],
            u: vec![0.0; n * PENDING],
            head: 0,
            len: 0,
        }
    }

    /// Appends; `false` if full.
    fn push(&mut self, arrival: u64, seq: u64, stamp: u64, state_stamp: u64, u: &[f64]) -> bool {
        if self.len == PENDING {
            return false;
        }
        let i = (self.head + self.len) % PENDING;
        self.arrival[i] = arrival;
        self.seq[i] = seq;
        self.stamp[i] = stamp;
        self.state_stamp[i] = state_stamp;
        ppc_control::copy_slice(&mut self.u[i * self.n..(i + 1) * self.n], u);
        self.len += 1;
        true
    }

    fn front_arrival(&self) -> Option<u64> {
        (self.len > 0).then(|| self.arrival[self.head])
    }

    /// Removes the front into `cmd`.
    fn pop_into(&mut self, cmd: &mut InForce) {
        let i = self.head;
        cmd.have = true;
        cmd.arrival = self.arrival[i];
        cmd.seq = self.seq[i];
        cmd.stamp = self.stamp[i];
        cmd.state_stamp = self.state_stamp[i];
        ppc_control::copy_slice(&mut cmd.u, &self.u[i * self.n..(i + 1) * self.n]);
        self.head = (self.head + 1) % PENDING;
        self.len -= 1;
    }

    /// Removes the front without using it.
    fn drop_front(&mut self) {
        self.head = (self.head + 1) % PENDING;
        self.len -= 1;
    }

    fn clear(&mut self) {
        self.len = 0;
    }
}

/// The command in force.
#[derive(Debug, Clone)]
struct InForce {
    have: bool,
    arrival: u64,
    seq: u64,
    stamp: u64,
    state_stamp: u64,
    u: Vec<f64>,
}

/// The robot: a bound socket and everything one run needs, allocated at [`Robot::bind`].
#[derive(Debug)]
pub struct Robot {
    port: Port,
    core: Core,
}

/// Everything but the socket (so that the socket's wait can hand datagrams to it).
#[derive(Debug)]
struct Core {
    n: usize,
    dt: f64,
    grid: TimeGrid,
    steps: u64,
    state_every: u64,
    record_every: u64,
    hold_ns: u64,
    timeout_ns: u64,
    damping: f64,
    lead_ns: u64,
    wait: Option<f64>,
    fixed_origin: Option<u64>,
    spin_ns: u64,
    nice: Option<i32>,
    grace_ns: u64,
    taubar_u: f64,
    clock: ClockMode,
    hello: Hello,

    /// The robot side: the plant, the observer, the drives, the disturbance, the noise (the
    /// simulator's, one code path).
    robot: RobotSide,
    reference: Sinusoids,
    funnels: Vec<Funnel>,

    out: Vec<u8>,
    scratch: Arrays,

    link: Link,
    peer: Option<SocketAddr>,
    origin_ns: u64,
    /// The watchdog's reference before a session's first command \[ns\].
    first_ref_ns: u64,
    session_start_t: f64,
    seq_out: u64,
    /// The newest datagram from the peer (its seq, stamp, our arrival).
    echo: Echo,
    last_version_reply_ns: u64,
    last_auth_reply_ns: u64,
    /// With a key: the session's keys, the challenges outstanding.
    auth: Option<RobotAuth>,
    /// Added to a session's command sequence numbers in the record (sessions restart at 1).
    seq_base: u64,
    stop_requested: Option<StopReason>,

    pending: Pending,
    cmd: InForce,
    /// Whether the command in force belongs to the current session.
    cmd_in_session: bool,
    mode: Mode,
    mode_since_t: f64,
    rearmed: bool,

    k: i64,
    k_first: i64,
    started: bool,
    y_q: Vec<f64>,
    y_qd: Vec<f64>,
    q_ref: Vec<f64>,
    qd_ref: Vec<f64>,
    qdd_ref: Vec<f64>,
    bound: Vec<f64>,
    zero_diag: Diagnostics,
    zero_u: Vec<f64>,

    report: RobotReport,
}

impl Robot {
    /// Builds the robot of a validated scenario (its robot side: plant, observer component,
    /// noise) and binds its socket. Everything the loop needs is allocated here.
    pub fn bind(cfg: &Config, opts: &RobotOptions) -> Result<Robot, RuntimeError> {
        Robot::bind_with(
            cfg,
            opts,
            RobotSide::new(cfg).map_err(|e| RuntimeError::build("robot side", e))?,
        )
    }

    /// As [`Robot::bind`], on a robot side of the caller's (e.g. another plant,
    /// [`RobotSide::with_plant`]).
    pub fn bind_with(
        cfg: &Config,
        opts: &RobotOptions,
        robot: RobotSide,
    ) -> Result<Robot, RuntimeError> {
        opts.check(cfg).map_err(RuntimeError::Options)?;
        let n = cfg.dof();
        let port = Port::bind(opts.listen).map_err(|source| RuntimeError::Socket {
            what: "bind",
            addr: opts.listen,
            source,
        })?;
        let steps = cfg.steps();
        let state_every = opts.state_every;
        // The lead-in: the option's, or up to the fixed start's distance.
        let lead = opts.origin_ns.map_or(opts.lead, |o| {
            opts.lead
                .max(o.saturating_sub(now_ns()) as f64 * 1e-9 + opts.lead)
        });
        let lead_ticks = (lead / cfg.dt()).ceil() as u64 + 1;
        let states = (steps + lead_ticks) / state_every + 16;
        let control_updates = steps / cfg.control_every() + 1;
        let rows = (steps / cfg.record_every().max(1)) as usize + 2;
        let width = 1 + ROBOT_COLUMNS.len() * n + 3;
        let z = vec![0.0; n];
        // The bound known to the controller, whatever the law (the simulator folds tau_u
        // against the same value).
        let taubar_u = cfg.input_delay_bound();
        let max_tau_s = cfg.controller().max_state_delay;
        let hello = scenario_hello(cfg, Role::Robot, state_every)?;
        let report = RobotReport {
            end: RobotEnd::Completed,
            message: None,
            origin_ns: 0,
            ticks: 0,
            lead_ticks: 0,
            t_last: 0.0,
            metrics: MetricsProbe::new(n),
            controlled_ticks: 0,
            controlled_until: 0.0,
            max_abs_command: z.clone(),
            rows: Vec::with_capacity(rows * width),
            width,
            states_sent: PacketLog::new(states as usize),
            commands_received: PacketLog::new(control_updates as usize + 4096),
            inbound: Inbound::default(),
            datagrams_sent: 0,
            send_errors: 0,
            sequence_gaps: 0,
            superseded: 0,
            pending_overflow: 0,
            refusals: 0,
            last_refusal: None,
            sessions: 0,
            watchdog: WatchdogReport {
                hold_s: opts.hold,
                timeout_s: opts.timeout,
                safe_at: Vec::with_capacity(64),
                ..WatchdogReport::default()
            },
            lateness: Histogram::timing(),
            catch_up_steps: 0,
            tick_cost: Histogram::timing(),
            tau_u_packets: Histogram::delays(),
            loop_delay: Histogram::delays(),
            tau_u_effective: Histogram::delays(),
            input_delay: ppc_sim::InputDelayFold::new(taubar_u),
            dt: cfg.dt(),
            taubar_u,
            offset: OffsetEstimator::default(),
            clock: opts.clock,
            events: EventLog::new("robot", opts.print),
            auth: AuthReport::new(opts.key.is_some()),
        };
        let core = Core {
            n,
            dt: cfg.dt(),
            grid: TimeGrid::new(cfg.dt()),
            steps,
            state_every,
            record_every: cfg.record_every().max(1),
            hold_ns: (opts.hold * 1e9).round() as u64,
            timeout_ns: (opts.timeout * 1e9).round() as u64,
            damping: opts.damping,
            lead_ns: (opts.lead * 1e9).round() as u64,
            wait: opts.wait,
            fixed_origin: opts.origin_ns,
            nice: opts.nice,
            spin_ns: (opts.spin * 1e9).round() as u64,
            grace_ns: ((0.1 + 2.0 * (max_tau_s + taubar_u)) * 1e9) as u64,
            taubar_u,
            clock: opts.clock,
            hello,
            robot,
            reference: cfg.reference().clone(),
            funnels: cfg.position_funnel().to_vec(),
            out: vec![0; MAX_DATAGRAM],
            scratch: Arrays::new(n),
            link: Link::Waiting,
            peer: None,
            origin_ns: 0,
            first_ref_ns: 0,
            session_start_t: 0.0,
            seq_out: 0,
            echo: Echo::default(),
            last_version_reply_ns: 0,
            last_auth_reply_ns: 0,
            auth: opts.key.as_ref().map(RobotAuth::new),
            seq_base: 0,
            stop_requested: None,
            pending: Pending::new(n),
            cmd: InForce {
                have: false,
                arrival: 0,
                seq: 0,
                stamp: 0,
                state_stamp: 0,
                u: z.clone(),
            },
            cmd_in_session: false,
            mode: Mode::Normal,
            mode_since_t: 0.0,
            rearmed: false,
            k: 0,
            k_first: 0,
            started: false,
            y_q: z.clone(),
            y_qd: z.clone(),
            q_ref: z.clone(),
            qd_ref: z.clone(),
            qdd_ref: z.clone(),
            bound: z.clone(),
            zero_diag: Diagnostics::new(n),
            zero_u: z,
            report,
        };
        Ok(Robot { port, core })
    }

    /// The bound address (with the port the system chose for port 0).
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.port.sock.local_addr()
    }

    /// Runs a whole session: waits for a controller, runs the plant to `t_end` (or until
    /// `cancel`), sends a stop, drains late packets, and returns the report. An interrupted
    /// run returns its report too (`end = Interrupted`).
    pub fn run(mut self, cancel: &AtomicBool) -> Result<RobotReport, RuntimeError> {
        crate::clock::prepare_thread(self.core.nice, &self.core.report.events);
        if !self.accept(cancel)? {
            return Ok(self.finish());
        }
        while let Step::Continue = self.step(cancel) {}
        self.drain_grace(cancel);
        Ok(self.finish())
    }

    /// Waits for an accepted handshake. `Ok(false)`: cancelled first.
    pub fn accept(&mut self, cancel: &AtomicBool) -> Result<bool, RuntimeError> {
        let addr = match self.local_addr() {
            Ok(a) => a.to_string(),
            Err(e) => format!("an unknown address ({e})"),
        };
        self.core.report.events.note(format_args!(
            "listening on {addr} ({} joints, {} s in steps of {} s, a state every {} s; watchdog: hold {} s, safe state {} s)",
            self.core.n,
            self.core.grid.time(self.core.steps as i64),
            self.core.dt,
            self.core.grid.time(self.core.state_every as i64),
            self.core.hold_ns as f64 / 1e9,
            self.core.timeout_ns as f64 / 1e9,
        ));
        if self.core.auth.is_some() {
            self.core.report.events.note(format_args!(
                "authenticated link: wire protocol {VERSION}, HMAC-SHA256 tags, a challenge-response handshake; datagrams without the key are rejected and counted"
            ));
        } else {
            self.core.report.events.note(format_args!(
                "the link is UNAUTHENTICATED (no --key-file): anyone who can send a datagram to this port can command the robot; use it on a dedicated network only"
            ));
        }
        let started = now_ns();
        let give_up = self.core.wait.map(|w| started + (w * 1e9) as u64);
        let Robot { port, core } = self;
        loop {
            let now = now_ns();
            let until = give_up.map_or(now + 20_000_000, |g| g.min(now + 20_000_000));
            let waited = port.wait_until(until, 0, cancel, &mut |b, from, at, sock| {
                core.ingest(b, from, at, sock);
                core.link != Link::Waiting
            });
            if core.link != Link::Waiting {
                core.begin();
                return Ok(true);
            }
            if waited == Waited::Cancelled {
                core.report.end = RobotEnd::Interrupted;
                return Ok(false);
            }
            if give_up.is_some_and(|g| now_ns() >= g) {
                return Err(RuntimeError::NoController {
                    waited_s: core.wait.unwrap_or(0.0),
                    refusal: core.report.last_refusal.clone(),
                });
            }
        }
    }

    /// Waits for the next tick's deadline (receiving meanwhile) and processes the tick.
    pub fn step(&mut self, cancel: &AtomicBool) -> Step {
        let Robot { port, core } = self;
        let deadline = core.deadline(core.k);
        let waited = port.wait_until(deadline, core.spin_ns, cancel, &mut |b, from, at, sock| {
            core.ingest(b, from, at, sock);
            false
        });
        if waited == Waited::Cancelled {
            core.interrupt(&port.sock);
            return Step::Done;
        }
        let woke = now_ns();
        let late = woke.saturating_sub(deadline) as i64;
        core.report.lateness.add(late);
        if late as f64 > core.dt * 1e9 {
            core.report.catch_up_steps += 1;
        }
        let step = core.tick(&port.sock);
        core.report
            .tick_cost
            .add(now_ns().saturating_sub(deadline) as i64);
        core.report.inbound.receive_errors = port.errors;
        step
    }

    /// After the last tick: keeps reading for a grace period (late packets are recorded).
    pub fn drain_grace(&mut self, cancel: &AtomicBool) {
        let Robot { port, core } = self;
        core.report.inbound.receive_errors =
            port.drain_grace(core.grace_ns, cancel, &mut |b, from, at, sock| {
                core.ingest(b, from, at, sock)
            });
    }

    /// The report.
    pub fn finish(self) -> RobotReport {
        let mut r = self.core.report;
        r.inbound.receive_errors = self.port.errors;
        r.inbound.kernel_drops = crate::port::kernel_drops(&self.port.sock).unwrap_or(0);
        r
    }

    /// The report so far.
    pub fn report(&self) -> &RobotReport {
        &self.core.report
    }
}

pub use crate::runtime::Step;

impl Core {
    /// The deadline of tick `k` on `CLOCK_MONOTONIC` \[ns\].
    fn deadline(&self, k: i64) -> u64 {
        let t = self.grid.time(k);
        (self.origin_ns as i128 + (t * 1e9).round() as i128).max(0) as u64
    }

    fn t(&self, k: i64) -> f64 {
        self.grid.time(k)
    }

    /// The task time of an event: the tick's once the loop runs, the clock's during the
    /// lead-in, NaN before any session.
    fn event_time(&self) -> f64 {
        if self.started {
            self.t(self.k)
        } else if self.origin_ns != 0 {
            secs_between(now_ns(), self.origin_ns)
        } else {
            f64::NAN
        }
    }

    fn event(&mut self, kind: EventKind, value: f64, code: i64, msg: std::fmt::Arguments<'_>) {
        let t = self.event_time();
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

    /// Sends `body` to the peer (or `to`), counting, tagged with the session's key (if any).
    fn send(&mut self, sock: &UdpSocket, to: SocketAddr, body: Body<'_>, stamp_ns: u64) -> u64 {
        self.send_tx(sock, to, body, stamp_ns, Tx::Session)
    }

    /// Sends a handshake reply whose echo field is `echo` (the handshake it answers, or none),
    /// the session's own echo left as it was.
    fn send_reply(
        &mut self,
        sock: &UdpSocket,
        from: SocketAddr,
        hello: Hello,
        status: HandshakeStatus,
        echo: Echo,
        tx: Tx<'_>,
    ) {
        let kept = std::mem::replace(&mut self.echo, echo);
        self.send_tx(
            sock,
            from,
            Body::HandshakeReply { hello, status },
            now_ns(),
            tx,
        );
        self.echo = kept;
    }

    /// Sends `body` to `to`, tagged as `tx` says, counting.
    fn send_tx(
        &mut self,
        sock: &UdpSocket,
        to: SocketAddr,
        body: Body<'_>,
        stamp_ns: u64,
        tx: Tx<'_>,
    ) -> u64 {
        self.seq_out += 1;
        let msg = Message {
            seq: self.seq_out,
            stamp_ns,
            echo: self.echo,
            body,
        };
        let key = match tx {
            Tx::Plain => None,
            Tx::Hello => self.auth.as_ref().map(|a| &a.hello),
            Tx::Session => self
                .auth
                .as_ref()
                .and_then(|a| a.session.as_ref())
                .map(|k| &k.robot),
            Tx::Key(k) => Some(k),
        };
        match encode_tagged(&msg, key, &mut self.out) {
            Ok(len) => {
                self.report.datagrams_sent += 1;
                if sock.send_to(&self.out[..len], to).is_err() {
                    self.report.send_errors += 1;
                }
            }
            Err(_) => self.report.send_errors += 1,
        }
        self.seq_out
    }

    fn send_stop(&mut self, sock: &UdpSocket, reason: StopReason) {
        if let Some(peer) = self.peer {
            self.send(sock, peer, Body::Stop(reason), now_ns());
            let t = self.event_time();
            self.report.events.push(
                Event {
                    t,
                    wall_ns: now_ns(),
                    kind: EventKind::StopSent,
                    value: 0.0,
                    code: i64::from(reason.code()),
                },
                format_args!("sent stop ({})", stop_name(reason)),
            );
        }
    }

    /// A datagram read from the socket.
    fn ingest(&mut self, bytes: &[u8], from: SocketAddr, at: u64, sock: &UdpSocket) {
        self.report.inbound.datagrams += 1;
        let d = match decode(bytes, &mut self.scratch) {
            Ok(d) => d,
            Err(r) => {
                self.report.inbound.rejects.add(r);
                if let Reject::BadVersion { found } = r {
                    self.version_mismatch(found, from, at, sock);
                }
                return;
            }
        };
        let fresh = match self.authenticate(&d, bytes, from, at, sock) {
            Gate::Pass(fresh) => fresh,
            Gate::Handled => {
                self.report.inbound.session += 1;
                return;
            }
            Gate::Reject(r) => {
                self.auth_reject(r, from);
                return;
            }
        };
        match d.payload {
            Payload::Handshake(theirs) => match self.handshake(&d, theirs, from, at, sock, fresh) {
                Ok(()) => self.report.inbound.session += 1,
                Err(r) => self.auth_reject(r, from),
            },
            Payload::Command {
                state_seq: _,
                state_stamp_ns,
            } => self.command(&d, state_stamp_ns, from, at),
            Payload::Stop(reason) => {
                if self.peer != Some(from) {
                    self.report.inbound.foreign += 1;
                } else if !in_window(self.echo.seq, d.seq) {
                    self.auth_reject(Reject::OutOfWindow, from);
                } else if d.seq <= self.echo.seq || self.link != Link::Active {
                    // A copy, or after the session: nothing to do.
                    self.report.inbound.session += 1;
                } else {
                    self.report.inbound.session += 1;
                    self.echo = Echo {
                        seq: d.seq,
                        stamp_ns: d.stamp_ns,
                        recv_ns: at,
                    };
                    self.stop_requested = Some(reason);
                }
            }
            Payload::State { .. } | Payload::HandshakeReply { .. } => {
                if self.peer.is_some_and(|p| p != from) {
                    self.report.inbound.foreign += 1;
                } else {
                    self.report.inbound.unexpected += 1;
                }
            }
        }
    }

    /// Counts a datagram rejected by the authentication or the sequence window, notes its
    /// source and prints the first three of each reason. Never changes the robot's state.
    fn auth_reject(&mut self, r: Reject, from: SocketAddr) {
        self.report.inbound.rejects.add(r);
        self.report.auth.note(from);
        let (code, what) = match r {
            Reject::Unauthenticated => (1, "no tag (this robot requires authenticated datagrams)"),
            Reject::BadMac => (2, "a tag that does not verify (forged, or another key)"),
            Reject::Replay => (3, "a replay of an earlier session or handshake"),
            Reject::UnexpectedMac => (4, "a tag, but this robot has no key"),
            Reject::OutOfWindow => (5, "a sequence number beyond the window"),
            _ => (0, "rejected"),
        };
        if self.report.inbound.rejects.get(r) <= 3 {
            self.event(
                EventKind::AuthRejected,
                0.0,
                code,
                format_args!("rejected a datagram from {from}: {what}"),
            );
        }
    }

    /// The authentication of a decoded datagram (see `docs/wire-protocol.md`, "Authenticated
    /// sessions"). Without a key only a tag is refused. With one: a first handshake (no
    /// robot nonce) must verify under the long-term key and is answered by a challenge,
    /// never opening a session; its answer must verify under the challenge's session key
    /// and passes with those keys; everything else must verify under the session's key.
    fn authenticate(
        &mut self,
        d: &Decoded,
        bytes: &[u8],
        from: SocketAddr,
        at: u64,
        sock: &UdpSocket,
    ) -> Gate {
        let hello = match d.payload {
            Payload::Handshake(h) => Some(h),
            _ => None,
        };
        let active = self.link == Link::Active;
        let Some(auth) = self.auth.as_mut() else {
            if !d.tagged {
                return Gate::Pass(None);
            }
            if let Some(h) = hello {
                self.auth_refusal(RefuseReason::NoKey, d, &h, from, at, sock);
            }
            return Gate::Reject(Reject::UnexpectedMac);
        };
        if !d.tagged {
            if let Some(h) = hello {
                self.auth_refusal(RefuseReason::KeyRequired, d, &h, from, at, sock);
            }
            return Gate::Reject(Reject::Unauthenticated);
        }
        let Some(h) = hello else {
            return match &auth.session {
                Some(k) if verify_tag(bytes, &k.controller) => Gate::Pass(None),
                _ if auth
                    .previous
                    .as_ref()
                    .is_some_and(|k| verify_tag(bytes, &k.controller)) =>
                {
                    Gate::Reject(Reject::Replay)
                }
                _ => Gate::Reject(Reject::BadMac),
            };
        };
        if h.nonce_r == [0; NONCE_LEN] {
            // The controller's first handshake: its key, then a challenge.
            if !verify_tag(bytes, &auth.hello) {
                self.auth_refusal(RefuseReason::KeyMismatch, d, &h, from, at, sock);
                return Gate::Reject(Reject::BadMac);
            }
            if auth.used.contains(&h.nonce_c) {
                return Gate::Reject(Reject::Replay);
            }
            if let Err(reason) = check_hello(&self.hello, &h) {
                self.refuse(d, &h, from, at, sock, reason, RefuseKey::Hello);
                return Gate::Handled;
            }
            self.challenge(d, &h, from, at, sock);
            return Gate::Handled;
        }
        // An answer to a challenge (or a copy of the session's own answer: a replay once
        // the session has ended).
        if let Some(k) = auth
            .session
            .as_ref()
            .filter(|k| k.is(&h.nonce_c, &h.nonce_r))
        {
            return match verify_tag(bytes, &k.controller) {
                true if active => Gate::Pass(None),
                true => Gate::Reject(Reject::Replay),
                false => Gate::Reject(Reject::BadMac),
            };
        }
        let slot = auth.slots.iter().position(|s| {
            s.as_ref()
                .is_some_and(|(a, k)| *a == from && k.is(&h.nonce_c, &h.nonce_r))
        });
        let Some(i) = slot else {
            return Gate::Reject(Reject::Replay);
        };
        match auth.slots[i].take() {
            Some((_, k)) if verify_tag(bytes, &k.controller) => Gate::Pass(Some(k)),
            other => {
                auth.slots[i] = other;
                Gate::Reject(Reject::BadMac)
            }
        }
    }

    /// Answers a controller's first handshake with a challenge: a fresh robot nonce, the
    /// reply tagged with the session key of both nonces. A retransmission (the same address
    /// and controller nonce) gets the same challenge. At most one per
    /// [`CHALLENGE_SPACING_NS`].
    fn challenge(
        &mut self,
        d: &Decoded,
        theirs: &Hello,
        from: SocketAddr,
        at: u64,
        sock: &UdpSocket,
    ) {
        let Some(auth) = self.auth.as_mut() else {
            return;
        };
        if auth.last_challenge_ns != 0
            && at.saturating_sub(auth.last_challenge_ns) < CHALLENGE_SPACING_NS
        {
            return;
        }
        auth.last_challenge_ns = at;
        let i = match auth.slots.iter().position(|s| {
            s.as_ref()
                .is_some_and(|(a, k)| *a == from && k.nonce_c == theirs.nonce_c)
        }) {
            Some(i) => i,
            None => {
                let Ok(nonce_r) = fresh_nonce() else {
                    self.report.send_errors += 1;
                    return;
                };
                let i = auth.next_slot;
                auth.next_slot = (i + 1) % CHALLENGE_SLOTS;
                auth.slots[i] = Some((
                    from,
                    SessionKeys::derive(&auth.key, &theirs.nonce_c, &nonce_r),
                ));
                i
            }
        };
        let Some((_, keys)) = auth.slots[i].clone() else {
            return;
        };
        let hello = Hello {
            origin_ns: 0,
            nonce_c: keys.nonce_c,
            nonce_r: keys.nonce_r,
            ..self.hello
        };
        self.send_reply(
            sock,
            from,
            hello,
            HandshakeStatus::Challenge,
            Echo {
                seq: d.seq,
                stamp_ns: d.stamp_ns,
                recv_ns: at,
            },
            Tx::Key(&keys.robot),
        );
    }

    /// An untagged refusal of a handshake the authentication rejected (the sender learns
    /// why), at most one per [`AUTH_REPLY_SPACING_NS`].
    fn auth_refusal(
        &mut self,
        reason: RefuseReason,
        d: &Decoded,
        theirs: &Hello,
        from: SocketAddr,
        at: u64,
        sock: &UdpSocket,
    ) {
        if self.last_auth_reply_ns != 0
            && at.saturating_sub(self.last_auth_reply_ns) < AUTH_REPLY_SPACING_NS
        {
            return;
        }
        self.last_auth_reply_ns = at;
        self.refuse(d, theirs, from, at, sock, reason, RefuseKey::Plain);
    }

    /// Refuses a handshake for `reason`, echoing it, tagged as `key` says.
    #[allow(clippy::too_many_arguments)]
    fn refuse(
        &mut self,
        d: &Decoded,
        theirs: &Hello,
        from: SocketAddr,
        at: u64,
        sock: &UdpSocket,
        reason: RefuseReason,
        key: RefuseKey<'_>,
    ) {
        let (nonce_r, tx) = match key {
            RefuseKey::Plain => ([0; NONCE_LEN], Tx::Plain),
            RefuseKey::Hello => ([0; NONCE_LEN], Tx::Hello),
            RefuseKey::Session(k) => (k.nonce_r, Tx::Key(&k.robot)),
        };
        let hello = Hello {
            origin_ns: 0,
            nonce_c: theirs.nonce_c,
            nonce_r,
            ..self.hello
        };
        self.send_reply(
            sock,
            from,
            hello,
            HandshakeStatus::Refused(reason),
            Echo {
                seq: d.seq,
                stamp_ns: d.stamp_ns,
                recv_ns: at,
            },
            tx,
        );
        self.report.refusals += 1;
        if self.report.refusals <= 3 || reason == RefuseReason::Busy {
            let why = describe_refusal(reason, &self.hello, theirs);
            self.event(
                EventKind::Refused,
                0.0,
                i64::from(reason.code()),
                format_args!("refused the handshake of {from}: {why}"),
            );
            self.report.last_refusal = Some(format!("refused {from}: {why}"));
        }
    }

    fn version_mismatch(&mut self, found: u8, from: SocketAddr, at: u64, sock: &UdpSocket) {
        // Every sender learns why (a refusal in our version), spaced out against a flood.
        if self.last_version_reply_ns != 0
            && at.saturating_sub(self.last_version_reply_ns) < VERSION_REPLY_SPACING_NS
        {
            return;
        }
        self.last_version_reply_ns = at;
        let hello = Hello {
            origin_ns: 0,
            ..self.hello
        };
        self.send_reply(
            sock,
            from,
            hello,
            HandshakeStatus::Refused(RefuseReason::ProtocolVersion),
            Echo::default(),
            Tx::Plain,
        );
        self.report.refusals += 1;
        if self.report.refusals <= 3 {
            let r = Reject::BadVersion { found };
            self.report.last_refusal = Some(format!("refused {from}: {r}"));
            self.event(
                EventKind::VersionRefused,
                0.0,
                i64::from(found),
                format_args!("refused {from}: {r}"),
            );
        }
    }

    /// A handshake that passed the authentication. Without a key: the rules of
    /// `docs/wire-protocol.md` (a restarted sequence space from the peer opens a new
    /// session). With one: `fresh` holds the keys of an answered challenge (a new session,
    /// unless the robot is in a live session with another peer: busy); `None` is a copy of
    /// the session's own answer (answered again, never reopening). `Err`: the datagram is
    /// rejected (a sequence number beyond the window).
    fn handshake(
        &mut self,
        d: &Decoded,
        theirs: Hello,
        from: SocketAddr,
        at: u64,
        sock: &UdpSocket,
        fresh: Option<SessionKeys>,
    ) -> Result<(), Reject> {
        if let Err(reason) = check_hello(&self.hello, &theirs) {
            let key = match &fresh {
                Some(k) => RefuseKey::Session(k),
                None if self.auth.is_some() => RefuseKey::Hello,
                None => RefuseKey::Plain,
            };
            self.refuse(d, &theirs, from, at, sock, reason, key);
            return Ok(());
        }
        let same_peer = self.peer == Some(from);
        let open = if self.auth.is_some() {
            match &fresh {
                None => {
                    if self.link != Link::Active || !same_peer || d.stamp_ns <= self.echo.stamp_ns {
                        // A delayed copy, or of a session that has ended.
                        return Ok(());
                    }
                    false
                }
                Some(k) => {
                    if self.link == Link::Active && !same_peer && self.mode != Mode::Safe {
                        self.refuse(
                            d,
                            &theirs,
                            from,
                            at,
                            sock,
                            RefuseReason::Busy,
                            RefuseKey::Session(k),
                        );
                        return Ok(());
                    }
                    true
                }
            }
        } else {
            match self.link {
                Link::Waiting => true,
                Link::Active if same_peer => {
                    if d.stamp_ns <= self.echo.stamp_ns {
                        // A delayed copy of an older handshake.
                        return Ok(());
                    }
                    if !in_window(self.echo.seq, d.seq) {
                        return Err(Reject::OutOfWindow);
                    }
                    // A new session restarts its sequence space; a higher seq is a
                    // retransmission (our reply was lost).
                    d.seq <= self.echo.seq
                }
                Link::Active if self.mode == Mode::Safe => true,
                Link::Active => {
                    self.refuse(
                        d,
                        &theirs,
                        from,
                        at,
                        sock,
                        RefuseReason::Busy,
                        RefuseKey::Plain,
                    );
                    return Ok(());
                }
                Link::Ended { .. } => !same_peer || d.stamp_ns > self.echo.stamp_ns,
            }
        };
        self.echo = Echo {
            seq: d.seq,
            stamp_ns: d.stamp_ns,
            recv_ns: at,
        };
        if let (Some(auth), Some(k)) = (self.auth.as_mut(), fresh) {
            auth.used[auth.used_next] = k.nonce_c;
            auth.used_next = (auth.used_next + 1) % USED_NONCES;
            auth.previous = auth.session.replace(k);
        }
        if open {
            self.open_session(from, at);
        }
        let (nonce_c, nonce_r) = self
            .auth
            .as_ref()
            .and_then(|a| a.session.as_ref())
            .map_or(([0; NONCE_LEN], [0; NONCE_LEN]), |k| (k.nonce_c, k.nonce_r));
        let hello = Hello {
            origin_ns: self.origin_ns,
            nonce_c,
            nonce_r,
            ..self.hello
        };
        self.send(
            sock,
            from,
            Body::HandshakeReply {
                hello,
                status: HandshakeStatus::Accepted,
            },
            now_ns(),
        );
        Ok(())
    }

    fn open_session(&mut self, from: SocketAddr, at: u64) {
        let first = self.link == Link::Waiting;
        if first {
            self.origin_ns = match self.fixed_origin {
                Some(o) if o > at + self.lead_ns / 2 => o,
                Some(_) => {
                    self.report.events.note(format_args!(
                        "the handshake came late for the given start: t = 0 is {} s from now instead",
                        self.lead_ns as f64 * 1e-9
                    ));
                    at + self.lead_ns
                }
                None => at + self.lead_ns,
            };
            self.report.origin_ns = self.origin_ns;
        }
        if !first {
            self.seq_base = self.report.commands_received.newest_arrived();
        }
        self.peer = Some(from);
        self.link = Link::Active;
        self.pending.clear();
        self.cmd_in_session = false;
        self.stop_requested = None;
        self.report.sessions += 1;
        let start = at.max(self.origin_ns);
        self.first_ref_ns = start + (self.taubar_u * 1e9) as u64;
        self.session_start_t = secs_between(start, self.origin_ns);
        if self.mode == Mode::Safe {
            self.rearmed = true;
        }
        let (sessions, origin) = (self.report.sessions, self.origin_ns);
        self.event(
            EventKind::Connected,
            sessions as f64,
            0,
            format_args!(
                "controller {from} connected (session {sessions}); t = 0 at CLOCK_MONOTONIC {origin} ns"
            ),
        );
    }

    /// Called once after the first accepted handshake: the first tick.
    fn begin(&mut self) {
        let now = now_ns();
        let dt_ns = self.dt * 1e9;
        let mut k = -(((self.origin_ns as f64 - now as f64) / dt_ns).floor() as i64);
        k = k.min(0);
        while k < 0 && self.deadline(k) < now {
            k += 1;
        }
        self.k = k;
        self.k_first = k;
        self.started = true;
        self.report.lead_ticks = (-k).max(0) as u64;
    }

    fn command(&mut self, d: &Decoded, state_stamp: u64, from: SocketAddr, at: u64) {
        if self.peer != Some(from) {
            self.report.inbound.foreign += 1;
            return;
        }
        if self.link != Link::Active {
            self.report.inbound.unexpected += 1;
            return;
        }
        if !in_window(self.echo.seq, d.seq) {
            self.auth_reject(Reject::OutOfWindow, from);
            return;
        }
        // A later session's sequence numbers are recorded after the earlier ones'.
        let first = self.report.commands_received.record_arrival(
            d.seq + self.seq_base,
            d.stamp_ns,
            state_stamp,
            at,
        ) == Arrival::First;
        if first {
            // The round trip first: the tau_u below uses the estimate (estimated clock).
            if let Some(rt) = RoundTrip::from_echo(&d.echo, d.stamp_ns, at) {
                self.report.offset.add(rt);
            }
            // The link's delays, of every packet that arrived (late ones too).
            let sent_robot = d.stamp_ns as i128 + self.controller_to_robot_ns() as i128;
            self.report
                .tau_u_packets
                .add((at as i128 - sent_robot) as i64);
            self.report
                .loop_delay
                .add((at as i128 - state_stamp as i128) as i64);
        }
        if d.seq == self.echo.seq {
            self.report.inbound.rejects.add(Reject::Duplicate);
            return;
        }
        if d.seq < self.echo.seq {
            self.report.inbound.rejects.add(Reject::Stale);
            return;
        }
        self.report.inbound.accepted += 1;
        self.report.sequence_gaps += d.seq - self.echo.seq - 1;
        self.echo = Echo {
            seq: d.seq,
            stamp_ns: d.stamp_ns,
            recv_ns: at,
        };
        for (m, u) in self.report.max_abs_command.iter_mut().zip(&self.scratch.u) {
            *m = m.max(u.abs());
        }
        if !self
            .pending
            .push(at, d.seq, d.stamp_ns, state_stamp, &self.scratch.u)
        {
            self.report.pending_overflow += 1;
        }
    }

    /// The robot's clock minus the controller's \[ns\] (0 on one clock).
    fn controller_to_robot_ns(&self) -> i64 {
        match self.clock {
            ClockMode::Shared => 0,
            ClockMode::Estimated => self.report.offset.offset_ns().map_or(0, |o| -o),
        }
    }

    fn interrupt(&mut self, sock: &UdpSocket) {
        self.report.end = RobotEnd::Interrupted;
        self.event(
            EventKind::Interrupted,
            0.0,
            0,
            format_args!("interrupted: stopping"),
        );
        self.send_stop(sock, StopReason::Operator);
    }

    fn enter_safe(&mut self, t: f64, age: f64, reason: Option<StopReason>) {
        if self.mode == Mode::Holding {
            self.report.watchdog.hold_time_s += t - self.mode_since_t;
        }
        self.mode = Mode::Safe;
        self.mode_since_t = t;
        self.rearmed = false;
        let w = &mut self.report.watchdog;
        w.safe_entries += 1;
        if w.safe_at.len() < 64 {
            w.safe_at.push(t);
        }
        if w.first_safe_age_s.is_none() {
            w.first_safe_age_s = Some(age);
        }
        let code = reason.map_or(0, |r| i64::from(r.code()));
        let timeout_ms = self.timeout_ns as f64 * 1e-6;
        match reason {
            None if !age.is_finite() => self.event(
                EventKind::SafeState,
                age,
                code,
                format_args!(
                    "SAFE STATE latched: no command has arrived in this session (timeout {timeout_ms:.1} ms); zero torque and joint damping until the controller hand-shakes again"
                ),
            ),
            None => self.event(
                EventKind::SafeState,
                age,
                code,
                format_args!(
                    "SAFE STATE latched: no fresh command for {:.1} ms (timeout {:.1} ms); zero torque and joint damping until the controller hand-shakes again",
                    age * 1e3,
                    timeout_ms
                ),
            ),
            Some(r) => self.event(
                EventKind::SafeState,
                age,
                code,
                format_args!(
                    "SAFE STATE latched: the controller stopped ({}); zero torque and joint damping until it hand-shakes again",
                    stop_name(r)
                ),
            ),
        }
    }

    /// Steps 1-2 of the tick: due commands, stops, the watchdog.
    fn commands_and_watchdog(&mut self, t: f64, deadline: u64) {
        // 1. Commands due by the deadline: the newest wins.
        let mut applied = 0u64;
        while self.pending.front_arrival().is_some_and(|a| a <= deadline) {
            if self.mode == Mode::Safe && !self.rearmed {
                self.pending.drop_front();
                self.report.watchdog.ignored_in_safe_state += 1;
                continue;
            }
            applied += 1;
            self.pending.pop_into(&mut self.cmd);
            self.cmd_in_session = true;
        }
        if applied > 1 {
            self.report.superseded += applied - 1;
        }
        if applied > 0 && self.mode == Mode::Safe && self.rearmed {
            self.report.watchdog.safe_time_s += t - self.mode_since_t;
            self.report.watchdog.safe_clears += 1;
            self.mode = Mode::Normal;
            self.mode_since_t = t;
            self.rearmed = false;
            self.event(
                EventKind::SafeCleared,
                0.0,
                0,
                format_args!("safe state released by the new session's first command"),
            );
        }
        if let Some(reason) = self.stop_requested.take() {
            self.link = Link::Ended {
                normal: reason == StopReason::Finished,
            };
            self.event(
                EventKind::StopReceived,
                0.0,
                i64::from(reason.code()),
                format_args!("the controller ended its session ({})", stop_name(reason)),
            );
            if reason != StopReason::Finished && self.mode != Mode::Safe {
                self.enter_safe(t, 0.0, Some(reason));
            }
        }
        // 2. The watchdog (in a live session, from t = 0).
        if self.k < 0 || self.link != Link::Active || self.mode == Mode::Safe {
            return;
        }
        let reference = if self.cmd_in_session {
            self.cmd.arrival
        } else {
            self.first_ref_ns
        };
        let age_ns = deadline.saturating_sub(reference);
        let age = age_ns as f64 * 1e-9;
        if age_ns > self.timeout_ns {
            let age_cmd = if self.cmd_in_session { age } else { f64::NAN };
            self.enter_safe(t, age_cmd, None);
        } else if self.cmd_in_session && age_ns > self.hold_ns {
            if self.mode == Mode::Normal {
                self.mode = Mode::Holding;
                self.mode_since_t = t;
                self.report.watchdog.hold_entries += 1;
                self.event(
                    EventKind::HoldBegin,
                    age,
                    0,
                    format_args!(
                        "holding the last command: no fresh command for {:.2} ms",
                        age * 1e3
                    ),
                );
            }
        } else if self.mode == Mode::Holding {
            let held = t - self.mode_since_t;
            self.report.watchdog.hold_time_s += held;
            self.report.watchdog.hold_exits += 1;
            self.mode = Mode::Normal;
            self.mode_since_t = t;
            self.event(
                EventKind::HoldEnd,
                held,
                0,
                format_args!("fresh command after holding for {:.2} ms", held * 1e3),
            );
        }
    }

    /// One tick (see the module docs).
    fn tick(&mut self, sock: &UdpSocket) -> Step {
        let n = self.n;
        let k = self.k;
        let t = self.t(k);
        let deadline = self.deadline(k);
        self.commands_and_watchdog(t, deadline);
        let publish = k.rem_euclid(self.state_every as i64) == 0;
        if k < 0 {
            // The pre-history: the initial state, held (the plant is not stepped before
            // t = 0, and no torque applied yet), published.
            if publish {
                self.robot.sense();
                self.publish(sock, deadline);
            }
            self.k += 1;
            return Step::Continue;
        }
        // 3. The observer, the applied torque and the disturbance (the robot side).
        self.robot.sense();
        let drive = if self.mode == Mode::Safe {
            Drive::Safe {
                damping: self.damping,
            }
        } else if self.cmd.have {
            Drive::Command(&self.cmd.u)
        } else {
            Drive::Command(&self.zero_u)
        };
        let status = self.robot.actuate(k as u64, t, drive);
        if !status.is_ok() {
            return self.diverge(sock, t, format_args!("{}", status.describe()));
        }
        self.reference
            .derivatives(t, &mut self.q_ref, &mut self.qd_ref, &mut self.qdd_ref);
        for i in 0..n {
            self.bound[i] = self.funnels[i].value(t);
        }
        let last = k as u64 == self.steps;
        self.observe(k as u64, t, last);
        if publish {
            self.publish(sock, deadline);
        }
        self.report.ticks += 1;
        self.report.t_last = t;
        if last {
            self.event(EventKind::Finished, 0.0, 0, format_args!("reached t_end"));
            self.send_stop(sock, StopReason::Finished);
            self.close_modes(t);
            return Step::Done;
        }
        // 5. The plant.
        if !self.robot.integrate(self.dt).is_ok() {
            return self.diverge(
                sock,
                t,
                format_args!("the plant's state became non-finite after t = {t}"),
            );
        }
        self.k += 1;
        Step::Continue
    }

    fn close_modes(&mut self, t: f64) {
        match self.mode {
            Mode::Holding => self.report.watchdog.hold_time_s += t - self.mode_since_t,
            Mode::Safe => self.report.watchdog.safe_time_s += t - self.mode_since_t,
            Mode::Normal => {}
        }
        self.mode_since_t = t;
    }

    fn diverge(&mut self, sock: &UdpSocket, t: f64, why: std::fmt::Arguments<'_>) -> Step {
        let message = format!("at t = {t}: {why}");
        self.event(EventKind::Diverged, 0.0, 0, format_args!("{message}"));
        self.report.end = RobotEnd::Diverged;
        self.report.message = Some(message);
        self.send_stop(sock, StopReason::InternalError);
        self.close_modes(t);
        Step::Done
    }

    /// The probes of a tick from `t = 0`: metrics (under control), the record, the input
    /// delay against `taubar_u`.
    fn observe(&mut self, k: u64, t: f64, last: bool) {
        let controlled = self.mode != Mode::Safe;
        let (tau_s, tau_u) = if self.cmd.have {
            let c2r = self.controller_to_robot_ns() as i128;
            let sent = (self.cmd.stamp as i128 + c2r) as f64;
            (
                (sent - self.cmd.state_stamp as f64) * 1e-9,
                (self.cmd.arrival as f64 - sent) * 1e-9,
            )
        } else {
            (f64::NAN, f64::NAN)
        };
        let u_in_force: &[f64] = if self.cmd.have {
            &self.cmd.u
        } else {
            &self.zero_u
        };
        if controlled {
            // The input delay: the age of the command in force, t - s (s its send stamp on
            // this clock); before a session's first command s = the session's start.
            let s = if self.cmd.have && self.cmd_in_session {
                let c2r = self.controller_to_robot_ns() as i128;
                secs_between((self.cmd.stamp as i128 + c2r).max(0) as u64, self.origin_ns)
            } else {
                self.session_start_t
            };
            let age = (t - s).max(0.0);
            if self.link == Link::Active {
                self.report.tau_u_effective.add_secs(age);
                self.report.input_delay.add(k, age);
            }
            let view = TickView {
                k,
                t,
                last,
                tau_s,
                tau_u,
                q: self.robot.q(),
                qd: self.robot.qd(),
                q_ref: &self.q_ref,
                qd_ref: &self.qd_ref,
                bound: &self.bound,
                u: u_in_force,
                u_applied: u_in_force,
                f: self.robot.applied(),
                d: self.robot.disturbance(),
                d_hat: self.robot.estimate(),
                diagnostics: &self.zero_diag,
                observer_active: self.robot.observer().is_observer(),
                dt: self.dt,
                saturated: self.robot.saturated(),
                violated: false,
            };
            self.report.metrics.observe(&view);
            self.report.controlled_ticks += 1;
            self.report.controlled_until = t;
        }
        if k.is_multiple_of(self.record_every) || last {
            let rows = &mut self.report.rows;
            if rows.len() + self.report.width <= rows.capacity() {
                rows.push(t);
                for g in [
                    self.robot.q(),
                    self.robot.qd(),
                    &self.q_ref,
                    &self.qd_ref,
                    &self.bound,
                    self.robot.applied(),
                    self.robot.disturbance(),
                    self.robot.estimate(),
                    u_in_force,
                ] {
                    rows.extend_from_slice(g);
                }
                rows.push(tau_s);
                rows.push(tau_u);
                rows.push(match self.mode {
                    Mode::Normal => 0.0,
                    Mode::Holding => 1.0,
                    Mode::Safe => 2.0,
                });
            }
        }
    }

    /// Step 4: the state, measured at `deadline`.
    fn publish(&mut self, sock: &UdpSocket, deadline: u64) {
        // Only to a live session (after the peer's stop nobody reads them).
        let Some(peer) = self.peer.filter(|_| self.link == Link::Active) else {
            return;
        };
        self.robot.measure(&mut self.y_q, &mut self.y_qd);
        let mut flags = 0;
        // A new session re-arms a latched safe state: its first command releases it, so its
        // controller is not told to stop (the flag means "commands are ignored").
        if self.mode == Mode::Safe && !self.rearmed {
            flags |= StateFlags::SAFE_STATE;
        }
        if self.mode == Mode::Holding {
            flags |= StateFlags::HOLDING;
        }
        let sent = now_ns();
        self.seq_out += 1;
        let msg = Message {
            seq: self.seq_out,
            stamp_ns: sent,
            echo: self.echo,
            body: Body::State {
                measured_ns: deadline,
                q: &self.y_q,
                qd: &self.y_qd,
                tau: self.robot.applied(),
                flags: StateFlags(flags),
            },
        };
        let key = self
            .auth
            .as_ref()
            .and_then(|a| a.session.as_ref())
            .map(|k| &k.robot);
        match encode_tagged(&msg, key, &mut self.out) {
            Ok(len) => {
                self.report.datagrams_sent += 1;
                self.report
                    .states_sent
                    .record_sent(self.seq_out, sent, deadline);
                if sock.send_to(&self.out[..len], peer).is_err() {
                    self.report.send_errors += 1;
                }
            }
            Err(_) => self.report.send_errors += 1,
        }
    }
}

/// A stop reason's name.
pub fn stop_name(r: StopReason) -> &'static str {
    match r {
        StopReason::Finished => "finished",
        StopReason::Operator => "operator",
        StopReason::Watchdog => "watchdog",
        StopReason::SafeState => "safe state",
        StopReason::ProtocolError => "protocol error",
        StopReason::InternalError => "internal error",
        StopReason::FunnelLeft => "funnel left",
        StopReason::Other(_) => "other",
    }
}

impl RobotReport {
    /// The input delay as applied, folded as the simulator folds it (`metrics.json`'s
    /// `input_delay`; no packetised directions: the real link's are in its `link` section).
    pub fn delay_report(&self) -> ppc_sim::DelayReport {
        let grid = TimeGrid::new(self.dt);
        self.input_delay.report(self.dt, |k| grid.time(k as i64))
    }

    /// Time under control with `tau_u(t) > taubar_u` \[s\] (`dt` per tick).
    pub fn time_above_taubar_u(&self) -> f64 {
        self.delay_report().ticks_above as f64 * self.dt
    }

    /// The summaries of the timing and delay histograms.
    pub fn summaries(&self) -> [(&'static str, Summary); 5] {
        [
            ("lateness", self.lateness.summary()),
            ("tick_cost", self.tick_cost.summary()),
            ("tau_u_packets", self.tau_u_packets.summary()),
            ("loop_delay", self.loop_delay.summary()),
            ("tau_u_effective", self.tau_u_effective.summary()),
        ]
    }

    /// The protocol version spoken.
    pub fn version(&self) -> u8 {
        VERSION
    }
}
