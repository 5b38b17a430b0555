//! A non-blocking UDP socket with a wait that ends at an absolute deadline or when a
//! datagram can be read, so that every datagram is stamped on arrival (not at the next
//! period) and the loops never sleep past their deadlines.

use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};

use rustix::event::{PollFd, PollFlags};
use rustix::time::Timespec;

use crate::clock::now_ns;
use crate::codec::MAX_DATAGRAM;

/// The longest single wait before the cancel flag is looked at again \[ns\].
const MAX_POLL_NS: u64 = 20_000_000;

/// How a wait ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Waited {
    /// The deadline passed.
    Deadline,
    /// The cancel flag was set.
    Cancelled,
    /// The datagram handler asked to stop waiting.
    Early,
}

/// A bound, non-blocking UDP socket and its receive buffer (one byte longer than the
/// largest datagram, so that an oversized datagram reads as one and is rejected by size).
#[derive(Debug)]
pub(crate) struct Port {
    pub(crate) sock: UdpSocket,
    buf: Vec<u8>,
    /// Socket receive errors.
    pub(crate) errors: u64,
}

/// The receive buffer asked for every socket of the runtimes and the proxy \[bytes\]: about
/// 4,000 datagrams of ours, 0.4 s of states at 10 kHz, so that a thread starved for a few
/// tens of milliseconds loses none (the kernel caps it at `net.core.rmem_max`).
pub(crate) const RECEIVE_BUFFER: usize = 4 << 20;

/// Asks for [`RECEIVE_BUFFER`] on `sock` (best effort: the kernel may give less).
pub(crate) fn enlarge_receive_buffer(sock: &UdpSocket) {
    let _ = rustix::net::sockopt::set_socket_recv_buffer_size(sock, RECEIVE_BUFFER);
}

/// The datagrams the kernel dropped for `sock` before they could be read (its receive
/// buffer was full: the reader was starved), from the `drops` column of `/proc/net/udp` or
/// `/proc/net/udp6` at the socket's inode. `None` where that is not known (not Linux, no
/// `/proc`). These never reach the reader's counters; with this count every datagram sent to
/// it is accounted for.
pub(crate) fn kernel_drops(sock: &UdpSocket) -> Option<u64> {
    let inode = rustix::fs::fstat(sock).ok()?.st_ino.to_string();
    for table in ["/proc/net/udp", "/proc/net/udp6"] {
        let Ok(text) = std::fs::read_to_string(table) else {
            continue;
        };
        for line in text.lines().skip(1) {
            let f: Vec<&str> = line.split_whitespace().collect();
            // sl local rem st tx:rx tr:when retrnsmt uid timeout inode ref pointer drops
            if f.get(9) == Some(&inode.as_str()) {
                return f.get(12).and_then(|d| d.parse().ok());
            }
        }
    }
    None
}

impl Port {
    /// Binds `addr`, non-blocking, with a large receive buffer.
    pub(crate) fn bind(addr: SocketAddr) -> io::Result<Port> {
        let sock = UdpSocket::bind(addr)?;
        sock.set_nonblocking(true)?;
        enlarge_receive_buffer(&sock);
        Ok(Port {
            sock,
            buf: vec![0; MAX_DATAGRAM + 1],
            errors: 0,
        })
    }

    /// Whether a datagram can be read within `timeout_ns` (poll; an interrupted poll counts
    /// as "maybe").
    fn readable_within(&self, timeout_ns: u64) -> bool {
        let ts = Timespec {
            tv_sec: (timeout_ns / 1_000_000_000) as _,
            tv_nsec: (timeout_ns % 1_000_000_000) as _,
        };
        let mut fds = [PollFd::new(&self.sock, PollFlags::IN)];
        match rustix::event::poll(&mut fds, Some(&ts)) {
            Ok(n) => n > 0,
            Err(_) => true,
        }
    }

    /// Reads every datagram waiting, calling `on(bytes, from, arrival_ns, socket)` for each;
    /// returns whether a call returned `true` (stop waiting).
    pub(crate) fn drain(
        &mut self,
        on: &mut impl FnMut(&[u8], SocketAddr, u64, &UdpSocket) -> bool,
    ) -> bool {
        let mut early = false;
        loop {
            match self.sock.recv_from(&mut self.buf) {
                Ok((len, from)) => {
                    let at = now_ns();
                    early |= on(&self.buf[..len], from, at, &self.sock);
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return early,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(_) => {
                    // E.g. ECONNREFUSED reported for an earlier send: counted, then go on.
                    self.errors += 1;
                    return early;
                }
            }
        }
    }

    /// The end of a run: reads the datagrams that arrive within `grace_ns` from now (late
    /// packets, recorded by `on`, never applied) and returns the socket's receive errors.
    pub(crate) fn drain_grace(
        &mut self,
        grace_ns: u64,
        cancel: &AtomicBool,
        on: &mut impl FnMut(&[u8], SocketAddr, u64, &UdpSocket),
    ) -> u64 {
        let until = now_ns() + grace_ns;
        self.wait_until(until, 0, cancel, &mut |b, from, at, sock| {
            on(b, from, at, sock);
            false
        });
        self.errors
    }

    /// Waits until `deadline_ns`, handing every datagram that arrives meanwhile to `on` as it
    /// arrives. Sleeps in `poll` until `spin_ns` before the deadline, then polls the socket
    /// without sleeping. Returns early when `cancel` is set, or when `on` returns `true`.
    pub(crate) fn wait_until(
        &mut self,
        deadline_ns: u64,
        spin_ns: u64,
        cancel: &AtomicBool,
        on: &mut impl FnMut(&[u8], SocketAddr, u64, &UdpSocket) -> bool,
    ) -> Waited {
        loop {
            if self.drain(on) {
                return Waited::Early;
            }
            if cancel.load(Ordering::Relaxed) {
                return Waited::Cancelled;
            }
            let now = now_ns();
            if now >= deadline_ns {
                return Waited::Deadline;
            }
            let left = deadline_ns - now;
            if left > spin_ns {
                if self.readable_within((left - spin_ns).min(MAX_POLL_NS)) {
                    continue;
                }
            } else {
                std::hint::spin_loop();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Conservation: every datagram sent to a socket that does not read is either queued
    /// (read afterwards) or counted by [`kernel_drops`].
    #[test]
    fn every_datagram_is_queued_or_counted_as_a_kernel_drop() {
        let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
        rx.set_nonblocking(true).unwrap();
        let Some(before) = kernel_drops(&rx) else {
            println!("SKIPPED: no /proc/net/udp here");
            return;
        };
        assert_eq!(before, 0);
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        let to = rx.local_addr().unwrap();
        // The default receive buffer (not enlarged) holds a few hundred: 5,000 overflow it.
        let sent = 5_000u64;
        for _ in 0..sent {
            tx.send_to(&[0u8; 100], to).unwrap();
        }
        let mut queued = 0u64;
        let mut buf = [0u8; 256];
        while rx.recv(&mut buf).is_ok() {
            queued += 1;
        }
        let dropped = kernel_drops(&rx).unwrap();
        assert!(dropped > 0, "nothing dropped: {queued} queued");
        assert_eq!(queued + dropped, sent);
    }
}
