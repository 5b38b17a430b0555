//! The authenticated link (wire protocol 3) on 127.0.0.1, with the real robot and controller
//! runtimes: datagrams forged without the key (a command, a sequence number of 2^63, a
//! handshake, also after a safe state), replays of a captured earlier session (its
//! handshake, its answer to the challenge, its commands and stop), a wrong key, a keyless
//! end and a version-2 peer. Every one is rejected and counted by reason, never changes the
//! robot's state, and the real controller keeps control. Each test stops by itself within a
//! few seconds; the counts are exact (the attacker's datagrams are counted one by one).

use std::net::{SocketAddr, UdpSocket};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use ppc_net::auth::{KEY_LEN, Key, MacKey, NONCE_LEN};
use ppc_net::clock::{now_ns, sleep_until};
use ppc_net::codec::{HEADER_LEN, offset};
use ppc_net::controller::{Controller, ControllerEnd, ControllerOptions, ControllerReport};
use ppc_net::robot::{Robot, RobotEnd, RobotOptions, RobotReport};
use ppc_net::runtime::{RuntimeError, scenario_hello};
use ppc_net::{
    Arrays, Body, Echo, HandshakeStatus, MAX_DATAGRAM, Message, Payload, RefuseReason, Reject,
    Role, decode, encode, encode_tagged,
};
use ppc_sim::{Config, Source};

use super::{config, localhost};

fn key(b: u8) -> Key {
    Key::from_bytes([b; KEY_LEN])
}

fn print() -> bool {
    std::env::var("PPC_TEST_PRINT").is_ok()
}

fn robot_options(cfg: &Config, k: Option<Key>) -> RobotOptions {
    let mut o = RobotOptions::new(cfg, localhost());
    o.print = print();
    o.lead = 0.05;
    // Wider than the defaults: a loaded test machine must not latch a safe state of its own.
    o.hold = 0.02;
    o.timeout = 0.1;
    o.wait = Some(5.0);
    o.key = k;
    o
}

fn controller_options(cfg: &Config, robot: SocketAddr, k: Option<Key>) -> ControllerOptions {
    let mut o = ControllerOptions::new(cfg, robot);
    o.print = print();
    o.state_timeout = 0.1;
    o.connect_timeout = 2.0;
    o.key = k;
    o
}

/// One datagram of `body`, `seq` and a stamp of now, tagged under `mac` if given.
fn datagram(seq: u64, body: Body<'_>, mac: Option<&MacKey>) -> Vec<u8> {
    let mut out = [0u8; MAX_DATAGRAM];
    let msg = Message {
        seq,
        stamp_ns: now_ns(),
        echo: Echo::default(),
        body,
    };
    let n = encode_tagged(&msg, mac, &mut out).unwrap();
    out[..n].to_vec()
}

/// The RMSE of joint 1 of a robot's run.
fn rmse(r: &RobotReport) -> f64 {
    r.metrics.joints()[0].rmse
}

/// A keyed robot and controller on 127.0.0.1; `attack(robot address, origin)` runs in a
/// thread of its own meanwhile.
fn keyed_run(
    cfg: &Config,
    attack: impl FnOnce(SocketAddr) + Send,
) -> (RobotReport, ControllerReport) {
    let robot = Robot::bind(cfg, &robot_options(cfg, Some(key(7)))).unwrap();
    let addr = robot.local_addr().unwrap();
    let controller = Controller::bind(cfg, &controller_options(cfg, addr, Some(key(7)))).unwrap();
    let cancel = AtomicBool::new(false);
    std::thread::scope(|s| {
        let r = s.spawn(|| robot.run(&cancel).unwrap());
        let c = s.spawn(|| controller.run(&cancel).unwrap());
        let a = s.spawn(move || attack(addr));
        a.join().unwrap();
        (r.join().unwrap(), c.join().unwrap())
    })
}

#[test]
fn forged_commands_handshakes_and_a_huge_sequence_number_change_nothing() {
    let cfg = config(0.6);
    let (clean, clean_c) = keyed_run(&cfg, |_| {});
    let attacker = UdpSocket::bind(localhost()).unwrap();
    let attacker_addr = attacker.local_addr().unwrap();
    let (robot, ctl) = keyed_run(&cfg, |addr| {
        let hello = scenario_hello(&cfg, Role::Controller, cfg.control_every()).unwrap();
        let wrong = key(8).mac();
        let u = [500.0, -500.0];
        let cmd = |_: u64| Body::Command {
            state_seq: 1,
            state_stamp_ns: now_ns(),
            u: &u,
        };
        // Into the session (the robot's handshake and lead-in take about 0.06 s).
        std::thread::sleep(Duration::from_millis(250));
        for i in 0..5u64 {
            // Untagged, with the sequence number that locked the real controller out in v2.
            attacker
                .send_to(&datagram(1 << 63, cmd(i), None), addr)
                .unwrap();
            // Tagged under another key.
            attacker
                .send_to(&datagram((1 << 63) + i, cmd(i), Some(&wrong)), addr)
                .unwrap();
            std::thread::sleep(Duration::from_millis(5));
        }
        for i in 0..3u64 {
            attacker
                .send_to(&datagram(1 + i, Body::Handshake(hello), None), addr)
                .unwrap();
            attacker
                .send_to(&datagram(1 + i, Body::Handshake(hello), Some(&wrong)), addr)
                .unwrap();
            std::thread::sleep(Duration::from_millis(15));
        }
    });
    let rj = &robot.inbound.rejects;
    assert_eq!(
        (rj.unauthenticated, rj.bad_mac, rj.replay, rj.out_of_window),
        (8, 8, 0, 0),
        "{rj:?}"
    );
    assert!(robot.inbound.balanced(), "{:?}", robot.inbound);
    assert_eq!(robot.auth.sources, [attacker_addr]);
    // Answers to rejected handshakes are rate-limited (one per 10 ms): of each pair sent
    // together, 15 ms apart, the first ("a key is required") is answered.
    assert_eq!(robot.refusals, 3, "{:?}", robot.last_refusal);
    for (r, c) in [(&clean, &clean_c), (&robot, &ctl)] {
        assert_eq!(r.end, RobotEnd::Completed);
        assert_eq!(c.end, ControllerEnd::Completed, "{:?}", c.message);
        assert_eq!(r.sessions, 1);
        assert_eq!(r.watchdog.safe_entries, 0, "{:?}", r.watchdog);
        // Every command applied is one the controller sent (a forged 500 N m never was).
        assert_eq!(r.max_abs_command, c.max_abs_command);
        assert_eq!(r.commands_received.received, c.commands_sent.sent_count);
    }
    let (a, b) = (rmse(&clean), rmse(&robot));
    assert!(
        (a - b).abs() <= 0.05 * a,
        "RMSE {b} under attack, {a} without: the real controller kept control"
    );
}

/// A relay between a controller and the robot that keeps a copy of every datagram from the
/// controller (what a recording attacker on the path sees), and can send from its own
/// address (the recorded session's source address) afterwards.
struct Tap {
    sock: UdpSocket,
    robot: SocketAddr,
    recorded: Mutex<Vec<Vec<u8>>>,
}

impl Tap {
    fn new(robot: SocketAddr) -> Tap {
        let sock = UdpSocket::bind(localhost()).unwrap();
        sock.set_read_timeout(Some(Duration::from_millis(5)))
            .unwrap();
        Tap {
            sock,
            robot,
            recorded: Mutex::new(Vec::new()),
        }
    }

    /// Relays until `stop`.
    fn relay(&self, stop: &AtomicBool) {
        let mut buf = vec![0u8; MAX_DATAGRAM + 1];
        let mut controller = None;
        while !stop.load(Ordering::Relaxed) {
            let Ok((n, from)) = self.sock.recv_from(&mut buf) else {
                continue;
            };
            if from == self.robot {
                if let Some(c) = controller {
                    let _ = self.sock.send_to(&buf[..n], c);
                }
            } else {
                controller = Some(from);
                self.recorded.lock().unwrap().push(buf[..n].to_vec());
                let _ = self.sock.send_to(&buf[..n], self.robot);
            }
        }
    }

    /// The recorded datagrams of message type `kind` (and, for handshakes, whether they
    /// carry the robot's nonce: the answer to the challenge).
    fn recorded(&self, kind: u8, answer: bool) -> Vec<Vec<u8>> {
        let nonce_r = HEADER_LEN + 56..HEADER_LEN + 56 + NONCE_LEN;
        self.recorded
            .lock()
            .unwrap()
            .iter()
            .filter(|d| d[offset::TYPE] == kind)
            .filter(|d| kind != 1 || d[nonce_r.clone()].iter().any(|&b| b != 0) == answer)
            .cloned()
            .collect()
    }

    fn replay(&self, d: &[u8]) {
        self.sock.send_to(d, self.robot).unwrap();
    }
}

#[test]
fn replays_of_an_earlier_session_are_rejected_and_a_new_session_needs_the_key() {
    let cfg = config(0.9);
    let robot = Robot::bind(&cfg, &robot_options(&cfg, Some(key(7)))).unwrap();
    let addr = robot.local_addr().unwrap();
    let tap = Tap::new(addr);
    let first = Controller::bind(
        &cfg,
        &controller_options(&cfg, tap.sock.local_addr().unwrap(), Some(key(7))),
    )
    .unwrap();
    // It connects after t = 0: its state timeout, which also bounds the wait for a first
    // state, must reach past its start.
    let mut co = controller_options(&cfg, addr, Some(key(7)));
    co.state_timeout = 0.4;
    let second = Controller::bind(&cfg, &co).unwrap();
    let (robot_stop, first_stop, second_stop, tap_stop) = (
        AtomicBool::new(false),
        AtomicBool::new(false),
        AtomicBool::new(false),
        AtomicBool::new(false),
    );
    let hello = scenario_hello(&cfg, Role::Controller, cfg.control_every()).unwrap();
    let (robot, a, b, second_connected) = std::thread::scope(|s| {
        let r = s.spawn(|| robot.run(&robot_stop).unwrap());
        let t = s.spawn(|| tap.relay(&tap_stop));
        let a = s.spawn(|| first.run(&first_stop).unwrap());
        // The first session: stopped by its operator at about t = 0.1 s, which latches the
        // robot's safe state.
        std::thread::sleep(Duration::from_millis(150));
        first_stop.store(true, Ordering::Relaxed);
        let a = a.join().unwrap();
        std::thread::sleep(Duration::from_millis(30));
        // After the safe state: handshakes without the key, and the recorded ones.
        let attacker = UdpSocket::bind(localhost()).unwrap();
        attacker
            .send_to(&datagram(1, Body::Handshake(hello), None), addr)
            .unwrap();
        attacker
            .send_to(
                &datagram(2, Body::Handshake(hello), Some(&key(9).mac())),
                addr,
            )
            .unwrap();
        let (h1, h2) = (tap.recorded(1, false), tap.recorded(1, true));
        assert!(
            !h1.is_empty() && !h2.is_empty(),
            "the first handshake was recorded"
        );
        tap.replay(&h1[0]);
        tap.replay(&h2[0]);
        std::thread::sleep(Duration::from_millis(30));
        // The second session (a new controller with the key) releases the safe state.
        let connected = now_ns();
        let b = s.spawn(|| second.run(&second_stop).unwrap());
        std::thread::sleep(Duration::from_millis(200));
        // During it, the first session replayed from its own source address.
        let commands = tap.recorded(4, false);
        let stops = tap.recorded(5, false);
        assert!(commands.len() >= 5 && !stops.is_empty());
        tap.replay(&h1[0]);
        tap.replay(&h2[0]);
        for c in commands.iter().rev().take(5) {
            tap.replay(c);
        }
        tap.replay(&stops[0]);
        let b = b.join().unwrap();
        let robot = r.join().unwrap();
        tap_stop.store(true, Ordering::Relaxed);
        t.join().unwrap();
        (robot, a, b, connected)
    });
    let _ = (&robot_stop, &second_stop);
    assert_eq!(a.end, ControllerEnd::Interrupted);
    assert_eq!(b.end, ControllerEnd::Completed, "{:?}", b.message);
    assert_eq!(robot.end, RobotEnd::Completed);
    let rj = &robot.inbound.rejects;
    // After the safe state: one untagged, one under another key, the recorded handshake and
    // its answer; during the second session: those two again, 5 commands and a stop.
    assert_eq!(
        (rj.unauthenticated, rj.bad_mac, rj.replay),
        (1, 1, 10),
        "{rj:?}"
    );
    assert!(robot.inbound.balanced(), "{:?}", robot.inbound);
    assert_eq!(robot.sessions, 2);
    let w = &robot.watchdog;
    assert_eq!((w.safe_entries, w.safe_clears), (1, 1), "{w:?}");
    // Released by the second controller's first command, not by anything before it.
    let cleared = robot
        .events
        .events()
        .iter()
        .find(|e| e.kind == ppc_net::events::EventKind::SafeCleared)
        .expect("released")
        .wall_ns;
    assert!(cleared > second_connected);
    assert!(
        b.updates > 100,
        "the second controller commanded ({} updates)",
        b.updates
    );
}

#[test]
fn a_wrong_key_or_a_missing_one_fails_the_handshake_saying_why() {
    let cfg = config(0.3);
    for (robot_key, controller_key, says) in [
        (Some(key(1)), Some(key(2)), "the keys differ"),
        (Some(key(1)), None, "requires an authenticated link"),
        (None, Some(key(2)), "the robot has no key"),
    ] {
        let mut ro = robot_options(&cfg, robot_key.clone());
        ro.wait = Some(1.0);
        let mut robot = Robot::bind(&cfg, &ro).unwrap();
        let addr = robot.local_addr().unwrap();
        let mut co = controller_options(&cfg, addr, controller_key.clone());
        co.connect_timeout = 1.0;
        let controller = Controller::bind(&cfg, &co).unwrap();
        let cancel = AtomicBool::new(false);
        let (accepted, refused) = std::thread::scope(|s| {
            let c = s.spawn(|| controller.run(&cancel));
            let accepted = robot.accept(&cancel);
            (accepted, c.join().unwrap())
        });
        let e = refused.expect_err("refused");
        let msg = e.to_string();
        assert!(matches!(e, RuntimeError::Refused(_)), "{msg}");
        assert!(msg.contains(says), "{msg}");
        for k in [&robot_key, &controller_key].into_iter().flatten() {
            let _ = k;
            assert!(
                !msg.contains("0101010101") && !msg.contains("0202020202"),
                "{msg}"
            );
        }
        let refusal = match accepted {
            Err(RuntimeError::NoController { refusal, .. }) => refusal.unwrap_or_default(),
            other => panic!("the robot opened no session: {other:?}"),
        };
        assert!(refusal.contains(says), "{refusal}");
        let rj = &robot.report().inbound.rejects;
        let counted = match (robot_key.is_some(), controller_key.is_some()) {
            (true, true) => rj.bad_mac,
            (true, false) => rj.unauthenticated,
            _ => rj.unexpected_mac,
        };
        assert!(counted >= 1, "{rj:?}");
        assert_eq!(robot.report().sessions, 0);
    }
}

/// A version-2 handshake (40-byte payload, CRC), as a build of protocol 2 sends it.
fn v2_handshake(cfg: &Config) -> Vec<u8> {
    let h = scenario_hello(cfg, Role::Controller, cfg.control_every()).unwrap();
    let mut e = Vec::new();
    e.extend_from_slice(b"PPCW");
    e.push(2);
    e.push(1);
    e.extend_from_slice(&h.joints.to_le_bytes());
    e.extend_from_slice(&0u32.to_le_bytes());
    e.extend_from_slice(&40u32.to_le_bytes());
    e.extend_from_slice(&1u64.to_le_bytes());
    e.extend_from_slice(&now_ns().to_le_bytes());
    e.extend_from_slice(&[0; 24]);
    e.push(2);
    e.extend_from_slice(&[0; 7]);
    for x in [h.state_period_ns, h.control_period_ns, h.scenario_hash, 0] {
        e.extend_from_slice(&x.to_le_bytes());
    }
    let crc = crc32fast::hash(&e);
    e.extend_from_slice(&crc.to_le_bytes());
    e
}

#[test]
fn a_version_2_peer_is_refused_clearly() {
    let cfg = config(0.3);
    // A version-2 controller at a version-3 robot: a refusal it can read the reason of.
    let mut ro = robot_options(&cfg, Some(key(1)));
    ro.wait = Some(0.3);
    let mut robot = Robot::bind(&cfg, &ro).unwrap();
    let addr = robot.local_addr().unwrap();
    let old = UdpSocket::bind(localhost()).unwrap();
    old.set_read_timeout(Some(Duration::from_millis(500)))
        .unwrap();
    old.send_to(&v2_handshake(&cfg), addr).unwrap();
    let cancel = AtomicBool::new(false);
    let e = robot.accept(&cancel).unwrap_err().to_string();
    assert!(
        e.contains("wire protocol version 2, this build speaks 3"),
        "{e}"
    );
    assert_eq!(robot.report().inbound.rejects.bad_version, 1);
    let mut buf = [0u8; MAX_DATAGRAM];
    let n = old.recv(&mut buf).unwrap();
    match decode(&buf[..n], &mut Arrays::new(cfg.dof()))
        .unwrap()
        .payload
    {
        Payload::HandshakeReply { status, .. } => {
            assert_eq!(
                status,
                HandshakeStatus::Refused(RefuseReason::ProtocolVersion)
            );
        }
        other => panic!("{other:?}"),
    }
    // A version-3 controller at a version-2 robot (it answers in version 2).
    let old_robot = UdpSocket::bind(localhost()).unwrap();
    let at = old_robot.local_addr().unwrap();
    let controller = Controller::bind(&cfg, &controller_options(&cfg, at, Some(key(1)))).unwrap();
    let e = std::thread::scope(|s| {
        let c = s.spawn(|| controller.run(&cancel));
        let (_, from) = old_robot.recv_from(&mut buf).unwrap();
        let mut reply = v2_handshake(&cfg);
        reply[offset::TYPE] = 2;
        let end = reply.len() - 4;
        let crc = crc32fast::hash(&reply[..end]);
        reply[end..].copy_from_slice(&crc.to_le_bytes());
        old_robot.send_to(&reply, from).unwrap();
        c.join().unwrap().unwrap_err()
    });
    assert!(
        e.to_string()
            .contains("speaks wire protocol version 2, this build speaks 3"),
        "{e}"
    );
    let _ = (encode, Reject::BadMac, sleep_until);
}

/// Without a key, the sequence window: a datagram of the session's own peer with a sequence
/// number 2^63 is rejected (`out_of_window`) and the peer's next command is applied, where
/// version 2 would have ignored every later one (newest wins).
#[test]
fn without_a_key_a_huge_sequence_number_cannot_lock_the_controller_out() {
    let cfg = config(0.3);
    let robot = Robot::bind(&cfg, &robot_options(&cfg, None)).unwrap();
    let addr = robot.local_addr().unwrap();
    let cancel = AtomicBool::new(false);
    let report = std::thread::scope(|s| {
        let h = s.spawn(|| robot.run(&cancel).unwrap());
        let mut c = super::Fake::new(addr);
        let (hello, status) = c.handshake(&cfg);
        assert_eq!(status, HandshakeStatus::Accepted);
        let origin = hello.origin_ns;
        let at = |t: f64| (origin as i128 + (t * 1e9) as i128) as u64;
        let mut t = 0.0;
        let mut sent = 0;
        while t < 0.25 {
            sleep_until(at(t));
            if sent == 50 {
                let seq = c.seq;
                c.seq = (1 << 63) - 1;
                c.send(Body::Command {
                    state_seq: 0,
                    state_stamp_ns: origin,
                    u: &[900.0, 900.0],
                });
                c.seq = seq;
            }
            c.send(Body::Command {
                state_seq: 0,
                state_stamp_ns: origin,
                u: &[0.01, 0.0],
            });
            sent += 1;
            t += 1e-3;
        }
        h.join().unwrap()
    });
    assert_eq!(report.inbound.rejects.out_of_window, 1);
    assert_eq!(report.max_abs_command, [0.01, 0.0]);
    assert_eq!(report.watchdog.safe_entries, 0, "{:?}", report.watchdog);
    let _ = Source::builtin;
}
