//! The parameters of one direction of a link, as written in a scenario and on the command line.
//!
//! One [`LinkParams`] describes one direction (`state`: robot to controller, `input`:
//! controller to robot). Its field names are the scenario's keys (`delay.state.jitter`) and,
//! with `_` written `-` and the direction as a prefix, the flags of `ppc link`
//! (`--state-jitter`); [`FIELD_NAMES`] is the list. Every field is optional and the defaults
//! impair nothing.

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// The field names of [`LinkParams`], in declaration order: the scenario keys and (with `_`
/// as `-`, after `--state-` or `--input-`) the flags of `ppc link`.
pub const FIELD_NAMES: [&str; 15] = [
    "delay",
    "jitter",
    "distribution",
    "pareto_shape",
    "loss",
    "loss_model",
    "ge_p",
    "ge_r",
    "loss_good",
    "loss_bad",
    "duplicate",
    "reorder",
    "corrupt",
    "rate_bps",
    "trace",
];

/// The longest delay a link may have \[s\] (about 11.6 days): `delay`, `jitter`, a trace's
/// delays and one packet's whole delay. Arrival times are compared to 1 ns (the simulator's
/// tolerance, the proxy's clock); the spacing of `f64` stays below that up to about 4.5e6 s, so
/// 1e6 s is still resolved. Longer delays are refused before any work, never looped over.
pub const MAX_DELAY_S: f64 = 1e6;

/// The slowest link rate \[bit/s\]: below, a datagram of 65,535 bytes (UDP's largest) would
/// occupy the link longer than [`MAX_DELAY_S`].
pub const MIN_RATE_BPS: f64 = 1.0;

/// The default Pareto shape `alpha` (mean tail `jitter / (alpha - 1)`, finite variance).
pub const DEFAULT_PARETO_SHAPE: f64 = 3.0;
/// The default loss probability in the Gilbert-Elliott good state (netem's `1-k`).
pub const DEFAULT_LOSS_GOOD: f64 = 0.0;
/// The default loss probability in the Gilbert-Elliott bad state (netem's `1-h`).
pub const DEFAULT_LOSS_BAD: f64 = 1.0;

/// How the random part of the delay is drawn (`U`, `V` independent uniforms on `[0, 1)`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JitterDistribution {
    /// `delay + jitter (2U - 1)`: uniform on `[delay - jitter, delay + jitter]`.
    #[default]
    Uniform,
    /// `delay + jitter Z`, `Z = sqrt(-2 ln(1 - U)) cos(2 pi V)` (Box-Muller): `N(delay,
    /// jitter^2)`.
    Normal,
    /// `delay + jitter ((1 - U)^(-1/alpha) - 1)` with `alpha = pareto_shape`: a Lomax
    /// (Pareto type II) tail above `delay`, `P(extra > x) = (1 + x / jitter)^(-alpha)`, mean
    /// `delay + jitter / (alpha - 1)`, median `delay + jitter (2^(1/alpha) - 1)`.
    Pareto,
}

impl JitterDistribution {
    /// Every value, in the order of the docs.
    pub const ALL: [JitterDistribution; 3] = [
        JitterDistribution::Uniform,
        JitterDistribution::Normal,
        JitterDistribution::Pareto,
    ];

    /// The name used in scenarios and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            JitterDistribution::Uniform => "uniform",
            JitterDistribution::Normal => "normal",
            JitterDistribution::Pareto => "pareto",
        }
    }
}

/// How packets are lost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LossModel {
    /// Each packet is lost independently with probability `loss`.
    #[default]
    Bernoulli,
    /// A two-state Markov chain (good, bad) stepped once per packet (good to bad with
    /// probability `ge_p`, bad to good with `ge_r`), then a loss with probability `loss_good`
    /// or `loss_bad` in the new state: netem's `loss gemodel p r 1-h 1-k`. Stationary loss
    /// rate `pi_bad loss_bad + (1 - pi_bad) loss_good`, `pi_bad = p / (p + r)`.
    GilbertElliott,
}

impl LossModel {
    /// Every value, in the order of the docs.
    pub const ALL: [LossModel; 2] = [LossModel::Bernoulli, LossModel::GilbertElliott];

    /// The name used in scenarios and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            LossModel::Bernoulli => "bernoulli",
            LossModel::GilbertElliott => "gilbert_elliott",
        }
    }
}

/// A name that is not one of an enumeration's values.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} {value:?}: expected one of {allowed}")]
pub struct UnknownName {
    /// What was being named (`distribution`, `loss_model`, `direction`).
    pub what: &'static str,
    /// The name given.
    pub value: String,
    /// The accepted names, comma-separated.
    pub allowed: &'static str,
}

impl FromStr for JitterDistribution {
    type Err = UnknownName;
    fn from_str(s: &str) -> Result<Self, UnknownName> {
        JitterDistribution::ALL
            .into_iter()
            .find(|d| d.as_str() == s)
            .ok_or_else(|| UnknownName {
                what: "distribution",
                value: s.to_string(),
                allowed: "uniform, normal, pareto",
            })
    }
}

impl FromStr for LossModel {
    type Err = UnknownName;
    fn from_str(s: &str) -> Result<Self, UnknownName> {
        LossModel::ALL
            .into_iter()
            .find(|d| d.as_str() == s)
            .ok_or_else(|| UnknownName {
                what: "loss_model",
                value: s.to_string(),
                allowed: "bernoulli, gilbert_elliott",
            })
    }
}

impl fmt::Display for JitterDistribution {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl fmt::Display for LossModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The impairment of one direction of a link. All fields are optional; the defaults impair
/// nothing (zero delay, no loss).
///
/// The delay of a delivered packet sent at `t` with `len` bytes is
///
/// ```text
/// delay_k = queue_k + prop_k,
/// queue_k = end_k - t,  end_k = max(t, end_{k-1}) + 8 len / rate_bps   (0 without rate_bps)
/// prop_k  = max(0, delay + jitter X_k)   X_k from `distribution`, or the trace's delay at t,
///           and 0 for a packet chosen for reordering (probability `reorder`)
/// ```
///
/// `max(0, .)` clamps: with `jitter` large against `delay` the uniform and normal delays have a
/// mass at 0 and a mean above `delay` (the Pareto tail is never negative).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinkParams {
    /// Base (propagation) delay \[s\], `>= 0`.
    pub delay: f64,
    /// Scale of the random part of the delay \[s\], `>= 0`: the half-width (uniform), the
    /// standard deviation (normal) or the Lomax scale (pareto).
    pub jitter: f64,
    /// The jitter's distribution: `"uniform"` (default), `"normal"` or `"pareto"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distribution: Option<JitterDistribution>,
    /// The Pareto shape `alpha > 1` (only with `distribution = "pareto"`; default 3).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pareto_shape: Option<f64>,
    /// Bernoulli loss probability in `[0, 1]` (only with the default `loss_model`).
    pub loss: f64,
    /// `"bernoulli"` (default: `loss`) or `"gilbert_elliott"` (`ge_p`, `ge_r`, `loss_good`,
    /// `loss_bad`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub loss_model: Option<LossModel>,
    /// Gilbert-Elliott: probability of the good to bad transition per packet (required).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ge_p: Option<f64>,
    /// Gilbert-Elliott: probability of the bad to good transition per packet (required).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ge_r: Option<f64>,
    /// Gilbert-Elliott: loss probability in the good state (default 0; netem's `1-k`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub loss_good: Option<f64>,
    /// Gilbert-Elliott: loss probability in the bad state (default 1; netem's `1-h`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub loss_bad: Option<f64>,
    /// Probability that a delivered packet is also delivered a second time, with its own
    /// delay draw.
    pub duplicate: f64,
    /// Probability that a delivered packet skips the propagation delay (`delay`, `jitter` or
    /// the trace's delay): sent at once, it overtakes the packets still in flight (netem's
    /// `reorder`).
    pub reorder: f64,
    /// Probability that one bit, chosen uniformly among the datagram's `8 len`, is flipped.
    pub corrupt: f64,
    /// Link rate \[bit/s\], `> 0`: each packet occupies the link for `8 len / rate_bps` and
    /// waits for the packets before it. None: infinite rate.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_bps: Option<f64>,
    /// A trace file whose delays (and losses) replace `delay`, `jitter` and the loss model:
    /// see [`crate::Trace`]. Relative paths are resolved by the caller.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trace: Option<PathBuf>,
}

/// A parameter with a bad value, or two parameters that do not go together.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{field} = {value}: {problem}")]
pub struct ParamError {
    /// The field's name (one of [`FIELD_NAMES`]).
    pub field: &'static str,
    /// The value given, as written.
    pub value: String,
    /// What is wrong and how to fix it.
    pub problem: String,
}

fn err(field: &'static str, value: impl fmt::Display, problem: impl Into<String>) -> ParamError {
    ParamError {
        field,
        value: shown(value),
        problem: problem.into(),
    }
}

/// A number as every message shows it: shortest round-trip form (`0.1`, not
/// `0.10000000000000001`), rounded to 12 decimals, with an exponent outside `[1e-3, 1e6)` so
/// that a huge value is never 300 digits long (`1e300`, `1e15`, `2.5e-7`).
pub fn number(x: f64) -> String {
    if x == 0.0 {
        "0".to_string()
    } else if !x.is_finite() {
        format!("{x}")
    } else if x.abs() >= 1e-3 && x.abs() < 1e6 {
        format!("{}", (x * 1e12).round() / 1e12)
    } else {
        format!("{x:e}")
    }
}

/// A value as a message shows it: as written, but a number longer than 32 characters in
/// exponent form (`1e300`, not its 301 digits) and other long text cut after 32 characters.
pub fn shown(value: impl fmt::Display) -> String {
    let value = value.to_string();
    if value.len() <= 32 {
        return value;
    }
    match value.parse::<f64>() {
        Ok(x) => format!("{x:e}"),
        Err(_) => format!("{}...", value.chars().take(32).collect::<String>()),
    }
}

/// A delay-like value in seconds: finite, `>= 0` and at most [`MAX_DELAY_S`].
fn seconds(field: &'static str, x: f64) -> Result<(), ParamError> {
    if !(x.is_finite() && x >= 0.0) {
        Err(err(
            field,
            number(x),
            format!("must be a finite number >= 0 (seconds); allowed range [0, {MAX_DELAY_S:e}]"),
        ))
    } else if x > MAX_DELAY_S {
        Err(err(
            field,
            number(x),
            format!(
                "is longer than the longest delay a link may have, {MAX_DELAY_S:e} s (about 11.6 \
                 days: arrival times are resolved to 1 ns up to there); allowed range [0, \
                 {MAX_DELAY_S:e}]: use a delay of seconds, e.g. 0.008"
            ),
        ))
    } else {
        Ok(())
    }
}

fn probability(field: &'static str, x: f64) -> Result<(), ParamError> {
    if (0.0..=1.0).contains(&x) {
        Ok(())
    } else {
        Err(err(
            field,
            number(x),
            "must be a probability; allowed range [0, 1]",
        ))
    }
}

/// The loss process, resolved from the parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Loss {
    /// Independent losses with this probability.
    Bernoulli(f64),
    /// Gilbert-Elliott: transition probabilities and per-state loss probabilities.
    GilbertElliott { p: f64, r: f64, good: f64, bad: f64 },
}

impl LinkParams {
    /// Checks every value and every combination; the first problem found is returned.
    ///
    /// Ranges: `delay`, `jitter` in `[0, MAX_DELAY_S]` \[s\]; probabilities (`loss`, `ge_p`, `ge_r`,
    /// `loss_good`, `loss_bad`, `duplicate`, `reorder`, `corrupt`) in `[0, 1]`;
    /// `pareto_shape` finite `> 1`; `rate_bps` finite `>= MIN_RATE_BPS`. Combinations: `pareto_shape` only
    /// with `distribution = "pareto"`; `ge_*`, `loss_good`, `loss_bad` only with `loss_model =
    /// "gilbert_elliott"`, which needs `ge_p` and `ge_r` and excludes `loss`; `trace` excludes
    /// `delay`, `jitter`, `distribution`, `pareto_shape`, `loss` and `loss_model`.
    pub fn validate(&self) -> Result<(), ParamError> {
        seconds("delay", self.delay)?;
        seconds("jitter", self.jitter)?;
        let distribution = self.distribution.unwrap_or_default();
        if let Some(a) = self.pareto_shape {
            if distribution != JitterDistribution::Pareto {
                return Err(err(
                    "pareto_shape",
                    a,
                    format!(
                        "is only used with distribution = \"pareto\" (distribution is \
                         \"{distribution}\"): set distribution = \"pareto\" or remove pareto_shape"
                    ),
                ));
            }
            if !(a.is_finite() && a > 1.0) {
                return Err(err(
                    "pareto_shape",
                    a,
                    "must be a finite number > 1 (the tail's mean jitter / (shape - 1) must be \
                     finite); allowed range (1, inf)",
                ));
            }
        }
        probability("loss", self.loss)?;
        let model = self.loss_model.unwrap_or_default();
        let ge = [
            ("ge_p", self.ge_p),
            ("ge_r", self.ge_r),
            ("loss_good", self.loss_good),
            ("loss_bad", self.loss_bad),
        ];
        for (field, v) in ge {
            if let Some(v) = v {
                if model != LossModel::GilbertElliott {
                    return Err(err(
                        field,
                        v,
                        format!(
                            "is only used with loss_model = \"gilbert_elliott\" (loss_model is \
                             \"{model}\"): set loss_model = \"gilbert_elliott\" or remove {field}"
                        ),
                    ));
                }
                probability(field, v)?;
            }
        }
        if model == LossModel::GilbertElliott {
            if self.loss != 0.0 {
                return Err(err(
                    "loss",
                    self.loss,
                    "is the Bernoulli model's probability; with loss_model = \"gilbert_elliott\" \
                     set loss_good and loss_bad instead",
                ));
            }
            for (field, v) in &ge[..2] {
                if v.is_none() {
                    return Err(err(
                        field,
                        "(missing)",
                        "is required with loss_model = \"gilbert_elliott\" (a probability in [0, 1])",
                    ));
                }
            }
        }
        probability("duplicate", self.duplicate)?;
        probability("reorder", self.reorder)?;
        probability("corrupt", self.corrupt)?;
        if let Some(r) = self.rate_bps
            && !(r.is_finite() && r >= MIN_RATE_BPS)
        {
            return Err(err(
                "rate_bps",
                number(r),
                format!(
                    "must be a finite number >= {MIN_RATE_BPS} (bit/s; slower, one datagram would \
                     occupy the link longer than the longest delay, {MAX_DELAY_S:e} s); allowed \
                     range [{MIN_RATE_BPS}, inf), or leave it out for an infinite rate"
                ),
            ));
        }
        if let Some(path) = &self.trace {
            let shown = path.display();
            if path.as_os_str().is_empty() {
                return Err(err("trace", "\"\"", "must be the path of a trace file"));
            }
            let replaced: [(&'static str, bool); 6] = [
                ("delay", self.delay != 0.0),
                ("jitter", self.jitter != 0.0),
                ("distribution", self.distribution.is_some()),
                ("pareto_shape", self.pareto_shape.is_some()),
                ("loss", self.loss != 0.0),
                ("loss_model", self.loss_model.is_some()),
            ];
            if let Some((field, _)) = replaced.into_iter().find(|(_, set)| *set) {
                return Err(err(
                    "trace",
                    shown,
                    format!(
                        "replaces delay, jitter, distribution, pareto_shape, loss and loss_model, \
                         but {field} is set too: remove {field} or the trace"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Whether these parameters impair nothing (every packet delivered once, at once, intact).
    pub fn is_identity(&self) -> bool {
        self.delay == 0.0
            && self.jitter == 0.0
            && self.loss == 0.0
            && self.loss_model.is_none()
            && self.duplicate == 0.0
            && self.reorder == 0.0
            && self.corrupt == 0.0
            && self.rate_bps.is_none()
            && self.trace.is_none()
    }

    /// The time a datagram of `len` bytes occupies the link, `8 len / rate_bps` \[s\] (0 at an
    /// infinite rate).
    pub fn serialisation(&self, len: usize) -> f64 {
        self.rate_bps.map_or(0.0, |r| 8.0 * len as f64 / r)
    }

    /// The least delay a datagram of `len` bytes can have on an idle link \[s\]: its
    /// serialisation plus the least propagation, `max(0, delay - jitter)` (uniform), `0`
    /// (normal with jitter, or any `reorder > 0`: a reordered packet skips the propagation),
    /// `delay` (pareto, or no jitter). A trace's delays are not read here: 0. Whatever the
    /// draws, no packet of that size arrives sooner, so a receiver that needs a packet within
    /// less than this can never be served.
    pub fn least_delay(&self, len: usize) -> f64 {
        let propagation = if self.trace.is_some() || self.reorder > 0.0 {
            0.0
        } else if self.jitter == 0.0 {
            self.delay
        } else {
            match self.distribution.unwrap_or_default() {
                JitterDistribution::Uniform => (self.delay - self.jitter).max(0.0),
                JitterDistribution::Normal => 0.0,
                JitterDistribution::Pareto => self.delay,
            }
        };
        self.serialisation(len) + propagation
    }

    /// Notes on valid but perhaps surprising settings (for the caller to print).
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        let distribution = self.distribution.unwrap_or_default();
        let clamps = match distribution {
            JitterDistribution::Uniform => self.jitter > self.delay,
            JitterDistribution::Normal => self.jitter > 0.0 && 3.0 * self.jitter > self.delay,
            JitterDistribution::Pareto => false,
        };
        if clamps {
            w.push(format!(
                "jitter = {} with delay = {} and distribution = \"{distribution}\": drawn delays \
                 below 0 are clamped to 0, so the mean delay is above delay",
                shown(self.jitter),
                shown(self.delay)
            ));
        }
        if self.jitter > 0.0 && self.distribution.is_none() {
            w.push(
                "jitter without distribution: uniform on [delay - jitter, delay + jitter]; \
                 measured links are right-skewed (distribution = \"pareto\")"
                    .to_string(),
            );
        }
        w
    }

    /// The Pareto shape in use.
    pub(crate) fn shape(&self) -> f64 {
        self.pareto_shape.unwrap_or(DEFAULT_PARETO_SHAPE)
    }

    /// The resolved loss process (after [`validate`](Self::validate)).
    pub(crate) fn loss_process(&self) -> Loss {
        match self.loss_model.unwrap_or_default() {
            LossModel::Bernoulli => Loss::Bernoulli(self.loss),
            LossModel::GilbertElliott => Loss::GilbertElliott {
                p: self.ge_p.unwrap_or(0.0),
                r: self.ge_r.unwrap_or(0.0),
                good: self.loss_good.unwrap_or(DEFAULT_LOSS_GOOD),
                bad: self.loss_bad.unwrap_or(DEFAULT_LOSS_BAD),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(toml_text: &str) -> Result<LinkParams, String> {
        toml::from_str::<LinkParams>(toml_text).map_err(|e| e.to_string())
    }

    #[test]
    fn defaults_impair_nothing_and_validate() {
        let p = LinkParams::default();
        assert!(p.is_identity());
        assert_eq!(p.validate(), Ok(()));
        assert_eq!(parse("").unwrap(), p);
        assert!(p.warnings().is_empty());
    }

    #[test]
    fn field_names_are_the_serde_keys() {
        // Every field set: serialising gives exactly FIELD_NAMES, in order.
        let p = LinkParams {
            delay: 0.01,
            jitter: 0.002,
            distribution: Some(JitterDistribution::Pareto),
            pareto_shape: Some(2.5),
            loss: 0.0,
            loss_model: Some(LossModel::GilbertElliott),
            ge_p: Some(0.1),
            ge_r: Some(0.5),
            loss_good: Some(0.0),
            loss_bad: Some(1.0),
            duplicate: 0.01,
            reorder: 0.02,
            corrupt: 0.03,
            rate_bps: Some(1e6),
            trace: Some("x.csv".into()),
        };
        let text = toml::to_string(&p).unwrap();
        let keys: Vec<&str> = text
            .lines()
            .map(|l| l.split(" = ").next().unwrap())
            .collect();
        assert_eq!(keys, FIELD_NAMES);
        // And it reads back.
        assert_eq!(parse(&text).unwrap(), p);
    }

    #[test]
    fn unknown_keys_and_names_are_refused() {
        let e = parse("jiter = 0.1").unwrap_err();
        assert!(e.contains("unknown field `jiter`"), "{e}");
        let e = parse("distribution = \"gauss\"").unwrap_err();
        assert!(e.contains("uniform") && e.contains("pareto"), "{e}");
        let e = "gauss".parse::<JitterDistribution>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown distribution \"gauss\": expected one of uniform, normal, pareto"
        );
        assert_eq!("gilbert_elliott".parse(), Ok(LossModel::GilbertElliott));
        assert_eq!("pareto".parse(), Ok(JitterDistribution::Pareto));
        // Integers are accepted where seconds are expected.
        assert_eq!(parse("delay = 1").unwrap().delay, 1.0);
    }

    fn invalid(toml_text: &str) -> ParamError {
        let p = parse(toml_text).unwrap();
        p.validate().unwrap_err()
    }

    #[test]
    fn ranges_are_checked_with_the_field_and_value() {
        let e = invalid("delay = -0.001");
        assert_eq!(e.field, "delay");
        assert_eq!(e.value, "-0.001");
        assert!(
            e.to_string()
                .starts_with("delay = -0.001: must be a finite number >= 0")
        );
        assert_eq!(invalid("jitter = nan").field, "jitter");
        assert_eq!(invalid("loss = 1.5").field, "loss");
        assert!(invalid("loss = 1.5").problem.contains("[0, 1]"));
        assert_eq!(invalid("duplicate = -0.1").field, "duplicate");
        assert_eq!(invalid("reorder = 2").field, "reorder");
        assert_eq!(invalid("corrupt = inf").field, "corrupt");
        assert_eq!(invalid("rate_bps = 0").field, "rate_bps");
        assert_eq!(
            invalid("distribution = \"pareto\"\npareto_shape = 1").field,
            "pareto_shape"
        );
        assert_eq!(
            invalid("loss_model = \"gilbert_elliott\"\nge_p = 0.1\nge_r = 1.1").field,
            "ge_r"
        );
        // Delays beyond MAX_DELAY_S and rates below MIN_RATE_BPS: refused before any work (a
        // packet of 1e300 s, or one bit per 1e300 s, would be looped over).
        for (text, field) in [
            ("delay = 1e300", "delay"),
            ("delay = 1000000.001", "delay"),
            ("jitter = 1e15", "jitter"),
            ("rate_bps = 1e-300", "rate_bps"),
            ("rate_bps = 0.999", "rate_bps"),
        ] {
            let e = invalid(text);
            assert_eq!(e.field, field, "{text}");
            assert!(e.problem.contains("1e6 s"), "{text}: {e}");
        }
        // Limits are inclusive where documented.
        for ok in [
            "loss = 1",
            "loss = 0",
            "rate_bps = 1",
            "delay = 1e6\njitter = 1e6",
            "distribution = \"pareto\"\npareto_shape = 1.0001",
        ] {
            assert_eq!(parse(ok).unwrap().validate(), Ok(()), "{ok}");
        }
    }

    #[test]
    fn combinations_are_checked() {
        let e = invalid("pareto_shape = 2");
        assert_eq!(e.field, "pareto_shape");
        assert!(e.problem.contains("distribution = \"pareto\""), "{e}");
        let e = invalid("ge_p = 0.1");
        assert_eq!(e.field, "ge_p");
        assert!(e.problem.contains("gilbert_elliott"), "{e}");
        let e = invalid("loss_model = \"gilbert_elliott\"\nge_p = 0.1");
        assert_eq!((e.field, e.value.as_str()), ("ge_r", "(missing)"));
        let e = invalid("loss_model = \"gilbert_elliott\"\nge_p = 0.1\nge_r = 0.2\nloss = 0.1");
        assert_eq!(e.field, "loss");
        let e = invalid("trace = \"t.csv\"\njitter = 0.001");
        assert_eq!(e.field, "trace");
        assert!(e.problem.contains("jitter is set too"), "{e}");
        let e = invalid("trace = \"\"");
        assert_eq!(e.field, "trace");
        // A trace with the impairments it does not replace is fine.
        assert_eq!(
            parse("trace = \"t.csv\"\nduplicate = 0.1\nreorder = 0.1\nrate_bps = 1e6")
                .unwrap()
                .validate(),
            Ok(())
        );
    }

    #[test]
    fn the_least_delay_bounds_every_draw() {
        // Against the model itself: no decision of many packets is below the least delay.
        for text in [
            "delay = 0.01\njitter = 0.004",
            "delay = 0.01\njitter = 0.004\ndistribution = \"normal\"",
            "delay = 0.01\njitter = 0.004\ndistribution = \"pareto\"",
            "delay = 0.01\nreorder = 0.2",
            "delay = 0.002\nrate_bps = 80000",
        ] {
            let p = parse(text).unwrap();
            let least = p.least_delay(100);
            let mut link = crate::Impairment::new(&p, 3, crate::Direction::State).unwrap();
            let mut lowest = f64::INFINITY;
            for k in 0..20_000 {
                // A packet a second apart: the link is idle at each send.
                let d = link.decide(k as f64, 100);
                lowest = lowest.min(d.delay);
            }
            // (to the rounding of `end - t` at t of 2e4 s)
            assert!(lowest >= least - 1e-9, "{text}: {lowest} < {least}");
            // And it is reached (or nearly: the uniform's and the reorder's floor).
            assert!(lowest - least < 2e-5, "{text}: {lowest} vs {least}");
        }
        // The serialisation: 100 bytes at 80 kbit/s are 10 ms.
        let p = parse("delay = 0.002\nrate_bps = 80000").unwrap();
        assert!((p.serialisation(100) - 0.01).abs() < 1e-15);
        assert!((p.least_delay(100) - 0.012).abs() < 1e-15);
        assert_eq!(LinkParams::default().least_delay(100), 0.0);
    }

    #[test]
    fn warnings_name_the_clamp() {
        let p = parse("delay = 0.001\njitter = 0.002").unwrap();
        let w = p.warnings();
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(w[0].contains("clamped"));
        let p = parse("delay = 0.01\njitter = 0.002\ndistribution = \"uniform\"").unwrap();
        assert!(p.warnings().is_empty());
        let p = parse("delay = 0.0\njitter = 0.002\ndistribution = \"pareto\"").unwrap();
        assert!(p.warnings().is_empty());
    }

    /// The recipe for a scenario loader: `delay.state.kind = "random"` next to these keys,
    /// through an internally tagged enum; unknown keys are still refused.
    #[test]
    fn embeds_in_an_internally_tagged_scenario_enum() {
        #[derive(Debug, Deserialize, PartialEq)]
        #[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
        enum DelaySpec {
            None,
            Constant { offset: f64 },
            Random(LinkParams),
        }
        #[derive(Debug, Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Delays {
            state: DelaySpec,
        }
        #[derive(Debug, Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Scenario {
            delay: Delays,
        }
        let s: Scenario = toml::from_str(
            "[delay.state]\nkind = \"random\"\ndelay = 0.008\njitter = 0.002\n\
             distribution = \"pareto\"\nloss = 0.01\n",
        )
        .unwrap();
        let DelaySpec::Random(p) = s.delay.state else {
            panic!("not random: {:?}", s.delay.state)
        };
        assert_eq!(p.delay, 0.008);
        assert_eq!(p.distribution, Some(JitterDistribution::Pareto));
        assert_eq!(p.loss, 0.01);
        let e = toml::from_str::<Scenario>("[delay.state]\nkind = \"random\"\njiter = 0.1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown field `jiter`"), "{e}");
        let s: Scenario = toml::from_str("[delay.state]\nkind = \"none\"\n").unwrap();
        assert_eq!(s.delay.state, DelaySpec::None);
    }
}
