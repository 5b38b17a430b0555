//! The sweep file: raw serde types, exactly the TOML a user writes, and the expansion of a
//! `range` into values.
//!
//! ```toml
//! base = "../paper/delay1.toml"     # the base scenario, relative to the sweep file
//! name = "k11-sensitivity"          # optional; default: the file stem
//! mode = "grid"                     # or "zip"
//! seeds = 1                         # runs per combination
//! seed = 0                          # master seed
//! set = ["sim.t_end=5"]             # fixed overrides of every run, like `ppc run --set`
//!
//! [[axis]]
//! key = "controller.k_position"
//! values = [[2.0, 0.25], [2.2, 0.25]]
//!
//! [[axis]]
//! key = "sim.control_period"
//! range = { start = 0.001, stop = 0.01, step = 0.001 }   # or { start, stop, count }
//! ```

use ppc_sim::config::fmt as short;
use serde::{Deserialize, Serialize};

/// Most values one range may expand to (more is refused, `--force` or not).
pub const MAX_RANGE_VALUES: usize = 1_000_000;

/// A whole sweep file. Unknown keys are rejected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// The base scenario file, relative to the sweep file's directory (or absolute).
    pub base: String,
    /// Name of the sweep; default output directory `runs/sweep-<name>`. Default: the sweep
    /// file's stem.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Free text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// How the axes combine.
    #[serde(default)]
    pub mode: Mode,
    /// Runs per combination (>= 1). With `seeds > 1`, run `s` of a combination sets
    /// `noise.seed = derive_seed(seed, s)`; with `seeds = 1`, `noise.seed` is the base
    /// scenario's (or an axis's, or `set`'s).
    #[serde(default = "one")]
    pub seeds: u64,
    /// The master seed.
    #[serde(default)]
    pub seed: u64,
    /// `KEY=VALUE` overrides applied to every run before the axis values.
    #[serde(default)]
    pub set: Vec<String>,
    /// The axes, in order.
    #[serde(default)]
    pub axis: Vec<AxisSpec>,
    /// Written by `ppc sweep` into the output's `sweep.toml` (where the file and its base
    /// were, the list of runs); ignored when read.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resolved: Option<toml::Value>,
}

fn one() -> u64 {
    1
}

/// How the axes combine into runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// The Cartesian product, row-major: the first axis slowest, the last fastest.
    #[default]
    Grid,
    /// The `i`-th values of every axis together (all axes of the same length).
    Zip,
}

impl Mode {
    /// `"grid"` or `"zip"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Grid => "grid",
            Mode::Zip => "zip",
        }
    }
}

/// One `[[axis]]`: a scenario key and its values, listed or as a range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisSpec {
    /// A dotted scenario key, as for `--set`: `controller.k_position`.
    pub key: String,
    /// The values, any TOML values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<toml::Value>>,
    /// Or a range of numbers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<RangeSpec>,
}

/// `range = { start, stop, step }` or `{ start, stop, count }`: numbers from `start` to `stop`
/// inclusive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeSpec {
    /// First value.
    pub start: toml::Value,
    /// Last value (reached within rounding).
    pub stop: toml::Value,
    /// Spacing (> 0); `start + i step` for every `i` with `start + i step <= stop` (within a
    /// relative `1e-9` of a step).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<toml::Value>,
    /// Or the number of values (>= 1), evenly spaced, both ends included.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub count: Option<toml::Value>,
}

/// A range checked and ready to expand (see [`RangeSpec::check`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// All of start, stop and step integers: integer values.
    Integer {
        /// First value.
        start: i64,
        /// Spacing (> 0).
        step: i64,
        /// Number of values.
        len: usize,
    },
    /// Float values `round15(start + i step)`.
    Float {
        /// First value.
        start: f64,
        /// Spacing (> 0).
        step: f64,
        /// Number of values.
        len: usize,
    },
}

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(x) => Some(*x),
        _ => None,
    }
}

impl RangeSpec {
    /// Checks the range and computes its length, without materialising the values. Errors
    /// are `(key, message)` with the key relative to the range (`step`, `count`, ...).
    ///
    /// With `step`: `len = floor((stop - start) / step + 1e-9 max(1, (stop - start) / step)) + 1`,
    /// so that `0.001 .. 0.01` by `0.001` has exactly 10 values despite rounding.
    /// With `count`: `step = (stop - start) / (count - 1)` (integers if that divides exactly
    /// and both ends are integers).
    pub fn check(&self) -> Result<Range, (String, String)> {
        let err = |k: &str, m: String| Err((k.to_string(), m));
        let num = |k: &str, v: &toml::Value| -> Result<f64, (String, String)> {
            match number(v) {
                Some(x) if x.is_finite() => Ok(x),
                Some(x) => Err((k.to_string(), format!("= {}: must be finite", short(x)))),
                None => Err((
                    k.to_string(),
                    format!(
                        "= {}: must be a number",
                        ppc_sim::config::bounded(&v.to_string())
                    ),
                )),
            }
        };
        let start = num("start", &self.start)?;
        let stop = num("stop", &self.stop)?;
        if stop < start {
            return err(
                "stop",
                format!(
                    "= {} is below start = {}: a range goes upwards",
                    short(stop),
                    short(start)
                ),
            );
        }
        let ints = match (&self.start, &self.stop) {
            (toml::Value::Integer(a), toml::Value::Integer(b)) => Some((*a, *b)),
            _ => None,
        };
        match (&self.step, &self.count) {
            (Some(_), Some(_)) => err("count", "give either step or count, not both".to_string()),
            (None, None) => err(
                "step",
                "is missing: give step (the spacing) or count (the number of values)".to_string(),
            ),
            (Some(step_v), None) => {
                let step = num("step", step_v)?;
                if step <= 0.0 {
                    return err("step", format!("= {}: must be > 0", short(step)));
                }
                let too_many = |len: f64| {
                    err(
                        "step",
                        format!(
                            "= {} gives {len:.3e} values from {} to {}, more than the limit of {MAX_RANGE_VALUES} values per range",
                            short(step),
                            short(start),
                            short(stop)
                        ),
                    )
                };
                if let (Some((a, b)), toml::Value::Integer(s)) = (ints, step_v) {
                    // i128: `b - a` of two i64 cannot overflow it.
                    let len = (b as i128 - a as i128) / *s as i128 + 1;
                    if len > MAX_RANGE_VALUES as i128 {
                        return too_many(len as f64);
                    }
                    return Ok(Range::Integer {
                        start: a,
                        step: *s,
                        len: len as usize,
                    });
                }
                let ratio = (stop - start) / step;
                if !ratio.is_finite() || ratio >= MAX_RANGE_VALUES as f64 {
                    return too_many(ratio + 1.0);
                }
                let len = (ratio + 1e-9 * ratio.max(1.0)).floor() as usize + 1;
                Ok(Range::Float { start, step, len })
            }
            (None, Some(count_v)) => {
                let count = match count_v {
                    toml::Value::Integer(c) if *c as u128 > MAX_RANGE_VALUES as u128 => {
                        return err(
                            "count",
                            format!(
                                "= {c}: more than the limit of {MAX_RANGE_VALUES} values per range"
                            ),
                        );
                    }
                    toml::Value::Integer(c) if *c >= 1 => *c as usize,
                    toml::Value::Integer(c) => {
                        return err("count", format!("= {c}: must be >= 1"));
                    }
                    other => {
                        return err(
                            "count",
                            format!(
                                "= {}: must be an integer",
                                ppc_sim::config::bounded(&other.to_string())
                            ),
                        );
                    }
                };
                if count == 1 {
                    if stop != start {
                        return err(
                            "count",
                            format!(
                                "= 1 cannot reach stop = {} from start = {}; use values = [{}]",
                                short(stop),
                                short(start),
                                short(start)
                            ),
                        );
                    }
                    return Ok(Range::Float {
                        start,
                        step: 1.0,
                        len: 1,
                    });
                }
                if let Some((a, b)) = ints
                    && let Some(span) = b.checked_sub(a)
                    && span % (count as i64 - 1) == 0
                {
                    return Ok(Range::Integer {
                        start: a,
                        step: (span / (count as i64 - 1)).max(1),
                        len: count,
                    });
                }
                Ok(Range::Float {
                    start,
                    step: (stop - start) / (count - 1) as f64,
                    len: count,
                })
            }
        }
    }
}

impl Range {
    /// Number of values.
    pub fn len(&self) -> usize {
        match *self {
            Range::Integer { len, .. } | Range::Float { len, .. } => len,
        }
    }

    /// Whether the range has no value (never, once checked).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values: integers `start + i step`, or floats `round15(start + i step)` (rounded to
    /// 15 significant digits, so that `0.001 + 2 * 0.001` is `0.003`, not
    /// `0.0030000000000000001`).
    pub fn values(&self) -> Vec<toml::Value> {
        match *self {
            Range::Integer { start, step, len } => (0..len as i64)
                .map(|i| toml::Value::Integer(start + i * step))
                .collect(),
            Range::Float { start, step, len } => (0..len)
                .map(|i| toml::Value::Float(round15(start + i as f64 * step)))
                .collect(),
        }
    }
}

/// `x` rounded to 15 significant digits (the most a decimal number keeps through an f64).
pub fn round15(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    format!("{x:.14e}").parse().unwrap_or(x)
}

/// A TOML value as TOML text, numbers in shortest round-trip form: `0.002`, `1e-7`, `2.0`,
/// `[2.2, 0.25]`, `"sine"`, `{ start = 2.0, end = 0.1 }`. Parsing the text gives the value back.
pub fn toml_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(x) if x.is_nan() => "nan".to_string(),
        toml::Value::Float(x) if x.is_infinite() => {
            if *x > 0.0 { "inf" } else { "-inf" }.to_string()
        }
        toml::Value::Float(x) => format!("{x:?}"),
        toml::Value::Array(a) => {
            let items: Vec<String> = a.iter().map(toml_text).collect();
            format!("[{}]", items.join(", "))
        }
        toml::Value::Table(t) => {
            let items: Vec<String> = t
                .iter()
                .map(|(k, v)| {
                    let key = if !k.is_empty()
                        && k.chars()
                            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
                    {
                        k.clone()
                    } else {
                        toml::Value::String(k.clone()).to_string()
                    };
                    format!("{key} = {}", toml_text(v))
                })
                .collect();
            if items.is_empty() {
                "{}".to_string()
            } else {
                format!("{{ {} }}", items.join(", "))
            }
        }
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn range(text: &str) -> Result<Range, (String, String)> {
        let t: toml::Table = format!("r = {text}").parse().unwrap();
        let r: RangeSpec = t["r"].clone().try_into().unwrap();
        r.check()
    }

    fn floats(r: &Range) -> Vec<f64> {
        r.values().iter().map(|v| v.as_float().unwrap()).collect()
    }

    #[test]
    fn step_range_includes_stop_despite_rounding() {
        let r = range("{ start = 0.001, stop = 0.01, step = 0.001 }").unwrap();
        assert_eq!(r.len(), 10);
        let v = floats(&r);
        assert_eq!(v[0], 0.001);
        assert_eq!(v[2], 0.003);
        assert_eq!(v[9], 0.01);
        // The naive float loop drifts: 0.1 + 0.1 + 0.1 = 0.30000000000000004.
        let r = range("{ start = 0.1, stop = 0.3, step = 0.1 }").unwrap();
        assert_eq!(floats(&r), vec![0.1, 0.2, 0.3]);
        // A step that does not divide the span stops below `stop`.
        let r = range("{ start = 0.0, stop = 1.0, step = 0.3 }").unwrap();
        assert_eq!(floats(&r), vec![0.0, 0.3, 0.6, 0.9]);
    }

    #[test]
    fn count_range_is_evenly_spaced_with_both_ends() {
        let r = range("{ start = 1.0, stop = 2.0, count = 5 }").unwrap();
        assert_eq!(floats(&r), vec![1.0, 1.25, 1.5, 1.75, 2.0]);
        let r = range("{ start = 0.001, stop = 0.01, count = 10 }").unwrap();
        assert_eq!(floats(&r)[9], 0.01);
        assert_eq!(floats(&r)[3], 0.004);
        let r = range("{ start = 0.5, stop = 0.5, count = 1 }").unwrap();
        assert_eq!(floats(&r), vec![0.5]);
    }

    #[test]
    fn integer_ranges_stay_integers() {
        let r = range("{ start = 0, stop = 9, step = 3 }").unwrap();
        let v: Vec<i64> = r.values().iter().map(|v| v.as_integer().unwrap()).collect();
        assert_eq!(v, vec![0, 3, 6, 9]);
        let r = range("{ start = 10, stop = 40, count = 4 }").unwrap();
        let v: Vec<i64> = r.values().iter().map(|v| v.as_integer().unwrap()).collect();
        assert_eq!(v, vec![10, 20, 30, 40]);
        // Not evenly divisible: floats.
        let r = range("{ start = 0, stop = 1, count = 3 }").unwrap();
        assert_eq!(floats(&r), vec![0.0, 0.5, 1.0]);
    }

    #[test]
    fn bad_ranges_name_the_key() {
        for (text, key, needle) in [
            ("{ start = 0.0, stop = 1.0, step = 0.0 }", "step", "> 0"),
            ("{ start = 0.0, stop = 1.0, step = -0.1 }", "step", "> 0"),
            (
                "{ start = 1.0, stop = 0.0, step = 0.1 }",
                "stop",
                "below start",
            ),
            ("{ start = 0.0, stop = 1.0, count = 0 }", "count", ">= 1"),
            ("{ start = 0.0, stop = 1.0 }", "step", "missing"),
            (
                "{ start = 0.0, stop = 1.0, step = 0.5, count = 3 }",
                "count",
                "not both",
            ),
            (
                "{ start = \"a\", stop = 1.0, step = 0.5 }",
                "start",
                "number",
            ),
            (
                "{ start = 0.0, stop = 1.0, count = 1 }",
                "count",
                "cannot reach",
            ),
            (
                "{ start = 0.0, stop = 1.0, count = 2.5 }",
                "count",
                "integer",
            ),
        ] {
            let (k, m) = range(text).unwrap_err();
            assert_eq!(k, key, "{text}: {m}");
            assert!(m.contains(needle), "{text}: {m}");
        }
    }

    #[test]
    fn toml_text_round_trips() {
        for text in [
            "[2.2, 0.25]",
            "0.002",
            "1e-7",
            "2.0",
            "\"sine\"",
            "3",
            "true",
            "{ end = 0.1, start = 2.0 }",
            "[[1.0, 2.0], [3.0]]",
            "1e300",
        ] {
            let t: toml::Table = format!("v = {text}").parse().unwrap();
            let out = toml_text(&t["v"]);
            assert_eq!(out, text);
            let back: toml::Table = format!("v = {out}").parse().unwrap();
            assert_eq!(back["v"], t["v"]);
        }
    }
}
