//! `ppc`: simulate prescribed performance control of a manipulator over delayed links.
//!
//! Thin: arguments are parsed here, everything else is done by the libraries. Exit codes:
//! 0 the command completed (a run that left the funnel is a result, not a failure), 2 invalid
//! input, 1 internal error.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use ppc_sim::ScenarioError;

mod controller;
mod dynamics;
mod init;
mod key;
mod link;
mod margin;
mod net;
mod reproduce;
mod robot;
mod run;
mod sweep;
mod tune;

#[derive(Parser)]
#[command(
    name = "ppc",
    version,
    about = "Prescribed performance control of robot manipulators under state and input delays"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scenario and write trajectory.csv, metrics.json, scenario.toml and plots.
    Run {
        /// Scenario file (TOML). Without it, the paper's Delay-1 scenario runs.
        scenario: Option<PathBuf>,
        /// Output directory [default: runs/NAME, NAME the scenario's name].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a key: --set sim.t_end=5 --set controller.k_position=[3,0.25].
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Skip the plots.
        #[arg(long)]
        no_plots: bool,
        /// Also rerun at dt/2 ... dt/2^K (t_end, the control period and the recording
        /// interval kept in time) and write refine.json: whether the outcome (inside the
        /// funnel, or left it and when) is stable under refinement.
        #[arg(long, value_name = "K")]
        refine: Option<u32>,
        /// Replace an output directory that holds files other than an earlier ppc output
        /// (they are moved aside to DIR.replaced-N, never deleted).
        #[arg(long)]
        force: bool,
    },
    /// Validate a scenario and print it resolved (every default filled in).
    Check {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Override a key, as for `run`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Redraw the plots of an earlier run from its trajectory.csv.
    Plot {
        /// A directory written by `ppc run`.
        run_dir: PathBuf,
    },
    /// Run a parameter sweep (a sweep file over a base scenario) and write results.csv.
    Sweep(sweep::Args),
    /// Write a complete, commented scenario for a robot (a URDF or a built-in), every per-joint
    /// value derived from its model, and run it once (--tune: improve its gains).
    Init(init::Args),
    /// Print a robot's M, C, G, C qd + G (and, with --tau, qdd) at one state, as JSON.
    Dynamics(dynamics::Args),
    /// Regenerate every figure and table of the paper, ours beside the paper's, and a report.
    Reproduce(reproduce::Args),
    /// Relay UDP between a controller and a robot, impairing each direction (delay, jitter,
    /// loss, bursts, duplicates, reordering, corruption, rate, traces).
    Link(link::Args),
    /// Run a scenario's plant in real time behind a UDP port: robot-side observer, states
    /// published, the newest command applied, a watchdog (hold, then a latched safe state).
    Robot(robot::Args),
    /// Run a scenario's controller in real time against `ppc robot` (directly or through
    /// `ppc link`): tau_s measured from stamps, deadlines and misses reported.
    Controller(controller::Args),
    /// Run robot, link and controller on 127.0.0.1 in real time and write a run directory
    /// (metrics with a link section, trajectory, delays.csv, plots).
    Net(net::Args),
    /// Make the key of an authenticated link: `ppc key new FILE` (32 random bytes, mode 0600).
    Key(key::Args),
    /// The largest value of a key (a delay, its bound, the control period, a gain...) for which
    /// the run keeps its funnel, by a deterministic parallel bisection; writes margin.json.
    Margin(margin::Args),
    /// Tune the PPC gains (Nelder-Mead in log-space) for a tracking-and-effort cost with the
    /// funnel held over delay cases; writes the tuned scenario, tune.json and a plot.
    Tune(tune::Args),
}

/// An error with its exit code.
pub(crate) struct Failure {
    pub(crate) code: u8,
    pub(crate) message: String,
}

impl Failure {
    pub(crate) fn input(message: impl std::fmt::Display) -> Failure {
        Failure {
            code: 2,
            message: message.to_string(),
        }
    }
    /// An internal failure (exit 1). A full disk (`ENOSPC`, the OS's "No space left on
    /// device" somewhere in the message) is said in plain words, with what it left behind.
    pub(crate) fn internal(message: impl std::fmt::Display) -> Failure {
        let mut message = message.to_string();
        if message.contains("(os error 28)") || message.contains("No space left on device") {
            message.push_str(
                "\n       the disk is full (the file system that holds the output): nothing was published, an earlier output there is as it was; free some space and run again",
            );
        }
        Failure { code: 1, message }
    }
}

impl From<ScenarioError> for Failure {
    fn from(e: ScenarioError) -> Failure {
        Failure::input(e)
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            scenario,
            out,
            set,
            no_plots,
            refine,
            force,
        } => run::run(scenario.as_deref(), out, &set, !no_plots, force, refine),
        Command::Check { scenario, set } => run::check(&scenario, &set),
        Command::Plot { run_dir } => run::plot(&run_dir),
        Command::Sweep(args) => sweep::sweep(&args),
        Command::Dynamics(args) => dynamics::dynamics(&args),
        Command::Init(args) => init::init(&args),
        Command::Reproduce(args) => reproduce::reproduce(&args),
        Command::Link(args) => link::link(&args),
        Command::Robot(args) => robot::robot(&args),
        Command::Controller(args) => controller::controller(&args),
        Command::Net(args) => net::net(&args),
        Command::Key(args) => key::key(&args),
        Command::Margin(args) => margin::margin(&args),
        Command::Tune(args) => tune::tune(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}
