//! The problem collector shared by the table validators, and the number formatting of
//! messages.

use crate::error::Problem;
use crate::load::Source;

/// Collects every problem of a scenario; `source` tells which keys the user wrote (for
/// messages about defaults).
pub(crate) struct Validator<'s> {
    pub(crate) problems: Vec<Problem>,
    pub(crate) source: &'s Source,
}

impl<'s> Validator<'s> {
    pub(crate) fn new(source: &'s Source) -> Self {
        Validator {
            problems: Vec::new(),
            source,
        }
    }

    pub(crate) fn push(&mut self, p: Problem) {
        self.problems.push(p);
    }

    /// Number of problems so far (to tell whether a table added any).
    pub(crate) fn count(&self) -> usize {
        self.problems.len()
    }

    /// Whether the user wrote `key` (in the file or with `--set`); `false` means its value is
    /// a default.
    pub(crate) fn given(&self, key: &str) -> bool {
        self.source.locate(key).is_some()
    }

    pub(crate) fn positive(&mut self, key: &str, x: f64, example: &str) -> bool {
        let ok = x > 0.0 && x.is_finite();
        if !ok {
            self.push(
                Problem::new(key, fmt(x), "must be a finite number > 0")
                    .fix(format!("use {example}")),
            );
        }
        ok
    }

    pub(crate) fn nonnegative(&mut self, key: &str, x: f64, example: &str) -> bool {
        let ok = x >= 0.0 && x.is_finite();
        if !ok {
            self.push(
                Problem::new(key, fmt(x), "must be a finite number >= 0")
                    .fix(format!("use {example}")),
            );
        }
        ok
    }

    /// A delay in seconds no longer than the longest a link may have
    /// ([`ppc_link::MAX_DELAY_S`]), for every delay key, continuous or packetised.
    pub(crate) fn delay_length(&mut self, key: &str, x: f64) -> bool {
        let ok = x <= ppc_link::MAX_DELAY_S;
        if !ok {
            self.push(
                Problem::new(
                    key,
                    fmt(x),
                    format!(
                        "makes a delay longer than the longest a link may have, {} s (about 11.6 days: the run's times are resolved to 1 ns up to there)",
                        fmt(ppc_link::MAX_DELAY_S)
                    ),
                )
                .fix("use a delay of seconds, e.g. 0.008"),
            );
        }
        ok
    }

    pub(crate) fn finite(&mut self, key: &str, x: f64) -> bool {
        let ok = x.is_finite();
        if !ok {
            self.push(Problem::new(key, fmt(x), "must be a finite number"));
        }
        ok
    }

    /// A per-joint vector of length `n` with finite entries (a copy, zero-padded on error),
    /// for the values no component checks (initial state, noise).
    pub(crate) fn vector(&mut self, key: &str, x: &[f64], n: usize) -> Vec<f64> {
        let v = self.shape(key, x, n);
        for (i, &xi) in x.iter().enumerate() {
            self.finite(&format!("{key}[{}]", i + 1), xi);
        }
        v
    }

    /// A per-joint vector of length `n` (a copy, zero-padded on error); its values are checked
    /// by the component that uses them. A length mismatch of a key the user did not write
    /// says that its default is the paper's two-joint value.
    pub(crate) fn shape(&mut self, key: &str, x: &[f64], n: usize) -> Vec<f64> {
        if x.len() != n {
            let p = if self.given(key) {
                Problem::new(
                    key,
                    list(x),
                    format!("has {} entries but the robot has {n} joints", x.len()),
                )
                .fix(format!("give one value per joint ({n})"))
            } else {
                Problem::new(
                    key,
                    "",
                    format!(
                        "is not given, and its default {} is the paper's value for its two-joint arm; the robot has {n} joints",
                        list(x)
                    ),
                )
                .fix(format!(
                    "give {key} with {n} values, or let `ppc init ROBOT` write a complete scenario for this robot (every per-joint value derived from its model)"
                ))
            };
            self.push(p);
        }
        let mut v = x.to_vec();
        v.resize(n, 0.0);
        v
    }

    /// The problems of a component's configuration, each at the scenario key its field path
    /// maps to ([`component_key`]); `prefix` is put before the paths of a signal checked on
    /// its own (`"disturbance."`), `scalar` says which funnel parts were given as one number
    /// for every joint (their problems are reported once, without a joint index).
    pub(crate) fn component(
        &mut self,
        errors: &ppc_control::ConfigErrors,
        prefix: &str,
        scalar: &dyn Fn(&str) -> bool,
    ) {
        for e in errors.errors() {
            let path = format!("{prefix}{}", e.path);
            let base = component_key(&path);
            let key = match e.joint {
                Some(j) if !scalar(&path) => format!("{base}[{}]", j + 1),
                _ => base,
            };
            if self
                .problems
                .iter()
                .any(|p| p.key == key && p.message == e.why)
            {
                continue;
            }
            // A user law's refusal has no number of its own.
            let value = if e.path == "law" {
                "(the law's parameters)".to_string()
            } else {
                fmt(e.value)
            };
            let mut p = Problem::new(key, value, e.why.to_string());
            if !e.fix.is_empty() {
                p = p.fix(e.fix);
            }
            self.push(p);
        }
    }
}

/// The scenario key of a component's field path (`ppc_control::FIELD_PATHS`), the one place
/// the two names meet: `k_position` is `controller.k_position`, `input_delay_bound` is
/// `delay.input.bound`, `max_state_delay` the state delay's table, `min_period` the control
/// period, `observer.*` the observer's keys. Paths of a signal checked on its own keep their
/// prefix (`disturbance.amplitude`).
pub fn component_key(path: &str) -> String {
    match path {
        "sign" | "kp" | "kd" | "k_position" | "k_velocity" | "position_funnel"
        | "velocity_funnel" | "clamp_at" => format!("controller.{path}"),
        p if p.starts_with("position_funnel.") || p.starts_with("velocity_funnel.") => {
            format!("controller.{p}")
        }
        "input_delay_bound" => "delay.input.bound".into(),
        "max_state_delay" => "delay.state".into(),
        "min_period" | "observer.period" => "sim.control_period".into(),
        "stamp_tolerance" | "observer.period_tolerance" => "sim".into(),
        "observer.dof" => "robot".into(),
        "law" => "controller.params".into(),
        other => other.to_string(),
    }
}

/// Most characters of a value echoed in a message (longer values are cut with a count).
pub const MAX_ECHO: usize = 100;

/// A value as shown in a message: at most [`MAX_ECHO`] characters, longer text cut with the
/// number of characters left out.
pub fn bounded(text: &str) -> String {
    let count = text.chars().count();
    if count <= MAX_ECHO {
        return text.to_string();
    }
    let head: String = text.chars().take(MAX_ECHO - 20).collect();
    format!("{head}... ({count} characters)")
}

/// A list of numbers as shown in a message: `[1, 2, 3]`, or the first entries and the count.
pub fn list(x: &[f64]) -> String {
    const SHOWN: usize = 8;
    let items: Vec<String> = x.iter().take(SHOWN).map(|v| fmt(*v)).collect();
    if x.len() <= SHOWN {
        format!("[{}]", items.join(", "))
    } else {
        format!("[{}, ... ({} entries)]", items.join(", "), x.len())
    }
}

/// Shortest round-trip formatting of a number (`0.1`, not `0.10000000000000001`), with an
/// exponent outside `[1e-3, 1e6)` so that a huge value is never 300 digits long.
pub fn fmt(x: f64) -> String {
    ppc_link::number(x)
}

/// `Some(k)` if `x` is within `1e-9` relative of the whole number `k`.
pub(crate) fn whole(x: f64) -> Option<u64> {
    let k = x.round();
    (x.is_finite() && k >= 0.0 && k < u64::MAX as f64 && (x - k).abs() <= 1e-9 * k.max(1.0))
        .then_some(k as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_short() {
        assert_eq!(fmt(0.1), "0.1");
        assert_eq!(fmt(1e300), "1e300");
        assert_eq!(fmt(-2.5e-7), "-2.5e-7");
        assert_eq!(fmt(f64::NAN), "NaN");
        assert_eq!(fmt(12.0), "12");
    }

    #[test]
    fn long_values_are_cut_with_a_count() {
        let long = "x".repeat(10_000);
        let b = bounded(&long);
        assert!(b.len() < 120 && b.ends_with("(10000 characters)"), "{b}");
        assert_eq!(bounded("short"), "short");
        let v: Vec<f64> = (0..1_000_000).map(f64::from).collect();
        let l = list(&v);
        assert!(l.ends_with("(1000000 entries)]") && l.len() < 80, "{l}");
        assert_eq!(list(&[1.0, 2.5]), "[1, 2.5]");
    }

    #[test]
    fn every_component_path_has_a_scenario_key() {
        // The scenario's tables and keys (a key path's first segment must be a table).
        let tables = [
            "controller",
            "delay",
            "reference",
            "observer",
            "sim",
            "robot",
            "disturbance",
        ];
        for path in ppc_control::FIELD_PATHS {
            let key = component_key(path);
            let table = key.split('.').next().unwrap();
            assert!(tables.contains(&table), "{path} -> {key}");
            assert!(
                !key.contains("min_period") && !key.contains("max_state"),
                "{key}"
            );
        }
        assert_eq!(component_key("input_delay_bound"), "delay.input.bound");
        assert_eq!(
            component_key("position_funnel.end"),
            "controller.position_funnel.end"
        );
        assert_eq!(
            component_key("reference.frequency_hz"),
            "reference.frequency_hz"
        );
        assert_eq!(component_key("observer.alpha3"), "observer.alpha3");
        assert_eq!(component_key("clamp_at"), "controller.clamp_at");
    }

    #[test]
    fn whole_numbers() {
        assert_eq!(whole(3.0 + 1e-12), Some(3));
        assert_eq!(whole(2.5), None);
        assert_eq!(whole(f64::INFINITY), None);
        assert_eq!(whole(-1.0), None);
        assert_eq!(whole(1e30), None);
    }
}
