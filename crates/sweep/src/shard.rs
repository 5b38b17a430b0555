//! Sharded sweeps: one sweep spread over many machines (a Slurm job array, a batch queue, a
//! few hosts by hand), then merged into the `results.csv` that one machine would have written,
//! byte for byte.
//!
//! # Shards
//!
//! Shard `I/N` (0-based `I < N`) holds the runs `I, I + N, I + 2N, ...` of the sweep
//! ([`Shard::runs`]): an interleaving, so that every shard gets a share of every region of a
//! grid (runs that are slow together, e.g. long horizons on the last axis, spread out).
//! `N` may exceed the run count (the shards past the last run are empty). A shard's output
//! directory ([`Sweep::run_shard`]), an output of kind [`SHARD_KIND`], holds:
//!
//! - `results.csv`: the header and the rows of its runs ([`Sweep::header_line`],
//!   [`Sweep::row_line`]), in index order;
//! - `sweep.toml`: the resolved sweep, as `ppc sweep` writes it;
//! - `shard.toml` ([`ShardInfo`]): the sweep's name and identity ([`Sweep::identity`], a hash
//!   of everything that decides the rows), `I`, `N`, the run count, how many of its runs
//!   finished, whether it saved its runs;
//! - with `save_runs`, `runs/NNNN/` of its runs, named as in the unsharded sweep.
//!
//! An interrupted shard is published with `complete = false` in its marker (and is refused
//! by the merge).
//!
//! # Merging
//!
//! [`merge`] reads only the shard directories (not the sweep file nor the scenarios: it can
//! run anywhere the directories are) and checks, before writing anything, that they are
//! every shard `0/N` to `N-1/N` of one sweep, once each, complete: a directory that is not a
//! shard, an incomplete or interrupted one, one of another sweep (another identity: other
//! axes, another base scenario, another ppc version), of another `N`, a duplicate or a missing
//! index, rows that are not exactly the shard's runs: each is a [`SweepError::Shard`] naming
//! the directory (a missing index, [`SweepError::Merge`], names the directories given). It
//! then writes `results.csv` as the header and every row in run order, which is the unsharded
//! sweep's `results.csv` byte for byte (rows are computed by the same code from
//! bit-identical runs: [`crate::exec`]), and `sweep.toml` of shard 0. With shards that
//! saved their runs, `runs/NNNN/` of every shard are gathered in the output (hard links when
//! on the same file system, else copies): the unsharded `--save-runs` tree.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use ppc_outdir::Kind;
use serde::{Deserialize, Serialize};

use crate::error::SweepError;
use crate::output::{RESULTS_FILE, RUNS_DIR, RunOptions, SWEEP_FILE, io_err, outdir_error};
use crate::plan::Sweep;

/// The marker kind of a shard's output directory: `ppc sweep --shard` (a shard is not a
/// sweep: a reader that needs a whole sweep refuses it).
pub const SHARD_KIND: Kind = Kind::Other("sweep --shard");

/// The shard's identity file.
pub const SHARD_FILE: &str = "shard.toml";

/// The version of [`SHARD_FILE`]'s format.
pub const SHARD_FORMAT: u32 = 1;

/// Most shards of one sweep.
pub const MAX_SHARDS: usize = 1_000_000;

/// Shard `index` of `count` (0-based): the runs `index, index + count, ...`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// `I`, in `0..count`.
    pub index: usize,
    /// `N >= 1`.
    pub count: usize,
}

impl Shard {
    /// Shard `index` of `count`: `count` in `1..=MAX_SHARDS`, `index < count`.
    pub fn new(index: usize, count: usize) -> Result<Shard, SweepError> {
        let bad = |message: String| SweepError::ShardSpec {
            value: format!("{index}/{count}"),
            message,
        };
        if count == 0 {
            return Err(bad(
                "N = 0: there must be at least one shard (N >= 1), e.g. --shard 0/4".into(),
            ));
        }
        if count > MAX_SHARDS {
            return Err(bad(format!("N = {count}: at most {MAX_SHARDS} shards")));
        }
        if index >= count {
            return Err(bad(format!(
                "I = {index} is not below N = {count}: shards are numbered 0 to {} (0-based, e.g. $SLURM_ARRAY_TASK_ID with --array=0-{})",
                count - 1,
                count - 1
            )));
        }
        Ok(Shard { index, count })
    }

    /// Parses `I/N` (as `--shard` takes it).
    pub fn parse(text: &str) -> Result<Shard, SweepError> {
        let bad = |message: &str| SweepError::ShardSpec {
            value: text.to_string(),
            message: message.to_string(),
        };
        let (i, n) = text
            .split_once('/')
            .ok_or_else(|| bad("expected I/N, e.g. --shard 0/4 (shard I of N, 0-based)"))?;
        let num = |s: &str, what: &str| {
            s.trim().parse::<usize>().map_err(|_| {
                bad(&format!(
                    "{what} = \"{}\" is not a whole number >= 0: expected I/N, e.g. --shard 0/4",
                    ppc_sim::config::bounded(s.trim())
                ))
            })
        };
        Shard::new(num(i, "I")?, num(n, "N")?)
    }

    /// Whether run `run` (expansion order) belongs to this shard.
    pub fn contains(&self, run: usize) -> bool {
        run % self.count == self.index
    }

    /// The runs of this shard among `total`, in index order.
    pub fn runs(&self, total: usize) -> impl Iterator<Item = usize> + use<> {
        (self.index..total).step_by(self.count)
    }

    /// How many of `total` runs this shard has.
    pub fn len(&self, total: usize) -> usize {
        total.saturating_sub(self.index).div_ceil(self.count)
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// `shard.toml`: what a merge checks a shard against the others with.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardInfo {
    /// [`SHARD_FORMAT`].
    pub format: u32,
    /// The sweep's name.
    pub sweep: String,
    /// [`Sweep::identity`].
    pub identity: String,
    /// `I`.
    pub index: usize,
    /// `N`.
    pub count: usize,
    /// The sweep's run count.
    pub runs: usize,
    /// The shard's run count ([`Shard::len`]).
    pub shard_runs: usize,
    /// How many of them finished (all, unless interrupted).
    pub finished: usize,
    /// Whether `runs/NNNN/` of its runs were saved.
    pub save_runs: bool,
    /// The version of ppc that ran it.
    pub ppc_version: String,
}

/// 64-bit FNV-1a, written out here (a guard against accidents, such as merging shards of two
/// different sweeps; not against forgery).
#[derive(Debug, Clone, Copy)]
struct Fnv(u64);

impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    /// Hashes `bytes` preceded by their length (so that field boundaries count).
    fn field(&mut self, bytes: &[u8]) {
        for b in (bytes.len() as u64).to_le_bytes().iter().chain(bytes) {
            self.0 ^= u64::from(*b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01B3);
        }
    }
}

impl Sweep {
    /// The sweep's identity: 16 hex digits of a 64-bit FNV-1a hash of everything that decides
    /// its `results.csv` rows: the ppc version, the name, the header, and for every run its
    /// index, its overrides and its resolved scenario (every key, defaults filled in). Two
    /// sweep files that expand to the same runs over the same scenarios have the same
    /// identity, wherever they are; changing a value, an axis, the base scenario or ppc
    /// changes it.
    pub fn identity(&self) -> Result<String, SweepError> {
        let mut h = Fnv::new();
        h.field(b"ppc-sweep identity 1");
        h.field(env!("CARGO_PKG_VERSION").as_bytes());
        h.field(self.name.as_bytes());
        h.field(self.header_line()?.as_bytes());
        for (run, cfg) in self.runs.iter().zip(&self.configs) {
            h.field(&(run.index as u64).to_le_bytes());
            h.field(run.overrides.join("\n").as_bytes());
            let scenario = toml::to_string(cfg.scenario()).map_err(|e| SweepError::Io {
                path: SHARD_FILE.to_string(),
                message: format!("serialising the scenario of run {}: {e}", run.index),
            })?;
            h.field(scenario.as_bytes());
        }
        Ok(format!("{:016x}", h.0))
    }

    /// Runs the runs of `shard` only ([`Sweep::run`]'s way: in parallel, cancellable, saved
    /// with `save_runs`) and publishes them as a shard directory `dir` (see the module docs).
    /// Check `dir` with [`check_shard_dir`] first.
    pub fn run_shard(
        &self,
        dir: &Path,
        shard: Shard,
        options: &RunOptions,
    ) -> Result<crate::Report, SweepError> {
        self.run_part(dir, options, Some(shard))
    }

    /// Writes a shard's `sweep.toml`, `results.csv` (its rows) and `shard.toml` into `dir`.
    pub(crate) fn write_shard(
        &self,
        dir: &Path,
        shard: Shard,
        runs: &[usize],
        records: &[crate::RunRecord],
        save_runs: bool,
    ) -> Result<(), SweepError> {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let mut results = self.header_line()?;
        for (&run, record) in runs.iter().zip(records) {
            results.push_str(&self.row_line(run, record)?);
        }
        let info = ShardInfo {
            format: SHARD_FORMAT,
            sweep: self.name.clone(),
            identity: self.identity()?,
            index: shard.index,
            count: shard.count,
            runs: self.runs.len(),
            shard_runs: runs.len(),
            finished: records.iter().filter(|r| r.is_some()).count(),
            save_runs,
            ppc_version: env!("CARGO_PKG_VERSION").to_string(),
        };
        let info = format!(
            "# Written by `ppc sweep --shard {shard}`: what `ppc sweep merge` checks this shard with.\n{}",
            toml::to_string(&info).map_err(|e| SweepError::Io {
                path: SHARD_FILE.to_string(),
                message: e.to_string(),
            })?
        );
        for (name, text) in [
            (SWEEP_FILE, self.resolved_toml()?),
            (RESULTS_FILE, results),
            (SHARD_FILE, info),
        ] {
            let p = dir.join(name);
            ppc_outdir::write_atomic(&p, text.as_bytes()).map_err(io_err(&p))?;
        }
        Ok(())
    }
}

/// Checks, before anything runs, that `dir` may take a shard's outputs (the policy of every
/// command, [`ppc_outdir::check_target`], for [`SHARD_KIND`]).
pub fn check_shard_dir(dir: &Path, force: bool) -> Result<(), SweepError> {
    ppc_outdir::check_target(dir, SHARD_KIND, ppc_outdir::Policy { force })
        .map(|_| ())
        .map_err(outdir_error)
}

/// What [`merge`] wrote.
#[derive(Debug, Clone)]
pub struct MergeReport {
    /// The sweep's name.
    pub sweep: String,
    /// Its run count (every run, once).
    pub runs: usize,
    /// The shard count.
    pub shards: usize,
    /// Whether `runs/NNNN/` were gathered.
    pub save_runs: bool,
    /// The merged directory.
    pub path: PathBuf,
    /// What publishing repaired or moved aside, and other remarks, one sentence each.
    pub notes: Vec<String>,
}

/// One shard directory read for the merge.
struct Read {
    dir: PathBuf,
    info: ShardInfo,
    header: Vec<u8>,
    /// The bytes of each row (terminator included), in index order.
    rows: Vec<Vec<u8>>,
    sweep_toml: Vec<u8>,
}

fn shard_err(dir: &Path, message: impl Into<String>) -> SweepError {
    SweepError::Shard {
        dir: dir.display().to_string(),
        message: message.into(),
    }
}

/// Reads and checks one shard directory on its own: a complete output of `ppc sweep --shard`
/// with a `shard.toml`, a `sweep.toml` and a `results.csv` holding exactly its runs.
fn read_shard(dir: &Path) -> Result<Read, SweepError> {
    ppc_outdir::require_output(dir, SHARD_KIND).map_err(|e| {
        let text = e.to_string();
        // The outdir message starts with the path: keep only what follows.
        let shown = dir.display().to_string();
        let reason = text
            .strip_prefix(&format!("`{shown}`"))
            .or_else(|| text.strip_prefix(&shown))
            .map(|s| s.trim_start_matches([':', ' ']).to_string())
            .unwrap_or(text);
        shard_err(
            dir,
            format!("not a complete shard of `ppc sweep --shard`: {reason}"),
        )
    })?;
    // Regular files only, bounded, never blocking (a FIFO in place of a file would block a
    // plain read forever).
    let read = |name: &str| {
        ppc_outdir::read_regular(&dir.join(name), MAX_SHARD_FILE_BYTES).map_err(|e| {
            shard_err(
                dir,
                format!("cannot read {name}: it {e}; the shard is damaged: run it again"),
            )
        })
    };
    let info_text = read(SHARD_FILE)?;
    let info: ShardInfo = std::str::from_utf8(&info_text)
        .ok()
        .and_then(|t| toml::from_str(t).ok())
        .ok_or_else(|| {
            shard_err(
                dir,
                format!("{SHARD_FILE} is not a shard description of this version of ppc (format {SHARD_FORMAT}); run the shard again"),
            )
        })?;
    if info.format != SHARD_FORMAT {
        return Err(shard_err(
            dir,
            format!(
                "{SHARD_FILE} has format {}, this ppc reads format {SHARD_FORMAT}: run the shard again with this version",
                info.format
            ),
        ));
    }
    let shard = Shard::new(info.index, info.count)
        .map_err(|e| shard_err(dir, format!("{SHARD_FILE}: {e}")))?;
    if info.shard_runs != shard.len(info.runs) {
        return Err(shard_err(
            dir,
            format!(
                "{SHARD_FILE} says {} runs, but shard {shard} of a {}-run sweep has {}",
                info.shard_runs,
                info.runs,
                shard.len(info.runs)
            ),
        ));
    }
    if info.finished != info.shard_runs {
        return Err(shard_err(
            dir,
            format!(
                "shard {shard} is incomplete: {} of its {} runs finished (it was interrupted); run it again",
                info.finished, info.shard_runs
            ),
        ));
    }
    let results = read(RESULTS_FILE)?;
    let (header, rows) =
        split_rows(&results).map_err(|m| shard_err(dir, format!("{RESULTS_FILE}: {m}")))?;
    check_rows(&header, &rows).map_err(|m| {
        shard_err(
            dir,
            format!("{RESULTS_FILE}: {m}; the shard was altered or damaged: run it again"),
        )
    })?;
    let want: Vec<usize> = shard.runs(info.runs).collect();
    let got: Vec<Option<usize>> = rows
        .iter()
        .map(|r| {
            let end = r
                .iter()
                .position(|&b| b == b',' || b == b'\n')
                .unwrap_or(r.len());
            std::str::from_utf8(&r[..end]).ok()?.parse().ok()
        })
        .collect();
    if got.len() != want.len() || got.iter().zip(&want).any(|(g, w)| *g != Some(*w)) {
        let shown = |v: &[Option<usize>]| -> String {
            let s: Vec<String> = v
                .iter()
                .take(8)
                .map(|x| x.map_or("?".into(), |x| x.to_string()))
                .collect();
            format!("{}{}", s.join(", "), if v.len() > 8 { ", ..." } else { "" })
        };
        let want_opt: Vec<Option<usize>> = want.iter().map(|&w| Some(w)).collect();
        return Err(shard_err(
            dir,
            format!(
                "{RESULTS_FILE} holds {} rows (runs {}) but shard {shard} of {} runs must hold {} (runs {}): the shard is incomplete or was altered; run it again",
                got.len(),
                shown(&got),
                info.runs,
                want.len(),
                shown(&want_opt)
            ),
        ));
    }
    let sweep_toml = read(SWEEP_FILE)?;
    if info.save_runs {
        let runs_dir = dir.join(RUNS_DIR);
        let mut names: Vec<String> = match std::fs::read_dir(&runs_dir) {
            Ok(rd) => rd
                .flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect(),
            Err(_) if want.is_empty() => Vec::new(),
            Err(e) => {
                return Err(shard_err(
                    dir,
                    format!(
                        "cannot read {RUNS_DIR}/: {e}; the shard saved its runs (--save-runs) but they are gone: run it again"
                    ),
                ));
            }
        };
        names.sort();
        // Only directories and regular files (what a run writes): checked here, before the
        // output is touched, as every other check.
        if let Err((path, what)) = plain_tree(&runs_dir) {
            return Err(shard_err(
                dir,
                format!(
                    "{} is a {what}, not a file or directory of a run: the shard was altered; run it again",
                    path.display()
                ),
            ));
        }
        let width = info.runs.saturating_sub(1).to_string().len().max(4);
        let mut expected: Vec<String> = want.iter().map(|i| format!("{i:0width$}")).collect();
        expected.sort();
        if names != expected {
            return Err(shard_err(
                dir,
                format!(
                    "{RUNS_DIR}/ holds {} entries but shard {shard} saved {} runs ({}...): some run directories are missing or foreign; run the shard again",
                    names.len(),
                    expected.len(),
                    expected.first().map(String::as_str).unwrap_or("")
                ),
            ));
        }
    }
    Ok(Read {
        dir: dir.to_path_buf(),
        info,
        header,
        rows,
        sweep_toml,
    })
}

/// Largest file of a shard read by the merge \[bytes\] (`results.csv` is about 1 KiB a run).
pub const MAX_SHARD_FILE_BYTES: u64 = 1 << 30;

/// The statuses a row of `results.csv` may have: every [`ppc_sim::RunStatus`] name and
/// [`crate::output::ERROR_STATUS`].
fn known_status(s: &str) -> bool {
    s == crate::output::ERROR_STATUS || ppc_sim::RunStatus::parse(s).is_some()
}

/// Whether a TOML value holds only finite numbers.
fn finite_toml(v: &toml::Value) -> bool {
    match v {
        toml::Value::Float(x) => x.is_finite(),
        toml::Value::Array(a) => a.iter().all(finite_toml),
        toml::Value::Table(t) => t.values().all(finite_toml),
        _ => true,
    }
}

/// Whether `name` is one of the metric columns that follow `message` in a sweep's header
/// ([`crate::Sweep::columns`]): `<metric>_<joint>`, `until_violation_t`, `until_violation_by`
/// or `<metric>_until_violation_<joint>`.
fn metric_column(name: &str) -> bool {
    use crate::output::{JOINT_COLUMNS, UNTIL_COLUMNS};
    let per_joint = |list: &[&str], suffix: &str| {
        name.rsplit_once('_').is_some_and(|(base, j)| {
            j.parse::<usize>().is_ok()
                && base
                    .strip_suffix(suffix)
                    .is_some_and(|metric| list.contains(&metric))
        })
    };
    name == "until_violation_t"
        || name == "until_violation_by"
        || per_joint(&JOINT_COLUMNS, "")
        || per_joint(&UNTIL_COLUMNS, "_until_violation")
}

/// Checks what a merge copies: the header is a sweep's (`run`, the axes, `seed`, `status`,
/// the violation's three columns, `message`, then the metric columns of [`metric_column`]), and every row holds
/// what [`Sweep::row_line`] writes: a TOML value of finite numbers per axis, an integer seed,
/// a known status, an empty or finite violation time, an empty or integer joint, an empty or
/// known stage, and empty or finite numbers in every per-joint column. A NaN or a made-up
/// status in a shard is refused, never published.
fn check_rows(header: &[u8], rows: &[Vec<u8>]) -> Result<(), String> {
    let record = |bytes: &[u8]| -> Result<Vec<String>, String> {
        let mut r = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(bytes);
        let mut rec = csv::StringRecord::new();
        match r.read_record(&mut rec) {
            Ok(true) => Ok(rec.iter().map(str::to_string).collect()),
            Ok(false) => Err("an empty record".to_string()),
            Err(e) => Err(format!("not UTF-8 CSV ({e})")),
        }
    };
    let names = record(header).map_err(|e| format!("header: {e}"))?;
    let fixed = [
        "seed",
        "status",
        "violation_t",
        "violation_joint",
        "violation_stage",
        "message",
    ];
    let seed_at = names.iter().position(|n| n == "seed");
    let shape_ok = names.first().is_some_and(|n| n == "run")
        && seed_at.is_some_and(|i| {
            names.len() >= i + fixed.len()
                && names[i..i + fixed.len()]
                    .iter()
                    .zip(fixed)
                    .all(|(a, b)| a == b)
                && names[i + fixed.len()..].iter().all(|n| metric_column(n))
        });
    let Some(seed_at) = seed_at.filter(|_| shape_ok) else {
        return Err(
            "its header is not the columns of a sweep (run, the axes, seed, status, violation_t, violation_joint, violation_stage, message, the per-joint columns)"
                .to_string(),
        );
    };
    for row in rows {
        let cells = record(row)?;
        let run = cells.first().map_or("?", String::as_str);
        let bad = |column: &str, value: &str, why: &str| {
            format!(
                "row of run {}: {column} = \"{}\": {why}",
                ppc_sim::config::bounded(run),
                ppc_sim::config::bounded(value)
            )
        };
        if cells.len() != names.len() {
            return Err(format!(
                "row of run {}: {} fields, the header has {}",
                ppc_sim::config::bounded(run),
                cells.len(),
                names.len()
            ));
        }
        for (i, (name, cell)) in names.iter().zip(&cells).enumerate() {
            let number = |c: &str| c.is_empty() || c.parse::<f64>().is_ok_and(f64::is_finite);
            let ok = match i {
                0 => true, // checked against the shard's runs
                i if i < seed_at => toml::from_str::<toml::Table>(&format!("v = {cell}"))
                    .is_ok_and(|t| t.len() == 1 && t.values().all(finite_toml)),
                i if i == seed_at => cell.parse::<u64>().is_ok(),
                i if i == seed_at + 1 => known_status(cell),
                i if i == seed_at + 2 => number(cell),
                i if i == seed_at + 3 => cell.is_empty() || cell.parse::<usize>().is_ok(),
                i if i == seed_at + 4 => {
                    cell.is_empty() || cell == "position" || cell == "velocity"
                }
                i if i == seed_at + 5 => true, // the message: any text
                _ if name == "until_violation_by" => {
                    cell.is_empty() || cell == "controller" || cell == "true_error"
                }
                _ => number(cell),
            };
            if !ok {
                let why = match i {
                    i if i < seed_at => "not a TOML value of finite numbers (an axis value)",
                    i if i == seed_at => "not a seed (an unsigned integer)",
                    i if i == seed_at + 1 => {
                        "not a status (completed, funnel_violated, diverged, link_lost, interrupted, controller_failed or error)"
                    }
                    i if i == seed_at + 3 => "not a joint number",
                    i if i == seed_at + 4 => "not a stage (position or velocity)",
                    _ if name == "until_violation_by" => "not controller or true_error (or empty)",
                    _ => "not a finite number (or empty)",
                };
                return Err(bad(name, cell, why));
            }
        }
    }
    Ok(())
}

/// The first entry under `dir` (recursively) that is neither a directory nor a regular file
/// (a symbolic link, a FIFO, a device), with what it is.
fn plain_tree(dir: &Path) -> Result<(), (PathBuf, &'static str)> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries.flatten() {
        let path = e.path();
        let Ok(ft) = e.file_type() else { continue };
        if ft.is_dir() {
            plain_tree(&path)?;
        } else if !ft.is_file() {
            let what = if ft.is_symlink() {
                "symbolic link"
            } else {
                "special file (a FIFO, a device or a socket)"
            };
            return Err((path, what));
        }
    }
    Ok(())
}

/// Splits `results.csv` into its header and its rows, each the exact bytes of one CSV record
/// with its terminator (a quoted field may hold a newline: records are found by the CSV
/// reader, not by lines).
fn split_rows(bytes: &[u8]) -> Result<(Vec<u8>, Vec<Vec<u8>>), String> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(false)
        .from_reader(bytes);
    let mut starts = Vec::new();
    let mut record = csv::ByteRecord::new();
    loop {
        let start = reader.position().byte() as usize;
        match reader.read_byte_record(&mut record) {
            Ok(true) => starts.push(start),
            Ok(false) => break,
            Err(e) => {
                return Err(format!(
                    "not a valid CSV file ({e}); the shard is damaged: run it again"
                ));
            }
        }
    }
    if starts.is_empty() {
        return Err("is empty (no header); the shard is damaged: run it again".into());
    }
    if !bytes.ends_with(b"\n") {
        return Err("does not end with a newline (it was cut short); run the shard again".into());
    }
    starts.push(bytes.len());
    let mut parts = starts.windows(2).map(|w| bytes[w[0]..w[1]].to_vec());
    let header = parts.next().unwrap_or_default();
    Ok((header, parts.collect()))
}

/// Merges the shard directories `dirs` (in any order) into the sweep directory `out` (see
/// the module docs): `results.csv` byte-identical to the unsharded sweep's, `sweep.toml`, and
/// `runs/NNNN/` when the shards saved their runs. Every check is done before `out` is
/// touched; `out` follows the policy of every command ([`ppc_outdir::check_target`]; `force`
/// to replace a foreign directory, moved aside). [`check_shards`] then [`MergePlan::write`].
pub fn merge(dirs: &[PathBuf], out: &Path, force: bool) -> Result<MergeReport, SweepError> {
    check_shards(dirs)?.write(out, force)
}

/// Shards checked to make one whole sweep, with the merged `results.csv`, ready to be
/// written ([`check_shards`]).
pub struct MergePlan {
    shards: Vec<Read>,
    /// The index in `shards` of shard 0.
    shard0: usize,
    results: Vec<u8>,
    notes: Vec<String>,
}

impl MergePlan {
    /// The sweep's name.
    pub fn sweep(&self) -> &str {
        &self.shards[0].info.sweep
    }

    /// The merged `results.csv`.
    pub fn results_csv(&self) -> &[u8] {
        &self.results
    }

    /// Writes the merge into `out` (refused if `out` is one of the shards), as one published
    /// directory of kind `sweep`.
    pub fn write(self, out: &Path, force: bool) -> Result<MergeReport, SweepError> {
        let out_abs = std::path::absolute(out).unwrap_or_else(|_| out.to_path_buf());
        for s in &self.shards {
            let d = &s.dir;
            let same = match (std::fs::canonicalize(d), std::fs::canonicalize(out)) {
                (Ok(a), Ok(b)) => a == b,
                _ => std::path::absolute(d).is_ok_and(|a| a == out_abs),
            };
            if same {
                return Err(shard_err(
                    d,
                    "is also the output directory (--out): give another --out, the shards are read, not replaced",
                ));
            }
        }
        let MergePlan {
            shards,
            shard0,
            results,
            mut notes,
        } = self;
        let first = &shards[0];
        let (total, n) = (first.info.runs, first.info.count);
        let shard0 = &shards[shard0];
        ppc_outdir::check_target(out, Kind::Sweep, ppc_outdir::Policy { force })
            .map_err(outdir_error)?;
        let staging = ppc_outdir::Staging::begin(out, Kind::Sweep, ppc_outdir::Policy { force })
            .map_err(outdir_error)?;
        notes.extend(staging.notes().iter().cloned());
        let stage = staging.path().to_path_buf();
        for (name, bytes) in [(SWEEP_FILE, &shard0.sweep_toml), (RESULTS_FILE, &results)] {
            let p = stage.join(name);
            ppc_outdir::write_atomic(&p, bytes).map_err(io_err(&p))?;
        }
        let save_runs = first.info.save_runs;
        if save_runs {
            let runs_out = stage.join(RUNS_DIR);
            std::fs::create_dir_all(&runs_out).map_err(io_err(&runs_out))?;
            let mut copied = false;
            for s in &shards {
                let from = s.dir.join(RUNS_DIR);
                if s.info.shard_runs == 0 {
                    continue;
                }
                for e in std::fs::read_dir(&from).map_err(io_err(&from))? {
                    let e = e.map_err(io_err(&from))?;
                    copied |= link_tree(&e.path(), &runs_out.join(e.file_name()))?;
                }
            }
            if copied {
                notes.push(format!(
                    "the shards' {RUNS_DIR}/ are on another file system than the output: copied, not linked"
                ));
            }
        }
        let committed = staging
            .commit(
                &format!("sweep {}: {total} of {total} runs", first.info.sweep),
                true,
            )
            .map_err(outdir_error)?;
        notes.extend(committed.notes);
        if let Some(r) = &committed.replaced {
            notes.push(format!(
                "the directory's previous content (not a ppc output) was moved to {}",
                r.display()
            ));
        }
        Ok(MergeReport {
            sweep: first.info.sweep.clone(),
            runs: total,
            shards: n,
            save_runs,
            path: committed.path,
            notes,
        })
    }
}

/// Reads the shard directories `dirs` and checks that they are every shard of one sweep,
/// once each, complete (see the module docs); returns the merge, not yet written.
pub fn check_shards(dirs: &[PathBuf]) -> Result<MergePlan, SweepError> {
    if dirs.is_empty() {
        return Err(SweepError::Merge {
            message: "no shard directory given: ppc sweep merge SHARD_DIR... --out DIR".into(),
        });
    }
    let shards = dirs
        .iter()
        .map(|d| read_shard(d))
        .collect::<Result<Vec<_>, _>>()?;
    let first = &shards[0];
    for s in &shards[1..] {
        let (a, b) = (&first.info, &s.info);
        if a.identity != b.identity || a.runs != b.runs || a.sweep != b.sweep {
            return Err(shard_err(
                &s.dir,
                format!(
                    "is a shard of another sweep: `{}` ({} runs, identity {}, ppc {}) but {} is of `{}` ({} runs, identity {}, ppc {}): merge the shards of one sweep, run with the same sweep file, scenarios and ppc",
                    b.sweep,
                    b.runs,
                    b.identity,
                    b.ppc_version,
                    first.dir.display(),
                    a.sweep,
                    a.runs,
                    a.identity,
                    a.ppc_version
                ),
            ));
        }
        if a.count != b.count {
            return Err(shard_err(
                &s.dir,
                format!(
                    "is shard {}/{} but {} is shard {}/{}: the shards of one merge must come from one split (the same N)",
                    b.index,
                    b.count,
                    first.dir.display(),
                    a.index,
                    a.count
                ),
            ));
        }
        if a.save_runs != b.save_runs {
            let (with, without) = if b.save_runs {
                (&s.dir, &first.dir)
            } else {
                (&first.dir, &s.dir)
            };
            return Err(shard_err(
                &s.dir,
                format!(
                    "{} saved its runs (--save-runs) but {} did not: run every shard with or every shard without --save-runs",
                    with.display(),
                    without.display()
                ),
            ));
        }
        if s.header != first.header {
            return Err(shard_err(
                &s.dir,
                format!(
                    "{RESULTS_FILE} has other columns than {}'s",
                    first.dir.display()
                ),
            ));
        }
    }
    let n = first.info.count;
    let mut by_index: BTreeMap<usize, &Read> = BTreeMap::new();
    for s in &shards {
        if let Some(prev) = by_index.insert(s.info.index, s) {
            let same = matches!(
                (std::fs::canonicalize(&s.dir), std::fs::canonicalize(&prev.dir)),
                (Ok(a), Ok(b)) if a == b
            );
            return Err(shard_err(
                &s.dir,
                if same {
                    format!(
                        "is given twice (shard {}/{n}): give each shard once",
                        s.info.index
                    )
                } else {
                    format!(
                        "is shard {}/{n}, as {} is: give each shard once",
                        s.info.index,
                        prev.dir.display()
                    )
                },
            ));
        }
    }
    let missing: Vec<usize> = (0..n).filter(|i| !by_index.contains_key(i)).collect();
    if !missing.is_empty() {
        let shown: Vec<String> = missing
            .iter()
            .take(10)
            .map(|i| format!("{i}/{n}"))
            .collect();
        let given: Vec<String> = shards
            .iter()
            .take(10)
            .map(|s| format!("{} ({}/{n})", s.dir.display(), s.info.index))
            .collect();
        return Err(SweepError::Merge {
            message: format!(
                "sweep `{}` has {n} shards but {} {} missing: {}{}; the directories given hold {}{}\n    fix: run `ppc sweep SWEEP.toml --shard I/{n}` for each missing I and add its directory",
                first.info.sweep,
                missing.len(),
                if missing.len() == 1 { "is" } else { "are" },
                shown.join(", "),
                if missing.len() > 10 { ", ..." } else { "" },
                given.join(", "),
                if shards.len() > 10 { ", ..." } else { "" },
            ),
        });
    }
    let total = first.info.runs;
    let mut results = Vec::with_capacity(
        first.header.len()
            + shards
                .iter()
                .map(|s| s.rows.iter().map(Vec::len).sum::<usize>())
                .sum::<usize>(),
    );
    results.extend_from_slice(&first.header);
    for run in 0..total {
        let s = by_index[&(run % n)];
        results.extend_from_slice(&s.rows[run / n]);
    }
    let shard0 = by_index[&0];
    let mut notes = Vec::new();
    if let Some(other) = shards.iter().find(|s| s.sweep_toml != shard0.sweep_toml) {
        notes.push(format!(
            "{SWEEP_FILE} of {} differs from {}'s (the same runs, written from another place): the merge keeps shard 0's",
            other.dir.display(),
            shard0.dir.display()
        ));
    }
    let shard0 = shards
        .iter()
        .position(|s| s.info.index == 0)
        .unwrap_or_default();
    Ok(MergePlan {
        shards,
        shard0,
        results,
        notes,
    })
}

/// Recreates the tree `from` at `to`: directories made, files hard-linked (a shard's files
/// are never rewritten in place: every output is written to a temporary name and renamed),
/// copied when linking fails (another file system). Returns whether a file was copied.
fn link_tree(from: &Path, to: &Path) -> Result<bool, SweepError> {
    let meta = std::fs::symlink_metadata(from).map_err(io_err(from))?;
    if meta.is_dir() {
        std::fs::create_dir(to).map_err(io_err(to))?;
        let mut copied = false;
        for e in std::fs::read_dir(from).map_err(io_err(from))? {
            let e = e.map_err(io_err(from))?;
            copied |= link_tree(&e.path(), &to.join(e.file_name()))?;
        }
        Ok(copied)
    } else if meta.is_file() {
        if std::fs::hard_link(from, to).is_ok() {
            return Ok(false);
        }
        std::fs::copy(from, to).map_err(io_err(to))?;
        Ok(true)
    } else {
        Err(SweepError::Shard {
            dir: from.display().to_string(),
            message: "is neither a file nor a directory (a run's files are): the shard was altered; run it again".into(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_runs() {
        for total in [0usize, 1, 5, 12, 13] {
            for count in 1..=9 {
                let mut seen = vec![0; total];
                for index in 0..count {
                    let s = Shard::new(index, count).unwrap();
                    let runs: Vec<usize> = s.runs(total).collect();
                    assert_eq!(runs.len(), s.len(total), "{s} of {total}");
                    for r in runs {
                        assert!(s.contains(r));
                        seen[r] += 1;
                    }
                }
                assert!(
                    seen.iter().all(|&c| c == 1),
                    "total {total}, count {count}: {seen:?}"
                );
            }
        }
        assert_eq!(
            Shard::new(2, 3).unwrap().runs(10).collect::<Vec<_>>(),
            [2, 5, 8]
        );
    }

    #[test]
    fn shard_specs_are_checked() {
        assert_eq!(Shard::parse("0/1").unwrap(), Shard { index: 0, count: 1 });
        assert_eq!(
            Shard::parse(" 3 / 7 ").unwrap(),
            Shard { index: 3, count: 7 }
        );
        for (text, needle) in [
            ("3/3", "I = 3 is not below N = 3"),
            ("0/0", "N = 0"),
            ("1", "expected I/N"),
            ("-1/4", "I = \"-1\""),
            ("a/4", "I = \"a\""),
            ("1/x", "N = \"x\""),
            ("0/2000000", "at most 1000000"),
        ] {
            let e = Shard::parse(text).unwrap_err().to_string();
            assert!(e.contains(needle), "{text}: {e}");
            assert!(
                e.contains(&format!("--shard {text}")) || e.contains("--shard"),
                "{e}"
            );
        }
    }

    #[test]
    fn fnv_matches_the_reference_vectors() {
        // FNV-1a 64 of "" and "a" (the published test vectors), without the length prefix.
        let raw = |s: &[u8]| {
            let mut h = Fnv::new();
            for b in s {
                h.0 ^= u64::from(*b);
                h.0 = h.0.wrapping_mul(0x0000_0100_0000_01B3);
            }
            h.0
        };
        assert_eq!(raw(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(raw(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(raw(b"foobar"), 0x8594_4171_f739_67e8);
        // With lengths, field boundaries count.
        let two = |a: &[u8], b: &[u8]| {
            let mut h = Fnv::new();
            h.field(a);
            h.field(b);
            h.0
        };
        assert_ne!(two(b"ab", b"c"), two(b"a", b"bc"));
    }

    #[test]
    fn rows_are_split_as_records_not_lines() {
        let csv = b"run,message\n0,\"two\nlines\"\n1,plain\n";
        let (h, rows) = split_rows(csv).unwrap();
        assert_eq!(h, b"run,message\n");
        assert_eq!(
            rows,
            vec![b"0,\"two\nlines\"\n".to_vec(), b"1,plain\n".to_vec()]
        );
        assert!(split_rows(b"run\n0").unwrap_err().contains("newline"));
        assert!(split_rows(b"").unwrap_err().contains("empty"));
    }
}
