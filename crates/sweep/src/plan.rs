//! From a sweep file to the list of runs: validation, expansion, per-run seeds and every run's
//! validated [`Config`], all before anything runs.

use std::path::{Path, PathBuf};

use ppc_sim::{Config, ScenarioError, Source};

use crate::error::{InvalidRun, SweepError};
use crate::spec::{Mode, SweepFile, toml_text};

/// Most runs a sweep may expand to without `force`.
pub const MAX_RUNS: usize = 10_000;
/// Most runs a sweep may expand to even with `force`: every run's validated [`Config`] is
/// held in memory before any runs.
pub const MAX_RUNS_FORCED: usize = 200_000;
/// Largest sweep file read \[bytes\].
pub const MAX_SWEEP_BYTES: u64 = 1024 * 1024;
/// Runs from which validation shows a progress bar (on a terminal).
const VALIDATION_PROGRESS_FROM: usize = 2_000;

/// One axis with its values (a `range` expanded).
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The dotted scenario key.
    pub key: String,
    /// The values, in order.
    pub values: Vec<toml::Value>,
}

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Index in expansion order (0-based).
    pub index: usize,
    /// For each axis, the index of its value.
    pub point: Vec<usize>,
    /// Which of the combination's `seeds` runs this is (0-based).
    pub seed_index: u64,
    /// `noise.seed` set by the sweep (`seeds > 1`), else `None` (the scenario's own).
    pub seed: Option<u64>,
    /// The run's overrides on top of the base scenario and the sweep's `set`:
    /// `KEY=VALUE` for every axis in order, then `noise.seed=S` if `seed` is set.
    pub overrides: Vec<String>,
}

/// The splitmix64 finaliser (Steele, Lea, Flood 2014): a bijection of `u64` that mixes every
/// input bit into every output bit.
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The `noise.seed` of seed index `s` under master seed `master`:
/// `splitmix64(splitmix64(master) ^ s) >> 1`. It depends only on `(master, s)`, not on the
/// combination nor the thread count; the shift keeps it within a TOML integer (`< 2^63`).
pub fn derive_seed(master: u64, s: u64) -> u64 {
    splitmix64(splitmix64(master) ^ s) >> 1
}

/// Number of runs of `lens` (values per axis) under `mode` with `seeds` runs per
/// combination; `None` on overflow. Zero axes: one combination.
pub fn count_runs(lens: &[usize], mode: Mode, seeds: u64) -> Option<u64> {
    let combos = match mode {
        Mode::Grid => lens
            .iter()
            .try_fold(1u64, |acc, &n| acc.checked_mul(n as u64))?,
        Mode::Zip => lens.iter().copied().min().unwrap_or(1) as u64,
    };
    combos.checked_mul(seeds)
}

/// [`count_runs`] exactly, in `u128` (five axes of 65,536 values are 1.2e24 runs, not a
/// saturated `u64`); `None` only if even that overflows.
fn exact_count(lens: &[usize], mode: Mode, seeds: u64) -> Option<u128> {
    let combos = match mode {
        Mode::Grid => lens
            .iter()
            .try_fold(1u128, |acc, &n| acc.checked_mul(n as u128))?,
        Mode::Zip => lens.iter().copied().min().unwrap_or(1) as u128,
    };
    combos.checked_mul(seeds as u128)
}

/// The runs of `axes`, in expansion order:
///
/// - `grid`: row-major over the axes in file order (the first axis slowest, the last
///   fastest), `seeds` runs innermost: `(a0, b0, s0), (a0, b0, s1), (a0, b1, s0), ...`;
/// - `zip`: the `i`-th values of every axis together (the shortest axis bounds the count;
///   [`Sweep::load`] requires equal lengths), `seeds` innermost.
///
/// With `seeds > 1`, run `s` of every combination sets `noise.seed = derive_seed(master, s)`.
pub fn expand(axes: &[Axis], mode: Mode, seeds: u64, master: u64) -> Vec<Run> {
    let lens: Vec<usize> = axes.iter().map(|a| a.values.len()).collect();
    let combos = count_runs(&lens, mode, 1).unwrap_or(0) as usize;
    let seeds = seeds.max(1);
    let mut runs = Vec::with_capacity(combos.saturating_mul(seeds as usize));
    for c in 0..combos {
        let point: Vec<usize> = match mode {
            Mode::Zip => vec![c; axes.len()],
            Mode::Grid => {
                let mut point = vec![0; axes.len()];
                let mut rest = c;
                for a in (0..axes.len()).rev() {
                    point[a] = rest % lens[a];
                    rest /= lens[a];
                }
                point
            }
        };
        for s in 0..seeds {
            let seed = (seeds > 1).then(|| derive_seed(master, s));
            let mut overrides: Vec<String> = axes
                .iter()
                .zip(&point)
                .map(|(a, &i)| format!("{}={}", a.key, toml_text(&a.values[i])))
                .collect();
            if let Some(seed) = seed {
                overrides.push(format!("noise.seed={seed}"));
            }
            runs.push(Run {
                index: runs.len(),
                point: point.clone(),
                seed_index: s,
                seed,
                overrides,
            });
        }
    }
    runs
}

/// A validated sweep: its file, the base scenario, the axes, every run and every run's
/// [`Config`], built before anything runs.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The sweep file as given.
    pub path: PathBuf,
    /// Its content.
    pub file: SweepFile,
    /// `name`, or the file stem.
    pub name: String,
    /// The base scenario's path (`base` joined to the sweep file's directory).
    pub base_path: PathBuf,
    /// The base scenario with the sweep's `set` overrides.
    pub base: Source,
    /// The axes, ranges expanded.
    pub axes: Vec<Axis>,
    /// The runs, in expansion order.
    pub runs: Vec<Run>,
    /// One validated config per run.
    pub configs: Vec<Config>,
    /// Things that are valid but probably not meant (e.g. seeds over a noiseless scenario).
    pub warnings: Vec<String>,
}

impl Sweep {
    /// Reads and validates a sweep file (see [`Sweep::from_text`]).
    pub fn load(path: &Path, force: bool) -> Result<Sweep, SweepError> {
        let text =
            ppc_sim::load::read_text(path, MAX_SWEEP_BYTES, "sweep").map_err(|e| match e {
                ScenarioError::Read { file, message } => SweepError::Read { file, message },
                ScenarioError::Syntax {
                    file,
                    line,
                    column,
                    message,
                } => SweepError::Syntax {
                    file,
                    line,
                    column,
                    message,
                },
                other => SweepError::Read {
                    file: path.display().to_string(),
                    message: other.to_string(),
                },
            })?;
        Sweep::from_text(&text, path, force)
    }

    /// Validates the sweep file `text` found at `path` (the base is relative to `path`'s
    /// directory): parses it, loads the base scenario with `set`, checks every axis (key,
    /// values, range, types), the zip lengths and the run count (at most [`MAX_RUNS`] unless
    /// `force`), expands the runs and validates every run's scenario. Any problem is an
    /// error before anything runs.
    pub fn from_text(text: &str, path: &Path, force: bool) -> Result<Sweep, SweepError> {
        let file_name = path.display().to_string();
        let file: SweepFile = parse_file(text, &file_name)?;
        let invalid = |key: &str, message: String| SweepError::Invalid {
            file: file_name.clone(),
            key: key.to_string(),
            message,
        };
        if file.seeds == 0 {
            return Err(invalid(
                "seeds",
                "= 0: must be >= 1 (the runs per combination)".into(),
            ));
        }
        // The name becomes the default output directory `runs/sweep-<name>`: a plain,
        // portable file name (the file stem, made portable, when omitted).
        let name = match &file.name {
            Some(n) => {
                if let Err(e) = ppc_outdir::portable_name(n, ppc_sim::config::MAX_NAME_LEN) {
                    return Err(invalid(
                        "name",
                        format!(
                            "= \"{}\" cannot name the output directory runs/sweep-<name>: {}\n    fix: use a plain name such as \"{}\" (letters, digits, `.`, `_`, `-`)",
                            ppc_sim::config::bounded(&n.escape_debug().to_string()),
                            e.rule,
                            e.suggestion
                        ),
                    ));
                }
                n.clone()
            }
            None => {
                let stem = path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "sweep".into());
                match ppc_outdir::portable_name(&stem, ppc_sim::config::MAX_NAME_LEN) {
                    Ok(()) => stem,
                    Err(e) => e.suggestion,
                }
            }
        };

        // The base scenario, with `set`.
        let base_path = {
            let b = Path::new(&file.base);
            if b.is_absolute() {
                b.to_path_buf()
            } else {
                path.parent().unwrap_or(Path::new("")).join(b)
            }
        };
        let base_err = |message: String| SweepError::Base {
            file: file_name.clone(),
            base: base_path.display().to_string(),
            message,
        };
        let base = Source::from_file(&base_path)
            .map_err(|e| {
                let why = match e {
                    ScenarioError::Read { message, .. } => message,
                    other => other.to_string(),
                };
                base_err(format!(
                    "cannot be read: {why}\n    fix: base = \"{}\" is relative to the sweep file's directory; give an existing scenario file",
                    file.base
                ))
            })?
            .with_overrides(&file.set);
        let mut labels: Vec<(String, String)> = file
            .set
            .iter()
            .map(|s| (s.clone(), "set by the sweep's `set`".to_string()))
            .collect();
        for (i, s) in file.set.iter().enumerate() {
            if !s.contains('=') {
                return Err(invalid(
                    &format!("set[{}]", i + 1),
                    format!("= \"{s}\": expected KEY=VALUE, e.g. \"sim.t_end=5\""),
                ));
            }
        }
        if let Err(e) = base.parse() {
            return Err(base_err(describe(&e, &labels)));
        }

        // The axes.
        let mut axes = Vec::with_capacity(file.axis.len());
        for (a, spec) in file.axis.iter().enumerate() {
            let axis_err = |value: Option<String>, message: String| SweepError::Axis {
                file: file_name.clone(),
                axis: a + 1,
                key: spec.key.clone(),
                value,
                message,
            };
            let key = spec.key.trim();
            if key.is_empty() || key.contains('=') {
                return Err(axis_err(
                    None,
                    "the key must be a dotted scenario path such as controller.k_position".into(),
                ));
            }
            if let Some(prev) = file.axis[..a].iter().position(|p| p.key.trim() == key) {
                return Err(axis_err(
                    None,
                    format!(
                        "the same key as axis {}: one axis per key (use mode = \"zip\" to vary keys together)",
                        prev + 1
                    ),
                ));
            }
            if file.seeds > 1 && key == "noise.seed" {
                return Err(axis_err(
                    None,
                    format!(
                        "seeds = {} sets noise.seed per run: remove this axis, or use seeds = 1",
                        file.seeds
                    ),
                ));
            }
            let values = match (&spec.values, &spec.range) {
                (Some(_), Some(_)) => {
                    return Err(axis_err(None, "has both values and range: give one".into()));
                }
                (None, None) => {
                    return Err(axis_err(
                        None,
                        "has no values: give values = [...] or range = { start, stop, step }"
                            .into(),
                    ));
                }
                (Some(v), None) if v.is_empty() => {
                    return Err(axis_err(
                        None,
                        "is empty (values = []): give at least one value".into(),
                    ));
                }
                (Some(v), None) => v.clone(),
                (None, Some(r)) => {
                    let range = r
                        .check()
                        .map_err(|(k, m)| axis_err(None, format!("range.{k} {m}")))?;
                    range.values()
                }
            };
            // The key must exist (the sim crate's check, with its suggestion): tried with the
            // first value; every value's type is checked below, once the run count is known.
            check_value(&base, &labels, a, key, &values[0]).map_err(|(v, m)| axis_err(v, m))?;
            axes.push(Axis {
                key: key.to_string(),
                values,
            });
        }
        if file.seeds > 1
            && let Some(s) = file
                .set
                .iter()
                .find(|s| s.split('=').next().map(str::trim) == Some("noise.seed"))
        {
            return Err(invalid(
                "set",
                format!(
                    "\"{s}\": seeds = {} sets noise.seed per run; remove it, or use seeds = 1",
                    file.seeds
                ),
            ));
        }
        if file.mode == Mode::Zip
            && let Some(first) = axes.first()
            && let Some((i, other)) = axes
                .iter()
                .enumerate()
                .find(|(_, x)| x.values.len() != first.values.len())
        {
            return Err(SweepError::Axis {
                file: file_name.clone(),
                axis: i + 1,
                key: other.key.clone(),
                value: None,
                message: format!(
                    "has {} value(s) but axis 1 (`{}`) has {}: with mode = \"zip\" every axis needs the same number of values",
                    other.values.len(),
                    first.key,
                    first.values.len()
                ),
            });
        }

        // The runs.
        let lens: Vec<usize> = axes.iter().map(|a| a.values.len()).collect();
        let total = exact_count(&lens, file.mode, file.seeds);
        let limit = if force { MAX_RUNS_FORCED } else { MAX_RUNS };
        if total.is_none_or(|n| n > limit as u128) {
            return Err(SweepError::TooManyRuns {
                file: file_name.clone(),
                runs: crate::error::RunCount(total),
                limit,
                forced: force,
            });
        }
        // Every value must fit its key: the sim crate's type checks.
        for (a, axis) in axes.iter().enumerate() {
            for v in &axis.values[1..] {
                check_value(&base, &labels, a, &axis.key, v).map_err(|(value, message)| {
                    SweepError::Axis {
                        file: file_name.clone(),
                        axis: a + 1,
                        key: axis.key.clone(),
                        value,
                        message,
                    }
                })?;
            }
        }
        let runs = expand(&axes, file.mode, file.seeds, file.seed);
        let mut configs = Vec::with_capacity(runs.len());
        let mut bad = Vec::new();
        let bar = (runs.len() >= VALIDATION_PROGRESS_FROM).then(|| {
            let bar = indicatif::ProgressBar::with_draw_target(
                Some(runs.len() as u64),
                indicatif::ProgressDrawTarget::stderr(),
            );
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "validating {msg} [{wide_bar}] {pos}/{len} runs, ETA {eta}",
            ) {
                bar.set_style(style.progress_chars("=> "));
            }
            bar.set_message(name.clone());
            bar
        });
        // Every run's scenario validates on its own (a random link's dry run included): in
        // parallel on rayon's global pool, collected in run order (the same configs and
        // errors whatever the thread count).
        let loaded: Vec<Result<Config, ScenarioError>> = {
            use rayon::prelude::*;
            runs.par_iter()
                .with_max_len(1)
                .map(|run| {
                    if let Some(b) = &bar {
                        b.inc(1);
                    }
                    Config::load(&base.clone().with_overrides(&run.overrides))
                })
                .collect()
        };
        for (run, loaded) in runs.iter().zip(loaded) {
            match loaded {
                Ok(c) => configs.push(c),
                Err(e) => {
                    labels.truncate(file.set.len());
                    for (a, o) in run.overrides.iter().enumerate() {
                        let label = if a < axes.len() {
                            format!("set by axis {}", a + 1)
                        } else {
                            "set by seeds".to_string()
                        };
                        labels.push((o.clone(), label));
                    }
                    bad.push(InvalidRun {
                        index: run.index,
                        values: axes
                            .iter()
                            .zip(&run.point)
                            .map(|(a, &i)| (a.key.clone(), toml_text(&a.values[i])))
                            .collect(),
                        seed: run.seed,
                        message: describe(&e, &labels),
                    });
                }
            }
        }
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        if !bad.is_empty() {
            return Err(SweepError::Runs {
                file: file_name,
                total: runs.len(),
                invalid: bad,
            });
        }

        let mut warnings = Vec::new();
        if file.seeds > 1
            && configs.iter().all(|c| {
                let n = &c.noise();
                let quiet = n
                    .position_std
                    .iter()
                    .chain(&n.velocity_std)
                    .chain(&n.torque_std)
                    .all(|&s| s == 0.0);
                // A random link draws from `noise.seed` unless its own `seed` is given.
                let seeded_link = [c.tau_s(), c.tau_u()].into_iter().any(|d| {
                    d.packets()
                        .is_some_and(|p| p.kind() == "random" && p.seed() == n.seed)
                });
                quiet && !seeded_link
            })
        {
            warnings.push(format!(
                "seeds = {} but no run has noise (noise.position_std, velocity_std, torque_std are 0) or a random link drawing from noise.seed: the runs of a combination are identical",
                file.seeds
            ));
        }
        Ok(Sweep {
            path: path.to_path_buf(),
            file,
            name,
            base_path,
            base,
            axes,
            runs,
            configs,
            warnings,
        })
    }

    /// Number of runs.
    pub fn len(&self) -> usize {
        self.runs.len()
    }

    /// Whether the sweep has no run (never, once loaded).
    pub fn is_empty(&self) -> bool {
        self.runs.is_empty()
    }

    /// Joints of the widest run's robot (the per-joint column count of `results.csv`).
    pub fn dof(&self) -> usize {
        self.configs.iter().map(Config::dof).max().unwrap_or(0)
    }
}

/// Whether `key = value` (axis `a`, 0-based) parses on top of `base`: `Err((value as TOML
/// text, or None when the key itself is at fault, message))`.
fn check_value(
    base: &Source,
    labels: &[(String, String)],
    a: usize,
    key: &str,
    value: &toml::Value,
) -> Result<(), (Option<String>, String)> {
    let text = toml_text(value);
    let o = format!("{key}={text}");
    let mut l = labels.to_vec();
    l.push((o.clone(), format!("set by axis {}", a + 1)));
    match base.clone().with_overrides(&[o]).parse() {
        Ok(_) => Ok(()),
        Err(e) => {
            // An unknown key is the key's fault, whatever the value.
            let key_fault = e
                .problems()
                .iter()
                .any(|p| p.message.starts_with("unknown key"))
                || matches!(e, ScenarioError::Override { .. });
            Err(((!key_fault).then_some(text), describe(&e, &l)))
        }
    }
}

/// Parses the sweep file's TOML: syntax errors and unknown keys with line and column, an
/// unknown key with the closest valid one.
fn parse_file(text: &str, file: &str) -> Result<SweepFile, SweepError> {
    toml::from_str::<SweepFile>(text).map_err(|e| {
        let (line, column) = e
            .span()
            .map(|s| ppc_sim::load::line_col(text, s.start))
            .unwrap_or((1, 1));
        let mut message = e.message().trim().to_string();
        if let Some(fix) = ppc_sim::load::suggestion(&message) {
            message.push_str(&format!("\n    fix: {fix}"));
        }
        SweepError::Syntax {
            file: file.to_string(),
            line,
            column,
            message,
        }
    })
}

/// A scenario error as text for a sweep message, with `--set` locations replaced by what set
/// the key: `labels` pairs each override string with its origin (`set by axis 2`, ...).
fn describe(e: &ScenarioError, labels: &[(String, String)]) -> String {
    match e {
        ScenarioError::Override { arg, message } => format!("`{arg}`: {message}"),
        ScenarioError::Invalid { file, problems } => {
            let lines: Vec<String> = problems
                .iter()
                .map(|p| {
                    let mut p = p.clone();
                    if p.location.as_deref() == Some("set by --set") {
                        p.location = origin(&p.key, labels).or(p.location);
                    }
                    format!("  - {p}")
                })
                .collect();
            format!("invalid scenario `{file}`:\n{}", lines.join("\n"))
        }
        other => other.to_string(),
    }
}

/// Which override (the last one naming `key` or a table above it) set `key`.
fn origin(key: &str, labels: &[(String, String)]) -> Option<String> {
    let key = ppc_sim::load::strip_indices(key);
    labels
        .iter()
        .rev()
        .find_map(|(o, label)| ppc_sim::load::override_sets(o, &key).then(|| label.clone()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(key: &str, n: usize) -> Axis {
        Axis {
            key: key.into(),
            values: (0..n).map(|i| toml::Value::Integer(i as i64)).collect(),
        }
    }

    #[test]
    fn grid_is_row_major_last_axis_fastest_seeds_innermost() {
        let runs = expand(&[axis("a", 2), axis("b", 3)], Mode::Grid, 2, 7);
        let order: Vec<(usize, usize, u64)> = runs
            .iter()
            .map(|r| (r.point[0], r.point[1], r.seed_index))
            .collect();
        let mut want = Vec::new();
        for a in 0..2 {
            for b in 0..3 {
                for s in 0..2 {
                    want.push((a, b, s));
                }
            }
        }
        assert_eq!(order, want);
        assert!(runs.iter().enumerate().all(|(i, r)| r.index == i));
        assert_eq!(
            runs[3].overrides,
            vec![
                "a=0".to_string(),
                "b=1".to_string(),
                format!("noise.seed={}", derive_seed(7, 1))
            ]
        );
    }

    #[test]
    fn zip_takes_the_ith_values_together_seeds_innermost() {
        let runs = expand(&[axis("a", 3), axis("b", 3)], Mode::Zip, 2, 0);
        let order: Vec<(usize, usize, u64)> = runs
            .iter()
            .map(|r| (r.point[0], r.point[1], r.seed_index))
            .collect();
        assert_eq!(
            order,
            vec![
                (0, 0, 0),
                (0, 0, 1),
                (1, 1, 0),
                (1, 1, 1),
                (2, 2, 0),
                (2, 2, 1)
            ]
        );
    }

    #[test]
    fn seeds_depend_only_on_master_and_index() {
        let runs = expand(&[axis("a", 4)], Mode::Grid, 3, 42);
        for r in &runs {
            assert_eq!(r.seed, Some(derive_seed(42, r.seed_index)));
        }
        // Same seed index, different combinations: same seed; different index: different.
        assert_eq!(runs[0].seed, runs[3].seed);
        assert_eq!(runs[1].seed, runs[10].seed);
        assert_ne!(runs[0].seed, runs[1].seed);
        // A different master changes every seed; all fit a TOML integer.
        assert_ne!(derive_seed(42, 0), derive_seed(43, 0));
        assert_ne!(derive_seed(0, 1), derive_seed(1, 0));
        assert!((0..1000).all(|s| derive_seed(u64::MAX, s) <= i64::MAX as u64));
        // seeds = 1: the scenario's own seed is left alone.
        let runs = expand(&[axis("a", 2)], Mode::Grid, 1, 42);
        assert!(
            runs.iter()
                .all(|r| r.seed.is_none() && r.overrides.len() == 1)
        );
    }

    #[test]
    fn splitmix64_matches_reference_values() {
        // First outputs of the reference splitmix64 generator seeded with 0 (state += golden
        // gamma before mixing): 0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4.
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(0x9E37_79B9_7F4A_7C15), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn no_axes_is_one_combination() {
        let runs = expand(&[], Mode::Grid, 3, 0);
        assert_eq!(runs.len(), 3);
        assert_eq!(count_runs(&[], Mode::Zip, 2), Some(2));
        assert_eq!(count_runs(&[usize::MAX, 3], Mode::Grid, 1), None);
    }
}
