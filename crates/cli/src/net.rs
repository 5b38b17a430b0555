//! `ppc net SCENARIO [link options]`: the robot, the impairment proxy and the controller on
//! 127.0.0.1 (three threads, ephemeral ports), the scenario's `t_end` in real time, then a
//! run directory like `ppc run`'s. Also what `ppc robot` and `ppc controller` share.
//!
//! The link's defaults come from the scenario's delay keys: a constant `tau_s` is a constant
//! delay on the state direction, a constant `tau_u` on the input direction, a sine a
//! `t,delay` trace sampled every millisecond (written into the run as
//! `link-state-trace.csv` / `link-input-trace.csv`) replayed on the task's clock; the
//! `--state-*` / `--input-*` flags override field by field (a delay-model flag replaces a
//! sine's trace). Exit codes: 0 the run ended (a funnel exit or a lost link is a result), 2
//! invalid input (nothing written), 1 internal error, 130 interrupted (a partial run,
//! marked so, is published).

use std::path::{Path, PathBuf};
use std::time::Duration;

use ppc_link::{Direction, LinkError, LinkParams};
use ppc_net::clock::ClockMode;
use ppc_net::controller::ControllerReport;
use ppc_net::histogram::Histogram;
use ppc_net::loopback::{LinkSetup, NetOptions, run_loopback, scenario_link};
use ppc_net::robot::{RobotOptions, RobotReport};
use ppc_net::runtime::{OptionError, steps_of_period};
use ppc_sim::{Config, RunMetrics};

use crate::Failure;
use crate::run::{INTERRUPTED, cancel_on_ctrl_c};

/// The options `ppc robot`, `ppc controller` and `ppc net` share.
#[derive(clap::Args, Debug)]
pub(crate) struct Common {
    /// Scenario file (TOML). Without it, the paper's Delay-1 scenario.
    pub(crate) scenario: Option<PathBuf>,
    /// Output directory [default: runs/NAME-net, runs/NAME-robot, runs/NAME-controller].
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Override a key: --set sim.t_end=2 --set sim.control_period=0.001.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub(crate) set: Vec<String>,
    /// Replace an output directory that holds files other than an earlier ppc output (they
    /// are moved aside to DIR.replaced-N, never deleted).
    #[arg(long)]
    pub(crate) force: bool,
    /// Seconds between two published states, a whole number of plant steps [default: the
    /// control period]. The robot and the controller must agree (checked at the handshake).
    #[arg(long, allow_negative_numbers = true, value_name = "SECONDS")]
    pub(crate) state_period: Option<f64>,
    /// shared: both ends read this host's CLOCK_MONOTONIC; estimated: the offset is estimated
    /// from round trips (across hosts; off by (tau_s - tau_u) / 2 on an asymmetric link).
    #[arg(long, default_value = "shared", value_name = "MODE")]
    pub(crate) clock: ClockMode,
    /// Poll without sleeping this many microseconds before each deadline (precision against
    /// CPU time).
    #[arg(
        long,
        allow_negative_numbers = true,
        default_value_t = 0.0,
        value_name = "MICROSECONDS"
    )]
    pub(crate) spin_us: f64,
    /// The nice value of the real-time threads: a negative one lets them preempt busy
    /// processes when they wake (needs root or CAP_SYS_NICE; otherwise a note and the default
    /// priority). 0 leaves the priority alone.
    #[arg(long, default_value_t = -10, allow_negative_numbers = true, value_name = "N",
          value_parser = clap::value_parser!(i32).range(-20..=19))]
    pub(crate) nice: i32,
    /// The key of an authenticated link (`ppc key new FILE`; the same file at both ends, mode
    /// 0600): every datagram carries an HMAC-SHA256 tag and sessions open by a
    /// challenge-response. Without it the link is unauthenticated (a dedicated network only).
    #[arg(long, value_name = "FILE")]
    pub(crate) key_file: Option<PathBuf>,
}

impl Common {
    /// The key of `--key-file` (exit 2 naming the file if it is missing, short, long or
    /// readable by group or others).
    pub(crate) fn key(&self) -> Result<Option<ppc_net::Key>, Failure> {
        self.key_file
            .as_deref()
            .map(|p| ppc_net::Key::read_file(p).map_err(Failure::input))
            .transpose()
    }

    /// The nice value, if one is to be set.
    pub(crate) fn nice(&self) -> Option<i32> {
        (self.nice != 0).then_some(self.nice)
    }

    /// The validated scenario.
    pub(crate) fn config(&self) -> Result<Config, Failure> {
        Ok(Config::load(&self.source()?)?)
    }

    /// The scenario's source (the file, or the built-in one, with the `--set` overrides).
    pub(crate) fn source(&self) -> Result<ppc_sim::Source, Failure> {
        crate::run::source(self.scenario.as_deref(), &self.set)
    }

    /// The state period in plant steps.
    pub(crate) fn state_every(&self, cfg: &Config) -> Result<u64, Failure> {
        match self.state_period {
            None => Ok(cfg.control_every()),
            Some(p) => steps_of_period(p, cfg.dt()).ok_or_else(|| {
                Failure::input(format!(
                    "--state-period = {p}: must be a whole, positive number of plant steps (dt = {} s)",
                    cfg.dt()
                ))
            }),
        }
    }

    /// `--out`, or `runs/<name>-<suffix>`.
    pub(crate) fn out(&self, cfg: &Config, suffix: &str) -> PathBuf {
        self.out
            .clone()
            .unwrap_or_else(|| Path::new("runs").join(format!("{}-{suffix}", cfg.name())))
    }
}

/// Option problems as one input failure, one per line.
pub(crate) fn options_failure(e: Vec<OptionError>) -> Failure {
    Failure::input(
        e.iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join("\n       "),
    )
}

/// A runtime's error as a failure: the user's input (addresses, mismatched ends, no answer)
/// exits 2 with nothing written, anything else is internal.
pub(crate) fn runtime_failure(e: ppc_net::runtime::RuntimeError) -> Failure {
    if e.is_input() {
        Failure::input(format!("{e}; nothing was written"))
    } else {
        Failure::internal(e)
    }
}

/// The watchdog and lead-in options of the robot.
#[derive(clap::Args, Debug)]
#[command(next_help_heading = "Robot")]
pub(crate) struct RobotTuning {
    /// Hold the last command (flagged) after this long without a fresh one [default: 3
    /// control periods].
    #[arg(long, allow_negative_numbers = true, value_name = "SECONDS")]
    pub(crate) hold: Option<f64>,
    /// Latch the safe state (zero torque and joint damping, until the controller hand-shakes
    /// again) after this long without a fresh command.
    #[arg(
        long,
        allow_negative_numbers = true,
        default_value_t = 0.02,
        value_name = "SECONDS"
    )]
    pub(crate) timeout: f64,
    /// Joint damping of the safe state [N m s/rad].
    #[arg(
        long,
        allow_negative_numbers = true,
        default_value_t = 2.0,
        value_name = "NMS_PER_RAD"
    )]
    pub(crate) damping: f64,
    /// Lead-in from the handshake to t = 0: the initial state is published meanwhile
    /// (the simulator's pre-history).
    #[arg(
        long,
        allow_negative_numbers = true,
        default_value_t = 0.1,
        value_name = "SECONDS"
    )]
    pub(crate) lead: f64,
}

impl RobotTuning {
    pub(crate) fn apply(&self, o: &mut RobotOptions) {
        if let Some(h) = self.hold {
            o.hold = h;
        }
        o.timeout = self.timeout;
        o.damping = self.damping;
        o.lead = self.lead;
    }
}

/// The controller's state timeout.
#[derive(clap::Args, Debug)]
#[command(next_help_heading = "Controller")]
pub(crate) struct ControllerTuning {
    /// Stop commanding when the newest state is older than this, or when no state at all has
    /// arrived this long after t = 0 [default: the scenario's largest tau_s + 0.02; ppc net:
    /// its link's].
    #[arg(long, allow_negative_numbers = true, value_name = "SECONDS")]
    pub(crate) state_timeout: Option<f64>,
}

/// Arguments of `ppc net`.
#[derive(clap::Args, Debug)]
pub(crate) struct Args {
    #[command(flatten)]
    common: Common,
    /// Connect the controller to the robot directly: no link, no delays.
    #[arg(long)]
    no_link: bool,
    /// Seed of the link's random streams (the same seed: the same decision for each packet).
    /// Default: the seed of the scenario's random link (`delay.*.seed`, else `noise.seed`),
    /// so that a scenario's `kind = "random"` link is the same packets in `ppc run` and
    /// here; 0 when the scenario's delays are not random.
    #[arg(long)]
    seed: Option<u64>,
    /// The link scheduler's spin before each release, in microseconds (precision against CPU
    /// time).
    #[arg(
        long,
        allow_negative_numbers = true,
        default_value_t = 0.0,
        value_name = "MICROSECONDS"
    )]
    link_spin_us: f64,
    /// Skip the plots.
    #[arg(long)]
    no_plots: bool,
    /// Run the link without a key (no tags, as on a dedicated network). By default `ppc net`
    /// authenticates with a key generated for the run and kept in memory (never written),
    /// or the one of --key-file.
    #[arg(long, conflicts_with = "key_file")]
    unauthenticated: bool,
    #[command(flatten)]
    robot: RobotTuning,
    #[command(flatten)]
    controller: ControllerTuning,
    #[command(flatten)]
    state: Box<crate::link::StateArgs>,
    #[command(flatten)]
    input: Box<crate::link::InputArgs>,
}

/// The estimate of the plots, the delays and the small files of a run \[bytes\].
const EXTRA_BYTES: u64 = 24 * 1024 * 1024;
/// Most trajectory rows drawn (longer runs are decimated for the plots).
const MAX_PLOT_ROWS: usize = ppc_run::MAX_PLOT_ROWS as usize;

fn link_failure(direction: Direction, e: LinkError) -> Failure {
    match e {
        LinkError::Param(p) => Failure::input(format!(
            "--{direction}-{} = {}: {}",
            p.field.replace('_', "-"),
            p.value,
            p.problem
        )),
        other => Failure::input(format!("--{direction}-trace: {other}")),
    }
}

/// The link parameters of one direction: the scenario's delay, then the flags.
fn direction_params(
    direction: Direction,
    scenario: LinkParams,
    models_delay: bool,
    overlay: impl Fn(LinkParams) -> LinkParams,
    seed: u64,
) -> Result<LinkParams, Failure> {
    let mut base = scenario;
    if models_delay && base.trace.is_some() {
        eprintln!(
            "note: the scenario's sine delay on the {direction} direction is replaced by the --{direction}-* delay flags"
        );
        base.trace = None;
    }
    let p = overlay(base);
    ppc_link::Impairment::new(&p, seed, direction).map_err(|e| link_failure(direction, e))?;
    for w in p.warnings() {
        eprintln!("warning: {direction} link: {w}");
    }
    Ok(p)
}

pub(crate) fn net(args: &Args) -> Result<(), Failure> {
    let cfg = args.common.config()?;
    let state_every = args.common.state_every(&cfg)?;
    let localhost = std::net::SocketAddr::from(([127, 0, 0, 1], 0));
    let key = match args.common.key()? {
        Some(k) => Some(k),
        None if args.unauthenticated => None,
        None => Some(ppc_net::Key::generate().map_err(Failure::internal)?),
    };
    let mut ro = RobotOptions::new(&cfg, localhost);
    ro.key = key.clone();
    ro.state_every = state_every;
    args.robot.apply(&mut ro);
    ro.clock = args.common.clock;
    ro.spin = args.common.spin_us * 1e-6;
    ro.nice = args.common.nice();
    let mut co = ppc_net::controller::ControllerOptions::new(&cfg, localhost);
    co.key = key;
    co.state_every = state_every;
    co.clock = args.common.clock;
    co.spin = args.common.spin_us * 1e-6;
    co.nice = args.common.nice();
    if let Some(s) = args.controller.state_timeout {
        co.state_timeout = s;
    }
    let mut problems = ro.check(&cfg).err().unwrap_or_default();
    // Options both ends share (--spin-us, --state-period) are reported once.
    for p in co.check().err().unwrap_or_default() {
        if !problems.contains(&p) {
            problems.push(p);
        }
    }
    if !(args.link_spin_us.is_finite() && (0.0..=10_000.0).contains(&args.link_spin_us)) {
        problems.push(OptionError::new(
            "link-spin-us",
            args.link_spin_us,
            "must be between 0 and 10000 microseconds",
        ));
    }
    if args.no_link {
        // Flags of a link that is not there would be ignored: refused, not dropped.
        let mut given = args.state.given();
        given.extend(args.input.given());
        if args.seed.is_some() {
            given.push("--seed".into());
        }
        if args.link_spin_us != 0.0 {
            given.push("--link-spin-us".into());
        }
        if !given.is_empty() {
            problems.push(OptionError::new(
                "no-link",
                given.join(" "),
                "connects the controller to the robot directly, without a link: these link options would be ignored; remove them, or drop --no-link",
            ));
        }
    } else {
        // The handshake crosses the link too: a base delay and jitter (and the serialisation
        // of a handshake datagram at --*-rate-bps) that outlast --connect-timeout would leave
        // it unanswered (a sine's peak is bounded by the scenario's own checks).
        let dry = |m: &ppc_sim::DelayModel| match m {
            ppc_sim::DelayModel::Packets(p) => p.params().clone(),
            ppc_sim::DelayModel::Continuous(ppc_sim::signals::Delay::Constant(v)) => LinkParams {
                delay: *v,
                ..LinkParams::default()
            },
            ppc_sim::DelayModel::Continuous(_) => LinkParams::default(),
        };
        let tag = if ro.key.is_some() {
            ppc_net::auth::TAG_LEN
        } else {
            0
        };
        let hello = ppc_net::codec::HEADER_LEN
            + ppc_net::codec::HELLO_PAYLOAD_LEN
            + tag
            + ppc_net::codec::CRC_LEN;
        for (names, p) in [
            (
                ["state-delay", "state-jitter", "state-rate-bps"],
                args.state.overlay(dry(cfg.tau_s())),
            ),
            (
                ["input-delay", "input-jitter", "input-rate-bps"],
                args.input.overlay(dry(cfg.tau_u())),
            ),
        ] {
            let serialisation = p.serialisation(hello);
            let worst = p.delay + p.jitter + serialisation;
            // The flag to blame: the largest part of the sum.
            let (name, value) = if serialisation > p.delay.max(p.jitter) {
                (names[2], p.rate_bps.unwrap_or(f64::INFINITY))
            } else if p.jitter > p.delay {
                (names[1], p.jitter)
            } else {
                (names[0], p.delay)
            };
            if worst.is_nan() || worst >= co.connect_timeout {
                problems.push(OptionError::new(
                    name,
                    ppc_link::number(value),
                    format!(
                        "the delay plus the jitter plus the serialisation of a {hello}-byte handshake ({} s in all) must stay below --connect-timeout ({} s): the handshake crosses the link too",
                        ppc_sim::config::fmt(worst),
                        co.connect_timeout
                    ),
                ));
            }
        }
    }
    if !problems.is_empty() {
        return Err(options_failure(problems));
    }
    let out = args.common.out(&cfg, "net");
    let policy = ppc_outdir::Policy {
        force: args.common.force,
    };
    let delays_bytes = (2 * (cfg.steps() / state_every.min(cfg.control_every()) + 16)) * 64;
    crate::run::check_output(
        &out,
        ppc_outdir::Kind::Net,
        policy,
        cfg.trajectory_bytes() as u64 + delays_bytes + EXTRA_BYTES,
    )?;
    let staging = crate::run::begin_output(&out, ppc_outdir::Kind::Net, policy)?;
    let seed = args.seed.unwrap_or_else(|| {
        [cfg.tau_s(), cfg.tau_u()]
            .into_iter()
            .filter_map(|d| d.packets())
            .find(|p| p.kind() == "random")
            .map_or(0, |p| p.seed())
    });
    let link = if args.no_link {
        None
    } else {
        let trace_dt = cfg.control_period().min(1e-3);
        let base = |delay, name: &str| {
            scenario_link(
                delay,
                cfg.t_end(),
                ro.lead + 0.5,
                trace_dt,
                &staging.path().join(name),
            )
            .map_err(|e| Failure::internal(format!("writing {name}: {e}")))
        };
        let state = direction_params(
            Direction::State,
            base(cfg.tau_s(), "link-state-trace.csv")?,
            args.state.models_delay(),
            |b| args.state.overlay(b),
            seed,
        )?;
        let input = direction_params(
            Direction::Input,
            base(cfg.tau_u(), "link-input-trace.csv")?,
            args.input.models_delay(),
            |b| args.input.overlay(b),
            seed,
        )?;
        // The link as `ppc run` would take it: the same validation (trace spans, delay
        // lengths, the dry run over the horizon), and the default --state-timeout from its
        // largest state age.
        let flags = [args.state.given(), args.input.given()];
        let linked = link_config(&args.common, &cfg, [&state, &input], seed, &flags)?;
        if args.controller.state_timeout.is_none() {
            co.state_timeout =
                ppc_net::controller::ControllerOptions::new(&linked, localhost).state_timeout;
            co.check().map_err(options_failure)?;
        }
        // No state can arrive fresh when every one is older than --state-timeout.
        let least = state.least_delay(ppc_sim::packets::state_datagram_len(cfg.dof()));
        if least >= co.state_timeout {
            return Err(Failure::input(format!(
                "--state-timeout = {} s: every state takes at least {} s over this link (its delay, the least jitter draw and the serialisation of a {}-byte state at --state-rate-bps), so none could arrive in time and the run would end link_lost at once; raise --state-timeout above {} s, or shorten --state-delay / raise --state-rate-bps; nothing was written",
                ppc_sim::config::fmt(co.state_timeout),
                ppc_sim::config::fmt(least),
                ppc_sim::packets::state_datagram_len(cfg.dof()),
                ppc_sim::config::fmt(least)
            )));
        }
        Some(LinkSetup {
            state,
            input,
            seed,
            spin: Duration::from_secs_f64(args.link_spin_us * 1e-6),
            nice: args.common.nice(),
        })
    };
    let cancel = cancel_on_ctrl_c("networked run")?;
    let opts = NetOptions {
        robot: ro,
        controller: co,
        link,
        start_delay: 0.5,
    };
    eprintln!(
        "ppc net: {} on 127.0.0.1 ({}), {} s in real time",
        cfg.name(),
        if opts.link.is_some() {
            "robot <- link -> controller"
        } else {
            "robot <-> controller, no link"
        },
        cfg.t_end()
    );
    let run = run_loopback(&cfg, &opts, &cancel).map_err(|e| match e {
        ppc_net::loopback::NetError::Runtime(r) if r.is_input() => Failure::input(r),
        other => Failure::internal(other),
    })?;
    if let (Some(e), false) = (&run.controller_error, run.interrupted) {
        return Err(Failure::internal(format!(
            "the controller could not start: {e}"
        )));
    }
    let mut files = ppc_net::record::write_run(
        staging.path(),
        &cfg,
        &run.robot,
        run.controller.as_ref(),
        run.proxy.as_ref(),
        run.direct,
        run.interrupted,
    )
    .map_err(|e| Failure::internal(format!("writing the run: {e}")))?
    .len();
    files += std::fs::read_dir(staging.path())
        .map(|d| {
            d.flatten()
                .filter(|e| e.file_name().to_string_lossy().starts_with("link-"))
                .count()
        })
        .unwrap_or(0);
    if !args.no_plots {
        files += render_plots(
            staging.path(),
            cfg.dof(),
            Some(&run.robot),
            run.controller.as_ref(),
        )?;
    }
    let metrics =
        ppc_net::record::run_metrics(&cfg, &run.robot, run.controller.as_ref(), run.interrupted);
    crate::run::publish(
        staging,
        &format!("scenario {} over the network", cfg.name()),
        !run.interrupted,
    )?;
    print_summary(
        &cfg,
        &metrics,
        Some(&run.robot),
        run.controller.as_ref(),
        run.wall_s,
    );
    wrote(files, &out, run.interrupted, "run")
}

/// The scenario with each direction's delay replaced by its link (`[delay.state]`,
/// `[delay.input]` as packetised tables, the input's `bound` and the state's `max_age`
/// kept), validated as `ppc run` validates a scenario: `ppc net` accepts exactly the links
/// `ppc run` accepts. A problem with a key set by a flag (`flags`: the `--state-*`, then the
/// `--input-*` given) is reported at the flag.
fn link_config(
    common: &Common,
    cfg: &Config,
    links: [&LinkParams; 2],
    seed: u64,
    flags: &[Vec<String>; 2],
) -> Result<Config, Failure> {
    let src = common.source()?;
    let mut scenario = cfg.scenario().clone();
    let (state, input) = (&scenario.delay.state, &scenario.delay.input);
    // A flag's trace is relative to the current directory, a table's to the scenario file:
    // absolute here.
    let absolute = |p: &LinkParams| LinkParams {
        trace: p
            .trace
            .as_ref()
            .map(|t| std::path::absolute(t).unwrap_or_else(|_| t.clone())),
        ..p.clone()
    };
    let mut st = ppc_sim::scenario::DelaySpec::packets(&absolute(links[0]), seed);
    st.max_age = state.max_age;
    let mut inp = ppc_sim::scenario::DelaySpec::packets(&absolute(links[1]), seed);
    inp.bound = input.bound;
    scenario.delay.state = st;
    scenario.delay.input = inp;
    Config::from_scenario(scenario, &src).map_err(|e| match e {
        ppc_sim::ScenarioError::Invalid { problems, .. } => {
            let lines: Vec<String> = problems
                .into_iter()
                .map(|mut p| {
                    for (direction, given) in ["state", "input"].iter().zip(flags) {
                        let field = p
                            .key
                            .strip_prefix(&format!("delay.{direction}."))
                            .map(|f| format!("--{direction}-{}", f.replace('_', "-")));
                        if let Some(flag) = field.filter(|f| given.contains(f)) {
                            p.key = flag;
                            p.location = None;
                        }
                    }
                    format!("  - {p}")
                })
                .collect();
            Failure::input(format!(
                "the link (the scenario's delays with the --state-* / --input-* options) is refused, as `ppc run` would refuse it; nothing was written:\n{}",
                lines.join("\n")
            ))
        }
        other => Failure::input(other),
    })
}

/// The end of a networked command: the files written; exit code 130 when it was interrupted
/// (its output, marked partial, is published all the same).
pub(crate) fn wrote(
    files: usize,
    out: &Path,
    interrupted: bool,
    what: &str,
) -> Result<(), Failure> {
    println!("wrote   {files} files to {}", out.display());
    if interrupted {
        return Err(Failure {
            code: INTERRUPTED,
            message: format!(
                "interrupted: a partial {what} (marked partial) was published in {}",
                out.display()
            ),
        });
    }
    Ok(())
}

/// The run's plots (`ppc run`'s, from `trajectory.csv`) and the delay histogram; returns the
/// number of files written.
pub(crate) fn render_plots(
    dir: &Path,
    n: usize,
    robot: Option<&RobotReport>,
    controller: Option<&ControllerReport>,
) -> Result<usize, Failure> {
    let mut files = 0;
    let csv = dir.join("trajectory.csv");
    if csv.exists() {
        let rows = robot.map_or(0, |r| r.rows.len() / r.width.max(1));
        if rows > 0 {
            let every = rows.div_ceil(MAX_PLOT_ROWS).max(1);
            let table = ppc_plot::Table::read_csv_every(&csv, every).map_err(Failure::internal)?;
            files += ppc_plot::render_run(&table, n, dir)
                .map_err(Failure::internal)?
                .len();
        }
    }
    let mut figure = ppc_plot::Figure::new("Measured one-way delays per packet");
    let panels: [(&str, Option<&Histogram>); 2] = [
        (
            "state (robot → controller): arrival − measurement instant",
            controller.map(|c| &c.state_delay),
        ),
        (
            "input (controller → robot): arrival − send stamp",
            robot.map(|r| &r.tau_u_packets),
        ),
    ];
    for (i, (title, h)) in panels.into_iter().enumerate() {
        let mut panel = ppc_plot::Panel::new(title, "delay [ms]", "packets");
        if let Some(h) = h.filter(|h| h.count() > 0) {
            let (x, y) = histogram_steps(h);
            panel = panel.with(ppc_plot::Series::new(
                if i == 0 {
                    "τₛ packets"
                } else {
                    "τᵤ packets"
                },
                x,
                y,
                ppc_plot::Style::Solid(i),
            ));
        }
        figure = figure.with(panel);
    }
    ppc_plot::render(&figure, &dir.join("delay_histogram")).map_err(Failure::internal)?;
    Ok(files + 2)
}

/// A step outline of a histogram in milliseconds: about 100 bins over its range up to the
/// 99.9th percentile (the rest in the last bin).
fn histogram_steps(h: &Histogram) -> (Vec<f64>, Vec<f64>) {
    let res = h.resolution_ns();
    let lo = (h.quantile_ns(0.0) - res as i64).max(0) as u64 / res;
    let hi = (h.quantile_ns(0.999) as u64 / res + 1).max(lo + 1);
    let per = (hi - lo).div_ceil(100).max(1);
    let mut x = vec![lo as f64 * res as f64 * 1e-6];
    let mut y = vec![0.0];
    let bins = h.bins();
    let mut b = lo;
    while b < hi {
        let end = (b + per).min(hi);
        let mut c: u64 = (b..end)
            .map(|i| u64::from(bins.get(i as usize).copied().unwrap_or(0)))
            .sum();
        if end == hi {
            c += bins
                .get(hi as usize..)
                .unwrap_or(&[])
                .iter()
                .map(|&v| u64::from(v))
                .sum::<u64>();
        }
        let (x0, x1) = (b as f64 * res as f64 * 1e-6, end as f64 * res as f64 * 1e-6);
        x.extend([x0, x1]);
        y.extend([c as f64, c as f64]);
        b = end;
    }
    x.push(*x.last().unwrap_or(&0.0));
    y.push(0.0);
    (x, y)
}

fn us(s: f64) -> f64 {
    s * 1e6
}

fn ms(s: f64) -> f64 {
    s * 1e3
}

/// The summary printed after a run (the same table as `ppc run`, then the link).
pub(crate) fn print_summary(
    cfg: &Config,
    m: &RunMetrics,
    robot: Option<&RobotReport>,
    controller: Option<&ControllerReport>,
    wall_s: f64,
) {
    println!("scenario {}", cfg.name());
    crate::run::print_status(m, "the controller stopped commanding, the robot went safe");
    println!(
        "time    t = {} of {} s under control, in {:.3} s of real time",
        m.t_stop, m.t_end, wall_s
    );
    crate::run::print_joints(m);
    if let Some(r) = robot {
        let link = ppc_net::record::link_report(r, controller, None, false);
        for (name, d) in [("state", &link.state), ("input", &link.input)] {
            if d.received == 0 && d.sent.is_none() {
                continue;
            }
            println!(
                "{name:<7} {} sent, {} received, {} lost, {} reordered, {} duplicated, {} corrupt, {} garbage, {} forged; delay p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
                d.sent.map_or("?".to_string(), |s| s.to_string()),
                d.received,
                d.lost,
                d.reordered,
                d.duplicated,
                d.corrupt,
                d.garbage,
                d.forged,
                ms(d.delay.p50_s),
                ms(d.delay.p99_s),
                ms(d.delay.max_s)
            );
        }
        if let Some(t) = link.tau_s {
            println!(
                "tau_s   at the updates: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
                ms(t.p50_s),
                ms(t.p99_s),
                ms(t.max_s)
            );
        }
        let e = link.tau_u_effective;
        println!(
            "tau_u   effective: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms; above taubar_u = {} s for {:.4} s",
            ms(e.p50_s),
            ms(e.p99_s),
            ms(e.max_s),
            r.taubar_u,
            r.time_above_taubar_u()
        );
        let rj = &r.inbound.rejects;
        if r.auth.mac == "none" {
            println!(
                "auth    none: the link was unauthenticated; {} datagram(s) rejected by the sequence window",
                rj.out_of_window
            );
        } else {
            println!(
                "auth    {}: {} datagram(s) rejected ({} unauthenticated, {} bad_mac, {} replay, {} out_of_window) from {}",
                r.auth.mac,
                rj.authentication() + rj.out_of_window,
                rj.unauthenticated,
                rj.bad_mac,
                rj.replay,
                rj.out_of_window,
                r.auth.sources_line()
            );
        }
        let l = r.lateness.summary();
        let w = &r.watchdog;
        println!(
            "robot   {} ticks, wake-up lateness p50 {:.0} us, p99 {:.0} us, max {:.0} us, {} catch-up steps; watchdog: {} holds ({:.4} s), {} safe states",
            r.ticks,
            us(l.p50_s),
            us(l.p99_s),
            us(l.max_s),
            r.catch_up_steps,
            w.hold_entries,
            w.hold_time_s,
            w.safe_entries
        );
    }
    if let Some(c) = controller {
        let (l, k) = (c.lateness.summary(), c.compute.summary());
        println!(
            "control {} updates, {} deadline misses; lateness p50 {:.0} us, p99 {:.0} us, max {:.0} us; compute p50 {:.1} us, p99 {:.1} us, max {:.1} us",
            c.updates,
            c.deadline_misses,
            us(l.p50_s),
            us(l.p99_s),
            us(l.max_s),
            us(k.p50_s),
            us(k.p99_s),
            us(k.max_s)
        );
        if c.clock == ClockMode::Estimated || c.offset.samples > 0 {
            println!(
                "clock   {}: offset used {:.3} ms; NTP-style estimate {:.3} ms (round trip {:.3} ms): on one host its error, (tau_u - tau_s) / 2",
                c.clock.as_str(),
                ms(c.offset_used_s),
                ms(c.offset.offset_s),
                ms(c.offset.rtt_min_s)
            );
        }
    }
}
