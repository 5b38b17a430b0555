//! A robot named on the command line (`ROBOT [--tip LINK] [--lock JOINT=VALUE]... [--g G]`),
//! loaded through the scenario's own `[robot]` rules ([`ppc_sim::robot_model`]): the flags
//! become the scenario keys `robot.kind` / `robot.urdf`, `robot.tip`, `robot.lock.JOINT` and
//! `robot.g`, applied as `--set` overrides, so a value is parsed and checked by the same code
//! as in a scenario file and its errors name the flag.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use ppc_dynamics::{Model, builtin_names};
use ppc_sim::{ScenarioError, Source};

/// A robot as given on the command line.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotArg {
    /// A built-in robot's name (`ppc_dynamics::builtin_names`) or a URDF file.
    pub robot: String,
    /// `--tip`: the link the chain ends at (`robot.tip`).
    pub tip: Option<String>,
    /// `--lock JOINT=VALUE`, in the order given (`robot.lock`).
    pub lock: Vec<String>,
    /// `--g`: gravity \[m/s^2\] (`robot.g`); `None`: the scenario's default, 9.81.
    pub g: Option<f64>,
}

/// What the robot is, for a scenario's `[robot]` table.
#[derive(Debug, Clone, PartialEq)]
pub enum RobotKind {
    /// A built-in robot, `kind = NAME`.
    Builtin(&'static str),
    /// A URDF file (absolute path), `kind = "urdf"`.
    Urdf(PathBuf),
}

/// A robot loaded from the command line: its model and how to name it in a scenario.
#[derive(Debug, Clone)]
pub struct LoadedRobot {
    /// The model, with its gravity.
    pub model: Model,
    /// Built in or a file.
    pub kind: RobotKind,
    /// The `--lock` values as parsed (the scenario's `robot.lock`).
    pub lock: BTreeMap<String, f64>,
    /// `robot.g`.
    pub g: f64,
}

/// Why a command-line robot does not load: the message names the flag (`ROBOT`, `--tip`,
/// `--lock`, `--g`) and gives the scenario's reason and fix.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct RobotError(pub String);

/// The flag a `[robot]` key came from.
fn flag(key: &str) -> &'static str {
    if key.starts_with("robot.tip") {
        "--tip"
    } else if key.starts_with("robot.lock") {
        "--lock"
    } else if key.starts_with("robot.g") {
        "--g"
    } else {
        "ROBOT"
    }
}

impl RobotArg {
    /// The `--set` overrides that say the same as the flags.
    fn overrides(&self) -> Result<(Vec<String>, RobotKind), RobotError> {
        let quoted = |s: &str| toml::Value::String(s.to_string()).to_string();
        let mut set = Vec::new();
        let kind = if let Some(b) = builtin_names().into_iter().find(|b| *b == self.robot) {
            set.push(format!("robot.kind={}", quoted(b)));
            RobotKind::Builtin(b)
        } else {
            let path = Path::new(&self.robot);
            if !path.exists() {
                return Err(RobotError(format!(
                    "unknown robot `{}`: not a built-in robot and no such file; give a URDF file or one of: {}",
                    self.robot,
                    builtin_names().join(", ")
                )));
            }
            let abs = path
                .canonicalize()
                .or_else(|_| std::path::absolute(path))
                .unwrap_or_else(|_| path.to_path_buf());
            set.push("robot.kind=\"urdf\"".to_string());
            set.push(format!("robot.urdf={}", quoted(&abs.display().to_string())));
            RobotKind::Urdf(abs)
        };
        if let Some(tip) = &self.tip {
            set.push(format!("robot.tip={}", quoted(tip)));
        }
        for item in &self.lock {
            let Some((joint, value)) = item.split_once('=') else {
                return Err(RobotError(format!(
                    "--lock {item}: expected JOINT=VALUE, e.g. --lock panda_finger_joint1=0.02 (rad or m)"
                )));
            };
            let joint = joint.trim();
            if joint.is_empty() || joint.contains(['.', '"', '\'', '[', ']', '=']) {
                return Err(RobotError(format!(
                    "--lock {item}: `{joint}` cannot be given as a joint name on the command line (empty, or with . \" ' [ ] =); name the joint in a scenario file's robot.lock = {{ \"...\" = value }}"
                )));
            }
            set.push(format!("robot.lock.{joint}={}", value.trim()));
        }
        if let Some(g) = self.g {
            set.push(format!("robot.g={}", ppc_tune::keys::toml_number(g)));
        }
        Ok((set, kind))
    }

    /// Loads the robot with the scenario's rules.
    pub fn load(&self) -> Result<LoadedRobot, RobotError> {
        let (set, kind) = self.overrides()?;
        let source = Source {
            name: "the command line".to_string(),
            text: String::new(),
            overrides: set,
            dir: None,
        };
        let spec = source.parse().map_err(|e| describe(&e))?;
        let model = ppc_sim::robot_model(&source).map_err(|e| describe(&e))?;
        Ok(LoadedRobot {
            model,
            kind,
            lock: spec.robot.lock.unwrap_or_default(),
            g: spec.robot.g,
        })
    }
}

/// A scenario error about the `[robot]` keys, in the flags' words.
fn describe(e: &ScenarioError) -> RobotError {
    match e {
        ScenarioError::Override { arg, message } => {
            let key = arg.split('=').next().unwrap_or("");
            RobotError(format!("{} {arg}: {message}", flag(key)))
        }
        ScenarioError::Invalid { problems, .. } => RobotError(
            problems
                .iter()
                .map(|p| {
                    let mut s = format!("{} (robot.{}", flag(&p.key), key_tail(&p.key));
                    if !p.value.is_empty() {
                        s.push_str(&format!(" = {}", p.value));
                    }
                    s.push_str(&format!("): {}", p.message));
                    if let Some(fix) = &p.fix {
                        s.push_str(&format!("\n    fix: {fix}"));
                    }
                    s
                })
                .collect::<Vec<_>>()
                .join("\n"),
        ),
        other => RobotError(other.to_string()),
    }
}

fn key_tail(key: &str) -> &str {
    key.strip_prefix("robot.").unwrap_or(key)
}
