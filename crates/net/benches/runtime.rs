//! The work of one period of each real-time loop, without the wait: what a tick or an update
//! costs against its budget (100 us at 10 kHz, 1 ms at 1 kHz). The paper's Delay-1 arm.
//!
//! - `robot_tick`: the plant's RK4 step, the observer component's update, the state encoded
//!   and sent over 127.0.0.1 (to a socket drained by another thread);
//! - `controller_period`: a state decoded, the controller component's update, the command
//!   encoded and sent.
//!
//! Each `plain` (no key) and `tagged` (wire protocol 3 with a key: the state tagged at the
//! robot; its tag verified and the command tagged at the controller, HMAC-SHA256).
//!
//! The loops' wake-up lateness and deadline misses are measured by `ppc net` runs (their
//! `metrics.json`, `link.robot.lateness`, `link.controller.lateness` and
//! `deadline_misses`): see the README's section "The networked loop".
//!
//! `cargo bench -p ppc-net --bench runtime`

use std::net::UdpSocket;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use divan::{Bencher, black_box};
use ppc_control::{ControllerComponent, Measurement};
use ppc_net::{
    Arrays, Body, Echo, MAX_DATAGRAM, MacKey, Message, StateFlags, decode, encode_tagged,
    verify_tag,
};
use ppc_sim::{Config, Drive, RobotSide, Source};

fn main() {
    divan::main();
}

fn config() -> Config {
    Config::load(&Source::builtin()).unwrap()
}

/// A socket pair on 127.0.0.1: the sender, and a thread draining the receiver until `stop`.
fn sink() -> (UdpSocket, std::net::SocketAddr, Arc<AtomicBool>) {
    let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
    rx.set_read_timeout(Some(std::time::Duration::from_millis(20)))
        .unwrap();
    let addr = rx.local_addr().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    std::thread::spawn(move || {
        let mut b = [0u8; 2048];
        while !s.load(Ordering::Relaxed) {
            let _ = rx.recv(&mut b);
        }
    });
    (UdpSocket::bind("127.0.0.1:0").unwrap(), addr, stop)
}

/// The session key of a `tagged` run, none for `plain`.
fn key(mode: &str) -> Option<MacKey> {
    (mode == "tagged").then(|| MacKey::new(&[7; 32]))
}

#[divan::bench(args = ["plain", "tagged"])]
fn robot_tick(bencher: Bencher, mode: &str) {
    let key = key(mode);
    let cfg = config();
    let mut robot = RobotSide::new(&cfg).unwrap();
    let (tx, to, stop) = sink();
    let (mut k, dt) = (0u64, cfg.dt());
    let u = [0.1, -0.05];
    let mut out = [0u8; MAX_DATAGRAM];
    bencher.bench_local(|| {
        let t = k as f64 * dt;
        robot.sense();
        let _ = robot.actuate(k, t, Drive::Command(&u));
        let _ = robot.integrate(dt);
        let len = encode_tagged(
            &Message {
                seq: k + 1,
                stamp_ns: k,
                echo: Echo::default(),
                body: Body::State {
                    measured_ns: k,
                    q: robot.q(),
                    qd: robot.qd(),
                    tau: robot.applied(),
                    flags: StateFlags(0),
                },
            },
            key.as_ref(),
            &mut out,
        )
        .unwrap();
        let _ = tx.send_to(black_box(&out[..len]), to);
        k += 1;
    });
    stop.store(true, Ordering::Relaxed);
}

#[divan::bench(args = ["plain", "tagged"])]
fn controller_period(bencher: Bencher, mode: &str) {
    let key = key(mode);
    let cfg = config();
    let mut c = ControllerComponent::configure(cfg.controller().clone()).unwrap();
    c.activate();
    let (tx, to, stop) = sink();
    let mut arrays = Arrays::new(2);
    let mut state = [0u8; MAX_DATAGRAM];
    let mut out = [0u8; MAX_DATAGRAM];
    let mut k = 0u64;
    let period = cfg.control_period();
    bencher.bench_local(|| {
        let t = k as f64 * period;
        let len = encode_tagged(
            &Message {
                seq: k + 1,
                stamp_ns: k,
                echo: Echo::default(),
                body: Body::State {
                    measured_ns: k,
                    q: &[0.01 * t.sin(), 0.2],
                    qd: &[0.0, 0.1],
                    tau: &[0.0, 0.0],
                    flags: StateFlags(0),
                },
            },
            key.as_ref(),
            &mut state,
        )
        .unwrap();
        let d = decode(black_box(&state[..len]), &mut arrays).unwrap();
        if let Some(k) = &key {
            assert!(verify_tag(black_box(&state[..len]), k));
        }
        let m = Measurement {
            stamp: t - 0.008,
            q: &arrays.q,
            qd: &arrays.qd,
        };
        let _ = c.update(t, &m);
        let len = encode_tagged(
            &Message {
                seq: k + 1,
                stamp_ns: k,
                echo: Echo {
                    seq: d.seq,
                    stamp_ns: d.stamp_ns,
                    recv_ns: k,
                },
                body: Body::Command {
                    state_seq: d.seq,
                    state_stamp_ns: k,
                    u: c.command(),
                },
            },
            key.as_ref(),
            &mut out,
        )
        .unwrap();
        let _ = tx.send_to(&out[..len], to);
        k += 1;
    });
    stop.store(true, Ordering::Relaxed);
}
