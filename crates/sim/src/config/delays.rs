//! `[delay.state]` and `[delay.input]`: the delay models `tau_s(t)`, `tau_u(t)` and the known
//! bound `taubar_u` (Assumption 1: bounded, derivative below 1, never negative).

use super::check::{Validator, fmt};
use super::grid::Grid;
use crate::error::Problem;
use crate::scenario::{DelayKind, DelaySpec, DelaysSpec};
use crate::signals::Delay;

/// The validated delays.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Delays {
    /// `tau_s(t)`.
    pub tau_s: Delay,
    /// `tau_u(t)`.
    pub tau_u: Delay,
    /// `taubar_u`.
    pub bound: f64,
    /// `max tau_s` over `[0, t_end]`.
    pub max_state: f64,
    /// `max tau_u` over `[0, t_end]`.
    pub max_input: f64,
}

/// The delay kind's name as written in a scenario.
pub(crate) fn kind_name(k: DelayKind) -> &'static str {
    match k {
        DelayKind::None => "none",
        DelayKind::Constant => "constant",
        DelayKind::Sine => "sine",
    }
}

impl Validator<'_> {
    /// Both delays and the bound; `None` if any is unusable.
    pub(crate) fn delays(&mut self, d: &DelaysSpec, grid: &Grid) -> Option<Delays> {
        let before = self.count();
        let tau_s = self.delay("delay.state", &d.state, grid);
        let tau_u = self.delay("delay.input", &d.input, grid);
        if let Some(b) = d.state.bound {
            self.push(Problem::new("delay.state.bound", fmt(b), "is not a key: tau_s is known to the controller, only the input delay has a bound")
                .fix("remove it; put the input-delay bound in delay.input.bound"));
        }
        let bound = match (d.input.bound, d.input.kind) {
            // Its range (finite, >= 0) is the controller's rule, checked by its component.
            (Some(b), _) => b,
            (None, DelayKind::None) => 0.0,
            (None, _) => {
                self.push(Problem::new("delay.input.bound", "", "is missing: the controller needs a known bound taubar_u of the input delay")
                    .fix("add bound = 0.015 (the paper's) under [delay.input]"));
                0.0
            }
        };
        let (Some(tau_s), Some(tau_u)) = (tau_s, tau_u) else {
            return None;
        };
        let max_state = tau_s.max_over(0.0, grid.t_end);
        let max_input = tau_u.max_over(0.0, grid.t_end);
        if bound.is_finite() && bound >= 0.0 && max_input > bound * (1.0 + 1e-12) {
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
        (self.count() == before).then_some(Delays {
            tau_s,
            tau_u,
            bound,
            max_state,
            max_input,
        })
    }

    /// One delay table. A sine's frequency must be below the plant step's Nyquist frequency
    /// and its every derived value (`2 pi f`, the rate `2 pi f |a|`, the extremes) finite.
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
                        self.nonnegative(
                            &format!("{key}.offset"),
                            x,
                            "a delay in seconds, e.g. 0.008",
                        );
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
        }
        (self.count() == before).then_some(delay)
    }
}
