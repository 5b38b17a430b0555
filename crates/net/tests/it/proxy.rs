//! The impairment proxy on 127.0.0.1: counters against the seeded decisions, delays at least
//! the decided ones, CRC rejects of corrupted datagrams, order, reordering, garbage, foreign
//! senders, queue limits and stopping by itself. Every test stops within a few seconds; timing
//! is only asserted as invariants (lower bounds, and upper bounds a second wide).

use std::net::{SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use ppc_link::{Decision, Direction, Impairment, JitterDistribution, LinkParams, LossModel};
use ppc_net::{
    Arrays, Body, Echo, MAX_DATAGRAM, Message, Proxy, ProxyConfig, ProxyError, ProxyStats, Reject,
    StateFlags, decode, encode,
};

const LOCAL: &str = "127.0.0.1:0";
const JOINTS: usize = 2;

struct Running {
    listen: SocketAddr,
    stop: Arc<AtomicBool>,
    handle: JoinHandle<ProxyStats>,
}

impl Running {
    fn finish(self) -> ProxyStats {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().unwrap()
    }
}

fn start(config: ProxyConfig) -> Running {
    let proxy = Proxy::bind(config).unwrap();
    let listen = proxy.listen_addr().unwrap();
    assert!(listen.ip().is_loopback());
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let handle = std::thread::spawn(move || proxy.run(&flag).unwrap());
    Running {
        listen,
        stop,
        handle,
    }
}

fn socket() -> UdpSocket {
    let s = UdpSocket::bind(LOCAL).unwrap();
    s.set_read_timeout(Some(Duration::from_millis(50))).unwrap();
    s
}

fn config(robot: &UdpSocket, seed: u64) -> ProxyConfig {
    let mut c = ProxyConfig::new(LOCAL.parse().unwrap(), robot.local_addr().unwrap());
    c.seed = seed;
    c.duration = Some(Duration::from_secs(20));
    c
}

fn datagram(direction: Direction, seq: u64) -> Vec<u8> {
    let x = [seq as f64, -(seq as f64)];
    let body = match direction {
        Direction::Input => Body::Command {
            state_seq: seq,
            state_stamp_ns: 0,
            u: &x,
        },
        Direction::State => Body::State {
            measured_ns: 4_999_000_000,
            q: &x,
            qd: &x,
            tau: &x,
            flags: StateFlags(0),
        },
    };
    let mut buf = [0u8; MAX_DATAGRAM];
    let n = encode(
        &Message {
            seq,
            stamp_ns: seq,
            echo: Echo::default(),
            body,
        },
        &mut buf,
    )
    .unwrap();
    buf[..n].to_vec()
}

/// Receives until `count` datagrams arrived or nothing came for `quiet`.
fn collect(sock: &UdpSocket, count: usize, quiet: Duration) -> Vec<(Instant, Vec<u8>, SocketAddr)> {
    let mut got = Vec::new();
    let mut buf = vec![0u8; 65_536];
    let mut last = Instant::now();
    while got.len() < count && last.elapsed() < quiet {
        if let Ok((n, src)) = sock.recv_from(&mut buf) {
            got.push((Instant::now(), buf[..n].to_vec(), src));
            last = Instant::now();
        }
    }
    got
}

/// [`collect`] on a thread, started before the sender so that the socket's receive buffer
/// never fills (the datagrams would be dropped by the kernel, not by the proxy).
fn collect_in_background(
    sock: &UdpSocket,
    count: usize,
    quiet: Duration,
) -> JoinHandle<Vec<(Instant, Vec<u8>, SocketAddr)>> {
    let sock = sock.try_clone().unwrap();
    std::thread::spawn(move || collect(&sock, count, quiet))
}

/// Sends seq 1..=n, `gap` apart; returns the send instants by seq - 1.
fn send_all(
    sock: &UdpSocket,
    to: SocketAddr,
    direction: Direction,
    n: usize,
    gap: Duration,
) -> Vec<Instant> {
    (1..=n as u64)
        .map(|seq| {
            let b = datagram(direction, seq);
            let at = Instant::now();
            sock.send_to(&b, to).unwrap();
            if !gap.is_zero() {
                std::thread::sleep(gap);
            }
            at
        })
        .collect()
}

fn seqs(got: &[(Instant, Vec<u8>, SocketAddr)]) -> Vec<u64> {
    let mut out = Arrays::new(JOINTS);
    got.iter()
        .map(|(_, b, _)| decode(b, &mut out).unwrap().seq)
        .collect()
}

#[test]
fn no_impairment_forwards_everything_in_order_both_ways() {
    let (robot, controller) = (socket(), socket());
    let p = start(config(&robot, 1));
    let n = 200;
    let rx = collect_in_background(&robot, n, Duration::from_secs(2));
    send_all(
        &controller,
        p.listen,
        Direction::Input,
        n,
        Duration::from_micros(100),
    );
    let at_robot = rx.join().unwrap();
    assert_eq!(seqs(&at_robot), (1..=n as u64).collect::<Vec<_>>());
    // The robot answers to where the datagrams came from: the proxy's robot side.
    let back = at_robot[0].2;
    assert!(back.ip().is_loopback() && back != p.listen);
    let rx = collect_in_background(&controller, n, Duration::from_secs(2));
    send_all(
        &robot,
        back,
        Direction::State,
        n,
        Duration::from_micros(100),
    );
    let at_controller = rx.join().unwrap();
    assert_eq!(seqs(&at_controller), (1..=n as u64).collect::<Vec<_>>());
    assert!(at_controller.iter().all(|(_, _, src)| *src == p.listen));
    let s = p.finish();
    for d in [&s.state, &s.input] {
        assert_eq!(
            (d.received, d.decided, d.forwarded),
            (n as u64, n as u64, n as u64)
        );
        assert_eq!(
            (d.lost, d.duplicated, d.reordered, d.corrupted),
            (0, 0, 0, 0)
        );
        assert_eq!(
            (
                d.pending_at_exit,
                d.dropped.queue_full,
                d.dropped.send_error
            ),
            (0, 0, 0)
        );
        assert_eq!(d.lateness.count, n as u64);
        assert!(d.lateness.max_us >= d.lateness.mean_us && d.lateness.mean_us >= 0.0);
    }
    assert_eq!(
        s.controller,
        Some(controller.local_addr().unwrap().to_string())
    );
}

fn input_params() -> LinkParams {
    LinkParams {
        delay: 0.002,
        jitter: 0.001,
        loss: 0.2,
        duplicate: 0.15,
        corrupt: 0.1,
        ..LinkParams::default()
    }
}

fn state_params() -> LinkParams {
    LinkParams {
        delay: 0.003,
        jitter: 0.001,
        distribution: Some(JitterDistribution::Pareto),
        loss_model: Some(LossModel::GilbertElliott),
        ge_p: Some(0.1),
        ge_r: Some(0.3),
        loss_bad: Some(0.8),
        duplicate: 0.1,
        corrupt: 0.1,
        ..LinkParams::default()
    }
}

/// Checks one direction's arrivals against the decisions of the same model and seed.
fn check_direction(
    name: &str,
    decisions: &[Decision],
    sent: &[Instant],
    got: &[(Instant, Vec<u8>, SocketAddr)],
    stats: &ppc_net::proxy::DirectionStats,
) {
    let n = decisions.len() as u64;
    let lost = decisions.iter().filter(|d| d.lost).count() as u64;
    let dup = decisions.iter().filter(|d| d.duplicate.is_some()).count() as u64;
    let corrupt = decisions.iter().filter(|d| d.corrupt_bit.is_some()).count() as u64;
    assert!(
        lost > 0 && dup > 0 && corrupt > 0,
        "{name}: the test needs every kind of event"
    );
    assert_eq!((stats.received, stats.decided), (n, n), "{name}");
    assert_eq!(
        (stats.lost, stats.duplicated, stats.corrupted),
        (lost, dup, corrupt),
        "{name}"
    );
    assert_eq!(stats.forwarded, n - lost + dup, "{name}");
    assert_eq!(
        got.len() as u64,
        n - lost + dup,
        "{name}: datagrams at the receiver"
    );
    assert_eq!(
        (
            stats.dropped.queue_full,
            stats.dropped.send_error,
            stats.pending_at_exit
        ),
        (0, 0, 0)
    );

    // Decode: corrupted originals are rejected (CRC, or magic / version when the bit is there).
    let mut out = Arrays::new(JOINTS);
    let mut arrivals: Vec<Vec<Instant>> = vec![Vec::new(); decisions.len()];
    let mut rejected = 0u64;
    for (at, b, _) in got {
        match decode(b, &mut out) {
            Ok(d) => arrivals[d.seq as usize - 1].push(*at),
            Err(Reject::BadCrc | Reject::BadMagic | Reject::BadVersion { .. }) => rejected += 1,
            Err(e) => panic!("{name}: unexpected reject {e:?}"),
        }
    }
    assert_eq!(
        rejected, corrupt,
        "{name}: every corrupted datagram is rejected"
    );
    for (k, d) in decisions.iter().enumerate() {
        // The intact copies of packet k and their decided delays, earliest first.
        let mut delays: Vec<f64> = Vec::new();
        if !d.lost && d.corrupt_bit.is_none() {
            delays.push(d.delay);
        }
        delays.extend(d.duplicate);
        delays.sort_by(f64::total_cmp);
        let mut seen: Vec<f64> = arrivals[k]
            .iter()
            .map(|a| (*a - sent[k]).as_secs_f64())
            .collect();
        seen.sort_by(f64::total_cmp);
        assert_eq!(seen.len(), delays.len(), "{name}: packet {k} ({d:?})");
        for (s, e) in seen.iter().zip(&delays) {
            assert!(
                *s >= *e,
                "{name}: packet {k} arrived after {s} s, decided {e} s"
            );
            assert!(
                *s < *e + 1.0,
                "{name}: packet {k} arrived after {s} s, decided {e} s"
            );
        }
    }
}

#[test]
fn counters_and_delays_match_the_seeded_decisions() {
    let seed = 7;
    let n = 300;
    let (robot, controller) = (socket(), socket());
    let mut c = config(&robot, seed);
    c.input = input_params();
    c.state = state_params();
    let p = start(c);

    let expected = |params: &LinkParams, dir: Direction| {
        let mut link = Impairment::new(params, seed, dir).unwrap();
        (0..n).map(|_| link.decide(0.0, 0)).collect::<Vec<_>>()
    };
    // Lengths and times do not enter these decisions (no rate, no trace), except the bit
    // position, which depends on the length: recompute with the real length.
    let len = datagram(Direction::Input, 1).len();
    let input: Vec<Decision> = {
        let mut link = Impairment::new(&input_params(), seed, Direction::Input).unwrap();
        (0..n).map(|_| link.decide(0.0, len)).collect()
    };
    assert_eq!(
        input
            .iter()
            .map(|d| (d.lost, d.delay, d.duplicate))
            .collect::<Vec<_>>(),
        expected(&input_params(), Direction::Input)
            .iter()
            .map(|d| (d.lost, d.delay, d.duplicate))
            .collect::<Vec<_>>()
    );
    let want = input
        .iter()
        .map(|d| usize::from(!d.lost) + usize::from(d.duplicate.is_some()))
        .sum();
    let rx = collect_in_background(&robot, want, Duration::from_secs(2));
    let sent = send_all(
        &controller,
        p.listen,
        Direction::Input,
        n,
        Duration::from_micros(200),
    );
    let at_robot = rx.join().unwrap();
    let back = at_robot[0].2;

    let slen = datagram(Direction::State, 1).len();
    let state: Vec<Decision> = {
        let mut link = Impairment::new(&state_params(), seed, Direction::State).unwrap();
        (0..n).map(|_| link.decide(0.0, slen)).collect()
    };
    let want = state
        .iter()
        .map(|d| usize::from(!d.lost) + usize::from(d.duplicate.is_some()))
        .sum();
    let rx = collect_in_background(&controller, want, Duration::from_secs(2));
    let ssent = send_all(
        &robot,
        back,
        Direction::State,
        n,
        Duration::from_micros(200),
    );
    let at_controller = rx.join().unwrap();
    let s = p.finish();
    assert_eq!(s.seed, seed);
    check_direction("input", &input, &sent, &at_robot, &s.input);
    check_direction("state", &state, &ssent, &at_controller, &s.state);
}

#[test]
fn reordering_seen_by_the_receiver_is_what_the_proxy_counts() {
    let (robot, controller) = (socket(), socket());
    let mut c = config(&robot, 3);
    c.input = LinkParams {
        delay: 0.03,
        reorder: 0.3,
        ..LinkParams::default()
    };
    let p = start(c);
    let n = 150;
    let rx = collect_in_background(&robot, n, Duration::from_secs(2));
    send_all(
        &controller,
        p.listen,
        Direction::Input,
        n,
        Duration::from_micros(500),
    );
    let got = rx.join().unwrap();
    assert_eq!(got.len(), n);
    let order = seqs(&got);
    let mut max = 0;
    let mut late = 0;
    for &s in &order {
        if s < max {
            late += 1;
        }
        max = max.max(s);
    }
    let mut sorted = order.clone();
    sorted.sort();
    assert_eq!(sorted, (1..=n as u64).collect::<Vec<_>>());
    let s = p.finish();
    assert_eq!(s.input.reordered, late);
    assert!(late > 0, "fast packets overtake the 30 ms queue");
}

#[test]
fn garbage_is_forwarded_untouched_and_foreign_senders_are_dropped() {
    let (robot, controller, stranger) = (socket(), socket(), socket());
    let p = start(config(&robot, 1));
    let blobs: Vec<Vec<u8>> = vec![
        vec![1, 2, 3],
        vec![],
        (0..2000).map(|i| (i * 7) as u8).collect(),
    ];
    for b in &blobs {
        controller.send_to(b, p.listen).unwrap();
    }
    let got = collect(&robot, blobs.len(), Duration::from_secs(2));
    assert_eq!(got.iter().map(|g| g.1.clone()).collect::<Vec<_>>(), blobs);
    let mut out = Arrays::new(JOINTS);
    assert!(got.iter().all(|g| decode(&g.1, &mut out).is_err()));
    stranger
        .send_to(&datagram(Direction::Input, 1), p.listen)
        .unwrap();
    assert!(collect(&robot, 1, Duration::from_millis(300)).is_empty());
    let s = p.finish();
    assert_eq!(
        (s.input.received, s.input.decided, s.input.forwarded),
        (4, 3, 3)
    );
    assert_eq!(s.input.dropped.foreign, 1);
}

#[test]
fn robot_datagrams_before_the_controller_have_nowhere_to_go() {
    let (robot, controller) = (socket(), socket());
    let proxy = Proxy::bind(config(&robot, 1)).unwrap();
    let (listen, robot_side) = (
        proxy.listen_addr().unwrap(),
        proxy.robot_side_addr().unwrap(),
    );
    assert!(robot_side.ip().is_loopback());
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let p = Running {
        listen,
        stop,
        handle: std::thread::spawn(move || proxy.run(&flag).unwrap()),
    };
    send_all(&robot, robot_side, Direction::State, 3, Duration::ZERO);
    assert!(collect(&controller, 1, Duration::from_millis(300)).is_empty());
    send_all(&controller, p.listen, Direction::Input, 1, Duration::ZERO);
    assert_eq!(collect(&robot, 1, Duration::from_secs(2)).len(), 1);
    robot
        .send_to(&datagram(Direction::State, 4), robot_side)
        .unwrap();
    assert_eq!(seqs(&collect(&controller, 1, Duration::from_secs(2))), [4]);
    let s = p.finish();
    assert_eq!(
        (s.state.received, s.state.decided, s.state.forwarded),
        (4, 1, 1)
    );
    assert_eq!(s.state.dropped.no_peer, 3);
}

#[test]
fn a_full_queue_drops_and_the_rest_is_forwarded() {
    let (robot, controller) = (socket(), socket());
    let mut c = config(&robot, 1);
    c.queue_capacity = 5;
    c.input = LinkParams {
        delay: 1.0,
        ..LinkParams::default()
    };
    let p = start(c);
    send_all(&controller, p.listen, Direction::Input, 20, Duration::ZERO);
    let got = collect(&robot, 5, Duration::from_secs(3));
    assert_eq!(seqs(&got), [1, 2, 3, 4, 5]);
    let s = p.finish();
    assert_eq!((s.input.forwarded, s.input.dropped.queue_full), (5, 15));
}

#[test]
fn stops_by_itself_and_counts_what_was_still_queued() {
    let (robot, controller) = (socket(), socket());
    let mut c = config(&robot, 1);
    c.duration = Some(Duration::from_millis(300));
    c.input = LinkParams {
        delay: 10.0,
        ..LinkParams::default()
    };
    let proxy = Proxy::bind(c).unwrap();
    let listen = proxy.listen_addr().unwrap();
    let stop = AtomicBool::new(false);
    let started = Instant::now();
    let stats = std::thread::scope(|s| {
        let h = s.spawn(|| proxy.run(&stop).unwrap());
        send_all(&controller, listen, Direction::Input, 10, Duration::ZERO);
        h.join().unwrap()
    });
    assert!(started.elapsed() < Duration::from_secs(5));
    assert!(stats.elapsed_s >= 0.3);
    assert_eq!(
        (
            stats.input.received,
            stats.input.forwarded,
            stats.input.pending_at_exit
        ),
        (10, 0, 10)
    );
}

#[test]
fn bad_parameters_and_busy_ports_are_errors() {
    let robot = socket();
    let mut c = config(&robot, 1);
    c.state.loss = 2.0;
    match Proxy::bind(c) {
        Err(ProxyError::Link {
            direction: Direction::State,
            source,
        }) => {
            assert!(source.to_string().starts_with("loss = 2"), "{source}")
        }
        other => panic!("{other:?}"),
    }
    let mut c = config(&robot, 1);
    c.listen = robot.local_addr().unwrap();
    let e = Proxy::bind(c).unwrap_err();
    assert!(matches!(e, ProxyError::Socket { what: "bind", .. }), "{e}");
    let mut c = config(&robot, 1);
    c.queue_capacity = 0;
    assert!(matches!(Proxy::bind(c), Err(ProxyError::Queue)));
}
