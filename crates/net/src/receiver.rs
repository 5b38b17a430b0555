//! The receiving end of one peer: decode, newest-wins sequencing, counters.

use serde::Serialize;

use crate::codec::{Arrays, Decoded, Payload, Reject, SEQ_WINDOW, decode};

/// Rejected datagrams, by reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct RejectCounts {
    /// [`Reject::WrongSize`].
    pub wrong_size: u64,
    /// [`Reject::BadMagic`].
    pub bad_magic: u64,
    /// [`Reject::BadVersion`].
    pub bad_version: u64,
    /// [`Reject::BadCrc`].
    pub bad_crc: u64,
    /// [`Reject::UnknownType`].
    pub unknown_type: u64,
    /// [`Reject::WrongJointCount`].
    pub wrong_joint_count: u64,
    /// [`Reject::BadField`].
    pub bad_field: u64,
    /// [`Reject::NonFinite`].
    pub non_finite: u64,
    /// [`Reject::Duplicate`].
    pub duplicate: u64,
    /// [`Reject::Stale`].
    pub stale: u64,
    /// [`Reject::OutOfWindow`].
    pub out_of_window: u64,
    /// [`Reject::Unauthenticated`].
    pub unauthenticated: u64,
    /// [`Reject::BadMac`].
    pub bad_mac: u64,
    /// [`Reject::Replay`].
    pub replay: u64,
    /// [`Reject::UnexpectedMac`].
    pub unexpected_mac: u64,
}

impl RejectCounts {
    /// Adds one datagram rejected for `r`.
    pub fn add(&mut self, r: Reject) {
        *self.slot(r) += 1;
    }

    fn slot(&mut self, r: Reject) -> &mut u64 {
        match r {
            Reject::WrongSize => &mut self.wrong_size,
            Reject::BadMagic => &mut self.bad_magic,
            Reject::BadVersion { .. } => &mut self.bad_version,
            Reject::BadCrc => &mut self.bad_crc,
            Reject::UnknownType { .. } => &mut self.unknown_type,
            Reject::WrongJointCount { .. } => &mut self.wrong_joint_count,
            Reject::BadField => &mut self.bad_field,
            Reject::NonFinite => &mut self.non_finite,
            Reject::Duplicate => &mut self.duplicate,
            Reject::Stale => &mut self.stale,
            Reject::OutOfWindow => &mut self.out_of_window,
            Reject::Unauthenticated => &mut self.unauthenticated,
            Reject::BadMac => &mut self.bad_mac,
            Reject::Replay => &mut self.replay,
            Reject::UnexpectedMac => &mut self.unexpected_mac,
        }
    }

    /// The count of one reason.
    pub fn get(&self, r: Reject) -> u64 {
        let mut copy = *self;
        *copy.slot(r)
    }

    /// All rejects.
    pub fn total(&self) -> u64 {
        self.wrong_size
            + self.bad_magic
            + self.bad_version
            + self.bad_crc
            + self.unknown_type
            + self.wrong_joint_count
            + self.bad_field
            + self.non_finite
            + self.duplicate
            + self.stale
            + self.out_of_window
            + self.authentication()
    }

    /// The rejects of the authentication: `unauthenticated + bad_mac + replay +
    /// unexpected_mac`.
    pub fn authentication(&self) -> u64 {
        self.unauthenticated + self.bad_mac + self.replay + self.unexpected_mac
    }
}

/// Everything a [`Receiver`] saw. `datagrams == accepted + rejects.total()` always.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Counters {
    /// Datagrams fed.
    pub datagrams: u64,
    /// Datagrams accepted (valid and newer than every accepted one).
    pub accepted: u64,
    /// Datagrams rejected, by reason.
    pub rejects: RejectCounts,
    /// Sequence numbers skipped by the accepted datagrams (`seq - newest - 1` summed, counting
    /// from 0): packets lost, or arrived too late to be used.
    pub lost: u64,
}

/// Whether `seq` is within the newest-wins window above `newest` ([`SEQ_WINDOW`]; any
/// sequence number is, before a first one was accepted).
pub fn in_window(newest: u64, seq: u64) -> bool {
    newest == 0 || seq <= newest || seq - newest <= SEQ_WINDOW
}

/// Receives the datagrams of one peer: decodes them, keeps only datagrams newer than the
/// newest accepted one (libfranka's rule: duplicates and late, reordered datagrams are
/// dropped), counts everything. Allocation-free after construction.
///
/// A datagram's sequence number `s` against the newest accepted `m` (0 at the start): `s > m`
/// accepted (and `s - m - 1` counted lost); `s == m` (with `m > 0`) a duplicate; `s < m`, or
/// `s == 0`, stale; `s > m + SEQ_WINDOW` (with `m > 0`) out of the window.
#[derive(Debug, Clone)]
pub struct Receiver {
    newest: u64,
    counters: Counters,
    current: Arrays,
    scratch: Arrays,
}

impl Receiver {
    /// A receiver for states and commands of `joints` joints.
    pub fn new(joints: usize) -> Receiver {
        Receiver {
            newest: 0,
            counters: Counters::default(),
            current: Arrays::new(joints),
            scratch: Arrays::new(joints),
        }
    }

    /// Feeds one datagram. On acceptance the state's (or command's) arrays are in
    /// [`arrays`](Self::arrays); a rejected datagram changes nothing but the counters.
    pub fn receive(&mut self, datagram: &[u8]) -> Result<Decoded, Reject> {
        self.counters.datagrams += 1;
        let result = decode(datagram, &mut self.scratch).and_then(|d| {
            if d.seq == 0 || d.seq < self.newest {
                Err(Reject::Stale)
            } else if d.seq == self.newest {
                Err(Reject::Duplicate)
            } else if !in_window(self.newest, d.seq) {
                Err(Reject::OutOfWindow)
            } else {
                Ok(d)
            }
        });
        match result {
            Ok(d) => {
                self.counters.accepted += 1;
                self.counters.lost = self.counters.lost.saturating_add(d.seq - self.newest - 1);
                self.newest = d.seq;
                match d.payload {
                    Payload::State { .. } => {
                        std::mem::swap(&mut self.current.q, &mut self.scratch.q);
                        std::mem::swap(&mut self.current.qd, &mut self.scratch.qd);
                        std::mem::swap(&mut self.current.tau, &mut self.scratch.tau);
                    }
                    Payload::Command { .. } => {
                        std::mem::swap(&mut self.current.u, &mut self.scratch.u);
                    }
                    _ => {}
                }
                Ok(d)
            }
            Err(r) => {
                self.counters.rejects.add(r);
                Err(r)
            }
        }
    }

    /// The arrays of the newest accepted state (`q`, `qd`, `tau`) and command (`u`).
    pub fn arrays(&self) -> &Arrays {
        &self.current
    }

    /// The counters.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The newest accepted sequence number (0: none).
    pub fn newest_seq(&self) -> u64 {
        self.newest
    }

    /// Forgets the sequence (a new session starts at 1 again); the counters are kept.
    pub fn restart(&mut self) {
        self.newest = 0;
    }
}
