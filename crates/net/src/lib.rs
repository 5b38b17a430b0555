//! The robot/controller link: the wire protocol and the impairment proxy.
//!
//! - [`auth`]: the key, the handshake's nonces, the session keys and the HMAC-SHA256 tags of
//!   protocol version 3.
//! - [`codec`]: the only place that knows the byte layout. [`encode`] a [`Message`] into a
//!   buffer; [`decode`] a datagram into a [`Decoded`] header and payload plus the state's or
//!   command's arrays, or a [`Reject`] reason. Neither allocates nor panics.
//! - [`Receiver`]: one peer's datagrams, newest wins (duplicates and late datagrams are
//!   dropped), every datagram counted ([`Counters`]: accepted + rejects by reason, and packets
//!   lost from sequence gaps).
//! - [`session`]: the handshake check ([`check_hello`]), the scenario hash and the round
//!   trip / clock offset from an echo ([`RoundTrip`]).
//! - [`proxy`]: the UDP relay of `ppc link`, impairing each direction with a
//!   [`ppc_link::Impairment`].
//!
//! The layout is documented byte by byte in `docs/wire-protocol.md`.
//!
//! ```
//! use ppc_net::{Arrays, Body, Echo, MAX_DATAGRAM, Message, Payload, StateFlags, decode, encode};
//!
//! let (q, qd, tau) = ([0.1, -0.2], [0.0, 0.5], [1.5, -2.0]);
//! let msg = Message {
//!     seq: 1,
//!     stamp_ns: 1_000_000,
//!     echo: Echo::default(),
//!     body: Body::State { measured_ns: 900_000, q: &q, qd: &qd, tau: &tau, flags: StateFlags::default() },
//! };
//! let mut buf = [0u8; MAX_DATAGRAM];
//! let len = encode(&msg, &mut buf).unwrap();
//! assert_eq!(len, 56 + 8 + 2 * 20 + 4);
//! let mut out = Arrays::new(2);
//! let d = decode(&buf[..len], &mut out).unwrap();
//! assert_eq!(d.seq, 1);
//! assert!(matches!(d.payload, Payload::State { measured_ns: 900_000, .. }));
//! assert_eq!(out.q, q);
//! ```

pub mod auth;
pub mod clock;
pub mod codec;
pub mod controller;
pub mod events;
pub mod histogram;
pub mod loopback;
pub mod packets;
mod port;
pub mod proxy;
pub mod receiver;
pub mod record;
pub mod robot;
pub mod runtime;
pub mod session;

pub use auth::{Key, KeyFileError, MacKey, SessionKeys};
pub use codec::{
    Arrays, Body, Decoded, Echo, EncodeError, HandshakeStatus, Hello, MAX_DATAGRAM, MAX_JOINTS,
    Message, MessageType, Payload, RefuseReason, Reject, Role, SEQ_WINDOW, StateFlags, StopReason,
    VERSION, crc_ok, decode, encode, encode_tagged, verify_tag,
};
pub use proxy::{Proxy, ProxyConfig, ProxyError, ProxyStats};
pub use receiver::{Counters, Receiver, RejectCounts, in_window};
pub use session::{RoundTrip, check_hello, describe_refusal, scenario_hash};
