//! `ppc robot SCENARIO --listen ADDR`: the scenario's plant in real time behind a UDP port,
//! with its robot-side observer and a watchdog (see `ppc_net::robot`). Waits for a
//! controller, runs to the scenario's `t_end` on its own clock (also when the controller
//! vanished: it then latches its safe state), and writes a record (`metrics.json` of the
//! true state, `trajectory.csv` with the controller's columns NaN, `delays.csv` of the
//! commands received, `events.csv`). Exit codes: 0 the run reached `t_end`, 2 invalid input or
//! no controller within `--wait` (nothing written), 1 internal error, 130 interrupted (a
//! partial record, marked so, is published).

use std::net::SocketAddr;

use ppc_net::robot::{Robot, RobotEnd, RobotOptions};

use crate::Failure;
use crate::net::{Common, RobotTuning, options_failure, print_summary, render_plots};
use crate::run::cancel_on_ctrl_c;

/// Arguments of `ppc robot`.
#[derive(clap::Args, Debug)]
pub(crate) struct Args {
    #[command(flatten)]
    common: Common,
    /// Address to listen on (e.g. 127.0.0.1:9002; port 0: a free port, printed at start).
    #[arg(long, value_name = "ADDR")]
    listen: SocketAddr,
    /// Wait at most this long for a controller (default: until Ctrl-C).
    #[arg(long, allow_negative_numbers = true, value_name = "SECONDS")]
    wait: Option<f64>,
    /// Skip the plots.
    #[arg(long)]
    no_plots: bool,
    #[command(flatten)]
    tuning: RobotTuning,
}

pub(crate) fn robot(args: &Args) -> Result<(), Failure> {
    let cfg = args.common.config()?;
    let mut o = RobotOptions::new(&cfg, args.listen);
    o.state_every = args.common.state_every(&cfg)?;
    args.tuning.apply(&mut o);
    o.wait = args.wait;
    o.clock = args.common.clock;
    o.spin = args.common.spin_us * 1e-6;
    o.nice = args.common.nice();
    o.key = args.common.key()?;
    o.check(&cfg).map_err(options_failure)?;
    let out = args.common.out(&cfg, "robot");
    let kind = ppc_outdir::Kind::Other("robot");
    let policy = ppc_outdir::Policy {
        force: args.common.force,
    };
    crate::run::check_output(
        &out,
        kind,
        policy,
        cfg.trajectory_bytes() as u64 + (24 << 20),
    )?;
    let robot = Robot::bind(&cfg, &o).map_err(Failure::input)?;
    let staging = crate::run::begin_output(&out, kind, policy)?;
    let cancel = cancel_on_ctrl_c("robot")?;
    let started = std::time::Instant::now();
    let report = robot.run(&cancel).map_err(crate::net::runtime_failure)?;
    let interrupted = report.end == RobotEnd::Interrupted;
    let mut files = ppc_net::record::write_run(
        staging.path(),
        &cfg,
        &report,
        None,
        None,
        false,
        interrupted,
    )
    .map_err(|e| Failure::internal(format!("writing the record: {e}")))?
    .len();
    if !args.no_plots {
        files += render_plots(staging.path(), cfg.dof(), Some(&report), None)?;
    }
    let metrics = ppc_net::record::run_metrics(&cfg, &report, None, interrupted);
    crate::run::publish(
        staging,
        &format!("robot of scenario {}", cfg.name()),
        !interrupted,
    )?;
    print_summary(
        &cfg,
        &metrics,
        Some(&report),
        None,
        started.elapsed().as_secs_f64(),
    );
    crate::net::wrote(files, &out, interrupted, "record")
}
