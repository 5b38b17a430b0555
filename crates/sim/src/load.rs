//! From text to a [`Scenario`]: TOML parsing (syntax errors with line and column), `--set`
//! overrides on dotted key paths, and deserialisation with the key path of any error and a
//! suggestion for a misspelt key.

use std::io::Read as _;
use std::path::Path;

use crate::config::{MAX_OVERRIDE_BYTES, MAX_SCENARIO_BYTES, bounded};
use crate::error::{Problem, ScenarioError};
use crate::scenario::Scenario;

/// Reads a text file of at most `limit` bytes: refuses anything but a regular file before
/// opening it (a FIFO would block, `/dev/zero` never ends), reads at most `limit + 1` bytes
/// (a file that grows meanwhile is still bounded), and reports invalid UTF-8 with its line and
/// column. `what` names the kind of file in messages (`scenario`, `sweep`).
pub fn read_text(path: &Path, limit: u64, what: &str) -> Result<String, ScenarioError> {
    let file = path.display().to_string();
    let err = |message: String| ScenarioError::Read {
        file: file.clone(),
        message,
    };
    let meta = std::fs::metadata(path).map_err(|e| err(e.to_string()))?;
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a directory"
        } else {
            "not a regular file (a FIFO, socket or device)"
        };
        return Err(err(format!("is {kind}; give a {what} file (TOML text)")));
    }
    if meta.len() > limit {
        return Err(err(format!(
            "is {} bytes, more than the limit of {limit} bytes for a {what} file; is it the right file?",
            meta.len()
        )));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    std::fs::File::open(path)
        .and_then(|f| f.take(limit + 1).read_to_end(&mut bytes))
        .map_err(|e| err(e.to_string()))?;
    if bytes.len() as u64 > limit {
        return Err(err(format!(
            "grew beyond the limit of {limit} bytes while being read"
        )));
    }
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let valid = std::str::from_utf8(&e.as_bytes()[..at]).unwrap_or("");
        let (line, column) = line_col(valid, at);
        ScenarioError::Syntax {
            file: file.clone(),
            line,
            column,
            message: format!(
                "invalid UTF-8 (byte {at}, value 0x{:02x}): a {what} file must be UTF-8 text; re-save it as UTF-8",
                e.as_bytes()[at]
            ),
        }
    })
}

/// The paper's Delay-1 scenario, the built-in default (`scenarios/paper/delay1.toml`).
pub const PAPER_DELAY1: &str = include_str!("../../../scenarios/paper/delay1.toml");

/// A scenario's text and where it came from.
#[derive(Debug, Clone)]
pub struct Source {
    /// The file path as given, or a description for built-in text.
    pub name: String,
    /// The TOML text.
    pub text: String,
    /// `--set KEY=VALUE` overrides, applied in order on top of the text.
    pub overrides: Vec<String>,
    /// The directory that relative paths in the scenario (`robot.urdf`, `nominal.urdf`)
    /// resolve against: the file's directory; `None` (built-in text) means the current
    /// directory. See [`Source::base_dir`].
    pub dir: Option<std::path::PathBuf>,
}

impl Source {
    /// Reads a scenario file: a regular file of at most [`MAX_SCENARIO_BYTES`] of UTF-8 text
    /// (a FIFO, a device or a directory is refused before it is opened; invalid UTF-8 is
    /// reported with its line and column).
    pub fn from_file(path: &std::path::Path) -> Result<Source, ScenarioError> {
        let text = read_text(path, MAX_SCENARIO_BYTES, "scenario")?;
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => std::path::PathBuf::from("."),
        };
        Ok(Source {
            name: path.display().to_string(),
            text,
            overrides: Vec::new(),
            dir: Some(dir),
        })
    }

    /// The built-in paper scenario (Delay 1).
    pub fn builtin() -> Source {
        Source {
            name: "<built-in: scenarios/paper/delay1.toml>".to_string(),
            text: PAPER_DELAY1.to_string(),
            overrides: Vec::new(),
            dir: None,
        }
    }

    /// Adds `--set` overrides.
    pub fn with_overrides(mut self, overrides: &[String]) -> Source {
        self.overrides.extend_from_slice(overrides);
        self
    }

    /// The directory relative paths in the scenario resolve against: the scenario file's
    /// directory, or `.` (the current directory) for built-in text.
    pub fn base_dir(&self) -> &std::path::Path {
        self.dir.as_deref().unwrap_or(std::path::Path::new("."))
    }

    /// Where `key` (a dotted path, indices stripped) is set: `--set` if an override names it,
    /// else the line of the file that assigns it.
    pub fn locate(&self, key: &str) -> Option<String> {
        let key = strip_indices(key);
        let overridden = self.overrides.iter().any(|o| override_sets(o, &key));
        if overridden {
            return Some("set by --set".to_string());
        }
        // The line assigning `key`, or failing that the one assigning its longest prefix (an
        // inline table such as `position_funnel = { start = 2.0, ... }`).
        let mut table = String::new();
        let mut best: Option<(usize, usize)> = None;
        for (i, raw) in self.text.lines().enumerate() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.starts_with('[') {
                table = line
                    .trim_matches(|c| c == '[' || c == ']')
                    .trim()
                    .to_string();
                // The header of the table itself (an unknown table is reported at its key).
                if table == key {
                    return Some(format!("line {}", i + 1));
                }
                if key.starts_with(&format!("{table}."))
                    && best.is_none_or(|(len, _)| table.len() > len)
                {
                    best = Some((table.len(), i + 1));
                }
                continue;
            }
            if let Some((k, _)) = line.split_once('=') {
                let k = k.trim().trim_matches('"');
                let full = if table.is_empty() {
                    k.to_string()
                } else {
                    format!("{table}.{k}")
                };
                if full == key {
                    return Some(format!("line {}", i + 1));
                }
                if key.starts_with(&format!("{full}."))
                    && best.is_none_or(|(len, _)| full.len() > len)
                {
                    best = Some((full.len(), i + 1));
                }
            }
        }
        best.map(|(_, line)| format!("line {line}"))
    }

    /// Parses, applies the overrides and deserialises.
    pub fn parse(&self) -> Result<Scenario, ScenarioError> {
        let mut table: toml::Table = self.text.parse().map_err(|e: toml::de::Error| {
            let (line, column) = e
                .span()
                .map(|s| line_col(&self.text, s.start))
                .unwrap_or((1, 1));
            ScenarioError::Syntax {
                file: self.name.clone(),
                line,
                column,
                message: e.message().trim().to_string(),
            }
        })?;
        for arg in &self.overrides {
            apply_override(&mut table, arg)?;
        }
        serde_path_to_error::deserialize::<_, Scenario>(table).map_err(|e| {
            let key = e.path().to_string();
            let inner = e.inner().message().trim().to_string();
            let message = match inner.split('`').nth(1) {
                Some(name) if inner.starts_with("unknown field") => format!("unknown key `{name}`"),
                Some(name) if inner.starts_with("unknown variant") => {
                    format!("unknown value `{name}`")
                }
                _ => humanize(&inner),
            };
            let mut p = Problem::new(display_path(&key), "", message);
            if let Some(fix) = suggestion(&inner).or_else(|| type_fix(&inner, &key)) {
                p = p.fix(fix);
            }
            p.location = self.locate(&key);
            ScenarioError::Invalid {
                file: self.name.clone(),
                problems: vec![p],
            }
        })
    }
}

/// serde's wording in the user's terms: `struct RobotSpec` is a table, `f64` a number,
/// `u64` a whole number, a sequence a list.
fn humanize(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut words = message.split(' ').peekable();
    while let Some(w) = words.next() {
        let replaced = match w.trim_end_matches(',') {
            "struct" | "map"
                if words
                    .peek()
                    .is_some_and(|n| n.ends_with("Spec") || n.ends_with("Spec,")) =>
            {
                let next = words.next().unwrap_or("");
                let comma = if next.ends_with(',') { "," } else { "" };
                format!("a table{comma}")
            }
            "f64" => format!("a number{}", if w.ends_with(',') { "," } else { "" }),
            "u64" | "usize" | "i64" => format!(
                "a whole number >= 0{}",
                if w.ends_with(',') { "," } else { "" }
            ),
            "sequence" => format!("list{}", if w.ends_with(',') { "," } else { "" }),
            _ => w.to_string(),
        };
        if !out.is_empty() {
            out.push(' ');
        }
        out.push_str(&replaced);
    }
    bounded(&out)
}

/// A fix for a type error, from what serde expected.
fn type_fix(message: &str, key: &str) -> Option<String> {
    let expected = message.split_once("expected ")?.1;
    let key = display_path(key);
    Some(
        if expected.starts_with("struct") || expected.starts_with("map") {
            format!(
                "`{key}` is a table: write it as [{key}] with its keys on the following lines, or inline as {key} = {{ ... }}"
            )
        } else if expected.starts_with("f64") {
            format!("write a number, e.g. {key} = 0.5")
        } else if expected.starts_with("u64") || expected.starts_with("usize") {
            format!("write a whole number, e.g. {key} = 10")
        } else if expected.starts_with("a sequence") || expected.starts_with("a number or a list") {
            format!("write a list with one number per joint, e.g. {key} = [1.0, 2.0]")
        } else if expected.starts_with("a boolean") {
            format!("write true or false, e.g. {key} = true")
        } else if expected.starts_with("a string") {
            format!("write a quoted string, e.g. {key} = \"...\"")
        } else {
            return None;
        },
    )
}

/// Whether the override `KEY=VALUE` sets `key` (an index-free key path): its key is `key`,
/// a table above it, or a key inside it (an unknown table created by `--set a.b=1` is `a`).
pub fn override_sets(arg: &str, key: &str) -> bool {
    let k = arg.split('=').next().unwrap_or("").trim();
    k == key || key.starts_with(&format!("{k}.")) || k.starts_with(&format!("{key}."))
}

/// 1-based line and column of byte offset `at` in `text`.
pub fn line_col(text: &str, at: usize) -> (usize, usize) {
    let before = &text[..at.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before
        .rsplit('\n')
        .next()
        .map(|l| l.chars().count())
        .unwrap_or(0)
        + 1;
    (line, column)
}

/// `a.b[0].c` -> `a.b.c`: a key path without its list indices.
pub fn strip_indices(key: &str) -> String {
    let mut out = String::new();
    let mut depth = 0;
    for c in key.chars() {
        match c {
            '[' => depth += 1,
            ']' => depth -= 1,
            _ if depth == 0 => out.push(c),
            _ => {}
        }
    }
    out
}

/// serde_path_to_error prints `.` for the root; show the 1-based joint in list indices.
fn display_path(key: &str) -> String {
    if key == "." {
        return "(top level)".to_string();
    }
    let mut out = String::new();
    let mut num = String::new();
    let mut in_index = false;
    for c in key.chars() {
        match c {
            '[' => {
                in_index = true;
                num.clear();
            }
            ']' if in_index => {
                in_index = false;
                let i: usize = num.parse().unwrap_or(0);
                out.push_str(&format!("[{}]", i + 1));
            }
            _ if in_index => num.push(c),
            _ => out.push(c),
        }
    }
    out
}

/// For serde's "unknown field `x`, expected one of `a`, `b`" (and "unknown variant"): the
/// closest valid name by Jaro-Winkler similarity (> 0.7) and the valid names, as a fix.
/// Every reader of our TOML files (scenarios, sweeps) uses it.
pub fn suggestion(message: &str) -> Option<String> {
    let unknown = message.split('`').nth(1)?;
    let (_, expected) = message.split_once("expected")?;
    let options: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
    if options.is_empty() {
        return None;
    }
    let best = options
        .iter()
        .map(|o| (strsim::jaro_winkler(unknown, o), *o))
        .fold((0.0, ""), |a, b| if b.0 > a.0 { b } else { a });
    if message.starts_with("unknown field") || message.starts_with("unknown variant") {
        if best.0 > 0.7 {
            Some(format!(
                "did you mean `{}`? valid: {}",
                best.1,
                options.join(", ")
            ))
        } else {
            Some(format!("valid: {}", options.join(", ")))
        }
    } else {
        None
    }
}

/// Applies `a.b.c=VALUE`: VALUE is a TOML value (`5`, `[3, 0.25]`, `"sine"`, `true`); a bare
/// word that is not valid TOML is taken as a string (`--set observer.kind=none`).
fn apply_override(table: &mut toml::Table, arg: &str) -> Result<(), ScenarioError> {
    let bad = |message: &str| ScenarioError::Override {
        arg: bounded(&arg.escape_debug().to_string()),
        message: message.to_string(),
    };
    let (key, raw) = arg
        .split_once('=')
        .ok_or_else(|| bad("expected KEY=VALUE, e.g. sim.t_end=5"))?;
    let path: Vec<&str> = key.trim().split('.').map(str::trim).collect();
    if path.iter().any(|s| s.is_empty()) {
        return Err(bad(
            "the key must be a dotted path such as controller.k_position",
        ));
    }
    if arg.len() > MAX_OVERRIDE_BYTES {
        return Err(bad(&format!(
            "is {} bytes long, more than the limit of {MAX_OVERRIDE_BYTES}; put large values in the scenario file",
            arg.len()
        )));
    }
    let raw = raw.trim();
    if raw.contains(['\n', '\r']) {
        return Err(bad(
            "the value spans several lines: one --set gives one KEY=VALUE; use another --set for another key",
        ));
    }
    let value = match format!("v = {raw}").parse::<toml::Table>() {
        Ok(t) if t.len() != 1 => {
            return Err(bad(
                "text after the value: one --set gives one KEY=VALUE; use another --set for another key",
            ));
        }
        Ok(mut t) => t.remove("v").ok_or_else(|| bad("no value"))?,
        Err(_) if !raw.is_empty() && !raw.contains(['[', '{', '"', '\'']) => {
            toml::Value::String(raw.to_string())
        }
        Err(e) => {
            return Err(bad(&format!(
                "the value is not valid TOML: {}",
                e.message().trim()
            )));
        }
    };
    let (last, parents) = path.split_last().ok_or_else(|| bad("empty key"))?;
    let mut cur = table;
    for (depth, seg) in parents.iter().enumerate() {
        let entry = cur
            .entry(seg.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = entry.as_table_mut().ok_or_else(|| {
            bad(&format!(
                "`{}` is a value, not a table",
                path[..=depth].join(".")
            ))
        })?;
    }
    cur.insert(last.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn src(text: &str, sets: &[&str]) -> Source {
        Source {
            name: "test.toml".into(),
            text: text.into(),
            overrides: sets.iter().map(|s| s.to_string()).collect(),
            dir: None,
        }
    }

    #[test]
    fn builtin_parses() {
        let s = Source::builtin().parse().unwrap();
        assert_eq!(s.controller.k_position, vec![2.0, 0.25]);
    }

    #[test]
    fn syntax_error_has_line_and_column() {
        let e = src("[sim]\nt_end = = 3\n", &[]).parse().unwrap_err();
        match e {
            ScenarioError::Syntax { line, column, .. } => assert_eq!((line, column), (2, 9)),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn unknown_key_is_named_with_a_suggestion_and_its_line() {
        let e = src("[controller]\nk_postion = [1, 2]\n", &[])
            .parse()
            .unwrap_err();
        let p = &e.problems()[0];
        assert_eq!(p.key, "controller.k_postion");
        assert!(
            p.fix
                .as_deref()
                .unwrap()
                .contains("did you mean `k_position`"),
            "{p}"
        );
        assert_eq!(p.location.as_deref(), Some("line 2"));
    }

    #[test]
    fn wrong_type_names_the_key() {
        let e = src("[sim]\ndt = \"fast\"\n", &[]).parse().unwrap_err();
        let p = &e.problems()[0];
        assert_eq!(p.key, "sim.dt");
        assert!(p.message.contains("invalid type"), "{p}");
    }

    #[test]
    fn overrides_apply_on_dotted_paths() {
        let s = src(
            "",
            &[
                "sim.t_end=5",
                "controller.k_position=[3,0.25]",
                "observer.kind=none",
            ],
        )
        .parse()
        .unwrap();
        assert_eq!(s.sim.t_end, 5.0);
        assert_eq!(s.controller.k_position, vec![3.0, 0.25]);
        assert_eq!(s.observer.kind, crate::scenario::ObserverKind::None);
        let e = src("", &["sim.t_end"]).parse().unwrap_err();
        assert!(matches!(e, ScenarioError::Override { .. }));
        let e = src("[sim]\ndt = 1e-4\n", &["sim.dt.x=1"])
            .parse()
            .unwrap_err();
        assert!(e.to_string().contains("`sim.dt` is a value"), "{e}");
        let e = src("", &["sim.dtt=1"]).parse().unwrap_err();
        assert_eq!(e.problems()[0].location.as_deref(), Some("set by --set"));
    }

    #[test]
    fn list_index_errors_are_one_based() {
        let e = src("[controller]\nk_position = [1, \"x\"]\n", &[])
            .parse()
            .unwrap_err();
        assert_eq!(e.problems()[0].key, "controller.k_position[2]");
    }
}
