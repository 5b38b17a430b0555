//! What one end saw of the link: every datagram read counted in exactly one bucket
//! ([`Inbound`]), and a per-packet record of the data packets of one direction
//! ([`PacketLog`]: sent, arrived, duplicated, reordered) from which `delays.csv` is written.

use serde::Serialize;

use crate::receiver::RejectCounts;

/// Every datagram one end read from its socket, each in exactly one bucket:
/// `datagrams = accepted + session + rejects.total() + foreign + unexpected`
/// ([`Inbound::balanced`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Inbound {
    /// Datagrams read.
    pub datagrams: u64,
    /// Data (states at the controller, commands at the robot) accepted as the newest.
    pub accepted: u64,
    /// Session messages handled: handshakes (from anyone), replies and stops from the peer.
    pub session: u64,
    /// Rejected by the decoder (size, magic, version, CRC, type, joints, field, non-finite)
    /// or by the sequence rule (duplicate, stale: older than the newest).
    pub rejects: RejectCounts,
    /// Valid datagrams from an address that is not the session's peer.
    pub foreign: u64,
    /// Valid datagrams of a type this end does not take now (e.g. a command before the
    /// session, a state at the robot).
    pub unexpected: u64,
    /// Socket receive errors (not datagrams; e.g. "connection refused" after the peer left).
    pub receive_errors: u64,
    /// Datagrams the kernel dropped before this end read them (its receive buffer was full:
    /// the end was starved), from `/proc/net/udp`; not in `datagrams`. 0 where not known.
    pub kernel_drops: u64,
}

impl Inbound {
    /// Whether every datagram is in one bucket.
    pub fn balanced(&self) -> bool {
        self.datagrams
            == self.accepted + self.session + self.rejects.total() + self.foreign + self.unexpected
    }
}

/// Most packets a [`PacketLog`] records (beyond: counted as `unrecorded`): 4 Mi packets,
/// about 70 minutes of one direction at 1 kHz, 96 MiB.
pub const MAX_LOGGED: usize = 4 << 20;

/// The data packets of one direction by sequence number: the sender's stamp and auxiliary
/// stamp (a state's measurement instant, a command's state stamp) and the arrival at the
/// receiver. A sender fills `sent`, a receiver `arrived` (and the stamps the datagram
/// carried). Allocated once; recording allocates nothing.
#[derive(Debug, Clone)]
pub struct PacketLog {
    sent: Vec<u64>,
    aux: Vec<u64>,
    arrived: Vec<u64>,
    /// Packets beyond the capacity (not recorded).
    pub unrecorded: u64,
    /// First arrivals.
    pub received: u64,
    /// Arrivals of a sequence number that had arrived before.
    pub duplicated: u64,
    /// First arrivals after a packet with a higher sequence number.
    pub reordered: u64,
    /// Packets recorded as sent.
    pub sent_count: u64,
    newest_arrived: u64,
}

/// A packet's first or repeated arrival.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Arrival {
    /// The first arrival of its sequence number.
    First,
    /// A copy of a packet that had arrived.
    Duplicate,
    /// Beyond the log's capacity (not recorded).
    Unrecorded,
}

/// One packet of a [`PacketLog`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Packet {
    /// Sequence number.
    pub seq: u64,
    /// The sender's stamp \[ns, sender's clock\] (0: unknown).
    pub sent_ns: u64,
    /// The auxiliary stamp \[ns\] (0: unknown).
    pub aux_ns: u64,
    /// Arrival \[ns, receiver's clock\] (0: not arrived).
    pub arrived_ns: u64,
}

impl PacketLog {
    /// A log for sequence numbers `1..=capacity` (at most [`MAX_LOGGED`]).
    pub fn new(capacity: usize) -> PacketLog {
        let c = capacity.clamp(1, MAX_LOGGED);
        PacketLog {
            sent: vec![0; c],
            aux: vec![0; c],
            arrived: vec![0; c],
            unrecorded: 0,
            received: 0,
            duplicated: 0,
            reordered: 0,
            sent_count: 0,
            newest_arrived: 0,
        }
    }

    fn index(&self, seq: u64) -> Option<usize> {
        let i = usize::try_from(seq.checked_sub(1)?).ok()?;
        (i < self.sent.len()).then_some(i)
    }

    /// The sender records packet `seq` sent at `sent_ns` (its clock) with `aux_ns`.
    pub fn record_sent(&mut self, seq: u64, sent_ns: u64, aux_ns: u64) {
        self.sent_count += 1;
        match self.index(seq) {
            Some(i) => {
                self.sent[i] = sent_ns;
                self.aux[i] = aux_ns;
            }
            None => self.unrecorded += 1,
        }
    }

    /// The receiver records an arrival of packet `seq` at `arrived_ns` (its clock), with the
    /// stamps it carried.
    pub fn record_arrival(
        &mut self,
        seq: u64,
        sent_ns: u64,
        aux_ns: u64,
        arrived_ns: u64,
    ) -> Arrival {
        let Some(i) = self.index(seq) else {
            self.unrecorded += 1;
            return Arrival::Unrecorded;
        };
        if self.arrived[i] != 0 {
            self.duplicated += 1;
            return Arrival::Duplicate;
        }
        self.arrived[i] = arrived_ns.max(1);
        self.sent[i] = sent_ns;
        self.aux[i] = aux_ns;
        self.received += 1;
        if seq < self.newest_arrived {
            self.reordered += 1;
        }
        self.newest_arrived = self.newest_arrived.max(seq);
        Arrival::First
    }

    /// The highest sequence number that arrived (0: none).
    pub fn newest_arrived(&self) -> u64 {
        self.newest_arrived
    }

    /// Every recorded packet (sent or arrived), in sequence order.
    pub fn packets(&self) -> impl Iterator<Item = Packet> + '_ {
        (0..self.sent.len())
            .filter(move |&i| self.sent[i] != 0 || self.arrived[i] != 0)
            .map(move |i| Packet {
                seq: i as u64 + 1,
                sent_ns: self.sent[i],
                aux_ns: self.aux[i],
                arrived_ns: self.arrived[i],
            })
    }

    /// Packet `seq`, if recorded.
    pub fn get(&self, seq: u64) -> Option<Packet> {
        let i = self.index(seq)?;
        (self.sent[i] != 0 || self.arrived[i] != 0).then(|| Packet {
            seq,
            sent_ns: self.sent[i],
            aux_ns: self.aux[i],
            arrived_ns: self.arrived[i],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrivals_are_classified() {
        let mut log = PacketLog::new(8);
        assert_eq!(log.record_arrival(2, 20, 19, 100), Arrival::First);
        assert_eq!(log.record_arrival(5, 50, 49, 110), Arrival::First);
        // 3 after 5: reordered; 5 again: a duplicate; 9: beyond the capacity; 0: never valid.
        assert_eq!(log.record_arrival(3, 30, 29, 120), Arrival::First);
        assert_eq!(log.record_arrival(5, 50, 49, 130), Arrival::Duplicate);
        assert_eq!(log.record_arrival(9, 90, 89, 140), Arrival::Unrecorded);
        assert_eq!(log.record_arrival(0, 1, 1, 150), Arrival::Unrecorded);
        assert_eq!(
            (log.received, log.reordered, log.duplicated, log.unrecorded),
            (3, 1, 1, 2)
        );
        assert_eq!(log.newest_arrived(), 5);
        let seqs: Vec<u64> = log.packets().map(|p| p.seq).collect();
        assert_eq!(seqs, [2, 3, 5]);
        assert_eq!(
            log.get(5),
            Some(Packet {
                seq: 5,
                sent_ns: 50,
                aux_ns: 49,
                arrived_ns: 110
            })
        );
        assert_eq!(log.get(4), None);
        let mut s = PacketLog::new(4);
        s.record_sent(1, 7, 6);
        s.record_sent(6, 8, 8);
        assert_eq!((s.sent_count, s.unrecorded), (2, 1));
        assert_eq!(s.get(1).map(|p| (p.sent_ns, p.arrived_ns)), Some((7, 0)));
    }
}
