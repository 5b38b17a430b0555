//! Two hosts: `ppc robot` and `ppc controller` in two network namespaces this test creates,
//! joined by a veth pair with addresses of its own (`10.213.X.1/30` and `10.213.X.2/30`,
//! nothing else is ever addressed), without a link, through `ppc link` (8 ms each way), and
//! through it with `--clock estimated` (the offset estimated from round trips, as across real
//! hosts). Each must end with the status of the same configuration over loopback and each
//! joint's RMSE within 10 % of it (the tolerance of `tests/net.rs` between the network and
//! the simulation). The namespaces have unique names and are deleted at the end, on failure
//! too; every wait is bounded. Where namespaces cannot be made (not root, no `ip`) the test
//! prints `SKIPPED: <reason>`; with `PPC_REQUIRE_NETNS=1` (CI) that is a failure.

mod common;

use std::net::SocketAddr;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use common::{paper, text};
use serde_json::Value;

/// The run: 1 s of the paper's Delay-1 scenario at a 1 kHz control rate.
const SET: [&str; 4] = ["--set", "sim.t_end=1", "--set", "sim.control_period=0.001"];

/// Two namespaces (robot, controller) and their veth pair; deleted when dropped.
struct Hosts {
    names: [String; 2],
    /// The robot's address (in the first namespace) and the controller's.
    addrs: [String; 2],
}

impl Hosts {
    fn new() -> Result<Hosts, String> {
        let nonce = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let pid = std::process::id();
        let names = [
            format!("ppc-{pid}-{nonce:x}-r"),
            format!("ppc-{pid}-{nonce:x}-c"),
        ];
        // A /30 of 10.213.0.0/16 of this run's own (only inside its namespaces anyway).
        let x = pid % 250 + 1;
        let hosts = Hosts {
            addrs: [format!("10.213.{x}.1"), format!("10.213.{x}.2")],
            names,
        };
        let [r, c] = &hosts.names;
        let [ra, ca] = &hosts.addrs;
        for args in [
            vec!["netns", "add", r],
            vec!["netns", "add", c],
            vec![
                "link", "add", "ppc0", "netns", r, "type", "veth", "peer", "name", "ppc1", "netns",
                c,
            ],
            vec!["-n", r, "addr", "add", &format!("{ra}/30"), "dev", "ppc0"],
            vec!["-n", c, "addr", "add", &format!("{ca}/30"), "dev", "ppc1"],
            vec!["-n", r, "link", "set", "ppc0", "up"],
            vec!["-n", c, "link", "set", "ppc1", "up"],
            vec!["-n", r, "link", "set", "lo", "up"],
            vec!["-n", c, "link", "set", "lo", "up"],
        ] {
            let o = Command::new("ip")
                .args(&args)
                .output()
                .map_err(|e| format!("cannot run `ip`: {e}"))?;
            if !o.status.success() {
                return Err(format!(
                    "`ip {}` failed: {}",
                    args.join(" "),
                    text(&o.stderr).trim()
                ));
            }
        }
        Ok(hosts)
    }

    /// `ppc ARGS` inside namespace `i` (0 robot, 1 controller), its stderr lines on a channel.
    fn spawn(&self, i: usize, args: &[&str], cwd: &Path) -> (Child, Receiver<String>) {
        common::spawn_lines(
            Command::new("ip")
                .args(["netns", "exec", &self.names[i], env!("CARGO_BIN_EXE_ppc")])
                .args(args)
                .current_dir(cwd)
                .stdin(Stdio::null())
                .stdout(Stdio::null()),
        )
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for n in &self.names {
            let _ = Command::new("ip").args(["netns", "del", n]).status();
        }
    }
}

/// The first stderr line containing `what` (bounded wait).
fn wait_for(rx: &Receiver<String>, what: &str, seen: &mut Vec<String>) -> String {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        match rx.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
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

/// The address after `marker` in a line ("listening on ADDR (", "controller -> ADDR ->").
fn addr_after(line: &str, marker: &str) -> SocketAddr {
    line.split(marker)
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

/// Waits (bounded) for a child; kills it past the limit.
fn finish(mut child: Child, what: &str) -> i32 {
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s.code().unwrap_or(-1);
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what} did not finish within 60 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Where the robot, the link and the controller run: a namespace of `hosts`, or this one
/// (loopback).
#[derive(Clone, Copy)]
enum Place {
    Loopback,
    Netns,
}

/// One networked run; returns the robot's metrics.json and the controller's controller.json.
fn run(
    hosts: &Hosts,
    place: Place,
    link: bool,
    clock: &str,
    cwd: &Path,
    tag: &str,
) -> (Value, Value) {
    let scenario = paper("delay1");
    let (robot_ip, ctl_ip) = match place {
        Place::Loopback => ("127.0.0.1", "127.0.0.1"),
        Place::Netns => (hosts.addrs[0].as_str(), hosts.addrs[1].as_str()),
    };
    let spawn = |i: usize, args: &[&str]| match place {
        Place::Netns => hosts.spawn(i, args, cwd),
        Place::Loopback => common::spawn_lines(
            Command::new(env!("CARGO_BIN_EXE_ppc"))
                .args(args)
                .current_dir(cwd)
                .stdin(Stdio::null())
                .stdout(Stdio::null()),
        ),
    };
    let (robot_out, ctl_out) = (format!("{tag}-robot"), format!("{tag}-controller"));
    let listen = format!("{robot_ip}:0");
    let mut args = vec![
        "robot",
        scenario.as_str(),
        "--listen",
        listen.as_str(),
        "--wait",
        "30",
        // Watchdogs widened from 20 ms: a starved test machine must not latch by itself.
        "--hold",
        "0.1",
        "--timeout",
        "0.5",
        "--clock",
        clock,
        "--out",
        robot_out.as_str(),
    ];
    args.extend_from_slice(&SET);
    let (robot, rrx) = spawn(0, &args);
    let mut seen = Vec::new();
    let robot_addr = addr_after(&wait_for(&rrx, "listening on", &mut seen), "listening on ");
    assert_eq!(robot_addr.ip().to_string(), robot_ip);
    // Every stderr channel is kept to the end: a dropped reader would break the pipe.
    let mut proxy = None;
    let mut keep = Vec::new();
    let target = if link {
        let (listen, to) = (format!("{ctl_ip}:0"), robot_addr.to_string());
        let (child, lrx) = spawn(
            1,
            &[
                "link",
                "--listen",
                &listen,
                "--to",
                &to,
                "--state-delay",
                "0.008",
                "--input-delay",
                "0.008",
                "--duration",
                "20",
            ],
        );
        let line = wait_for(&lrx, "ppc link: controller -> ", &mut seen);
        proxy = Some(child);
        keep.push(lrx);
        addr_after(&line, "controller -> ")
    } else {
        robot_addr
    };
    let target = target.to_string();
    let mut args = vec![
        "controller",
        scenario.as_str(),
        "--robot",
        target.as_str(),
        "--state-timeout",
        "0.5",
        "--clock",
        clock,
        "--out",
        ctl_out.as_str(),
    ];
    args.extend_from_slice(&SET);
    let (controller, crx) = spawn(1, &args);
    keep.push(crx);
    assert_eq!(finish(controller, "the controller"), 0, "{tag}: controller");
    assert_eq!(finish(robot, "the robot"), 0, "{tag}: robot");
    if let Some(mut p) = proxy {
        let _ = p.kill();
        let _ = p.wait();
    }
    let read = |p: &str| -> Value {
        serde_json::from_str(&std::fs::read_to_string(cwd.join(p)).unwrap()).unwrap()
    };
    (
        read(&format!("{robot_out}/metrics.json")),
        read(&format!("{ctl_out}/controller.json")),
    )
}

/// Same status at both ends, and each joint's RMSE within 10 % of the loopback run's.
fn agrees(tag: &str, (robot, ctl): &(Value, Value), (r0, c0): &(Value, Value)) {
    assert_eq!(robot["status"], r0["status"], "{tag}: robot status");
    assert_eq!(ctl["status"], c0["status"], "{tag}: controller status");
    assert_eq!(robot["status"], "completed", "{tag}: {robot:#}");
    for (j, (a, b)) in robot["joints"]
        .as_array()
        .unwrap()
        .iter()
        .zip(r0["joints"].as_array().unwrap())
        .enumerate()
    {
        let (x, y) = (a["rmse"].as_f64().unwrap(), b["rmse"].as_f64().unwrap());
        assert!(
            (x - y).abs() <= 0.1 * y,
            "{tag}: joint {}: rmse {x} across the namespaces, {y} over loopback",
            j + 1
        );
    }
}

#[test]
fn robot_and_controller_in_two_network_namespaces_agree_with_loopback() {
    let required = std::env::var("PPC_REQUIRE_NETNS").is_ok_and(|v| v == "1");
    let hosts = match Hosts::new() {
        Ok(h) => h,
        Err(why) => {
            assert!(!required, "PPC_REQUIRE_NETNS=1, but {why}");
            println!("SKIPPED: network namespaces cannot be made here: {why}");
            return;
        }
    };
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let started = Instant::now();
    let direct = run(&hosts, Place::Loopback, false, "shared", d, "lo-direct");
    let linked = run(&hosts, Place::Loopback, true, "shared", d, "lo-link");
    agrees(
        "two namespaces, no link",
        &run(&hosts, Place::Netns, false, "shared", d, "ns-direct"),
        &direct,
    );
    agrees(
        "two namespaces, ppc link",
        &run(&hosts, Place::Netns, true, "shared", d, "ns-link"),
        &linked,
    );
    let (robot, ctl) = run(&hosts, Place::Netns, true, "estimated", d, "ns-estimated");
    agrees(
        "two namespaces, ppc link, --clock estimated",
        &(robot.clone(), ctl.clone()),
        &linked,
    );
    // The estimate was used, and on a symmetric link it is near the one clock of this host
    // (the namespaces share CLOCK_MONOTONIC): within a millisecond.
    let clock = &ctl["link"]["clock"];
    assert_eq!(clock["mode"], "estimated", "{clock}");
    let offset = clock["offset_used_s"].as_f64().unwrap();
    assert!(offset.abs() < 1e-3, "estimated offset {offset} s");
    println!(
        "two hosts: 5 runs in {:.1} s",
        started.elapsed().as_secs_f64()
    );
}
