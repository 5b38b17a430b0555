//! The keys of `ppc margin --over`: `KEY[,KEY...]`, every key set to the same value.
//!
//! A key is a dotted scenario key path (`delay.input.offset`, `sim.control_period`,
//! `observer.alpha1`), optionally one entry of a per-joint list, `KEY[i]` with `i` 1-based as
//! in the error messages (`controller.k_position[2]`; a funnel parameter given as one number
//! for every joint is expanded to one entry per joint), and optionally scaled, `KEY*FACTOR`:
//! the key is set to `FACTOR * value` (so `delay.input.offset*0.5,delay.input.amplitude*0.5,
//! delay.input.bound` searches the peak of a sine delay `0.5 v (1 + sin)` with its bound tied).
//! The first key names the searched value: its current value (divided by its factor) is the
//! default lower end of the search.
//!
//! Keys are checked against the base scenario before anything runs: an unknown key (with the
//! closest valid one), a key whose value is not a number (a list without an index, a table, a
//! string), an index out of range, a malformed factor, a key given twice are input errors.

use std::collections::BTreeMap;

use ppc_sim::{Config, Source};
use serde::Serialize;

use crate::TuneError;

/// One key of `--over`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KeySpec {
    /// The dotted key path, without index or factor.
    pub key: String,
    /// The 1-based entry of a per-joint list, if any.
    pub index: Option<usize>,
    /// The key is set to `factor * value`.
    pub factor: f64,
}

impl KeySpec {
    /// The key as written: `key`, `key[i]`, `key[i]*factor`.
    pub fn label(&self) -> String {
        let mut s = self.key.clone();
        if let Some(i) = self.index {
            s.push_str(&format!("[{i}]"));
        }
        if self.factor != 1.0 {
            s.push_str(&format!("*{}", self.factor));
        }
        s
    }
}

/// Parses `KEY[,KEY...]` (each `key`, `key[i]`, optionally `*factor`).
pub fn parse_over(text: &str) -> Result<Vec<KeySpec>, TuneError> {
    let bad = |part: &str, why: &str| {
        TuneError::Input(format!(
            "--over {}: {why}",
            ppc_sim::config::bounded(&part.escape_debug().to_string())
        ))
    };
    let mut out: Vec<KeySpec> = Vec::new();
    if text.trim().is_empty() {
        return Err(bad(
            text,
            "no key; give a scalar key such as delay.input.offset",
        ));
    }
    for part in text.split(',') {
        let part = part.trim();
        let (path, factor) = match part.split_once('*') {
            Some((p, f)) => {
                let f: f64 = f.trim().parse().map_err(|_| {
                    bad(part, "the factor after `*` is not a number (write KEY*0.5)")
                })?;
                if !f.is_finite() || f == 0.0 {
                    return Err(bad(part, "the factor must be a finite number other than 0"));
                }
                (p.trim(), f)
            }
            None => (part, 1.0),
        };
        let (key, index) = match path.split_once('[') {
            Some((k, rest)) => {
                let i = rest
                    .strip_suffix(']')
                    .and_then(|i| i.trim().parse::<usize>().ok())
                    .filter(|i| *i >= 1)
                    .ok_or_else(|| {
                        bad(
                            part,
                            "an entry is written KEY[i] with i a joint number from 1, e.g. controller.k_position[1]",
                        )
                    })?;
                (k.trim(), Some(i))
            }
            None => (path, None),
        };
        let valid = !key.is_empty()
            && key
                .split('.')
                .all(|s| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'));
        if !valid {
            return Err(bad(
                part,
                "not a dotted key path such as delay.input.offset (letters, digits, `_`, `.`)",
            ));
        }
        let spec = KeySpec {
            key: key.to_string(),
            index,
            factor,
        };
        if out
            .iter()
            .any(|o| o.key == spec.key && o.index == spec.index)
        {
            return Err(bad(part, "the key is given twice"));
        }
        out.push(spec);
    }
    Ok(out)
}

/// What kind of quantity the searched value is (the default tolerance and the grid).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum KeyKind {
    /// A delay key (`delay.*`) \[s\].
    Delay,
    /// `sim.control_period`: searched on the grid of `sim.dt`.
    ControlPeriod,
    /// A whole number (`sim.record_every`, `noise.seed`): searched on the integers.
    Integer,
    /// Anything else (gains, amplitudes, funnel parameters).
    Other,
}

/// How one key is written into an override.
#[derive(Debug, Clone)]
enum Slot {
    /// A number (`integer`: written as a whole number).
    Scalar { integer: bool },
    /// One entry of a list, the other entries as in the base scenario.
    Entry { base: Vec<f64> },
}

/// The keys of a search, checked against a base scenario.
#[derive(Debug, Clone)]
pub struct Keys {
    specs: Vec<KeySpec>,
    slots: Vec<Slot>,
    current: Option<f64>,
    kind: KeyKind,
    grid: Option<f64>,
}

/// `a.b.c` in a TOML value.
pub(crate) fn lookup<'a>(root: &'a toml::Value, key: &str) -> Option<&'a toml::Value> {
    key.split('.').try_fold(root, |v, seg| v.get(seg))
}

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// The resolved scenario of `cfg` as a TOML value.
pub(crate) fn resolved(cfg: &Config) -> Result<toml::Value, TuneError> {
    toml::Value::try_from(cfg.scenario())
        .map_err(|e| TuneError::Internal(format!("serialising the resolved scenario: {e}")))
}

/// `x` as TOML text: the shortest text that reads back as the same `f64`.
pub fn toml_number(x: f64) -> String {
    let s = format!("{x:?}");
    if s.contains(['.', 'e', 'E']) || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

impl Keys {
    /// Checks `specs` against the base scenario (`source` and its validated `base` config).
    pub fn resolve(source: &Source, base: &Config, specs: Vec<KeySpec>) -> Result<Keys, TuneError> {
        let root = resolved(base)?;
        let mut slots = Vec::with_capacity(specs.len());
        let mut current = None;
        for (k, spec) in specs.iter().enumerate() {
            let key = &spec.key;
            let value = lookup(&root, key);
            let slot = match (value, spec.index) {
                (Some(v), None) => match v {
                    toml::Value::Float(_) | toml::Value::Integer(_) => {
                        if k == 0 {
                            current = number(v).map(|x| x / spec.factor);
                        }
                        Slot::Scalar {
                            integer: matches!(v, toml::Value::Integer(_)),
                        }
                    }
                    toml::Value::Array(a) => {
                        return Err(TuneError::Input(format!(
                            "--over {key}: is a list of {} values (one per joint), not a scalar; search one entry, e.g. --over {key}[1] (joints from 1), or several entries together: --over {key}[1],{key}[2]",
                            a.len()
                        )));
                    }
                    toml::Value::Table(_) => {
                        return Err(TuneError::Input(format!(
                            "--over {key}: is a table, not a number; name one of its keys, e.g. {key}.{}",
                            v.as_table()
                                .and_then(|t| t.keys().next().cloned())
                                .unwrap_or_default()
                        )));
                    }
                    other => {
                        return Err(TuneError::Input(format!(
                            "--over {key}: is {} ({}), not a number; --over searches a numeric key",
                            other.type_str(),
                            ppc_sim::config::bounded(&other.to_string())
                        )));
                    }
                },
                (Some(v), Some(i)) => {
                    let base_list: Vec<f64> = match v {
                        toml::Value::Array(a) => {
                            let list: Option<Vec<f64>> = a.iter().map(number).collect();
                            list.ok_or_else(|| {
                                TuneError::Input(format!(
                                    "--over {}: the list holds something other than numbers",
                                    spec.label()
                                ))
                            })?
                        }
                        // A per-joint parameter given as one number: one entry per joint.
                        toml::Value::Float(x) => vec![*x; base.dof()],
                        toml::Value::Integer(x) => vec![*x as f64; base.dof()],
                        _ => {
                            return Err(TuneError::Input(format!(
                                "--over {}: `{key}` is not a list of numbers",
                                spec.label()
                            )));
                        }
                    };
                    if i > base_list.len() {
                        return Err(TuneError::Input(format!(
                            "--over {}: `{key}` has {} entries (joints 1 to {}); use an index from 1 to {}",
                            spec.label(),
                            base_list.len(),
                            base_list.len(),
                            base_list.len()
                        )));
                    }
                    if k == 0 {
                        current = Some(base_list[i - 1] / spec.factor);
                    }
                    Slot::Entry { base: base_list }
                }
                (None, index) => {
                    // Not in the resolved scenario: an unknown key, or one this scenario
                    // leaves unset (an input delay's offset with kind = "none").
                    let value = if index.is_some() { "[1.0]" } else { "1.0" };
                    let probe = source
                        .clone()
                        .with_overrides(&[format!("{key}={value}")])
                        .parse();
                    if let Err(e) = probe {
                        return Err(TuneError::Input(format!("--over {}: {e}", spec.label())));
                    }
                    if index.is_some() {
                        return Err(TuneError::Input(format!(
                            "--over {}: `{key}` is not set in this scenario, so it has no entries to search; set it with --set {key}=[...] first",
                            spec.label()
                        )));
                    }
                    Slot::Scalar { integer: false }
                }
            };
            slots.push(slot);
        }
        let first = &specs[0];
        let kind = if specs.iter().any(|s| s.key == "sim.control_period") {
            KeyKind::ControlPeriod
        } else if first.key.starts_with("delay.") {
            KeyKind::Delay
        } else if matches!(slots[0], Slot::Scalar { integer: true }) {
            KeyKind::Integer
        } else {
            KeyKind::Other
        };
        let grid = match kind {
            KeyKind::ControlPeriod => specs
                .iter()
                .find(|s| s.key == "sim.control_period")
                .map(|s| base.dt() / s.factor.abs()),
            KeyKind::Integer => Some(1.0 / first.factor.abs()),
            _ => None,
        };
        Ok(Keys {
            specs,
            slots,
            current,
            kind,
            grid,
        })
    }

    /// The keys.
    pub fn specs(&self) -> &[KeySpec] {
        &self.specs
    }

    /// The keys as written, comma-separated.
    pub fn label(&self) -> String {
        self.specs
            .iter()
            .map(KeySpec::label)
            .collect::<Vec<_>>()
            .join(",")
    }

    /// The first key's value in the base scenario, divided by its factor (`None`: unset).
    pub fn current(&self) -> Option<f64> {
        self.current
    }

    /// The kind of the searched value.
    pub fn kind(&self) -> KeyKind {
        self.kind
    }

    /// The grid step of the searched value: `sim.dt` (over the control period's factor) for
    /// `sim.control_period`, `1` for whole-number keys; `None` for continuous keys.
    pub fn grid(&self) -> Option<f64> {
        self.grid
    }

    /// The `KEY=VALUE` overrides that set every key for the searched value `value` (entries
    /// of one list merged into one override).
    pub fn overrides(&self, value: f64) -> Vec<String> {
        let mut lists: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
        let mut order: Vec<&str> = Vec::new();
        let mut out = Vec::new();
        for (spec, slot) in self.specs.iter().zip(&self.slots) {
            let x = spec.factor * value;
            match slot {
                Slot::Scalar { integer: true } => {
                    out.push(format!("{}={}", spec.key, x.round() as i64));
                }
                Slot::Scalar { integer: false } => {
                    out.push(format!("{}={}", spec.key, toml_number(x)));
                }
                Slot::Entry { base } => {
                    let list = lists.entry(&spec.key).or_insert_with(|| {
                        order.push(&spec.key);
                        base.clone()
                    });
                    if let Some(i) = spec.index {
                        list[i - 1] = x;
                    }
                }
            }
        }
        for key in order {
            let list = &lists[key];
            let items: Vec<String> = list.iter().map(|x| toml_number(*x)).collect();
            out.push(format!("{key}=[{}]", items.join(", ")));
        }
        out
    }

    /// Checks that a scenario built with these keys still uses them: a key the resolved
    /// scenario drops (a key of another controller kind) would make the search meaningless.
    pub fn check_used(&self, cfg: &Config) -> Result<(), TuneError> {
        let root = resolved(cfg)?;
        for spec in &self.specs {
            if lookup(&root, &spec.key).is_none() {
                return Err(TuneError::Input(format!(
                    "--over {}: the scenario does not use `{}` (its resolved form drops it: a key of another controller or delay kind?); searching it would change nothing",
                    spec.label(),
                    spec.key
                )));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_keys_indices_and_factors() {
        let k = parse_over("delay.input.offset*0.5, delay.input.bound,controller.k_position[2]")
            .unwrap();
        assert_eq!(k.len(), 3);
        assert_eq!(k[0].factor, 0.5);
        assert_eq!(k[1].key, "delay.input.bound");
        assert_eq!(k[2].index, Some(2));
        assert_eq!(k[2].label(), "controller.k_position[2]");
        for bad in [
            "",
            "a..b",
            "a[0]",
            "a[x]",
            "a*0",
            "a*x",
            "a,a",
            "k[1],k[1]",
            "a b",
        ] {
            assert!(parse_over(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn numbers_read_back_exactly() {
        for x in [0.015, 1e-5, 3.0, 2.5e-5, 0.1 + 0.2, 1e300] {
            let text = toml_number(x);
            let v: toml::Table = format!("v = {text}").parse().unwrap();
            assert_eq!(v["v"].as_float(), Some(x), "{text}");
        }
    }

    #[test]
    fn overrides_merge_entries_of_one_list() {
        let src = Source::builtin();
        let cfg = Config::load(&src).unwrap();
        let specs = parse_over("controller.k_position[1],controller.k_position[2]*2").unwrap();
        let keys = Keys::resolve(&src, &cfg, specs).unwrap();
        assert_eq!(keys.current(), Some(2.0));
        assert_eq!(
            keys.overrides(3.0),
            vec!["controller.k_position=[3.0, 6.0]".to_string()]
        );
        let specs = parse_over("sim.control_period,sim.record_every").unwrap();
        let keys = Keys::resolve(&src, &cfg, specs).unwrap();
        assert_eq!(keys.kind(), KeyKind::ControlPeriod);
        assert_eq!(keys.grid(), Some(cfg.dt()));
        assert_eq!(
            keys.overrides(12.4),
            vec!["sim.control_period=12.4", "sim.record_every=12"]
        );
    }
}
