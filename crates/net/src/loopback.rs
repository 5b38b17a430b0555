//! `ppc net`: the robot, the impairment proxy and the controller on 127.0.0.1 with ephemeral
//! ports, each in its own thread, for one scenario; stopped together (also by a cancel flag,
//! which still returns every report so that the run can be published as partial).
//!
//! The robot's `t = 0` is fixed before the threads start (`start_delay` ahead) and is also
//! the proxy's model clock (`ProxyConfig::epoch`), so that a delay trace (a sine delay of the
//! scenario becomes one, see [`scenario_link`]) replays on the task's clock.

use std::net::{Ipv4Addr, SocketAddr};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use ppc_link::LinkParams;
use ppc_sim::Config;
use ppc_sim::signals::{Delay, DelayModel};

use crate::clock::{now_ns, tighten_timer_slack};
use crate::controller::{Controller, ControllerOptions, ControllerReport};
use crate::proxy::{Proxy, ProxyConfig, ProxyError, ProxyStats};
use crate::robot::{Robot, RobotOptions, RobotReport};
use crate::runtime::RuntimeError;

/// The link of a loopback run: the proxy's models, seed and spin.
#[derive(Debug, Clone)]
pub struct LinkSetup {
    /// Robot to controller.
    pub state: LinkParams,
    /// Controller to robot.
    pub input: LinkParams,
    /// The seed of both directions.
    pub seed: u64,
    /// The proxy scheduler's spin before each release.
    pub spin: Duration,
    /// The nice value of the proxy's threads.
    pub nice: Option<i32>,
}

/// Everything a loopback run takes besides the scenario.
#[derive(Debug, Clone)]
pub struct NetOptions {
    /// The robot's options (`listen` is replaced by 127.0.0.1:0).
    pub robot: RobotOptions,
    /// The controller's options (`robot` is replaced by the robot's or the proxy's address).
    pub controller: ControllerOptions,
    /// The link; `None`: the controller talks to the robot directly.
    pub link: Option<LinkSetup>,
    /// How far ahead `t = 0` is fixed when the threads start \[s\].
    pub start_delay: f64,
}

/// What a loopback run produced.
#[derive(Debug, Clone)]
pub struct NetRun {
    /// The robot's report.
    pub robot: RobotReport,
    /// The controller's report (`None` if its handshake failed; see `controller_error`).
    pub controller: Option<ControllerReport>,
    /// Why the controller could not run.
    pub controller_error: Option<String>,
    /// The proxy's counters.
    pub proxy: Option<ProxyStats>,
    /// Whether the cancel flag stopped the run.
    pub interrupted: bool,
    /// Wall time of the whole run \[s\].
    pub wall_s: f64,
    /// Whether the controller talked to the robot directly (no proxy).
    pub direct: bool,
}

/// Why a loopback run could not start.
#[derive(Debug, thiserror::Error)]
pub enum NetError {
    /// The robot or the controller could not be built.
    #[error(transparent)]
    Runtime(#[from] RuntimeError),
    /// The proxy could not be built.
    #[error("link: {0}")]
    Proxy(#[from] ProxyError),
    /// A thread panicked (a bug).
    #[error("the {0} thread panicked")]
    Panicked(&'static str),
}

/// The link parameters a scenario's delay keys give one direction: `none` no delay, a
/// constant a constant delay, a sine a `t,delay` trace (written to `trace_path`, sampled
/// every `dt_trace` from `-lead` to `t_end + 1 s`), which the proxy replays on the task's
/// clock; a packetised delay (`kind = "trace"` or `"random"`) its own link parameters, the
/// same numbers the simulator draws from.
pub fn scenario_link(
    delay: &DelayModel,
    t_end: f64,
    lead: f64,
    dt_trace: f64,
    trace_path: &std::path::Path,
) -> std::io::Result<LinkParams> {
    let delay = match delay {
        DelayModel::Packets(p) => return Ok(p.params().clone()),
        DelayModel::Continuous(d) => *d,
    };
    let mut p = LinkParams::default();
    match delay {
        Delay::None => {}
        Delay::Constant(v) => p.delay = v,
        Delay::Sine { .. } => {
            use std::fmt::Write as _;
            let mut s = String::from("t,delay\n");
            let (t0, t1) = (-lead - 1.0, t_end + 1.0);
            let n = ((t1 - t0) / dt_trace).ceil() as u64;
            for k in 0..=n {
                let t = t0 + k as f64 * dt_trace;
                let _ = writeln!(s, "{t:?},{:?}", delay.at(t).max(0.0));
            }
            std::fs::write(trace_path, s)?;
            p.trace = Some(trace_path.to_path_buf());
        }
    }
    Ok(p)
}

/// Runs the scenario over loopback: binds the robot, the proxy (if any) and the controller,
/// runs them in three threads until the robot's `t_end` (or `cancel`), stops the proxy, and
/// returns every report.
pub fn run_loopback(
    cfg: &Config,
    opts: &NetOptions,
    cancel: &AtomicBool,
) -> Result<NetRun, NetError> {
    let started = Instant::now();
    let localhost = SocketAddr::from((Ipv4Addr::LOCALHOST, 0));
    let origin = now_ns() + (opts.start_delay * 1e9) as u64;
    let mut ro = opts.robot.clone();
    ro.listen = localhost;
    ro.origin_ns = Some(origin);
    let robot = Robot::bind(cfg, &ro)?;
    let robot_addr = robot.local_addr().map_err(|source| RuntimeError::Socket {
        what: "read the address of",
        addr: localhost,
        source,
    })?;
    let proxy = match &opts.link {
        Some(l) => {
            let mut pc = ProxyConfig::new(localhost, robot_addr);
            pc.state = l.state.clone();
            pc.input = l.input.clone();
            pc.seed = l.seed;
            pc.spin = l.spin;
            pc.nice = l.nice;
            // CLOCK_MONOTONIC is Instant's clock: t = 0 as an Instant.
            let (now_i, now_n) = (Instant::now(), now_ns());
            pc.epoch = Some(now_i + Duration::from_nanos(origin.saturating_sub(now_n)));
            Some(Proxy::bind(pc)?)
        }
        None => None,
    };
    let target = match &proxy {
        Some(p) => p.listen_addr().map_err(|source| RuntimeError::Socket {
            what: "read the address of",
            addr: localhost,
            source,
        })?,
        None => robot_addr,
    };
    let mut co = opts.controller.clone();
    co.robot = target;
    co.bind = Some(localhost);
    let controller = Controller::bind(cfg, &co)?;

    let robot_stop = AtomicBool::new(false);
    let controller_stop = AtomicBool::new(false);
    let proxy_stop = AtomicBool::new(false);
    let direct = proxy.is_none();
    let nice = opts.link.as_ref().and_then(|l| l.nice);
    let (robot_r, controller_r, proxy_r, interrupted) = std::thread::scope(|s| {
        let rh = s.spawn(|| robot.run(&robot_stop));
        let ch = s.spawn(|| {
            let r = controller.run(&controller_stop);
            if r.is_err() {
                // No session: the robot would wait for ever.
                robot_stop.store(true, Ordering::Relaxed);
            }
            r
        });
        let ph = proxy.map(|p| {
            s.spawn(|| {
                tighten_timer_slack();
                let _ = crate::clock::apply_nice(nice);
                p.run(&proxy_stop)
            })
        });
        let mut interrupted = false;
        // Forward a cancel to both ends.
        while !(rh.is_finished() && ch.is_finished()) {
            if cancel.load(Ordering::Relaxed) && !interrupted {
                interrupted = true;
                robot_stop.store(true, Ordering::Relaxed);
                controller_stop.store(true, Ordering::Relaxed);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let r = rh.join();
        let c = ch.join();
        proxy_stop.store(true, Ordering::Relaxed);
        let p = ph.map(|h| h.join());
        (r, c, p, interrupted)
    });
    let robot = robot_r
        .map_err(|_| NetError::Panicked("robot"))?
        .map_err(NetError::Runtime)?;
    let (controller, controller_error) =
        match controller_r.map_err(|_| NetError::Panicked("controller"))? {
            Ok(r) => (Some(r), None),
            Err(e) => (None, Some(e.to_string())),
        };
    let proxy = match proxy_r {
        Some(r) => Some(r.map_err(|_| NetError::Panicked("proxy"))??),
        None => None,
    };
    Ok(NetRun {
        direct,
        robot,
        controller,
        controller_error,
        proxy,
        interrupted,
        wall_s: started.elapsed().as_secs_f64(),
    })
}
