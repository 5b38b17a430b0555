//! The robot and controller runtimes on 127.0.0.1: the watchdog's hold and latched safe state
//! (timed on the plant's clock, so exact to a tick), a new handshake releasing it, a second
//! controller refused as busy, and no allocation in one period of either loop (a counting
//! allocator, per thread). Each test runs well under a second of real time and stops by
//! itself; no timing is asserted beyond what the plant's clock makes exact.

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use ppc_net::clock::now_ns;
use ppc_net::controller::{Controller, ControllerOptions};
use ppc_net::events::EventKind;
use ppc_net::robot::{Robot, RobotOptions, Step};
use ppc_net::runtime::scenario_hello;
use ppc_net::{
    Arrays, Body, Echo, HandshakeStatus, MAX_DATAGRAM, Message, Payload, RefuseReason, Role,
    decode, encode,
};
use ppc_sim::{Config, Source};
use ppc_testkit::{CountingAllocator, allocations_during};

#[path = "runtime/auth.rs"]
mod auth;

#[global_allocator]
static ALLOC: CountingAllocator = CountingAllocator;

fn config(t_end: f64) -> Config {
    Config::load(&Source::builtin().with_overrides(&[
        format!("sim.t_end={t_end}"),
        "sim.control_period=0.001".to_string(),
    ]))
    .unwrap()
}

fn localhost() -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], 0))
}

/// A hand-written controller end: a socket, its sequence numbers, the newest datagram seen.
struct Fake {
    sock: UdpSocket,
    seq: u64,
    echo: Echo,
    buf: Vec<u8>,
}

impl Fake {
    fn new(robot: SocketAddr) -> Fake {
        let sock = UdpSocket::bind(localhost()).unwrap();
        sock.connect(robot).unwrap();
        Fake {
            sock,
            seq: 0,
            echo: Echo::default(),
            buf: vec![0; MAX_DATAGRAM + 1],
        }
    }

    fn send(&mut self, body: Body<'_>) {
        self.seq += 1;
        let mut out = [0u8; MAX_DATAGRAM];
        let len = encode(
            &Message {
                seq: self.seq,
                stamp_ns: now_ns(),
                echo: self.echo,
                body,
            },
            &mut out,
        )
        .unwrap();
        self.sock.send(&out[..len]).unwrap();
    }

    /// Sends a handshake and returns the reply, resending it every 50 ms as the controller
    /// does. Datagrams queued before (states the test did not read) are drained first: a
    /// full receive buffer would drop the reply.
    fn handshake(&mut self, cfg: &Config) -> (ppc_net::Hello, HandshakeStatus) {
        let hello = scenario_hello(cfg, Role::Controller, cfg.control_every()).unwrap();
        self.sock.set_nonblocking(true).unwrap();
        while self.sock.recv(&mut self.buf).is_ok() {}
        self.sock.set_nonblocking(false).unwrap();
        self.sock
            .set_read_timeout(Some(Duration::from_millis(50)))
            .unwrap();
        let mut arrays = Arrays::new(cfg.dof());
        for _ in 0..20 {
            self.send(Body::Handshake(hello));
            while let Ok(n) = self.sock.recv(&mut self.buf) {
                if let Ok(d) = decode(&self.buf[..n], &mut arrays)
                    && let Payload::HandshakeReply { hello, status } = d.payload
                {
                    return (hello, status);
                }
            }
        }
        panic!("no reply to 20 handshakes");
    }
}

/// Task time of a robot clock reading.
fn task(origin: u64, ns: u64) -> f64 {
    (ns as i128 - origin as i128) as f64 * 1e-9
}

#[test]
fn the_watchdog_holds_latches_and_a_new_handshake_releases() {
    let cfg = config(0.45);
    let mut o = RobotOptions::new(&cfg, localhost());
    o.print = std::env::var("PPC_TEST_PRINT").is_ok();
    o.lead = 0.05;
    // Wider than the defaults: a loaded test machine must not add a latch of its own.
    o.hold = 0.01;
    o.timeout = 0.05;
    let (hold, timeout, damping, dt) = (o.hold, o.timeout, o.damping, cfg.dt());
    let robot = Robot::bind(&cfg, &o).unwrap();
    let addr = robot.local_addr().unwrap();
    let cancel = AtomicBool::new(false);
    let report = std::thread::scope(|s| {
        let h = s.spawn(|| robot.run(&cancel).unwrap());
        let mut c = Fake::new(addr);
        let (hello, status) = c.handshake(&cfg);
        assert_eq!(status, HandshakeStatus::Accepted);
        let origin = hello.origin_ns;
        assert!(origin > now_ns(), "t = 0 lies ahead (the lead-in)");
        // A second controller during the session is refused as busy.
        let mut other = Fake::new(addr);
        let (_, status) = other.handshake(&cfg);
        assert_eq!(status, HandshakeStatus::Refused(RefuseReason::Busy));
        // Commands every millisecond until t = 0.1 s, then silence until t = 0.25 s.
        let u = [0.05, -0.02];
        let at = |t: f64| (origin as i128 + (t * 1e9) as i128) as u64;
        let mut t = 0.0;
        while t < 0.1 {
            ppc_net::clock::sleep_until(at(t));
            c.send(Body::Command {
                state_seq: 0,
                state_stamp_ns: origin,
                u: &u,
            });
            t += 1e-3;
        }
        ppc_net::clock::sleep_until(at(0.25));
        // A new session (sequence space from 1, a newer stamp) and commands again.
        c.seq = 0;
        let (hello2, status) = c.handshake(&cfg);
        assert_eq!(status, HandshakeStatus::Accepted);
        assert_eq!(hello2.origin_ns, origin, "the task clock goes on");
        let mut t = 0.26;
        while t < 0.449 {
            ppc_net::clock::sleep_until(at(t));
            c.send(Body::Command {
                state_seq: 0,
                state_stamp_ns: origin,
                u: &u,
            });
            t += 1e-3;
        }
        h.join().unwrap()
    });
    let w = &report.watchdog;
    assert_eq!((w.safe_entries, w.safe_clears), (1, 1), "{w:?}");
    assert!(w.hold_entries >= 1);
    let origin = report.origin_ns;
    // The last command of the first session and the latch, on the plant's clock.
    let last = report
        .commands_received
        .packets()
        .filter(|p| p.arrived_ns != 0 && task(origin, p.arrived_ns) < 0.15)
        .map(|p| task(origin, p.arrived_ns))
        .fold(f64::MIN, f64::max);
    let safe_t = w.safe_at[0];
    let waited = safe_t - last;
    assert!(
        waited > timeout && waited <= timeout + dt + 1e-9,
        "latched {waited} s after the last command (timeout {timeout}, dt {dt})"
    );
    let ev = report.events.events();
    let hold_ev = ev
        .iter()
        .rev()
        .find(|e| e.kind == EventKind::HoldBegin && e.t < safe_t)
        .expect("a hold before the latch");
    assert!(
        hold_ev.value > hold && hold_ev.value <= hold + dt + 1e-9,
        "held at age {} (hold {hold})",
        hold_ev.value
    );
    let cleared = ev
        .iter()
        .find(|e| e.kind == EventKind::SafeCleared)
        .expect("released")
        .t;
    assert!(cleared > 0.25 && cleared < 0.3, "released at {cleared}");
    // In the safe state the torque is the damping alone: F = -damping qd, bit for bit.
    let n = cfg.dof();
    let (mut safe_rows, mut after_rows) = (0, 0);
    for r in report.rows.chunks_exact(report.width) {
        let (t, mode) = (r[0], r[r.len() - 1]);
        let qd = &r[1 + n..1 + 2 * n];
        let f = &r[1 + 5 * n..1 + 6 * n];
        if t > safe_t && t < cleared {
            assert_eq!(mode, 2.0, "t = {t}");
            for i in 0..n {
                assert_eq!(f[i], -damping * qd[i], "t = {t}, joint {i}");
            }
            safe_rows += 1;
        }
        if t > cleared + 0.005 && t < 0.39 {
            assert_ne!(mode, 2.0, "t = {t}");
            after_rows += 1;
        }
    }
    assert!(
        safe_rows > 50 && after_rows > 20,
        "{safe_rows} {after_rows}"
    );
    // Every datagram the robot read is in one bucket.
    assert!(report.inbound.balanced(), "{:?}", report.inbound);
    // The metrics fold the ticks under control only: every tick but those of the safe state.
    let safe_ticks = ((cleared - safe_t) / dt).round() as u64;
    assert_eq!(report.controlled_ticks, report.ticks - safe_ticks);
    assert!((w.safe_time_s - (cleared - safe_t)).abs() < 1e-9, "{w:?}");
}

#[test]
fn a_period_of_either_loop_allocates_nothing() {
    let cfg = config(0.6);
    let cancel = AtomicBool::new(false);
    // Without a key and with one (every datagram tagged and verified on the stack).
    for key in [None, Some(ppc_net::Key::from_bytes([5; 32]))] {
        // The robot's loop measured, a real controller against it.
        let mut ro = RobotOptions::new(&cfg, localhost());
        ro.print = false;
        ro.lead = 0.05;
        ro.key = key.clone();
        let mut robot = Robot::bind(&cfg, &ro).unwrap();
        let mut co = ControllerOptions::new(&cfg, robot.local_addr().unwrap());
        co.print = false;
        co.state_timeout = 1.0;
        co.key = key.clone();
        let controller = Controller::bind(&cfg, &co).unwrap();
        let allocs = std::thread::scope(|s| {
            let h = s.spawn(|| controller.run(&cancel).unwrap());
            assert!(robot.accept(&cancel).unwrap());
            // Warm up past the lead-in and the first commands, then count 1000 ticks (0.1 s).
            for _ in 0..1500 {
                assert_eq!(robot.step(&cancel), Step::Continue);
            }
            let a = allocations_during(|| {
                for _ in 0..1000 {
                    let _ = robot.step(&cancel);
                }
            });
            while robot.step(&cancel) == Step::Continue {}
            let c = h.join().unwrap();
            assert!(c.updates > 300, "{}", c.updates);
            a
        });
        assert!(ppc_testkit::is_counting());
        assert_eq!(allocs, 0, "robot ticks allocated (key: {})", key.is_some());
        let report = robot.finish();
        assert!(report.commands_received.received > 300);

        // The controller's loop measured, a real robot against it.
        let mut ro = RobotOptions::new(&cfg, localhost());
        ro.print = false;
        ro.lead = 0.05;
        ro.key = key.clone();
        let robot = Robot::bind(&cfg, &ro).unwrap();
        let mut co = ControllerOptions::new(&cfg, robot.local_addr().unwrap());
        co.print = false;
        co.state_timeout = 1.0;
        co.key = key.clone();
        let mut controller = Controller::bind(&cfg, &co).unwrap();
        let allocs = std::thread::scope(|s| {
            let h = s.spawn(|| robot.run(&cancel).unwrap());
            assert!(controller.connect(&cancel).unwrap());
            for _ in 0..100 {
                assert_eq!(
                    controller.step(&cancel),
                    ppc_net::controller::Step::Continue
                );
            }
            let a = allocations_during(|| {
                for _ in 0..100 {
                    let _ = controller.step(&cancel);
                }
            });
            while controller.step(&cancel) == ppc_net::controller::Step::Continue {}
            let r = h.join().unwrap();
            assert!(r.commands_received.received > 300);
            a
        });
        assert_eq!(
            allocs,
            0,
            "controller periods allocated (key: {})",
            key.is_some()
        );
        let c = controller.finish();
        assert!(c.updates >= 200, "{}", c.updates);
        assert!(c.inbound.balanced());
        // The robot was commanded throughout: no safe state, the run completed.
        assert_eq!(c.end, ppc_net::controller::ControllerEnd::Completed);
    }
}
