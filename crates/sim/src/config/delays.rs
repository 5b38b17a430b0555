//! `[delay.state]` and `[delay.input]`: the delay models `tau_s(t)`, `tau_u(t)` and the known
//! bound `taubar_u`. The continuous models (`none`, `constant`, `sine`) follow Assumption 1
//! (bounded, derivative below 1, never negative, `tau_u <= taubar_u`); the packetised ones
//! (`trace`, `random`) are checked by `ppc_link` (the parameters, the trace file) and by a dry
//! run of the link over the horizon, which sizes the controller's `max_state_delay` and the
//! link's buffers exactly. Their `tau_u` may exceed `taubar_u`: that is measured, not refused.

use std::path::Path;

use ppc_link::{Direction, Impairment, LinkParams, Trace, TraceError};

use super::check::{Validator, fmt};
use super::grid::Grid;
use super::limits::{MAX_HISTORY_BYTES, MAX_IN_FLIGHT};
use crate::error::Problem;
use crate::packets::{
    self, Clock, LinkOverflow, LinkSetupError, PacketDelay, command_datagram_len,
    state_datagram_len,
};
use crate::scenario::{DelayKind, DelaySpec, DelaysSpec};
use crate::signals::{Delay, DelayModel};

/// The validated delays.
#[derive(Debug, Clone)]
pub(crate) struct Delays {
    /// `tau_s`.
    pub tau_s: DelayModel,
    /// `tau_u`.
    pub tau_u: DelayModel,
    /// `taubar_u`.
    pub bound: f64,
    /// The controller's `max_state_delay`: `max tau_s` over `[0, t_end]` (continuous), the
    /// watchdog `max_age` or the dry run's largest age (packets), plus `delay.state.tolerance`.
    pub max_state: f64,
    /// The delay the measurement history must cover (0 when the state is packetised).
    pub state_line: f64,
    /// The delay the command history must cover (0 when the input is packetised).
    pub input_line: f64,
    /// Memory of the packet buffers and age histograms \[bytes\].
    pub link_bytes: f64,
    /// The stamp of the measurement the controller holds at `t = 0` \[s\].
    pub initial_stamp: f64,
    /// The trace files as absolute paths (state, input), for the resolved scenario.
    pub traces: [Option<String>; 2],
}

/// The delay kind's name as written in a scenario.
pub(crate) fn kind_name(k: DelayKind) -> &'static str {
    match k {
        DelayKind::None => "none",
        DelayKind::Constant => "constant",
        DelayKind::Sine => "sine",
        DelayKind::Trace => "trace",
        DelayKind::Random => "random",
    }
}

/// Which kinds use a key of a delay table (for the "only used with" messages): the kinds'
/// names as the message lists them, and the kind a fix suggests.
fn users(name: &str) -> (&'static str, &'static str) {
    match name {
        "offset" => ("\"constant\" or \"sine\"", "constant"),
        "amplitude" | "frequency_hz" | "phase" => ("\"sine\"", "sine"),
        "trace" => ("\"trace\"", "trace"),
        "seed" | "max_age" | "duplicate" | "reorder" | "corrupt" | "rate_bps" => {
            ("\"trace\" or \"random\"", "random")
        }
        _ => ("\"random\"", "random"),
    }
}

/// Whether `kind` uses the key `name` of a delay table.
fn used_by(kind: DelayKind, name: &str) -> bool {
    match kind {
        DelayKind::None => false,
        DelayKind::Constant => name == "offset",
        DelayKind::Sine => matches!(name, "offset" | "amplitude" | "frequency_hz" | "phase"),
        DelayKind::Trace => matches!(
            name,
            "trace" | "seed" | "max_age" | "duplicate" | "reorder" | "corrupt" | "rate_bps"
        ),
        DelayKind::Random => !matches!(
            name,
            "offset" | "amplitude" | "frequency_hz" | "phase" | "trace"
        ),
    }
}

/// The keys of a delay table that are set (but `kind` and `bound`), with their values as
/// shown in messages.
fn given_keys(d: &DelaySpec) -> Vec<(&'static str, String)> {
    let f = |name: &'static str, x: Option<f64>| x.map(|x| (name, fmt(x)));
    [
        f("offset", d.offset),
        f("amplitude", d.amplitude),
        f("frequency_hz", d.frequency_hz),
        f("phase", d.phase),
        d.trace.as_ref().map(|t| ("trace", format!("\"{t}\""))),
        d.seed.map(|s| ("seed", s.to_string())),
        f("max_age", d.max_age),
        f("delay", d.delay),
        f("jitter", d.jitter),
        d.distribution
            .map(|x| ("distribution", format!("\"{}\"", x.as_str()))),
        f("pareto_shape", d.pareto_shape),
        f("loss", d.loss),
        d.loss_model
            .map(|x| ("loss_model", format!("\"{}\"", x.as_str()))),
        f("ge_p", d.ge_p),
        f("ge_r", d.ge_r),
        f("loss_good", d.loss_good),
        f("loss_bad", d.loss_bad),
        f("duplicate", d.duplicate),
        f("reorder", d.reorder),
        f("corrupt", d.corrupt),
        f("rate_bps", d.rate_bps),
    ]
    .into_iter()
    .flatten()
    .collect()
}

/// What the packetised delay of one table needs from the rest of the scenario.
pub(crate) struct PacketContext<'a> {
    /// Joints (the datagram lengths).
    pub n: usize,
    /// `noise.seed`, the link's seed unless the table gives one.
    pub noise_seed: u64,
    /// The scenario file's directory (relative trace paths).
    pub base: &'a Path,
}

impl Validator<'_> {
    /// Both delays and the bound; `None` if any is unusable.
    pub(crate) fn delays(
        &mut self,
        d: &DelaysSpec,
        grid: &Grid,
        cx: &PacketContext<'_>,
    ) -> Option<Delays> {
        let before = self.count();
        let tau_s = self.delay_table("delay.state", &d.state, grid, cx, Direction::State);
        self.kind_changed_by_set("delay.state", d.state.kind, before);
        let between = self.count();
        let tau_u = self.delay_table("delay.input", &d.input, grid, cx, Direction::Input);
        self.kind_changed_by_set("delay.input", d.input.kind, between);
        if let Some(b) = d.state.bound {
            self.push(Problem::new("delay.state.bound", fmt(b), "is not a key: tau_s is known to the controller, only the input delay has a bound")
                .fix("remove it; put the input-delay bound in delay.input.bound"));
        }
        if let Some(x) = d.input.max_age {
            self.push(
                Problem::new(
                    "delay.input.max_age",
                    fmt(x),
                    "is a key of delay.state only: the controller's watchdog on the age of its measurement; the robot holds the newest command whatever its age",
                )
                .fix("remove it; tau_u is measured against delay.input.bound (metrics.json: input_delay)"),
            );
        }
        if let Some(x) = d.input.tolerance {
            self.push(
                Problem::new(
                    "delay.input.tolerance",
                    fmt(x),
                    "is a key of delay.state only: the extra age of a measurement the controller accepts",
                )
                .fix("remove it; the robot holds the newest command whatever its age"),
            );
        }
        let tolerance = d.state.tolerance.unwrap_or(0.0);
        if !(tolerance.is_finite() && tolerance >= 0.0) {
            self.push(
                Problem::new("delay.state.tolerance", fmt(tolerance), "must be a finite number >= 0 [s]")
                    .fix("e.g. tolerance = 0.002 for a link whose measurements arrive up to 2 ms later than the model's delay"),
            );
        }
        let bound = match (d.input.bound, d.input.kind) {
            // Its range (finite, >= 0) is the controller's rule, checked by its component;
            // its length is every delay's.
            (Some(b), _) => {
                self.delay_length("delay.input.bound", b);
                b
            }
            (None, DelayKind::None) => 0.0,
            (None, _) => {
                self.push(Problem::new("delay.input.bound", "", "is missing: the controller needs a known bound taubar_u of the input delay")
                    .fix("add bound = 0.015 (the paper's) under [delay.input]"));
                0.0
            }
        };
        let (Some((tau_s, trace_s)), Some((tau_u, trace_u))) = (tau_s, tau_u) else {
            return None;
        };
        let max_state = match &tau_s {
            DelayModel::Continuous(t) => t.max_over(0.0, grid.t_end),
            DelayModel::Packets(p) => p.age_limit(),
        } + if tolerance.is_finite() {
            tolerance.max(0.0)
        } else {
            0.0
        };
        let max_input = tau_u.max_over_run(grid.t_end);
        // Assumption 1's bound is a rule of the continuous models only: packets may exceed
        // it (measured in metrics.json's input_delay).
        if let DelayModel::Continuous(_) = tau_u
            && bound.is_finite()
            && bound >= 0.0
            && max_input > bound * (1.0 + 1e-12)
        {
            self.push(
                Problem::new(
                    "delay.input.bound",
                    fmt(bound),
                    format!(
                        "is exceeded: tau_u reaches {} s in [0, t_end]",
                        fmt(max_input)
                    ),
                )
                .fix(format!(
                    "raise delay.input.bound to at least {}",
                    fmt(max_input)
                )),
            );
        }
        let link_bytes = [&tau_s, &tau_u]
            .iter()
            .filter_map(|m| m.packets())
            .map(|p| link_bytes(p, cx.n))
            .sum();
        let initial_stamp = match &tau_s {
            DelayModel::Continuous(t) => -t.at(0.0),
            DelayModel::Packets(p) => p.dry_run().initial_stamp,
        };
        (self.count() == before).then_some(Delays {
            state_line: if tau_s.is_packetised() {
                0.0
            } else {
                max_state
            },
            input_line: if tau_u.is_packetised() {
                0.0
            } else {
                max_input
            },
            tau_s,
            tau_u,
            bound,
            max_state,
            link_bytes,
            initial_stamp,
            traces: [trace_s, trace_u],
        })
    }

    /// When `--set` changed a table's `kind` and the file keeps keys of the old kind, the fix
    /// of each "only used with" problem since `since` says to replace the whole table.
    fn kind_changed_by_set(&mut self, key: &str, kind: DelayKind, since: usize) {
        let kind_key = format!("{key}.kind");
        if self.source.locate(&kind_key).as_deref() != Some("set by --set") {
            return;
        }
        let source = self.source;
        for p in &mut self.problems[since..] {
            let misplaced = p.message.contains("only used with kind")
                || p.message.contains("is not used with kind");
            let from_file = source.locate(&p.key).is_some_and(|l| l.starts_with("line"));
            if misplaced && from_file && p.key.starts_with(&format!("{key}.")) {
                p.fix = Some(format!(
                    "--set {kind_key} changed the kind, but the file keeps this key of the old one: replace the whole table instead, --set '{key}={{ kind = \"{}\", ... }}' (the file's other {key} keys then go with it)",
                    kind_name(kind)
                ));
            }
        }
    }

    /// One table: the keys its kind does not use are refused, then the model is checked.
    /// Returns the model and, for a trace, its absolute path.
    fn delay_table(
        &mut self,
        key: &str,
        d: &DelaySpec,
        grid: &Grid,
        cx: &PacketContext<'_>,
        direction: Direction,
    ) -> Option<(DelayModel, Option<String>)> {
        let before = self.count();
        // The continuous kinds report their own keys as before; every other misplaced key is
        // reported here.
        let own = |name: &str| {
            matches!(
                d.kind,
                DelayKind::None | DelayKind::Constant | DelayKind::Sine
            ) && matches!(name, "offset" | "amplitude" | "frequency_hz" | "phase")
        };
        for (name, value) in given_keys(d) {
            if used_by(d.kind, name) || own(name) || (name == "max_age" && key == "delay.input") {
                continue;
            }
            let (list, fix_kind) = users(name);
            self.push(
                Problem::new(
                    format!("{key}.{name}"),
                    value,
                    format!(
                        "is only used with kind = {list} (kind is \"{}\")",
                        kind_name(d.kind)
                    ),
                )
                .fix(format!("remove it, or set {key}.kind = \"{fix_kind}\"")),
            );
        }
        let model = if d.kind.is_packetised() {
            self.packets(key, d, grid, cx, direction)
                .map(|(p, path)| (DelayModel::Packets(Box::new(p)), path))
        } else {
            self.delay(key, d, grid)
                .map(|t| (DelayModel::Continuous(t), None))
        };
        if self.count() > before {
            return None;
        }
        model
    }

    /// A `trace` or `random` table: the link's parameters (checked once, by `ppc_link`), the
    /// trace file, the seed, the watchdog, and the dry run over the horizon.
    fn packets(
        &mut self,
        key: &str,
        d: &DelaySpec,
        grid: &Grid,
        cx: &PacketContext<'_>,
        direction: Direction,
    ) -> Option<(PacketDelay, Option<String>)> {
        let before = self.count();
        let trace_path = match (d.kind, &d.trace) {
            (DelayKind::Trace, Some(file)) => {
                let path = cx.base.join(file);
                let path = path
                    .canonicalize()
                    .or_else(|_| std::path::absolute(&path))
                    .unwrap_or(path);
                Some(path)
            }
            (DelayKind::Trace, None) => {
                self.push(
                    Problem::new(
                        format!("{key}.trace"),
                        "",
                        "is missing: kind = \"trace\" replays the delays of a trace file",
                    )
                    .fix(format!(
                        "add trace = \"delays.csv\" under [{key}] (a `ppc net` recording, or a `t,delay` table; relative to the scenario file)"
                    )),
                );
                return None;
            }
            _ => None,
        };
        // The random-only keys of a trace table were reported above: leave them out here.
        let random = d.kind == DelayKind::Random;
        let only = |x: Option<f64>| x.filter(|_| random);
        let params = LinkParams {
            delay: only(d.delay).unwrap_or(0.0),
            jitter: only(d.jitter).unwrap_or(0.0),
            distribution: d.distribution.filter(|_| random),
            pareto_shape: only(d.pareto_shape),
            loss: only(d.loss).unwrap_or(0.0),
            loss_model: d.loss_model.filter(|_| random),
            ge_p: only(d.ge_p),
            ge_r: only(d.ge_r),
            loss_good: only(d.loss_good),
            loss_bad: only(d.loss_bad),
            duplicate: d.duplicate.unwrap_or(0.0),
            reorder: d.reorder.unwrap_or(0.0),
            corrupt: d.corrupt.unwrap_or(0.0),
            rate_bps: d.rate_bps,
            trace: trace_path.clone(),
        };
        if let Err(e) = params.validate() {
            // The value as the other messages show it (a huge number in exponent form).
            let shown = given_keys(d)
                .into_iter()
                .find(|(name, _)| *name == e.field)
                .map_or(e.value, |(_, v)| v);
            let p = Problem::new(format!("{key}.{}", e.field), shown, e.problem);
            self.push(p);
            return None;
        }
        if let Some(x) = d.max_age
            && key == "delay.state"
            && self.positive(
                &format!("{key}.max_age"),
                x,
                "the oldest measurement the controller accepts in seconds, e.g. 0.05",
            )
        {
            self.delay_length(&format!("{key}.max_age"), x);
        }
        let trace = match &trace_path {
            Some(path) => match Trace::from_file(path, direction) {
                Ok(t) => {
                    self.trace_span(key, d, &t, grid);
                    Some(t)
                }
                Err(e) => {
                    let fix = trace_fix(&e, cx.base);
                    self.push(
                        Problem::new(
                            format!("{key}.trace"),
                            format!("\"{}\"", d.trace.as_deref().unwrap_or("")),
                            e.to_string(),
                        )
                        .fix(fix),
                    );
                    None
                }
            },
            None => None,
        };
        if self.count() > before {
            return None;
        }
        let seed = d.seed.unwrap_or(cx.noise_seed);
        let impairment = match Impairment::with_trace(&params, trace, seed, direction) {
            Ok(i) => i,
            Err(e) => {
                self.push(Problem::new(
                    key,
                    "",
                    format!("cannot build the link model: {e}"),
                ));
                return None;
            }
        };
        let (len, width) = match direction {
            Direction::State => (state_datagram_len(cx.n), 2 * cx.n),
            Direction::Input => (command_datagram_len(cx.n), cx.n),
        };
        // The buffer may hold at most MAX_IN_FLIGHT packets, and what the history limit allows.
        let most = MAX_IN_FLIGHT.min((MAX_HISTORY_BYTES / (8.0 * (width as f64 + 4.0))) as usize);
        let clock = Clock::new(grid.dt);
        let dry = match packets::dry_run(
            &impairment,
            direction,
            len,
            grid.control_every,
            clock,
            grid.steps,
            most,
        ) {
            Ok(dry) => dry,
            Err(LinkSetupError::Overflow(LinkOverflow { capacity })) => {
                self.push(
                    Problem::new(
                        key,
                        "",
                        format!(
                            "puts more than {capacity} packets in flight at once (the limit of one direction of the link)"
                        ),
                    )
                    .fix("shorten the delays, raise sim.control_period, or raise rate_bps"),
                );
                return None;
            }
            Err(e @ LinkSetupError::FirstDelay { .. }) => {
                self.push(
                    Problem::new(key, "", e.to_string()).fix(
                        "shorten delay or jitter (a pareto tail: raise pareto_shape), raise rate_bps, enlarge sim.dt, or draw another seed",
                    ),
                );
                return None;
            }
        };
        let kind = kind_name(d.kind);
        let max_age = if key == "delay.state" {
            d.max_age
        } else {
            None
        };
        // The watchdog must let the first measurement through: at t = 0 the controller holds
        // the newest pre-history packet, as old as packet 0's delay rounded up to a period.
        if let Some(x) = max_age
            && x > 0.0
            && -dry.initial_stamp > x + packets::ARRIVAL_TOLERANCE
        {
            self.push(
                Problem::new(
                    format!("{key}.max_age"),
                    fmt(x),
                    format!(
                        "is shorter than the age of the measurement the controller holds at t = 0 ({} s: packet 0's delay, rounded up to the control period), so the run would stop at once",
                        fmt(-dry.initial_stamp)
                    ),
                )
                .fix(format!("raise it above {} s", fmt(-dry.initial_stamp))),
            );
            return None;
        }
        Some((
            PacketDelay::new(kind, params, seed, direction, len, impairment, dry, max_age),
            trace_path.map(|p| p.display().to_string()),
        ))
    }

    /// A trace must cover the run: its last send stamp no earlier than `t_end` less one
    /// (mean) row spacing. Before its first row the first row's delay holds.
    fn trace_span(&mut self, key: &str, d: &DelaySpec, t: &Trace, grid: &Grid) {
        let (first, last) = t.span();
        let spacing = if t.len() > 1 {
            (last - first) / (t.len() - 1) as f64
        } else {
            0.0
        };
        if last + spacing < grid.t_end - 1e-9 {
            self.push(
                Problem::new(
                    format!("{key}.trace"),
                    format!("\"{}\"", d.trace.as_deref().unwrap_or("")),
                    format!(
                        "is shorter than the run: its last {} packet is sent at t = {} s (rows every {} s on average), but sim.t_end = {} s",
                        if key == "delay.state" { "state" } else { "input" },
                        fmt(last),
                        fmt(spacing),
                        fmt(grid.t_end)
                    ),
                )
                .fix(format!(
                    "shorten sim.t_end to at most {} s, or record a longer trace",
                    fmt(last + spacing)
                )),
            );
        }
    }

    /// One continuous delay table. A sine's frequency must be below the plant step's Nyquist
    /// frequency and its every derived value (`2 pi f`, the rate `2 pi f |a|`, the extremes)
    /// finite.
    fn delay(&mut self, key: &str, d: &DelaySpec, grid: &Grid) -> Option<Delay> {
        let before = self.count();
        let only_sine = |this: &mut Self, name: &str, x: Option<f64>| {
            if let Some(x) = x {
                this.push(
                    Problem::new(
                        format!("{key}.{name}"),
                        fmt(x),
                        format!(
                            "is only used with kind = \"sine\" (kind is \"{}\")",
                            kind_name(d.kind)
                        ),
                    )
                    .fix(format!("remove it, or set {key}.kind = \"sine\"")),
                );
            }
        };
        let delay = match d.kind {
            // Checked by `packets`.
            DelayKind::Trace | DelayKind::Random => return None,
            DelayKind::None => {
                if let Some(x) = d.offset {
                    self.push(
                        Problem::new(
                            format!("{key}.offset"),
                            fmt(x),
                            "is not used with kind = \"none\"",
                        )
                        .fix(format!("remove it, or set {key}.kind = \"constant\"")),
                    );
                }
                only_sine(self, "amplitude", d.amplitude);
                only_sine(self, "frequency_hz", d.frequency_hz);
                only_sine(self, "phase", d.phase);
                Delay::None
            }
            DelayKind::Constant => {
                only_sine(self, "amplitude", d.amplitude);
                only_sine(self, "frequency_hz", d.frequency_hz);
                only_sine(self, "phase", d.phase);
                match d.offset {
                    Some(x) => {
                        if self.nonnegative(
                            &format!("{key}.offset"),
                            x,
                            "a delay in seconds, e.g. 0.008",
                        ) {
                            self.delay_length(&format!("{key}.offset"), x);
                        }
                        Delay::Constant(x)
                    }
                    None => {
                        self.push(
                            Problem::new(
                                format!("{key}.offset"),
                                "",
                                "is missing: a constant delay needs its value",
                            )
                            .fix(format!("add offset = 0.008 under [{key}]")),
                        );
                        Delay::Constant(0.0)
                    }
                }
            }
            DelayKind::Sine => {
                let get = |x: Option<f64>| x.unwrap_or(0.0);
                if d.amplitude.is_none() || d.frequency_hz.is_none() {
                    self.push(Problem::new(key, "", "a sine delay needs offset, amplitude and frequency_hz (phase defaults to 0)").fix("e.g. offset = 0.004, amplitude = 0.004, frequency_hz = 0.5"));
                }
                let (offset, amplitude, frequency_hz, phase) = (
                    get(d.offset),
                    get(d.amplitude),
                    get(d.frequency_hz),
                    get(d.phase),
                );
                self.finite(&format!("{key}.offset"), offset);
                self.finite(&format!("{key}.amplitude"), amplitude);
                if self.nonnegative(
                    &format!("{key}.frequency_hz"),
                    frequency_hz,
                    "a frequency in Hz",
                ) && frequency_hz > grid.nyquist()
                {
                    self.push(
                        Problem::new(
                            format!("{key}.frequency_hz"),
                            fmt(frequency_hz),
                            format!(
                                "is above the Nyquist frequency of the plant step, 1 / (2 sim.dt) = {} Hz",
                                fmt(grid.nyquist())
                            ),
                        )
                        .fix(format!("use a frequency below {} Hz", fmt(grid.nyquist()))),
                    );
                }
                self.finite(&format!("{key}.phase"), phase);
                Delay::Sine {
                    offset,
                    amplitude,
                    frequency_hz,
                    phase,
                }
            }
        };
        if self.count() > before {
            return None;
        }
        let rate = delay.max_rate();
        if rate.is_nan() || rate >= 1.0 {
            self.push(Problem::new(format!("{key}.amplitude"), fmt(d.amplitude.unwrap_or(0.0)), format!("makes |tau'| reach 2 pi f |amplitude| = {} >= 1: the delayed time would run backwards (Assumption 1)", fmt(rate)))
                .fix("lower the amplitude or the frequency so that 2 pi f |amplitude| < 1"));
        }
        let min = delay.min_value();
        let max = delay.max_over(0.0, grid.t_end);
        if min.is_nan() || min < 0.0 {
            self.push(
                Problem::new(
                    format!("{key}.offset"),
                    fmt(d.offset.unwrap_or(0.0)),
                    format!("lets the delay go negative (min tau = {})", fmt(min)),
                )
                .fix("use offset >= |amplitude|"),
            );
        } else if !max.is_finite() {
            self.push(
                Problem::new(
                    format!("{key}.offset"),
                    fmt(d.offset.unwrap_or(0.0)),
                    "with the amplitude, makes the delay overflow",
                )
                .fix("use a delay of seconds, e.g. offset = 0.008"),
            );
        } else if max > ppc_link::MAX_DELAY_S {
            self.push(
                Problem::new(
                    format!("{key}.offset"),
                    fmt(d.offset.unwrap_or(0.0)),
                    format!(
                        "with the amplitude, makes the delay reach {} s, longer than the longest a link may have, {} s",
                        fmt(max),
                        fmt(ppc_link::MAX_DELAY_S)
                    ),
                )
                .fix("use a delay of seconds, e.g. offset = 0.008"),
            );
        }
        (self.count() == before).then_some(delay)
    }
}

/// The fix of a trace file's error.
fn trace_fix(e: &TraceError, base: &Path) -> String {
    match e {
        TraceError::Io { .. } | TraceError::NotRegular { .. } => {
            let dir = std::path::absolute(base).unwrap_or_else(|_| base.to_path_buf());
            format!(
                "a relative path is relative to the scenario file's directory, {}",
                dir.display()
            )
        }
        _ => "fix the line named (see scenarios/traces/README.md for the two layouts: `direction,seq,sent,arrived` as `ppc net` records it, or `t,delay`)".to_string(),
    }
}

/// Memory of one direction's packet buffer and age histogram \[bytes\].
fn link_bytes(p: &PacketDelay, n: usize) -> f64 {
    let width = match p.direction() {
        Direction::State => 2 * n,
        Direction::Input => n,
    } as f64;
    let bins = (p
        .dry_run()
        .max_age_ticks
        .min(packets::MAX_HISTOGRAM_BINS as u64)
        + 1) as f64;
    // A packet in flight: 32 bytes of bookkeeping and its payload.
    8.0 * (p.dry_run().peak_in_flight.max(1) as f64 * (width + 4.0) + bins)
}
