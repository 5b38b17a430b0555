//! `ppc controller SCENARIO --robot ADDR`: the scenario's controller component in real time
//! against a robot (see `ppc_net::controller`): hand-shakes, runs at the control period to
//! `t_end` (or a funnel exit, or a lost link), and writes a record (`updates.csv` of every
//! update, `controller.json` with its status and link counters, `delays.csv` of the states
//! received, `events.csv`). Exit codes: 0 the run ended (a funnel exit or a lost link is a
//! result), 2 invalid input, a refused handshake or no robot (nothing written), 1 internal
//! error, 130 interrupted (a partial record, marked so, is published).

use std::net::SocketAddr;

use ppc_net::controller::{Controller, ControllerEnd, ControllerOptions};

use crate::Failure;
use crate::net::{Common, ControllerTuning, options_failure};
use crate::run::cancel_on_ctrl_c;

/// Arguments of `ppc controller`.
#[derive(clap::Args, Debug)]
pub(crate) struct Args {
    #[command(flatten)]
    common: Common,
    /// The robot's address (or the link's --listen address).
    #[arg(long, value_name = "ADDR")]
    robot: SocketAddr,
    /// Wait at most this long for the robot's handshake reply.
    #[arg(
        long,
        allow_negative_numbers = true,
        default_value_t = 5.0,
        value_name = "SECONDS"
    )]
    connect_timeout: f64,
    #[command(flatten)]
    tuning: ControllerTuning,
}

pub(crate) fn controller(args: &Args) -> Result<(), Failure> {
    let cfg = args.common.config()?;
    let mut o = ControllerOptions::new(&cfg, args.robot);
    o.state_every = args.common.state_every(&cfg)?;
    o.connect_timeout = args.connect_timeout;
    o.clock = args.common.clock;
    o.spin = args.common.spin_us * 1e-6;
    o.nice = args.common.nice();
    o.key = args.common.key()?;
    if let Some(s) = args.tuning.state_timeout {
        o.state_timeout = s;
    }
    o.check().map_err(options_failure)?;
    let out = args.common.out(&cfg, "controller");
    let kind = ppc_outdir::Kind::Other("controller");
    let policy = ppc_outdir::Policy {
        force: args.common.force,
    };
    crate::run::check_output(&out, kind, policy, controller_bytes(&cfg, o.state_every))?;
    let controller = Controller::bind(&cfg, &o).map_err(Failure::input)?;
    let staging = crate::run::begin_output(&out, kind, policy)?;
    let cancel = cancel_on_ctrl_c("controller")?;
    let report = controller
        .run(&cancel)
        .map_err(crate::net::runtime_failure)?;
    let interrupted = report.end == ControllerEnd::Interrupted;
    let files = ppc_net::record::write_controller_run(staging.path(), &cfg, &report)
        .map_err(|e| Failure::internal(format!("writing the record: {e}")))?
        .len();
    crate::run::publish(
        staging,
        &format!("controller of scenario {}", cfg.name()),
        !interrupted,
    )?;
    println!("scenario {}", cfg.name());
    println!("status  {}", report.end.status());
    if let Some(m) = &report.message {
        println!("        {m}");
    }
    let (l, k, t) = (
        report.lateness.summary(),
        report.compute.summary(),
        report.tau_s.summary(),
    );
    println!(
        "control {} updates to t = {:.4} s, {} deadline misses; lateness p50 {:.0} us, p99 {:.0} us, max {:.0} us; compute p50 {:.1} us, p99 {:.1} us",
        report.updates,
        report.t_last,
        report.deadline_misses,
        l.p50_s * 1e6,
        l.p99_s * 1e6,
        l.max_s * 1e6,
        k.p50_s * 1e6,
        k.p99_s * 1e6
    );
    println!(
        "tau_s   p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms; states received {}, lost {}, reordered {}",
        t.p50_s * 1e3,
        t.p99_s * 1e3,
        t.max_s * 1e3,
        report.states_received.received,
        report.sequence_gaps,
        report.states_received.reordered
    );
    let rj = &report.inbound.rejects;
    println!(
        "auth    {}: {} datagram(s) rejected ({} unauthenticated, {} bad_mac, {} replay, {} unexpected_mac, {} out_of_window) from {}",
        report.auth.mac,
        rj.authentication() + rj.out_of_window,
        rj.unauthenticated,
        rj.bad_mac,
        rj.replay,
        rj.unexpected_mac,
        rj.out_of_window,
        report.auth.sources_line()
    );
    crate::net::wrote(files, &out, interrupted, "record")
}

/// The estimate of a controller's record \[bytes\]: `updates.csv` (one row per update, 25
/// bytes a value), `delays.csv` (64 bytes per state received) and the small files.
fn controller_bytes(cfg: &ppc_sim::Config, state_every: u64) -> u64 {
    let updates = cfg.steps() / cfg.control_every().max(1) + 2;
    let width = ppc_net::controller::ControllerReport::columns(cfg.dof()).len() as u64;
    let states = cfg.steps() / state_every.max(1) + 16;
    updates * width * ppc_sim::config::CSV_BYTES_PER_VALUE as u64 + states * 64 + (1 << 20)
}
