//! `ppc link --listen ADDR --to ADDR [--state-* ...] [--input-* ...]`: the impairment proxy.
//!
//! A controller sends to `--listen` as if it were the robot at `--to`; datagrams from the
//! controller get the `input` model, the robot's answers the `state` model. The model flags
//! are the scenario keys of `delay.state` / `delay.input` (`ppc_link::FIELD_NAMES`) with `_`
//! written `-` and the direction as a prefix: `--state-jitter`, `--input-loss-model`, ...
//! Stops after `--duration` or on Ctrl-C, prints the counters, and writes them as JSON with
//! `--stats FILE` (atomically). Exit codes: 0 stopped normally, 2 invalid input (a bad value,
//! an unreadable trace, an address that cannot be bound), 1 internal error.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use ppc_link::{Direction, JitterDistribution, LinkError, LinkParams, LossModel};
use ppc_net::{Proxy, ProxyConfig, ProxyError, ProxyStats};

use crate::Failure;

/// The model flags of one direction, `--<dir>-<field>`, from one list so that both
/// directions have the same names.
macro_rules! direction_args {
    ($name:ident, $dir:literal, $what:literal, $heading:literal) => {
        #[derive(clap::Args, Debug, Default)]
        #[command(next_help_heading = $heading)]
        pub(crate) struct $name {
            #[arg(long = concat!($dir, "-delay"), id = concat!($dir, "-delay"),
                  value_name = "SECONDS", allow_negative_numbers = true,
                  help = concat!("Base delay of ", $what, " datagrams [s]"))]
            delay: Option<f64>,
            #[arg(long = concat!($dir, "-jitter"), id = concat!($dir, "-jitter"),
                  value_name = "SECONDS", allow_negative_numbers = true,
                  help = "Jitter scale [s]: half-width (uniform), standard deviation (normal), Lomax scale (pareto)")]
            jitter: Option<f64>,
            #[arg(long = concat!($dir, "-distribution"), id = concat!($dir, "-distribution"),
                  value_name = "NAME", help = "Jitter distribution: uniform (default), normal, pareto")]
            distribution: Option<JitterDistribution>,
            #[arg(long = concat!($dir, "-pareto-shape"), id = concat!($dir, "-pareto-shape"),
                  value_name = "ALPHA", allow_negative_numbers = true,
                  help = "Pareto shape > 1 (default 3; mean tail jitter / (shape - 1))")]
            pareto_shape: Option<f64>,
            #[arg(long = concat!($dir, "-loss"), id = concat!($dir, "-loss"),
                  value_name = "P", allow_negative_numbers = true,
                  help = "Bernoulli loss probability")]
            loss: Option<f64>,
            #[arg(long = concat!($dir, "-loss-model"), id = concat!($dir, "-loss-model"),
                  value_name = "NAME", help = "Loss model: bernoulli (default), gilbert_elliott")]
            loss_model: Option<LossModel>,
            #[arg(long = concat!($dir, "-ge-p"), id = concat!($dir, "-ge-p"),
                  value_name = "P", allow_negative_numbers = true,
                  help = "Gilbert-Elliott good-to-bad probability per packet")]
            ge_p: Option<f64>,
            #[arg(long = concat!($dir, "-ge-r"), id = concat!($dir, "-ge-r"),
                  value_name = "P", allow_negative_numbers = true,
                  help = "Gilbert-Elliott bad-to-good probability per packet")]
            ge_r: Option<f64>,
            #[arg(long = concat!($dir, "-loss-good"), id = concat!($dir, "-loss-good"),
                  value_name = "P", allow_negative_numbers = true,
                  help = "Gilbert-Elliott loss probability in the good state (default 0)")]
            loss_good: Option<f64>,
            #[arg(long = concat!($dir, "-loss-bad"), id = concat!($dir, "-loss-bad"),
                  value_name = "P", allow_negative_numbers = true,
                  help = "Gilbert-Elliott loss probability in the bad state (default 1)")]
            loss_bad: Option<f64>,
            #[arg(long = concat!($dir, "-duplicate"), id = concat!($dir, "-duplicate"),
                  value_name = "P", allow_negative_numbers = true,
                  help = "Probability of a second copy (own delay draw)")]
            duplicate: Option<f64>,
            #[arg(long = concat!($dir, "-reorder"), id = concat!($dir, "-reorder"),
                  value_name = "P", allow_negative_numbers = true,
                  help = "Probability of skipping the delay (overtakes the datagrams in flight)")]
            reorder: Option<f64>,
            #[arg(long = concat!($dir, "-corrupt"), id = concat!($dir, "-corrupt"),
                  value_name = "P", allow_negative_numbers = true,
                  help = "Probability of flipping one random bit")]
            corrupt: Option<f64>,
            #[arg(long = concat!($dir, "-rate-bps"), id = concat!($dir, "-rate-bps"),
                  value_name = "BITS_PER_S", allow_negative_numbers = true,
                  help = "Link rate [bit/s]: serialisation delay and queueing")]
            rate_bps: Option<f64>,
            #[arg(long = concat!($dir, "-trace"), id = concat!($dir, "-trace"),
                  value_name = "FILE",
                  help = "Replay delays and losses from a trace (delays.csv or t,delay)")]
            trace: Option<PathBuf>,
        }

        impl $name {
            /// `base` with every field given on the command line replaced (`ppc net`: the
            /// scenario's delays, then the flags); a trace flag replaces the base's delay and
            /// loss model whole.
            pub(crate) fn overlay(&self, base: LinkParams) -> LinkParams {
                // A trace flag replaces the base's whole delay and loss model.
                let base = if self.trace.is_some() {
                    LinkParams {
                        duplicate: base.duplicate,
                        reorder: base.reorder,
                        corrupt: base.corrupt,
                        rate_bps: base.rate_bps,
                        ..LinkParams::default()
                    }
                } else {
                    base
                };
                LinkParams {
                    delay: self.delay.unwrap_or(base.delay),
                    jitter: self.jitter.unwrap_or(base.jitter),
                    distribution: self.distribution.or(base.distribution),
                    pareto_shape: self.pareto_shape.or(base.pareto_shape),
                    loss: self.loss.unwrap_or(base.loss),
                    loss_model: self.loss_model.or(base.loss_model),
                    ge_p: self.ge_p.or(base.ge_p),
                    ge_r: self.ge_r.or(base.ge_r),
                    loss_good: self.loss_good.or(base.loss_good),
                    loss_bad: self.loss_bad.or(base.loss_bad),
                    duplicate: self.duplicate.unwrap_or(base.duplicate),
                    reorder: self.reorder.unwrap_or(base.reorder),
                    corrupt: self.corrupt.unwrap_or(base.corrupt),
                    rate_bps: self.rate_bps.or(base.rate_bps),
                    trace: self.trace.clone().or(base.trace),
                }
            }

            /// Whether a delay-model flag (delay, jitter, distribution, shape, loss, loss
            /// model) was given: a scenario's trace gives way to them.
            pub(crate) fn models_delay(&self) -> bool {
                self.delay.is_some()
                    || self.jitter.is_some()
                    || self.distribution.is_some()
                    || self.pareto_shape.is_some()
                    || self.loss.is_some()
                    || self.loss_model.is_some()
            }

            /// The flags given, as `--<dir>-<field>` (for a message naming them).
            pub(crate) fn given(&self) -> Vec<String> {
                let d = &self.params();
                let set = [
                    ("delay", self.delay.is_some()),
                    ("jitter", self.jitter.is_some()),
                    ("distribution", self.distribution.is_some()),
                    ("pareto_shape", self.pareto_shape.is_some()),
                    ("loss", self.loss.is_some()),
                    ("loss_model", self.loss_model.is_some()),
                    ("ge_p", d.ge_p.is_some()),
                    ("ge_r", d.ge_r.is_some()),
                    ("loss_good", d.loss_good.is_some()),
                    ("loss_bad", d.loss_bad.is_some()),
                    ("duplicate", self.duplicate.is_some()),
                    ("reorder", self.reorder.is_some()),
                    ("corrupt", self.corrupt.is_some()),
                    ("rate_bps", self.rate_bps.is_some()),
                    ("trace", self.trace.is_some()),
                ];
                set.iter()
                    .filter(|(_, on)| *on)
                    .map(|(f, _)| format!("--{}-{}", $dir, f.replace('_', "-")))
                    .collect()
            }

            fn params(&self) -> LinkParams {
                LinkParams {
                    delay: self.delay.unwrap_or(0.0),
                    jitter: self.jitter.unwrap_or(0.0),
                    distribution: self.distribution,
                    pareto_shape: self.pareto_shape,
                    loss: self.loss.unwrap_or(0.0),
                    loss_model: self.loss_model,
                    ge_p: self.ge_p,
                    ge_r: self.ge_r,
                    loss_good: self.loss_good,
                    loss_bad: self.loss_bad,
                    duplicate: self.duplicate.unwrap_or(0.0),
                    reorder: self.reorder.unwrap_or(0.0),
                    corrupt: self.corrupt.unwrap_or(0.0),
                    rate_bps: self.rate_bps,
                    trace: self.trace.clone(),
                }
            }
        }
    };
}

direction_args!(
    StateArgs,
    "state",
    "robot-to-controller",
    "State link (robot to controller)"
);
direction_args!(
    InputArgs,
    "input",
    "controller-to-robot",
    "Input link (controller to robot)"
);

/// Arguments of `ppc link`.
#[derive(clap::Args, Debug)]
pub(crate) struct Args {
    /// Address to listen on: the controller sends here as if to the robot (e.g. 127.0.0.1:9001).
    #[arg(long, value_name = "ADDR")]
    listen: SocketAddr,
    /// The robot's address (e.g. 127.0.0.1:9002).
    #[arg(long, value_name = "ADDR")]
    to: SocketAddr,
    /// Seed of both directions' random streams (the same seed gives the same decision for each
    /// packet).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Stop after this many seconds (default: on Ctrl-C).
    #[arg(long, allow_negative_numbers = true, value_name = "SECONDS")]
    duration: Option<f64>,
    /// Also write the counters as JSON to FILE (atomically).
    #[arg(long, value_name = "FILE")]
    stats: Option<PathBuf>,
    /// Most datagrams waiting per direction; more are dropped and counted.
    #[arg(long, default_value_t = 65_536, value_name = "N")]
    queue: usize,
    /// Spin this many microseconds before each release instead of sleeping (precision against
    /// CPU time).
    #[arg(
        long,
        allow_negative_numbers = true,
        default_value_t = 200.0,
        value_name = "MICROSECONDS"
    )]
    spin_us: f64,
    // Boxed: the 30 model options would make `Command` large.
    #[command(flatten)]
    state: Box<StateArgs>,
    #[command(flatten)]
    input: Box<InputArgs>,
}

/// `--<dir>-<field>`.
fn flag(direction: Direction, field: &str) -> String {
    format!("--{direction}-{}", field.replace('_', "-"))
}

fn failure(e: ProxyError) -> Failure {
    match e {
        ProxyError::Link {
            direction,
            source: LinkError::Param(p),
        } => Failure::input(format!(
            "{} = {}: {}",
            flag(direction, p.field),
            p.value,
            p.problem
        )),
        ProxyError::Link { direction, source } => {
            Failure::input(format!("{}: {source}", flag(direction, "trace")))
        }
        e => Failure::input(e),
    }
}

fn config(args: &Args) -> Result<ProxyConfig, Failure> {
    let mut c = ProxyConfig::new(args.listen, args.to);
    c.state = args.state.params();
    c.input = args.input.params();
    c.seed = args.seed;
    c.queue_capacity = args.queue;
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(Failure::input(format!(
                "--duration = {d}: must be a finite number of seconds > 0"
            )));
        }
        c.duration = Some(Duration::from_secs_f64(d));
    }
    if !(args.spin_us.is_finite() && (0.0..=1e6).contains(&args.spin_us)) {
        return Err(Failure::input(format!(
            "--spin-us = {}: must be between 0 and 1000000",
            args.spin_us
        )));
    }
    c.spin = Duration::from_secs_f64(args.spin_us * 1e-6);
    Ok(c)
}

/// Runs the proxy until `stop` or the duration; prints and writes the counters.
fn run_until(args: &Args, stop: &AtomicBool) -> Result<ProxyStats, Failure> {
    let config = config(args)?;
    // The counters' file is written at the end: checked now, before the proxy runs.
    if let Some(path) = &args.stats {
        ppc_outdir::check_flag_file("--stats", path).map_err(crate::run::outdir_failure)?;
    }
    for (direction, params) in [
        (Direction::State, &config.state),
        (Direction::Input, &config.input),
    ] {
        for w in params.warnings() {
            eprintln!("warning: {direction} link: {w}");
        }
    }
    let proxy = Proxy::bind(config).map_err(failure)?;
    let listen = proxy.listen_addr().map_err(Failure::internal)?;
    let robot_side = proxy.robot_side_addr().map_err(Failure::internal)?;
    eprintln!(
        "ppc link: controller -> {listen} -> robot {} (from {robot_side}), seed {}{}",
        args.to,
        args.seed,
        match args.duration {
            Some(d) => format!(", for {d} s"),
            None => ", Ctrl-C to stop".to_string(),
        }
    );
    let stats = proxy.run(stop).map_err(failure)?;
    print!("{}", stats.table());
    if let Some(path) = &args.stats {
        let json = serde_json::to_string_pretty(&stats).map_err(Failure::internal)?;
        ppc_outdir::write_atomic(path, format!("{json}\n").as_bytes())
            .map_err(|e| Failure::internal(format!("cannot write {}: {e}", path.display())))?;
    }
    Ok(stats)
}

pub(crate) fn link(args: &Args) -> Result<(), Failure> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    })
    .map_err(|e| Failure::internal(format!("cannot install the Ctrl-C handler: {e}")))?;
    run_until(args, &stop).map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    fn parse(extra: &[&str]) -> Result<Args, clap::Error> {
        let mut argv = vec!["ppc-link", "--listen", "127.0.0.1:0", "--to", "127.0.0.1:9"];
        argv.extend_from_slice(extra);
        Cli::try_parse_from(argv).map(|c| c.args)
    }

    #[test]
    fn every_model_field_has_a_flag_in_both_directions() {
        let cmd = <Cli as clap::CommandFactory>::command();
        let longs: Vec<String> = cmd
            .get_arguments()
            .filter_map(|a| a.get_long().map(str::to_string))
            .collect();
        for field in ppc_link::FIELD_NAMES {
            for d in Direction::ALL {
                let f = flag(d, field);
                assert!(longs.contains(&f[2..].to_string()), "missing {f}");
            }
        }
        let model_flags = longs
            .iter()
            .filter(|l| l.starts_with("state-") || l.starts_with("input-"))
            .count();
        assert_eq!(model_flags, 2 * ppc_link::FIELD_NAMES.len());
    }

    #[test]
    fn given_names_every_flag_set() {
        let values = [
            "0.01",
            "0.001",
            "pareto",
            "2",
            "0",
            "gilbert_elliott",
            "0.1",
            "0.5",
            "0",
            "1",
            "0",
            "0",
            "0",
            "1e6",
            "x.csv",
        ];
        let mut argv = Vec::new();
        for (field, v) in ppc_link::FIELD_NAMES.iter().zip(values) {
            argv.push(flag(Direction::Input, field));
            argv.push(v.to_string());
        }
        let argv: Vec<&str> = argv.iter().map(String::as_str).collect();
        let a = parse(&argv).unwrap();
        let want: Vec<String> = ppc_link::FIELD_NAMES
            .iter()
            .map(|f| flag(Direction::Input, f))
            .collect();
        assert_eq!(a.input.given(), want);
        assert!(a.state.given().is_empty());
    }

    #[test]
    fn flags_build_the_same_params_as_the_scenario_keys() {
        let a = parse(&[
            "--state-delay",
            "0.008",
            "--state-jitter",
            "0.002",
            "--state-distribution",
            "pareto",
            "--state-pareto-shape",
            "2.5",
            "--state-duplicate",
            "0.01",
            "--state-rate-bps",
            "1e6",
            "--input-loss-model",
            "gilbert_elliott",
            "--input-ge-p",
            "0.05",
            "--input-ge-r",
            "0.5",
            "--input-loss-bad",
            "0.9",
            "--input-loss-good",
            "0.001",
            "--input-reorder",
            "0.02",
            "--input-corrupt",
            "0.001",
            "--seed",
            "7",
        ])
        .unwrap();
        let state: LinkParams = toml::from_str(
            "delay = 0.008\njitter = 0.002\ndistribution = \"pareto\"\npareto_shape = 2.5\n\
             duplicate = 0.01\nrate_bps = 1e6\n",
        )
        .unwrap();
        let input: LinkParams = toml::from_str(
            "loss_model = \"gilbert_elliott\"\nge_p = 0.05\nge_r = 0.5\nloss_bad = 0.9\n\
             loss_good = 0.001\nreorder = 0.02\ncorrupt = 0.001\n",
        )
        .unwrap();
        assert_eq!(a.state.params(), state);
        assert_eq!(a.input.params(), input);
        let c = config(&a).unwrap_or_else(|f| panic!("{}", f.message));
        assert_eq!((c.seed, c.duration), (7, None));
        assert_eq!(parse(&[]).unwrap().state.params(), LinkParams::default());
        let e = parse(&["--state-distribution", "gauss"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("expected one of uniform, normal, pareto"), "{e}");
    }

    #[test]
    fn bad_values_name_the_flag() {
        let run = |extra: &[&str]| {
            let a = parse(extra).unwrap();
            run_until(&a, &AtomicBool::new(true)).unwrap_err()
        };
        let f = run(&["--input-jitter", "-0.001"]);
        assert_eq!(f.code, 2);
        assert!(
            f.message
                .starts_with("--input-jitter = -0.001: must be a finite number >= 0"),
            "{}",
            f.message
        );
        let f = run(&["--state-ge-p", "0.1"]);
        assert!(
            f.message
                .starts_with("--state-ge-p = 0.1: is only used with"),
            "{}",
            f.message
        );
        let f = run(&["--state-trace", "/nonexistent/delays.csv"]);
        assert!(
            f.message
                .starts_with("--state-trace: /nonexistent/delays.csv"),
            "{}",
            f.message
        );
        let f = run(&["--duration", "0"]);
        assert!(f.message.starts_with("--duration = 0"), "{}", f.message);
    }

    #[test]
    fn runs_for_its_duration_and_writes_the_stats() {
        let dir = tempfile::tempdir().unwrap();
        let stats = dir.path().join("stats.json");
        let a = parse(&[
            "--duration",
            "0.2",
            "--seed",
            "3",
            "--stats",
            stats.to_str().unwrap(),
            "--state-delay",
            "0.001",
        ])
        .unwrap();
        let s = run_until(&a, &AtomicBool::new(false)).unwrap_or_else(|f| panic!("{}", f.message));
        assert!(s.elapsed_s >= 0.2);
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        assert_eq!(v["seed"], 3);
        assert_eq!(v["input"]["received"], 0);
        assert_eq!(v["state"]["dropped"]["queue_full"], 0);
        assert!(v["state"]["lateness"]["p99_us"].is_number());
    }
}
