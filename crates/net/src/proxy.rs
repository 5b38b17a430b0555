//! The impairment proxy behind `ppc link`: a UDP relay between a controller and a robot that
//! delays, drops, duplicates, reorders and corrupts datagrams with the [`ppc_link`] models.
//!
//! The controller sends to the proxy's listening address as if it were the robot; the first
//! datagram there fixes the controller's address (datagrams from any other address are
//! dropped and counted as `foreign`). The proxy relays them, with the `input` model, from a
//! second socket connected to the robot; the robot's answers to that socket go back to the
//! controller with the `state` model (dropped as `no_peer` until the controller is known).
//! The proxy never looks inside a datagram: garbage is relayed too, and corruption is for the
//! endpoints' CRC check to catch.
//!
//! Threads: one receiver per side stamps each datagram on arrival (`Instant`), takes the next
//! decision of its direction's [`Impairment`] at `t` = seconds since the proxy started, and
//! hands the datagram to the scheduler; the scheduler keeps a release queue ordered by release
//! time (arrival + decided delay), sleeps until `spin` before the earliest release, then
//! spins, sends, and records how late each send was. Packet `k` of a direction is the `k`-th
//! datagram that reached its model, so the same seed gives the same decision for each packet
//! (with `rate_bps` or a trace the decisions also depend on the arrival times).

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::io;
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr, UdpSocket};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError, TryRecvError};
use std::time::{Duration, Instant};

use ppc_link::{Decision, Direction, Impairment, LinkError, LinkParams, flip_bit};
use serde::Serialize;

/// How often blocked threads look at the stop flag.
const POLL: Duration = Duration::from_millis(20);
/// The largest UDP payload.
const MAX_UDP: usize = 65_536;

/// What the proxy does.
#[derive(Debug, Clone)]
pub struct ProxyConfig {
    /// Where the controller sends (the proxy's listening address).
    pub listen: SocketAddr,
    /// The robot's address.
    pub to: SocketAddr,
    /// Robot-to-controller impairment.
    pub state: LinkParams,
    /// Controller-to-robot impairment.
    pub input: LinkParams,
    /// Seed of both directions' streams.
    pub seed: u64,
    /// Stop after this long (None: until the stop flag).
    pub duration: Option<Duration>,
    /// Most datagrams waiting for release per direction; beyond, datagrams are dropped
    /// (`queue_full`).
    pub queue_capacity: usize,
    /// How long before a release the scheduler stops sleeping and spins.
    pub spin: Duration,
    /// The instant of `t = 0` of the models' clock (the send time a model and a trace are
    /// read at); `None`: the proxy's start. `ppc net` sets it to the robot's `t = 0`, so that a
    /// trace replays on the task's clock. Arrivals before it have negative times.
    pub epoch: Option<Instant>,
    /// The nice value of the proxy's threads (`None`: leave it); see
    /// [`crate::clock::set_thread_nice`].
    pub nice: Option<i32>,
}

impl ProxyConfig {
    /// A proxy with no impairment, seed 0, no time limit, a queue of 65536 per direction and a
    /// spin of 200 us.
    pub fn new(listen: SocketAddr, to: SocketAddr) -> ProxyConfig {
        ProxyConfig {
            listen,
            to,
            state: LinkParams::default(),
            input: LinkParams::default(),
            seed: 0,
            duration: None,
            queue_capacity: 65_536,
            spin: Duration::from_micros(200),
            epoch: None,
            nice: None,
        }
    }
}

/// Why the proxy could not start or run.
#[derive(Debug, thiserror::Error)]
pub enum ProxyError {
    /// A direction's parameters are invalid, or its trace could not be read.
    #[error("{direction} link: {source}")]
    Link {
        /// The direction.
        direction: Direction,
        /// The problem.
        source: LinkError,
    },
    /// A socket could not be bound or set up.
    #[error("cannot {what} {addr}: {source}")]
    Socket {
        /// What was tried.
        what: &'static str,
        /// The address.
        addr: SocketAddr,
        /// The operating system's error.
        source: io::Error,
    },
    /// `queue_capacity` is 0.
    #[error("queue capacity 0: give at least 1")]
    Queue,
}

/// Datagrams dropped for another reason than the model's loss.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Drops {
    /// The release queue of the direction was full.
    pub queue_full: u64,
    /// Sending failed (e.g. nobody listening at the robot's address).
    pub send_error: u64,
    /// A robot datagram before any controller datagram (nowhere to send it).
    pub no_peer: u64,
    /// A datagram at the listening address from another address than the controller's.
    pub foreign: u64,
}

/// How late sends were against their release time \[us\].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Lateness {
    /// Sends measured.
    pub count: u64,
    /// Mean.
    pub mean_us: f64,
    /// Median (1 us bins; 10000 us: at least that).
    pub p50_us: f64,
    /// 99th percentile (same bins).
    pub p99_us: f64,
    /// Largest.
    pub max_us: f64,
}

/// One direction's counters.
///
/// `received = foreign + no_peer + lost + delivered`, where `delivered` is the number of
/// datagrams that reached the release queue or were dropped trying: `delivered + duplicated
/// = forwarded + queue_full + send_error + pending_at_exit`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct DirectionStats {
    /// Datagrams read from this direction's source.
    pub received: u64,
    /// Datagrams the model decided on (received minus `foreign` and `no_peer`).
    pub decided: u64,
    /// Datagrams sent on (copies included).
    pub forwarded: u64,
    /// Dropped by the model.
    pub lost: u64,
    /// Copies made by the model.
    pub duplicated: u64,
    /// Sends of a datagram after one sent later (by arrival order) had been sent already.
    pub reordered: u64,
    /// Datagrams with a bit flipped by the model.
    pub corrupted: u64,
    /// Other drops.
    pub dropped: Drops,
    /// Datagrams still queued when the proxy stopped (not sent).
    pub pending_at_exit: u64,
    /// Receive errors (e.g. ICMP port unreachable reported on the robot-side socket).
    pub receive_errors: u64,
    /// Datagrams of this direction the kernel dropped before the proxy read them (its
    /// receive buffer was full), from `/proc/net/udp`; not in `received`. 0 where not known.
    pub kernel_drops: u64,
    /// Release lateness.
    pub lateness: Lateness,
}

/// Everything the proxy counted.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProxyStats {
    /// The seed.
    pub seed: u64,
    /// Seconds from start to stop.
    pub elapsed_s: f64,
    /// The listening address.
    pub listen: String,
    /// The robot's address.
    pub to: String,
    /// The controller's address, once learnt.
    pub controller: Option<String>,
    /// Robot to controller.
    pub state: DirectionStats,
    /// Controller to robot.
    pub input: DirectionStats,
}

/// One cell of the table: a direction's value as text.
type Cell = fn(&DirectionStats) -> String;

impl ProxyStats {
    /// A plain-text table of both directions.
    pub fn table(&self) -> String {
        let rows: [(&str, Cell); 18] = [
            ("received", |d| d.received.to_string()),
            ("decided", |d| d.decided.to_string()),
            ("forwarded", |d| d.forwarded.to_string()),
            ("lost", |d| d.lost.to_string()),
            ("duplicated", |d| d.duplicated.to_string()),
            ("reordered", |d| d.reordered.to_string()),
            ("corrupted", |d| d.corrupted.to_string()),
            ("dropped: queue full", |d| d.dropped.queue_full.to_string()),
            ("dropped: send error", |d| d.dropped.send_error.to_string()),
            ("dropped: no peer", |d| d.dropped.no_peer.to_string()),
            ("dropped: foreign", |d| d.dropped.foreign.to_string()),
            ("pending at exit", |d| d.pending_at_exit.to_string()),
            ("receive errors", |d| d.receive_errors.to_string()),
            ("dropped by the kernel", |d| d.kernel_drops.to_string()),
            ("lateness mean [us]", |d| {
                format!("{:.1}", d.lateness.mean_us)
            }),
            ("lateness p50 [us]", |d| format!("{:.0}", d.lateness.p50_us)),
            ("lateness p99 [us]", |d| format!("{:.0}", d.lateness.p99_us)),
            ("lateness max [us]", |d| format!("{:.0}", d.lateness.max_us)),
        ];
        let mut s = format!(
            "ppc link: {:.3} s, seed {}, {} <-> {} (controller {})\n{:<22}{:>12}{:>12}\n",
            self.elapsed_s,
            self.seed,
            self.listen,
            self.to,
            self.controller.as_deref().unwrap_or("none"),
            "",
            "state",
            "input"
        );
        for (name, f) in rows {
            s.push_str(&format!(
                "{name:<22}{:>12}{:>12}\n",
                f(&self.state),
                f(&self.input)
            ));
        }
        s
    }
}

/// A proxy with its sockets bound, ready to [`run`](Proxy::run).
#[derive(Debug)]
pub struct Proxy {
    config: ProxyConfig,
    controller_side: UdpSocket,
    robot_side: UdpSocket,
    state: Impairment,
    input: Impairment,
}

fn socket_err(what: &'static str, addr: SocketAddr) -> impl FnOnce(io::Error) -> ProxyError {
    move |source| ProxyError::Socket { what, addr, source }
}

impl Proxy {
    /// Validates both models (reading their traces), binds the listening socket, and binds
    /// and connects the robot-side socket (on the loopback interface when the robot is on it).
    pub fn bind(config: ProxyConfig) -> Result<Proxy, ProxyError> {
        if config.queue_capacity == 0 {
            return Err(ProxyError::Queue);
        }
        let link = |p: &LinkParams, d: Direction| {
            Impairment::new(p, config.seed, d).map_err(|source| ProxyError::Link {
                direction: d,
                source,
            })
        };
        let state = link(&config.state, Direction::State)?;
        let input = link(&config.input, Direction::Input)?;
        let controller_side =
            UdpSocket::bind(config.listen).map_err(socket_err("bind", config.listen))?;
        let local_ip = match config.to.ip() {
            ip if ip.is_loopback() => ip,
            IpAddr::V4(_) => IpAddr::V4(Ipv4Addr::UNSPECIFIED),
            IpAddr::V6(_) => IpAddr::V6(Ipv6Addr::UNSPECIFIED),
        };
        let local = SocketAddr::new(local_ip, 0);
        let robot_side = UdpSocket::bind(local).map_err(socket_err("bind", local))?;
        robot_side
            .connect(config.to)
            .map_err(socket_err("connect to", config.to))?;
        for s in [&controller_side, &robot_side] {
            s.set_read_timeout(Some(POLL))
                .map_err(socket_err("set a read timeout on", config.listen))?;
            crate::port::enlarge_receive_buffer(s);
        }
        Ok(Proxy {
            config,
            controller_side,
            robot_side,
            state,
            input,
        })
    }

    /// The listening address (with the port chosen by the system if 0 was asked).
    pub fn listen_addr(&self) -> io::Result<SocketAddr> {
        self.controller_side.local_addr()
    }

    /// The robot-side socket's address: where the robot's answers go.
    pub fn robot_side_addr(&self) -> io::Result<SocketAddr> {
        self.robot_side.local_addr()
    }

    /// Relays until `stop` is set or the configured duration has passed, then returns the
    /// counters. Datagrams still queued at that moment are counted as `pending_at_exit`.
    pub fn run(self, stop: &AtomicBool) -> Result<ProxyStats, ProxyError> {
        let Proxy {
            config,
            controller_side,
            robot_side,
            state,
            input,
        } = self;
        let listen = controller_side
            .local_addr()
            .map_err(socket_err("read the address of", config.listen))?;
        let t0 = Instant::now();
        let epoch = config.epoch.unwrap_or(t0);
        let deadline = config.duration.map(|d| t0 + d);
        let halted =
            || stop.load(Ordering::Relaxed) || deadline.is_some_and(|d| Instant::now() >= d);
        let controller: OnceLock<SocketAddr> = OnceLock::new();
        let (tx, rx) = mpsc::channel::<Arrival>();

        let (state_rx, input_rx, sched) = std::thread::scope(|s| {
            let input_thread = {
                let tx = tx.clone();
                let (sock, controller, halted) = (&controller_side, &controller, &halted);
                let nice = config.nice;
                s.spawn(move || {
                    let _ = crate::clock::apply_nice(nice);
                    receive_loop(sock, Direction::Input, input, epoch, tx, halted, |src| {
                        let known = *controller.get_or_init(|| src);
                        if known == src {
                            Ok(())
                        } else {
                            Err(Skip::Foreign)
                        }
                    })
                })
            };
            let state_thread = {
                let (sock, controller, halted) = (&robot_side, &controller, &halted);
                let nice = config.nice;
                s.spawn(move || {
                    let _ = crate::clock::apply_nice(nice);
                    receive_loop(sock, Direction::State, state, epoch, tx, halted, |_| {
                        if controller.get().is_some() {
                            Ok(())
                        } else {
                            Err(Skip::NoPeer)
                        }
                    })
                })
            };
            let sched = schedule(rx, &config, &halted, |dir, bytes| match dir {
                Direction::Input => robot_side.send(bytes).map(|_| ()),
                Direction::State => match controller.get() {
                    Some(a) => controller_side.send_to(bytes, a).map(|_| ()),
                    None => Err(io::Error::from(io::ErrorKind::NotConnected)),
                },
            });
            let join =
                |h: std::thread::ScopedJoinHandle<'_, ReceiveCounts>| h.join().unwrap_or_default();
            (join(state_thread), join(input_thread), sched)
        });

        let drops = |s: &UdpSocket| crate::port::kernel_drops(s).unwrap_or(0);
        let (state_drops, input_drops) = (drops(&robot_side), drops(&controller_side));
        let merge =
            |r: ReceiveCounts, q: &SchedCounts, lateness: Lateness, kernel_drops| DirectionStats {
                received: r.received,
                decided: r.decided,
                forwarded: q.forwarded,
                lost: r.lost,
                duplicated: r.duplicated,
                reordered: q.reordered,
                corrupted: r.corrupted,
                dropped: Drops {
                    queue_full: q.queue_full,
                    send_error: q.send_error,
                    no_peer: r.no_peer,
                    foreign: r.foreign,
                },
                pending_at_exit: q.pending,
                receive_errors: r.errors,
                kernel_drops,
                lateness,
            };
        Ok(ProxyStats {
            seed: config.seed,
            elapsed_s: t0.elapsed().as_secs_f64(),
            listen: listen.to_string(),
            to: config.to.to_string(),
            controller: controller.get().map(|a| a.to_string()),
            state: merge(
                state_rx,
                &sched.counts[0],
                sched.lateness[0].summary(),
                state_drops,
            ),
            input: merge(
                input_rx,
                &sched.counts[1],
                sched.lateness[1].summary(),
                input_drops,
            ),
        })
    }
}

/// A datagram on its way to the scheduler.
struct Arrival {
    direction: Direction,
    /// The packet's index in its direction.
    index: u64,
    at: Instant,
    bytes: Vec<u8>,
    decision: Decision,
}

/// Why a receiver skips a datagram before its model.
enum Skip {
    Foreign,
    NoPeer,
}

#[derive(Debug, Default, Clone, Copy)]
struct ReceiveCounts {
    received: u64,
    decided: u64,
    lost: u64,
    duplicated: u64,
    corrupted: u64,
    no_peer: u64,
    foreign: u64,
    errors: u64,
}

fn receive_loop(
    sock: &UdpSocket,
    direction: Direction,
    mut link: Impairment,
    epoch: Instant,
    tx: mpsc::Sender<Arrival>,
    halted: &(dyn Fn() -> bool + Sync),
    admit: impl Fn(SocketAddr) -> Result<(), Skip>,
) -> ReceiveCounts {
    let mut c = ReceiveCounts::default();
    let mut buf = vec![0u8; MAX_UDP];
    while !halted() {
        let (len, src) = match sock.recv_from(&mut buf) {
            Ok(x) => x,
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                continue;
            }
            Err(_) => {
                c.errors += 1;
                // Errors such as ECONNREFUSED repeat until the peer is back: do not spin.
                std::thread::sleep(Duration::from_millis(1));
                continue;
            }
        };
        let at = Instant::now();
        c.received += 1;
        match admit(src) {
            Ok(()) => {}
            Err(Skip::Foreign) => {
                c.foreign += 1;
                continue;
            }
            Err(Skip::NoPeer) => {
                c.no_peer += 1;
                continue;
            }
        }
        let index = link.packets();
        let t = match at.checked_duration_since(epoch) {
            Some(d) => d.as_secs_f64(),
            None => -(epoch - at).as_secs_f64(),
        };
        let decision = link.decide(t, len);
        c.decided += 1;
        if decision.lost {
            c.lost += 1;
            continue;
        }
        c.duplicated += u64::from(decision.duplicate.is_some());
        c.corrupted += u64::from(decision.corrupt_bit.is_some());
        let arrival = Arrival {
            direction,
            index,
            at,
            bytes: buf[..len].to_vec(),
            decision,
        };
        if tx.send(arrival).is_err() {
            break;
        }
    }
    c
}

#[derive(Debug, Default, Clone, Copy)]
struct SchedCounts {
    forwarded: u64,
    reordered: u64,
    queue_full: u64,
    send_error: u64,
    pending: u64,
}

/// Lateness histogram: 1 us bins up to 10 ms, then one overflow bin.
struct Histogram {
    bins: Vec<u64>,
    count: u64,
    sum_us: f64,
    max_us: f64,
}

const BINS: usize = 10_000;

impl Histogram {
    fn new() -> Histogram {
        Histogram {
            bins: vec![0; BINS + 1],
            count: 0,
            sum_us: 0.0,
            max_us: 0.0,
        }
    }

    fn add(&mut self, late: Duration) {
        let us = late.as_secs_f64() * 1e6;
        let bin = (us as usize).min(BINS);
        self.bins[bin] += 1;
        self.count += 1;
        self.sum_us += us;
        self.max_us = self.max_us.max(us);
    }

    fn quantile(&self, q: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let rank = ((q * self.count as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (i, &n) in self.bins.iter().enumerate() {
            seen += n;
            if seen >= rank {
                // The bin's upper edge: a conservative value.
                return (i + 1).min(BINS) as f64;
            }
        }
        BINS as f64
    }

    fn summary(&self) -> Lateness {
        Lateness {
            count: self.count,
            mean_us: if self.count > 0 {
                self.sum_us / self.count as f64
            } else {
                0.0
            },
            p50_us: self.quantile(0.5),
            p99_us: self.quantile(0.99),
            max_us: self.max_us,
        }
    }
}

struct Queued {
    release: Instant,
    order: u64,
    direction: Direction,
    index: u64,
    bytes: Vec<u8>,
}

impl PartialEq for Queued {
    fn eq(&self, o: &Self) -> bool {
        (self.release, self.order) == (o.release, o.order)
    }
}
impl Eq for Queued {}
impl PartialOrd for Queued {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Queued {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        (self.release, self.order).cmp(&(o.release, o.order))
    }
}

struct Schedule {
    counts: [SchedCounts; 2],
    lateness: [Histogram; 2],
}

fn schedule(
    rx: mpsc::Receiver<Arrival>,
    config: &ProxyConfig,
    halted: &dyn Fn() -> bool,
    send: impl Fn(Direction, &[u8]) -> io::Result<()>,
) -> Schedule {
    let mut out = Schedule {
        counts: [SchedCounts::default(); 2],
        lateness: [Histogram::new(), Histogram::new()],
    };
    let mut heap: BinaryHeap<Reverse<Queued>> = BinaryHeap::new();
    let mut pending = [0usize; 2];
    let mut newest_sent: [Option<u64>; 2] = [None, None];
    let mut order = 0u64;
    let secs = |s: f64| Duration::try_from_secs_f64(s).unwrap_or(Duration::MAX);
    let mut enqueue = |heap: &mut BinaryHeap<Reverse<Queued>>,
                       pending: &mut [usize; 2],
                       out: &mut Schedule,
                       a: Arrival| {
        let d = a.direction as usize;
        let mut copies: [Option<(f64, Vec<u8>)>; 2] = [None, None];
        if let Some(delay) = a.decision.duplicate {
            copies[1] = Some((delay, a.bytes.clone()));
        }
        let mut original = a.bytes;
        if let Some(bit) = a.decision.corrupt_bit {
            flip_bit(&mut original, bit);
        }
        copies[0] = Some((a.decision.delay, original));
        for (delay, bytes) in copies.into_iter().flatten() {
            if pending[d] >= config.queue_capacity {
                out.counts[d].queue_full += 1;
                continue;
            }
            pending[d] += 1;
            order += 1;
            // Delays are capped at a year so that the release time exists.
            let release = a.at.checked_add(secs(delay.min(3.15e7))).unwrap_or(a.at);
            heap.push(Reverse(Queued {
                release,
                order,
                direction: a.direction,
                index: a.index,
                bytes,
            }));
        }
    };
    let mut disconnected = false;
    loop {
        let now = Instant::now();
        while let Some(Reverse(top)) = heap.peek() {
            if top.release > now {
                break;
            }
            let Some(Reverse(q)) = heap.pop() else { break };
            let d = q.direction as usize;
            pending[d] -= 1;
            let late = Instant::now().saturating_duration_since(q.release);
            match send(q.direction, &q.bytes) {
                Ok(()) => {
                    out.counts[d].forwarded += 1;
                    out.lateness[d].add(late);
                    if newest_sent[d].is_some_and(|m| q.index < m) {
                        out.counts[d].reordered += 1;
                    }
                    newest_sent[d] = Some(newest_sent[d].map_or(q.index, |m| m.max(q.index)));
                }
                Err(_) => out.counts[d].send_error += 1,
            }
        }
        if halted() || (disconnected && heap.is_empty()) {
            break;
        }
        let wait = heap
            .peek()
            .map(|Reverse(top)| top.release.saturating_duration_since(Instant::now()));
        match wait {
            Some(w) if w <= config.spin => match rx.try_recv() {
                Ok(a) => enqueue(&mut heap, &mut pending, &mut out, a),
                Err(TryRecvError::Empty) => std::hint::spin_loop(),
                Err(TryRecvError::Disconnected) => disconnected = true,
            },
            _ if disconnected => {
                let w = wait.map_or(POLL, |w| (w - config.spin).min(POLL));
                std::thread::sleep(w);
            }
            _ => {
                let w = wait.map_or(POLL, |w| (w - config.spin).min(POLL));
                match rx.recv_timeout(w) {
                    Ok(a) => enqueue(&mut heap, &mut pending, &mut out, a),
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => disconnected = true,
                }
            }
        }
    }
    // Whatever the receivers hand over until they notice the stop (within POLL), and the
    // queue, is not sent.
    for a in rx.iter() {
        enqueue(&mut heap, &mut pending, &mut out, a);
    }
    for (c, p) in out.counts.iter_mut().zip(pending) {
        c.pending = p as u64;
    }
    out
}
