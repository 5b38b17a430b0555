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

impl Port {
    /// Binds `addr`, non-blocking.
    pub(crate) fn bind(addr: SocketAddr) -> io::Result<Port> {
        let sock = UdpSocket::bind(addr)?;
        sock.set_nonblocking(true)?;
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
