//! `ppc robot` and `ppc controller` as separate processes on 127.0.0.1: a killed controller
//! leaves the robot in its safe state within the watchdog's timeout, a port flooded with
//! garbage keeps working and counts every datagram by its reason, and mismatched ends (another
//! protocol version, another scenario, joint count or rate) are refused with a clear message
//! on both sides. Bounded: every process has a wait or a timeout and stops by itself.

mod common;

use std::net::{SocketAddr, UdpSocket};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use common::{paper, repo, text};
use ppc_net::{
    Arrays, Body, Echo, HandshakeStatus, Hello, MAX_DATAGRAM, Message, Payload, RefuseReason, Role,
    StopReason, decode, encode,
};
use serde_json::Value;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn spawn(args: &[&str], cwd: &Path) -> (Child, Receiver<String>) {
    common::spawn_lines(
        Command::new(env!("CARGO_BIN_EXE_ppc"))
            .args(args)
            .current_dir(cwd)
            .stdout(Stdio::piped()),
    )
}

/// Waits for a stderr line containing `what` and returns it (and every line before it).
fn wait_for(rx: &Receiver<String>, what: &str, seen: &mut Vec<String>) -> String {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match rx.recv_timeout(left) {
            Ok(l) => {
                seen.push(l.clone());
                if l.contains(what) {
                    return l;
                }
            }
            Err(_) => panic!("no line with {what:?}; seen:\n{}", seen.join("\n")),
        }
    }
}

/// The address in a robot's "listening on ADDR (" line.
fn listening(line: &str) -> SocketAddr {
    let rest = line.split("listening on ").nth(1).unwrap();
    rest.split(' ').next().unwrap().parse().unwrap()
}

fn robot(cwd: &Path, extra: &[&str]) -> (Child, Receiver<String>, SocketAddr, Vec<String>) {
    let scenario = paper("delay1");
    let mut args = vec![
        "robot",
        scenario.as_str(),
        "--listen",
        "127.0.0.1:0",
        "--set",
        "sim.control_period=0.001",
    ];
    args.extend_from_slice(extra);
    let (child, rx) = spawn(&args, cwd);
    let mut seen = Vec::new();
    let addr = listening(&wait_for(&rx, "listening on", &mut seen));
    (child, rx, addr, seen)
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn finish(child: Child, rx: &Receiver<String>, seen: &mut Vec<String>) -> (Option<i32>, String) {
    let o = child.wait_with_output().unwrap();
    // The reader thread may still hold the last lines: read until it hangs up (EOF).
    while let Ok(l) = rx.recv_timeout(Duration::from_secs(10)) {
        seen.push(l);
    }
    (o.status.code(), seen.join("\n"))
}

#[test]
fn a_killed_controller_leaves_the_robot_safe_within_the_timeout() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    // The timeout widened from 20 ms: a starved test machine must not latch by itself.
    let (timeout, dt) = (0.1, 1e-4);
    let (robot, rx, addr, mut seen) = robot(
        tmp.path(),
        &[
            "--set",
            "sim.t_end=2.5",
            "--out",
            "robot",
            "--wait",
            "20",
            "--hold",
            "0.02",
            "--timeout",
            "0.1",
        ],
    );
    let controller = Command::new(env!("CARGO_BIN_EXE_ppc"))
        .args([
            "controller",
            &paper("delay1"),
            "--robot",
            &addr.to_string(),
            "--set",
            "sim.t_end=2.5",
            "--set",
            "sim.control_period=0.001",
            "--out",
            "controller",
        ])
        .current_dir(tmp.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn();
    let mut controller = controller.unwrap();
    wait_for(&rx, "connected (session 1)", &mut seen);
    std::thread::sleep(Duration::from_millis(1100));
    controller.kill().unwrap();
    let _ = controller.wait();
    let (code, log) = finish(robot, &rx, &mut seen);
    assert_eq!(code, Some(0), "the robot runs to t_end: {log}");
    assert!(
        log.contains("SAFE STATE latched: no fresh command for"),
        "{log}"
    );
    let dir = tmp.path().join("robot");
    let m = json(&dir.join("metrics.json"));
    assert_eq!(m["status"], "link_lost");
    let w = &m["link"]["robot"]["watchdog"];
    assert_eq!(w["safe_entries"], 1, "{w}");
    let age = w["first_safe_age_s"].as_f64().unwrap();
    assert!(
        age > timeout && age <= timeout + dt + 1e-9,
        "latched {age} s after the last command"
    );
    let safe_t = w["safe_at"][0].as_f64().unwrap();
    assert!(safe_t > 0.8 && safe_t < 2.4, "{safe_t}");
    // The last command's arrival (delays.csv) and the latch, on the plant's clock.
    let d = std::fs::read_to_string(dir.join("delays.csv")).unwrap();
    let last = d
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(3).and_then(|a| a.parse::<f64>().ok()))
        .fold(f64::MIN, f64::max);
    let waited = safe_t - last;
    assert!(
        waited > timeout && waited <= timeout + dt + 1e-9,
        "{waited}"
    );
    // From then on: zero torque and joint damping, F = -2 qd (the default damping).
    let traj = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let cols: Vec<&str> = traj.lines().next().unwrap().split(',').collect();
    let at = |name: &str| cols.iter().position(|c| *c == name).unwrap();
    let (t, qd1, qd2, f1, f2) = (at("t"), at("qdot_1"), at("qdot_2"), at("f_1"), at("f_2"));
    let mut rows = 0;
    for line in traj.lines().skip(1) {
        // An undefined value (no controller record here) is an empty field.
        let v: Vec<f64> = line
            .split(',')
            .map(|x| {
                if x.is_empty() {
                    f64::NAN
                } else {
                    x.parse().unwrap()
                }
            })
            .collect();
        if v[t] > safe_t {
            assert_eq!(v[f1], -2.0 * v[qd1], "t = {}", v[t]);
            assert_eq!(v[f2], -2.0 * v[qd2], "t = {}", v[t]);
            rows += 1;
        }
    }
    assert!(rows > 50, "{rows}");
    let marker = ppc_outdir::read_marker(&dir).unwrap();
    assert!(marker.complete && marker.kind == "robot", "{marker:?}");
}

/// Garbage of known kinds, `n` of each, from `sock` to `to`, spaced over about `span`.
fn flood(sock: &UdpSocket, to: SocketAddr, n: usize, span: Duration) -> [u64; 5] {
    let mut counts = [0u64; 5];
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    // A valid datagram from a foreign address: a command with a huge sequence number.
    let mut cmd = [0u8; MAX_DATAGRAM];
    let len = encode(
        &Message {
            seq: 1 << 40,
            stamp_ns: 1,
            echo: Echo::default(),
            body: Body::Command {
                state_seq: 1,
                state_stamp_ns: 1,
                u: &[1e3, -1e3],
            },
        },
        &mut cmd,
    )
    .unwrap();
    let cmd = &cmd[..len];
    for _ in 0..n {
        // 0: short (wrong size), 1: long random bytes (bad magic), 2: another version,
        // 3: a corrupted datagram (bad CRC), 4: a valid datagram from a stranger (foreign).
        for (kind, c) in counts.iter_mut().enumerate() {
            let bytes: Vec<u8> = match kind {
                0 => (0..(next() % 59) as usize).map(|_| next() as u8).collect(),
                1 => std::iter::once(0)
                    .chain((0..60 + (next() % 1200) as usize).map(|_| next() as u8))
                    .collect(),
                2 => {
                    let mut b = cmd.to_vec();
                    b[4] = 99;
                    b
                }
                3 => {
                    let mut b = cmd.to_vec();
                    let at = 6 + (next() as usize % (b.len() - 10));
                    b[at] ^= 1 << (next() % 8);
                    b
                }
                _ => cmd.to_vec(),
            };
            sock.send_to(&bytes, to).unwrap();
            *c += 1;
        }
        std::thread::sleep(span / n as u32);
    }
    counts
}

#[test]
fn a_port_flooded_with_garbage_keeps_working_and_counts_it() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let (robot, rx, addr, mut seen) = robot(
        tmp.path(),
        &[
            "--set",
            "sim.t_end=2",
            "--out",
            "robot",
            "--wait",
            "20",
            "--timeout",
            "0.2",
        ],
    );
    let controller = Command::new(env!("CARGO_BIN_EXE_ppc"))
        .args([
            "controller",
            &paper("delay1"),
            "--robot",
            &addr.to_string(),
            "--set",
            "sim.t_end=2",
            "--set",
            "sim.control_period=0.001",
            "--state-timeout",
            "0.25",
            "--out",
            "controller",
        ])
        .current_dir(tmp.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for(&rx, "connected (session 1)", &mut seen);
    std::thread::sleep(Duration::from_millis(300));
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let sent = flood(&sock, addr, 200, Duration::from_millis(800));
    // The robot answers another version with a refusal in its own (spaced: at most one per
    // 10 ms).
    sock.set_read_timeout(Some(Duration::from_millis(300)))
        .unwrap();
    let mut buf = [0u8; 2048];
    let mut refusals = 0;
    let mut arrays = Arrays::new(2);
    while let Ok(n) = sock.recv(&mut buf) {
        let d = decode(&buf[..n], &mut arrays).unwrap();
        match d.payload {
            Payload::HandshakeReply { hello, status } => {
                assert_eq!(
                    status,
                    HandshakeStatus::Refused(RefuseReason::ProtocolVersion)
                );
                assert_eq!(hello.role, Role::Robot);
            }
            other => panic!("{other:?}"),
        }
        refusals += 1;
    }
    assert!(refusals >= 1 && refusals <= sent[2], "{refusals}");
    let c = controller.wait_with_output().unwrap();
    assert!(c.status.success(), "{}", text(&c.stderr));
    let (code, log) = finish(robot, &rx, &mut seen);
    assert_eq!(code, Some(0), "{log}");
    assert!(
        log.contains("wire protocol version 99, this build speaks 3"),
        "{log}"
    );
    let m = json(&tmp.path().join("robot/metrics.json"));
    // The run was not disturbed: under control to the end, inside the funnel.
    assert_eq!(m["status"], "completed", "{m:#}");
    for j in m["joints"].as_array().unwrap() {
        assert!(j["max_error_over_bound"].as_f64().unwrap() < 1.0);
    }
    // Every garbage datagram counted, by its reason.
    let inb = &m["link"]["robot"]["inbound"];
    let r = &inb["rejects"];
    assert_eq!(r["wrong_size"].as_u64().unwrap(), sent[0], "{inb}");
    assert_eq!(r["bad_magic"].as_u64().unwrap(), sent[1], "{inb}");
    assert_eq!(r["bad_version"].as_u64().unwrap(), sent[2], "{inb}");
    assert_eq!(r["bad_crc"].as_u64().unwrap(), sent[3], "{inb}");
    assert_eq!(inb["foreign"].as_u64().unwrap(), sent[4], "{inb}");
    let input = &m["link"]["input"];
    assert_eq!(input["corrupt"].as_u64().unwrap(), sent[3]);
    assert_eq!(
        input["garbage"].as_u64().unwrap(),
        sent[0] + sent[1] + sent[2]
    );
    // And every datagram is in one bucket.
    let total: u64 = ["accepted", "session", "foreign", "unexpected"]
        .iter()
        .map(|k| inb[*k].as_u64().unwrap())
        .sum::<u64>()
        + r.as_object()
            .unwrap()
            .values()
            .map(|v| v.as_u64().unwrap())
            .sum::<u64>();
    assert_eq!(total, inb["datagrams"].as_u64().unwrap());
}

/// The robot's side of a version mismatch: a handshake of version 99 gets a refusal (in the
/// robot's version), and the robot logs it and, with nobody else, exits 2 after its wait.
#[test]
fn another_protocol_version_is_refused_at_the_robot() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let (robot, rx, addr, mut seen) = robot(tmp.path(), &["--wait", "1", "--out", "robot"]);
    let hello = Hello {
        role: Role::Controller,
        joints: 2,
        state_period_ns: 1_000_000,
        control_period_ns: 1_000_000,
        scenario_hash: 1,
        origin_ns: 0,
        nonce_c: [0; 16],
        nonce_r: [0; 16],
    };
    let mut b = [0u8; MAX_DATAGRAM];
    let len = encode(
        &Message {
            seq: 1,
            stamp_ns: 1,
            echo: Echo::default(),
            body: Body::Handshake(hello),
        },
        &mut b,
    )
    .unwrap();
    let mut b = b[..len].to_vec();
    b[4] = 99;
    let crc = crc32(&b[..len - 4]);
    b[len - 4..].copy_from_slice(&crc.to_le_bytes());
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    sock.send_to(&b, addr).unwrap();
    let mut buf = [0u8; 2048];
    let n = sock.recv(&mut buf).expect("a refusal");
    let d = decode(&buf[..n], &mut Arrays::new(2)).unwrap();
    match d.payload {
        Payload::HandshakeReply { hello, status } => {
            assert_eq!(
                status,
                HandshakeStatus::Refused(RefuseReason::ProtocolVersion)
            );
            assert_eq!(hello.role, Role::Robot);
        }
        other => panic!("{other:?}"),
    }
    let (code, log) = finish(robot, &rx, &mut seen);
    assert_eq!(code, Some(2), "{log}");
    assert!(
        log.contains(
            "wire protocol version 99, this build speaks 3: use the same ppc version on both sides"
        ),
        "{log}"
    );
    assert!(log.contains("no controller connected within 1 s"), "{log}");
    assert!(!tmp.path().join("robot").exists(), "nothing is written");
}

/// The controller's side: a robot answering in version 99 is reported and nothing written.
#[test]
fn another_protocol_version_is_refused_at_the_controller() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let fake = UdpSocket::bind("127.0.0.1:0").unwrap();
    fake.set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let addr = fake.local_addr().unwrap();
    let (child, rx) = spawn(
        &[
            "controller",
            &paper("delay1"),
            "--robot",
            &addr.to_string(),
            "--connect-timeout",
            "5",
            "--out",
            "controller",
        ],
        tmp.path(),
    );
    let mut buf = [0u8; 2048];
    let (n, from) = fake.recv_from(&mut buf).expect("a handshake");
    let d = decode(&buf[..n], &mut Arrays::new(2)).unwrap();
    let Payload::Handshake(theirs) = d.payload else {
        panic!("{:?}", d.payload)
    };
    assert_eq!(theirs.role, Role::Controller);
    let mut b = [0u8; MAX_DATAGRAM];
    let len = encode(
        &Message {
            seq: 1,
            stamp_ns: 1,
            echo: Echo::default(),
            body: Body::Stop(StopReason::Finished),
        },
        &mut b,
    )
    .unwrap();
    let mut b = b[..len].to_vec();
    b[4] = 99;
    let crc = crc32(&b[..len - 4]);
    b[len - 4..].copy_from_slice(&crc.to_le_bytes());
    fake.send_to(&b, from).unwrap();
    let mut seen = Vec::new();
    let (code, log) = finish(child, &rx, &mut seen);
    assert_eq!(code, Some(2), "{log}");
    assert!(
        log.contains(&format!(
            "the robot at {addr} speaks wire protocol version 99, this build speaks 3"
        )),
        "{log}"
    );
    assert!(log.contains("nothing was written"), "{log}");
    assert!(!tmp.path().join("controller").exists());
}

fn crc32(b: &[u8]) -> u32 {
    // CRC-32/IEEE, bit by bit (the codec's own is not public).
    let mut c = 0xFFFF_FFFFu32;
    for &x in b {
        c ^= u32::from(x);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// Mismatched ends, robot and controller both real: each refusal names both values, on both
/// sides, and the controller exits 2 with nothing written.
#[test]
fn mismatched_ends_are_refused_on_both_sides() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let planar = repo().join("scenarios/robots/planar3.toml");
    let planar = planar.to_str().unwrap();
    let delay1 = paper("delay1");
    let cases: [(&[&str], &str); 3] = [
        (&["--set", "sim.t_end=3"], "scenarios differ (hash "),
        (&["--state-period", "0.002"], "state periods differ: "),
        (&[], "joint counts differ: "),
    ];
    let (robot, rx, addr, mut seen) = robot(tmp.path(), &["--wait", "4", "--out", "robot"]);
    let addr = addr.to_string();
    for (i, (extra, message)) in cases.iter().enumerate() {
        let scenario = if i == 2 { planar } else { delay1.as_str() };
        let mut args = vec![
            "controller",
            scenario,
            "--robot",
            &addr,
            "--set",
            "sim.control_period=0.001",
            "--connect-timeout",
            "3",
            "--out",
        ];
        let out = format!("c{i}");
        args.push(&out);
        args.extend_from_slice(extra);
        let o = common::ppc(&args, tmp.path());
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains("handshake refused: the robot at"), "{err}");
        assert!(err.contains(message), "{err}");
        assert!(err.contains("nothing was written"), "{err}");
        assert!(!tmp.path().join(&out).exists());
        // The robot's side names the same mismatch.
        wait_for(&rx, message, &mut seen);
    }
    let (code, log) = finish(robot, &rx, &mut seen);
    assert_eq!(code, Some(2), "{log}");
    assert!(log.contains("(last: refused 127.0.0.1:"), "{log}");
}

/// A robot that answers the handshake and then sends no state at all: the controller ends
/// `link_lost` once `--state-timeout` has passed from `t = 0` (as if the newest state were
/// measured then), with no update and a message naming the cause. Before, it ran to `t_end`
/// and reported `completed` with 0 updates.
#[test]
fn a_robot_that_answers_the_handshake_and_sends_no_state_is_a_lost_link() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let fake = UdpSocket::bind("127.0.0.1:0").unwrap();
    fake.set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let addr = fake.local_addr().unwrap();
    let (child, rx) = spawn(
        &[
            "controller",
            &paper("delay1"),
            "--robot",
            &addr.to_string(),
            "--set",
            "sim.t_end=30",
            "--set",
            "sim.control_period=0.001",
            "--state-timeout",
            "0.05",
            "--out",
            "controller",
        ],
        tmp.path(),
    );
    let mut buf = [0u8; 2048];
    let (n, from) = fake.recv_from(&mut buf).expect("a handshake");
    let d = decode(&buf[..n], &mut Arrays::new(2)).unwrap();
    let Payload::Handshake(theirs) = d.payload else {
        panic!("{:?}", d.payload)
    };
    // Accepted, t = 0 in 100 ms; then silence (only the later handshakes are read).
    let now = ppc_net::clock::now_ns();
    let mut b = [0u8; MAX_DATAGRAM];
    let len = encode(
        &Message {
            seq: 1,
            stamp_ns: now,
            echo: Echo {
                seq: d.seq,
                stamp_ns: d.stamp_ns,
                recv_ns: now,
            },
            body: Body::HandshakeReply {
                hello: Hello {
                    role: Role::Robot,
                    origin_ns: now + 100_000_000,
                    ..theirs
                },
                status: HandshakeStatus::Accepted,
            },
        },
        &mut b,
    )
    .unwrap();
    fake.send_to(&b[..len], from).unwrap();
    let mut seen = Vec::new();
    let (code, log) = finish(child, &rx, &mut seen);
    assert_eq!(code, Some(0), "a lost link is a result: {log}");
    assert!(log.contains("connected to the robot"), "{log}");
    let dir = tmp.path().join("controller");
    let c = json(&dir.join("controller.json"));
    assert_eq!(c["status"], "link_lost", "{c:#}");
    assert_eq!(c["link"]["controller"]["updates"], 0, "{c:#}");
    let message = c["message"].as_str().unwrap_or_default();
    assert!(
        message.contains("no state from the robot") && message.contains("--state-timeout 50.0 ms"),
        "{message}"
    );
    // It stopped just after t = 0.05 s, not at t_end = 30 s.
    let t: f64 = message
        .split("by t = ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|x| x.parse().ok())
        .unwrap();
    assert!((0.05..1.0).contains(&t), "stopped at t = {t}");
    // Every period up to then was skipped for want of a state (or missed, if late).
    let c = &c["link"]["controller"];
    let periods = c["skipped_no_state"].as_u64().unwrap() + c["deadline_misses"].as_u64().unwrap();
    assert!(periods >= 40, "{c:#}");
}
