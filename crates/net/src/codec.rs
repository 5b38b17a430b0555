//! The byte layout of the link's datagrams: [`encode`] and [`decode`].
//!
//! Every datagram is a 56-byte header, a payload that depends on the message type and the
//! joint count, with a key a 16-byte tag (HMAC-SHA256 of the header and payload under the
//! session's key, [`crate::auth`]; header flag bit 31 says it is there), and a CRC32 (IEEE) of
//! everything before it; all integers and floats are little-endian. `docs/wire-protocol.md` has the byte tables; the constants here are the
//! offsets. [`decode`] never allocates and never panics: any input gives a message or a
//! [`Reject`] reason.

use serde::Serialize;

use crate::auth::{MacKey, NONCE_LEN, Nonce, TAG_LEN};

/// The first four bytes of every datagram: `PPCW`.
pub const MAGIC: [u8; 4] = *b"PPCW";
/// The wire protocol version written in every header and required of every datagram.
pub const VERSION: u8 = 3;
/// Header length \[bytes\].
pub const HEADER_LEN: usize = 56;
/// Trailing CRC32 length \[bytes\].
pub const CRC_LEN: usize = 4;
/// The shortest valid datagram (a header and the CRC).
pub const MIN_LEN: usize = HEADER_LEN + CRC_LEN;
/// The largest joint count.
pub const MAX_JOINTS: usize = 64;
/// The largest datagram: a tagged state of [`MAX_JOINTS`] joints (1364 bytes, under a
/// 1400-byte budget for one Ethernet frame).
pub const MAX_DATAGRAM: usize = HEADER_LEN + state_payload_len(MAX_JOINTS) + TAG_LEN + CRC_LEN;
/// Payload length of a handshake or a handshake reply \[bytes\].
pub const HELLO_PAYLOAD_LEN: usize = 72;
/// Header flag (all types): a [`TAG_LEN`]-byte tag follows the payload.
pub const FLAG_TAGGED: u32 = 1 << 31;
/// The status byte of a robot's challenge (a handshake reply that is not an answer yet: the
/// controller proves its key by answering it).
pub const STATUS_CHALLENGE: u8 = 128;
/// Payload length of a stop \[bytes\].
pub const STOP_PAYLOAD_LEN: usize = 8;

/// Header field offsets \[bytes\].
pub mod offset {
    /// `[u8; 4]` magic.
    pub const MAGIC: usize = 0;
    /// `u8` protocol version.
    pub const VERSION: usize = 4;
    /// `u8` message type.
    pub const TYPE: usize = 5;
    /// `u16` joint count.
    pub const JOINTS: usize = 6;
    /// `u32` flags (per message type).
    pub const FLAGS: usize = 8;
    /// `u32` payload length \[bytes\].
    pub const PAYLOAD_LEN: usize = 12;
    /// `u64` sequence number of this datagram (1, 2, ... per sender).
    pub const SEQ: usize = 16;
    /// `u64` sender's monotonic clock at sending \[ns\].
    pub const STAMP: usize = 24;
    /// `u64` sequence number of the newest datagram received from the other side (0: none).
    pub const ECHO_SEQ: usize = 32;
    /// `u64` that datagram's stamp (the other side's clock) \[ns\].
    pub const ECHO_STAMP: usize = 40;
    /// `u64` when it was received (this side's clock) \[ns\].
    pub const ECHO_RECV: usize = 48;
    /// Start of the payload.
    pub const PAYLOAD: usize = 56;
}

/// Payload length of a state of `n` joints: the measurement instant, `q` and `qd` as f64,
/// `tau` as f32.
pub const fn state_payload_len(n: usize) -> usize {
    8 + 20 * n
}

/// Payload length of a command of `n` joints: the state's sequence and stamp, `u` as f64.
pub const fn command_payload_len(n: usize) -> usize {
    16 + 8 * n
}

/// Message types (header byte 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MessageType {
    /// 1: a handshake (either side opens with it).
    Handshake = 1,
    /// 2: the answer to a handshake: accepted, or refused with a reason.
    HandshakeReply = 2,
    /// 3: robot to controller: `q`, `qd`, the torque applied, robot flags.
    State = 3,
    /// 4: controller to robot: `u` and the state it was computed from.
    Command = 4,
    /// 5: either side ends the session, with a reason.
    Stop = 5,
}

impl MessageType {
    fn from_byte(b: u8) -> Option<MessageType> {
        Some(match b {
            1 => MessageType::Handshake,
            2 => MessageType::HandshakeReply,
            3 => MessageType::State,
            4 => MessageType::Command,
            5 => MessageType::Stop,
            _ => return None,
        })
    }
}

/// Which end of the link a handshake comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// 1: the robot (plant, observer, watchdog).
    Robot = 1,
    /// 2: the controller.
    Controller = 2,
}

impl Role {
    /// The other end.
    pub fn peer(self) -> Role {
        match self {
            Role::Robot => Role::Controller,
            Role::Controller => Role::Robot,
        }
    }

    /// `robot` or `controller`.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Robot => "robot",
            Role::Controller => "controller",
        }
    }
}

/// Why a handshake was refused (reply status byte; 0 is "accepted").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RefuseReason {
    /// 1: the protocol versions differ.
    ProtocolVersion,
    /// 2: the joint counts differ.
    JointCount,
    /// 3: the state periods differ.
    StatePeriod,
    /// 4: the control periods differ.
    ControlPeriod,
    /// 5: the resolved scenarios differ (their hashes).
    ScenarioHash,
    /// 6: both ends have the same role.
    Role,
    /// 7: the replier is in a session with another peer.
    Busy,
    /// 8: the robot requires authenticated datagrams and the handshake had no tag.
    KeyRequired,
    /// 9: the handshake's tag does not verify under the robot's key: the keys differ.
    KeyMismatch,
    /// 10: the handshake had a tag, but the robot has no key.
    NoKey,
    /// Any other code (from a newer peer).
    Other(u8),
}

impl RefuseReason {
    /// The status byte.
    pub fn code(self) -> u8 {
        match self {
            RefuseReason::ProtocolVersion => 1,
            RefuseReason::JointCount => 2,
            RefuseReason::StatePeriod => 3,
            RefuseReason::ControlPeriod => 4,
            RefuseReason::ScenarioHash => 5,
            RefuseReason::Role => 6,
            RefuseReason::Busy => 7,
            RefuseReason::KeyRequired => 8,
            RefuseReason::KeyMismatch => 9,
            RefuseReason::NoKey => 10,
            RefuseReason::Other(c) => c,
        }
    }

    /// The reason of a non-zero status byte.
    pub fn from_code(c: u8) -> RefuseReason {
        match c {
            1 => RefuseReason::ProtocolVersion,
            2 => RefuseReason::JointCount,
            3 => RefuseReason::StatePeriod,
            4 => RefuseReason::ControlPeriod,
            5 => RefuseReason::ScenarioHash,
            6 => RefuseReason::Role,
            7 => RefuseReason::Busy,
            8 => RefuseReason::KeyRequired,
            9 => RefuseReason::KeyMismatch,
            10 => RefuseReason::NoKey,
            c => RefuseReason::Other(c),
        }
    }
}

/// Why a session ends (stop payload byte 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StopReason {
    /// 1: the run is over.
    Finished,
    /// 2: an operator asked (Ctrl-C).
    Operator,
    /// 3: the watchdog fired (commands stopped arriving).
    Watchdog,
    /// 4: the robot latched its safe state.
    SafeState,
    /// 5: the peer broke the protocol.
    ProtocolError,
    /// 6: an internal error.
    InternalError,
    /// 7: the controller's normalised error reached its funnel (the controller stopped).
    FunnelLeft,
    /// Any other code.
    Other(u8),
}

impl StopReason {
    /// The reason byte.
    pub fn code(self) -> u8 {
        match self {
            StopReason::Finished => 1,
            StopReason::Operator => 2,
            StopReason::Watchdog => 3,
            StopReason::SafeState => 4,
            StopReason::ProtocolError => 5,
            StopReason::InternalError => 6,
            StopReason::FunnelLeft => 7,
            StopReason::Other(c) => c,
        }
    }

    /// The reason of a byte.
    pub fn from_code(c: u8) -> StopReason {
        match c {
            1 => StopReason::Finished,
            2 => StopReason::Operator,
            3 => StopReason::Watchdog,
            4 => StopReason::SafeState,
            5 => StopReason::ProtocolError,
            6 => StopReason::InternalError,
            7 => StopReason::FunnelLeft,
            c => StopReason::Other(c),
        }
    }
}

/// The robot's flags in a state's header (other bits are reserved: sent as 0, ignored).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct StateFlags(pub u32);

impl StateFlags {
    /// Bit 0: the robot has latched its safe state and ignores commands until restarted.
    pub const SAFE_STATE: u32 = 1;
    /// Bit 1: no fresh command within the watchdog's period: the last one is being held.
    pub const HOLDING: u32 = 2;

    /// Whether the safe state is latched.
    pub fn safe_state(self) -> bool {
        self.0 & Self::SAFE_STATE != 0
    }

    /// Whether the last command is being held.
    pub fn holding(self) -> bool {
        self.0 & Self::HOLDING != 0
    }
}

/// What one side announces in a handshake (and a replier about itself in its reply). The
/// protocol version is the header's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Hello {
    /// The sender's role.
    pub role: Role,
    /// Its joint count (header bytes 6-7).
    pub joints: u16,
    /// The period of state messages \[ns\].
    pub state_period_ns: u64,
    /// The period of the control loop \[ns\].
    pub control_period_ns: u64,
    /// A 64-bit hash of the resolved scenario ([`crate::scenario_hash`]).
    pub scenario_hash: u64,
    /// The time base: the sender's clock at task time `t = 0` \[ns\]. A robot's accepting
    /// reply carries it (the controller's `t` is `(clock + offset - origin_ns) 1e-9`); 0 in a
    /// controller's handshake and in a refusal.
    pub origin_ns: u64,
    /// The controller's nonce (all zero without a key).
    pub nonce_c: Nonce,
    /// The robot's nonce: zero in the controller's first handshake, the challenge's in its
    /// answer and in the robot's challenge and acceptance (all zero without a key).
    pub nonce_r: Nonce,
}

/// A handshake's outcome, in the reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum HandshakeStatus {
    /// Status 0: the session is open.
    Accepted,
    /// Status 1-127: refused.
    Refused(RefuseReason),
    /// Status 128: the robot's challenge (its nonce in `nonce_r`): answer it to open the
    /// session.
    Challenge,
}

impl HandshakeStatus {
    /// The status byte.
    pub fn code(self) -> u8 {
        match self {
            HandshakeStatus::Accepted => 0,
            HandshakeStatus::Refused(r) => r.code(),
            HandshakeStatus::Challenge => STATUS_CHALLENGE,
        }
    }

    /// The status of a byte.
    pub fn from_code(c: u8) -> HandshakeStatus {
        match c {
            0 => HandshakeStatus::Accepted,
            STATUS_CHALLENGE => HandshakeStatus::Challenge,
            c => HandshakeStatus::Refused(RefuseReason::from_code(c)),
        }
    }
}

/// The echo of the newest datagram received from the other side, for the round trip and the
/// clock offset ([`crate::RoundTrip`]). All zero: nothing received yet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Echo {
    /// Its sequence number (0: none).
    pub seq: u64,
    /// Its stamp, on the other side's clock \[ns\].
    pub stamp_ns: u64,
    /// When it arrived, on this side's clock \[ns\].
    pub recv_ns: u64,
}

/// A message's content, for [`encode`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Body<'a> {
    /// A handshake.
    Handshake(Hello),
    /// A reply: the replier's own hello and the outcome.
    HandshakeReply {
        /// The replier about itself.
        hello: Hello,
        /// Accepted or refused.
        status: HandshakeStatus,
    },
    /// The robot's state (`q`, `qd`, `tau` of one length `n`, 1 to 64).
    State {
        /// When `q`, `qd` were measured, on the robot's clock \[ns\] (at or before the
        /// header's send stamp): the stamp the controller's law uses.
        measured_ns: u64,
        /// Joint positions \[rad\].
        q: &'a [f64],
        /// Joint velocities \[rad/s\].
        qd: &'a [f64],
        /// The torque applied \[N m\]: sent as f32 (relative rounding below 6e-8).
        tau: &'a [f64],
        /// Robot flags.
        flags: StateFlags,
    },
    /// The controller's command.
    Command {
        /// The sequence number of the state it was computed from.
        state_seq: u64,
        /// That state's stamp (the robot's clock) \[ns\].
        state_stamp_ns: u64,
        /// The command \[N m\], `n` values.
        u: &'a [f64],
    },
    /// The end of the session.
    Stop(StopReason),
}

/// A datagram to encode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Message<'a> {
    /// This datagram's sequence number (1, 2, ... in one space per sender, all types).
    pub seq: u64,
    /// The sender's monotonic clock now \[ns\].
    pub stamp_ns: u64,
    /// The newest datagram received from the other side.
    pub echo: Echo,
    /// The content.
    pub body: Body<'a>,
}

/// Why a message could not be encoded (nothing usable is written).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum EncodeError {
    /// The buffer is shorter than the datagram.
    #[error("buffer of {have} bytes is too small for a {needed}-byte datagram")]
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
        /// Bytes given.
        have: usize,
    },
    /// No joints, or more than [`MAX_JOINTS`].
    #[error("{joints} joints: the protocol carries 1 to {MAX_JOINTS}")]
    JointCount {
        /// The count given.
        joints: usize,
    },
    /// `q`, `qd` and `tau` have different lengths.
    #[error("state arrays of different lengths (q {q}, qd {qd}, tau {tau})")]
    LengthMismatch {
        /// `q.len()`.
        q: usize,
        /// `qd.len()`.
        qd: usize,
        /// `tau.len()`.
        tau: usize,
    },
    /// A value is NaN or infinite (or `tau` does not fit an f32): refused before sending.
    #[error("{field}[{index}] is not finite: non-finite values are never sent")]
    NonFinite {
        /// `q`, `qd`, `tau` or `u`.
        field: &'static str,
        /// The joint.
        index: usize,
    },
}

/// Why a datagram was rejected. Each reason has a counter in [`crate::RejectCounts`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, thiserror::Error)]
pub enum Reject {
    /// Shorter than a header, longer than [`MAX_DATAGRAM`], or a length that does not match
    /// the type and joint count.
    #[error("wrong datagram size")]
    WrongSize,
    /// The first four bytes are not `PPCW`.
    #[error("bad magic (not a ppc datagram)")]
    BadMagic,
    /// Another protocol version.
    #[error(
        "wire protocol version {found}, this build speaks {VERSION}: use the same ppc version on both sides"
    )]
    BadVersion {
        /// The version found.
        found: u8,
    },
    /// The CRC32 does not match (corrupted in transit).
    #[error("bad CRC32 (corrupted datagram)")]
    BadCrc,
    /// An unknown message type.
    #[error("unknown message type {found}")]
    UnknownType {
        /// The type byte found.
        found: u8,
    },
    /// A state or command for another joint count (or a count above 64).
    #[error("joint count {found}, expected {expected}")]
    WrongJointCount {
        /// The count found.
        found: u16,
        /// The count expected.
        expected: u16,
    },
    /// A field outside its range (an unknown role).
    #[error("a field outside its range")]
    BadField,
    /// A NaN or infinite value in `q`, `qd`, `tau` or `u`.
    #[error("non-finite value")]
    NonFinite,
    /// The same sequence number as the newest accepted (a duplicate).
    #[error("duplicate of the newest datagram")]
    Duplicate,
    /// An older sequence number than the newest accepted (late or reordered: the newest wins).
    #[error("older than the newest datagram")]
    Stale,
    /// A sequence number more than [`SEQ_WINDOW`] above the newest accepted: it would move the
    /// newest-wins edge out of the real peer's reach.
    #[error("a sequence number beyond the window above the newest datagram")]
    OutOfWindow,
    /// No tag, at an end that requires one (it has a key).
    #[error("no tag: this end requires authenticated datagrams")]
    Unauthenticated,
    /// The tag does not verify under the key it must have.
    #[error("the tag does not verify (forged, or another key)")]
    BadMac,
    /// A datagram of an earlier session or handshake (its nonces or key are not this one's).
    #[error("a replay of an earlier session or handshake")]
    Replay,
    /// A tag at an end without a key.
    #[error("a tag, but this end has no key")]
    UnexpectedMac,
}

/// The newest-wins window: a datagram is accepted only with `newest < seq <= newest +
/// SEQ_WINDOW` (once a first one was accepted). 65536 datagrams in a row lost is 6.5 s at
/// 10 kHz, beyond every watchdog: a real peer never jumps that far.
pub const SEQ_WINDOW: u64 = 1 << 16;

/// What [`decode`] read: the header and the payload's fixed fields. The arrays (`q`, `qd`,
/// `tau` of a state, `u` of a command) are in the [`Arrays`] passed to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decoded {
    /// The message type.
    pub kind: MessageType,
    /// Header joint count.
    pub joints: u16,
    /// Header flags.
    pub flags: u32,
    /// Sequence number.
    pub seq: u64,
    /// Sender's stamp \[ns\].
    pub stamp_ns: u64,
    /// The echo.
    pub echo: Echo,
    /// Whether the datagram carries a tag (header flag bit 31; verify it with
    /// [`verify_tag`]).
    pub tagged: bool,
    /// The payload's fixed fields.
    pub payload: Payload,
}

/// The fixed fields of a decoded payload.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Payload {
    /// A handshake.
    Handshake(Hello),
    /// A reply.
    HandshakeReply {
        /// The replier about itself.
        hello: Hello,
        /// The outcome.
        status: HandshakeStatus,
    },
    /// A state (arrays in `Arrays::q`, `qd`, `tau`).
    State {
        /// The robot's flags.
        flags: StateFlags,
        /// When `q`, `qd` were measured (the robot's clock) \[ns\].
        measured_ns: u64,
    },
    /// A command (array in `Arrays::u`).
    Command {
        /// The state it was computed from.
        state_seq: u64,
        /// That state's stamp \[ns\].
        state_stamp_ns: u64,
    },
    /// A stop.
    Stop(StopReason),
}

/// The arrays a decoder writes, allocated once for the expected joint count.
#[derive(Debug, Clone, PartialEq)]
pub struct Arrays {
    /// `q` of the last state decoded into it.
    pub q: Vec<f64>,
    /// `qd` of the last state.
    pub qd: Vec<f64>,
    /// `tau` of the last state (from f32).
    pub tau: Vec<f64>,
    /// `u` of the last command.
    pub u: Vec<f64>,
}

impl Arrays {
    /// Zeroed arrays for `joints` joints: the joint count every state and command must have.
    pub fn new(joints: usize) -> Arrays {
        Arrays {
            q: vec![0.0; joints],
            qd: vec![0.0; joints],
            tau: vec![0.0; joints],
            u: vec![0.0; joints],
        }
    }

    /// The expected joint count.
    pub fn joints(&self) -> usize {
        self.q.len()
    }
}

/// The datagram length of a body, or why it cannot be encoded.
fn body_layout(body: &Body<'_>) -> Result<(MessageType, usize, usize), EncodeError> {
    let joints_ok = |n: usize| {
        if (1..=MAX_JOINTS).contains(&n) {
            Ok(n)
        } else {
            Err(EncodeError::JointCount { joints: n })
        }
    };
    Ok(match body {
        Body::Handshake(h) => (
            MessageType::Handshake,
            joints_ok(h.joints as usize)?,
            HELLO_PAYLOAD_LEN,
        ),
        Body::HandshakeReply { hello, .. } => (
            MessageType::HandshakeReply,
            joints_ok(hello.joints as usize)?,
            HELLO_PAYLOAD_LEN,
        ),
        Body::State { q, qd, tau, .. } => {
            if q.len() != qd.len() || q.len() != tau.len() {
                return Err(EncodeError::LengthMismatch {
                    q: q.len(),
                    qd: qd.len(),
                    tau: tau.len(),
                });
            }
            let n = joints_ok(q.len())?;
            (MessageType::State, n, state_payload_len(n))
        }
        Body::Command { u, .. } => {
            let n = joints_ok(u.len())?;
            (MessageType::Command, n, command_payload_len(n))
        }
        Body::Stop(_) => (MessageType::Stop, 0, STOP_PAYLOAD_LEN),
    })
}

fn check_finite(field: &'static str, x: &[f64]) -> Result<(), EncodeError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(EncodeError::NonFinite { field, index }),
        None => Ok(()),
    }
}

fn put(buf: &mut [u8], at: usize, bytes: &[u8]) {
    buf[at..at + bytes.len()].copy_from_slice(bytes);
}

fn put_hello(p: &mut [u8], h: &Hello, status: u8) {
    p[0] = h.role as u8;
    p[1] = status;
    p[2..8].fill(0);
    put(p, 8, &h.state_period_ns.to_le_bytes());
    put(p, 16, &h.control_period_ns.to_le_bytes());
    put(p, 24, &h.scenario_hash.to_le_bytes());
    put(p, 32, &h.origin_ns.to_le_bytes());
    put(p, 40, &h.nonce_c);
    put(p, 40 + NONCE_LEN, &h.nonce_r);
}

/// Writes `msg` into `buf`, without a tag, and returns the datagram's length. Allocates
/// nothing. Refuses (before writing anything) non-finite values, joint counts outside 1 to 64
/// and a buffer shorter than the datagram ([`MAX_DATAGRAM`] bytes always suffice).
pub fn encode(msg: &Message<'_>, buf: &mut [u8]) -> Result<usize, EncodeError> {
    encode_tagged(msg, None, buf)
}

/// As [`encode`], with a tag under `key` when given: header flag bit 31 set, then
/// `tag = HMAC-SHA256(key, header || payload)[0..16]` after the payload, then the CRC32 of
/// everything before it. Allocates nothing (the tag is computed on the stack).
pub fn encode_tagged(
    msg: &Message<'_>,
    key: Option<&MacKey>,
    buf: &mut [u8],
) -> Result<usize, EncodeError> {
    let (kind, joints, payload_len) = body_layout(&msg.body)?;
    let tag_len = if key.is_some() { TAG_LEN } else { 0 };
    let len = HEADER_LEN + payload_len + tag_len + CRC_LEN;
    if buf.len() < len {
        return Err(EncodeError::BufferTooSmall {
            needed: len,
            have: buf.len(),
        });
    }
    let mut flags = 0u32;
    match &msg.body {
        Body::State {
            q,
            qd,
            tau,
            flags: f,
            ..
        } => {
            check_finite("q", q)?;
            check_finite("qd", qd)?;
            if let Some(index) = tau.iter().position(|&t| !(t as f32).is_finite()) {
                return Err(EncodeError::NonFinite {
                    field: "tau",
                    index,
                });
            }
            flags = f.0;
        }
        Body::Command { u, .. } => check_finite("u", u)?,
        _ => {}
    }
    flags &= !FLAG_TAGGED;
    if key.is_some() {
        flags |= FLAG_TAGGED;
    }
    let buf = &mut buf[..len];
    put(buf, offset::MAGIC, &MAGIC);
    buf[offset::VERSION] = VERSION;
    buf[offset::TYPE] = kind as u8;
    put(buf, offset::JOINTS, &(joints as u16).to_le_bytes());
    put(buf, offset::FLAGS, &flags.to_le_bytes());
    put(
        buf,
        offset::PAYLOAD_LEN,
        &(payload_len as u32).to_le_bytes(),
    );
    put(buf, offset::SEQ, &msg.seq.to_le_bytes());
    put(buf, offset::STAMP, &msg.stamp_ns.to_le_bytes());
    put(buf, offset::ECHO_SEQ, &msg.echo.seq.to_le_bytes());
    put(buf, offset::ECHO_STAMP, &msg.echo.stamp_ns.to_le_bytes());
    put(buf, offset::ECHO_RECV, &msg.echo.recv_ns.to_le_bytes());
    let p = &mut buf[HEADER_LEN..HEADER_LEN + payload_len];
    match &msg.body {
        Body::Handshake(h) => put_hello(p, h, 0),
        Body::HandshakeReply { hello, status } => put_hello(p, hello, status.code()),
        Body::State {
            q,
            qd,
            tau,
            measured_ns,
            ..
        } => {
            let n = q.len();
            put(p, 0, &measured_ns.to_le_bytes());
            for i in 0..n {
                put(p, 8 + 8 * i, &q[i].to_le_bytes());
                put(p, 8 + 8 * (n + i), &qd[i].to_le_bytes());
                put(p, 8 + 16 * n + 4 * i, &(tau[i] as f32).to_le_bytes());
            }
        }
        Body::Command {
            state_seq,
            state_stamp_ns,
            u,
        } => {
            put(p, 0, &state_seq.to_le_bytes());
            put(p, 8, &state_stamp_ns.to_le_bytes());
            for (i, x) in u.iter().enumerate() {
                put(p, 16 + 8 * i, &x.to_le_bytes());
            }
        }
        Body::Stop(r) => {
            p.fill(0);
            p[0] = r.code();
        }
    }
    if let Some(k) = key {
        let end = HEADER_LEN + payload_len;
        let tag = k.tag(&buf[..end]);
        put(buf, end, &tag);
    }
    let crc = crc32fast::hash(&buf[..len - CRC_LEN]);
    put(buf, len - CRC_LEN, &crc.to_le_bytes());
    Ok(len)
}

/// Whether a tagged datagram's tag (the 16 bytes before the CRC) is
/// `HMAC-SHA256(key, header || payload)[0..16]`. False for a datagram too short to have one.
pub fn verify_tag(datagram: &[u8], key: &MacKey) -> bool {
    match datagram.len().checked_sub(CRC_LEN + TAG_LEN) {
        Some(end) if end >= HEADER_LEN => match datagram.get(end..end + TAG_LEN) {
            Some(tag) => key.verify(&datagram[..end], tag),
            None => false,
        },
        _ => false,
    }
}

#[inline]
fn bytes<const N: usize>(b: &[u8], at: usize) -> Result<[u8; N], Reject> {
    b.get(at..at.wrapping_add(N))
        .and_then(|s| s.try_into().ok())
        .ok_or(Reject::WrongSize)
}

#[inline]
fn u16_at(b: &[u8], at: usize) -> Result<u16, Reject> {
    bytes::<2>(b, at).map(u16::from_le_bytes)
}

#[inline]
fn u32_at(b: &[u8], at: usize) -> Result<u32, Reject> {
    bytes::<4>(b, at).map(u32::from_le_bytes)
}

#[inline]
fn u64_at(b: &[u8], at: usize) -> Result<u64, Reject> {
    bytes::<8>(b, at).map(u64::from_le_bytes)
}

#[inline]
fn f64_at(b: &[u8], at: usize) -> Result<f64, Reject> {
    let x = f64::from_le_bytes(bytes::<8>(b, at)?);
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Reject::NonFinite)
    }
}

#[inline]
fn f32_at(b: &[u8], at: usize) -> Result<f64, Reject> {
    let x = f32::from_le_bytes(bytes::<4>(b, at)?);
    if x.is_finite() {
        Ok(f64::from(x))
    } else {
        Err(Reject::NonFinite)
    }
}

fn hello_at(p: &[u8], joints: u16) -> Result<(Hello, u8), Reject> {
    let role = match p.first() {
        Some(1) => Role::Robot,
        Some(2) => Role::Controller,
        Some(_) => return Err(Reject::BadField),
        None => return Err(Reject::WrongSize),
    };
    let status = *p.get(1).ok_or(Reject::WrongSize)?;
    Ok((
        Hello {
            role,
            joints,
            state_period_ns: u64_at(p, 8)?,
            control_period_ns: u64_at(p, 16)?,
            scenario_hash: u64_at(p, 24)?,
            origin_ns: u64_at(p, 32)?,
            nonce_c: bytes::<NONCE_LEN>(p, 40)?,
            nonce_r: bytes::<NONCE_LEN>(p, 40 + NONCE_LEN)?,
        },
        status,
    ))
}

/// Whether the last four bytes of `datagram` are the CRC32 (IEEE) of the bytes before them.
pub fn crc_ok(datagram: &[u8]) -> bool {
    match datagram.len().checked_sub(CRC_LEN) {
        Some(end) => {
            let (body, tail) = datagram.split_at(end);
            u32_at(tail, 0).is_ok_and(|c| c == crc32fast::hash(body))
        }
        None => false,
    }
}

/// Reads one datagram. States and commands must have `out.joints()` joints; their arrays are
/// written into `out` only when the whole datagram is valid. Allocates nothing, never panics.
///
/// Checks, in order: size (at least a header and a CRC, at most [`MAX_DATAGRAM`]), magic,
/// version, CRC, type, joint count (states and commands: equal to the expected count;
/// handshakes: at most 64), payload length against the type and joint count (and the tag,
/// with flag bit 31), the payload's fields (role), finiteness of every array value. The tag
/// is not verified here (the key depends on the message: [`verify_tag`]).
pub fn decode(datagram: &[u8], out: &mut Arrays) -> Result<Decoded, Reject> {
    let b = datagram;
    if b.len() < MIN_LEN || b.len() > MAX_DATAGRAM {
        return Err(Reject::WrongSize);
    }
    if bytes::<4>(b, offset::MAGIC)? != MAGIC {
        return Err(Reject::BadMagic);
    }
    let version = *b.get(offset::VERSION).ok_or(Reject::WrongSize)?;
    if version != VERSION {
        return Err(Reject::BadVersion { found: version });
    }
    if !crc_ok(b) {
        return Err(Reject::BadCrc);
    }
    let type_byte = *b.get(offset::TYPE).ok_or(Reject::WrongSize)?;
    let kind = MessageType::from_byte(type_byte).ok_or(Reject::UnknownType { found: type_byte })?;
    let joints = u16_at(b, offset::JOINTS)?;
    let n = joints as usize;
    let expected = out.joints();
    let wrong_joints = Reject::WrongJointCount {
        found: joints,
        expected: expected.min(u16::MAX as usize) as u16,
    };
    let payload_len = match kind {
        MessageType::State | MessageType::Command if n != expected || n > MAX_JOINTS => {
            return Err(wrong_joints);
        }
        MessageType::Handshake | MessageType::HandshakeReply if n > MAX_JOINTS => {
            return Err(wrong_joints);
        }
        MessageType::Handshake | MessageType::HandshakeReply => HELLO_PAYLOAD_LEN,
        MessageType::State => state_payload_len(n),
        MessageType::Command => command_payload_len(n),
        MessageType::Stop => STOP_PAYLOAD_LEN,
    };
    let tagged = u32_at(b, offset::FLAGS)? & FLAG_TAGGED != 0;
    let tag_len = if tagged { TAG_LEN } else { 0 };
    if u32_at(b, offset::PAYLOAD_LEN)? as usize != payload_len
        || b.len() != HEADER_LEN + payload_len + tag_len + CRC_LEN
    {
        return Err(Reject::WrongSize);
    }
    let p = b
        .get(HEADER_LEN..HEADER_LEN + payload_len)
        .ok_or(Reject::WrongSize)?;
    let payload = match kind {
        MessageType::Handshake => Payload::Handshake(hello_at(p, joints)?.0),
        MessageType::HandshakeReply => {
            let (hello, code) = hello_at(p, joints)?;
            Payload::HandshakeReply {
                hello,
                status: HandshakeStatus::from_code(code),
            }
        }
        MessageType::State => {
            // Validate everything first: `out` is untouched by a rejected datagram.
            for i in 0..2 * n {
                f64_at(p, 8 + 8 * i)?;
            }
            for i in 0..n {
                f32_at(p, 8 + 16 * n + 4 * i)?;
            }
            let (q, qd, tau) = (&mut out.q, &mut out.qd, &mut out.tau);
            for i in 0..n {
                if let (Some(a), Some(v), Some(t)) = (q.get_mut(i), qd.get_mut(i), tau.get_mut(i)) {
                    *a = f64_at(p, 8 + 8 * i)?;
                    *v = f64_at(p, 8 + 8 * (n + i))?;
                    *t = f32_at(p, 8 + 16 * n + 4 * i)?;
                }
            }
            Payload::State {
                flags: StateFlags(u32_at(b, offset::FLAGS)? & !FLAG_TAGGED),
                measured_ns: u64_at(p, 0)?,
            }
        }
        MessageType::Command => {
            for i in 0..n {
                f64_at(p, 16 + 8 * i)?;
            }
            for (i, slot) in out.u.iter_mut().enumerate().take(n) {
                *slot = f64_at(p, 16 + 8 * i)?;
            }
            Payload::Command {
                state_seq: u64_at(p, 0)?,
                state_stamp_ns: u64_at(p, 8)?,
            }
        }
        MessageType::Stop => {
            Payload::Stop(StopReason::from_code(*p.first().ok_or(Reject::WrongSize)?))
        }
    };
    Ok(Decoded {
        kind,
        joints,
        flags: u32_at(b, offset::FLAGS)? & !FLAG_TAGGED,
        tagged,
        seq: u64_at(b, offset::SEQ)?,
        stamp_ns: u64_at(b, offset::STAMP)?,
        echo: Echo {
            seq: u64_at(b, offset::ECHO_SEQ)?,
            stamp_ns: u64_at(b, offset::ECHO_STAMP)?,
            recv_ns: u64_at(b, offset::ECHO_RECV)?,
        },
        payload,
    })
}
