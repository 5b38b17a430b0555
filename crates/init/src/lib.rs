//! `ppc init ROBOT`: a complete, commented scenario for a new robot (a URDF file or a built-in
//! robot), every per-joint value derived from its model, then its first run, and on request
//! gains tuned by `ppc tune` on a small case set.
//!
//! # The rules
//!
//! The scenario runs the paper's controller and super-twisting observer under the paper's
//! Delay 1 (`tau_s = tau_u = 8 ms`, `taubar_u = 15 ms`), with a 1 kHz control period `T_c`
//! over a `dt = 1e-4 s` plant step for `t_end = 10 s` (one period of the reference), and no
//! disturbance (the paper's form, scaled to the robot, is written commented out). The
//! constants are in [`mod@derive`]; per joint `i`:
//!
//! - **Refusals.** A revolute or prismatic joint without position limits, or with an empty
//!   range; a chain whose mass matrix is not positive definite at any candidate pose (a joint
//!   that moves no mass). A joint without a velocity limit gets the paper's reference speed.
//! - **Reference** `q_d,i = q0_i + A_i sin(0.2 pi t)`: `A_i = min(0.2 rad (0.02 m), 1/4 of the
//!   range left between margins of 10 % of the range at each limit, 1/4 of the velocity
//!   limit / (0.2 pi))`: inside the limits, clear of them, at a quarter of the joint's speed.
//! - **Model bounds** over 64 samples of one period of the reference: `M_ii` (min, max),
//!   `max |G_i|`, `max |tau_ref,i|` (inverse dynamics along the reference), the first sag
//!   `max |(M^-1 G)_i|` and the coupling `max |M_ij| / M_ii`.
//! - **Velocity gains.** Near `sigma = 0` the velocity stage is a damper
//!   `u = -K_d (x2 + s I - mu)`, `K_d = 4 k_i2 / lambda_i2^2`. Every joint starts at its own
//!   rate `K_d,i / max M_ii = w_max = 1.5 / (tau_s + taubar_u + T_c)` (62.5 rad/s: faster
//!   modes lose their phase margin to the delay), then the modes of `M(q)^-1 diag(K_d)` over the
//!   reference that are faster than `w_max` are shaved: the joints that make such a mode (its
//!   eigenvector's weights) lose gain until none is faster. Heavy joints keep their damping;
//!   light joints coupled to heavy ones give theirs up.
//! - **Position gains.** In steady tracking the position stage supplies the offset
//!   `mu_i = max |qd_d,i| + max |tau_ref,i| (tau_s + taubar_u + 1 / K_d,i)` (the reference's
//!   speed, the torque held by the damper and by the integral of past `u`), at `|z_i| = 1/3`:
//!   `k_i1 = mu_i / T(1/3)`.
//! - **Funnels.** `lambda_i1(inf) = max(0.05 rad (0.005 m), 20 max |qd_d,i| (tau_s + T_c),
//!   min(4 k_i1 / (K_d,i / max M_ii), 3 A_i))`: the paper's bound, the reference's travel over
//!   a delayed control period, and a position loop `2 k_i1 / lambda_i1` at most half the
//!   joint's velocity loop (capped at three amplitudes); `lambda_i1(0) = max(0.5 rad, 2
//!   lambda_i1(inf))`, rate 3/s (the paper's). `lambda_i2` constant, `max(2 rad/s, 2 e_i)`
//!   with `e_i` the larger of the joint's own velocity-stage excursion (`mu_i`, or its first
//!   sag `max |(M^-1 G)_i| (tau_s + taubar_u + T_c + 1 / w_max)` before the loop answers) and
//!   what the other joints' excursions induce, `sum_j max |M_ij| / M_ii e_j`.
//! - **Pose.** The centre `q0` (also the initial pose, at rest): 256 candidates in the box the
//!   limits leave (the midpoint, then a low-discrepancy sequence), ranked by
//!   `max_i |G_i(q)| / K_d,i(q)`, the speed at which gravity makes a joint sag against its
//!   damper. The rules above are applied around the best one and the scenario is run; if it
//!   leaves the funnel, around the next ones ([`POSE_TRIALS`] at most), and the first that
//!   holds it is kept (none: the best-ranked, reported). The file lists every pose tried.
//!
//! The rules are checked, not assumed: every robot the tests have (the shipped ones and the
//! real files of `crates/dynamics/tests/fixtures/real`, with the Talos arm, the Unitree Z1 and
//! the Kinova arm of example-robot-data where installed) runs its generated scenario inside
//! its funnel (`crates/init/tests/robots.rs`), and the README lists each one's delay margins.
//!
//! ```
//! use ppc_init::{Init, InitOptions, RobotArg};
//!
//! let robot = RobotArg { robot: "planar3".into(), tip: None, lock: vec![], g: None };
//! let options = InitOptions { t_end: 0.5, ..InitOptions::default() };
//! let init = Init::new(&robot, std::path::Path::new("."), "ppc init planar3", &options).unwrap();
//! assert!(init.text.contains("k_velocity = ["));
//! assert!(init.run.inside);                       // its run held the funnel
//! assert_eq!(init.run.metrics.t_stop, 0.5);
//! ```

pub mod derive;
pub mod robot;
pub mod text;

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use ppc_sim::{Config, RunMetrics, RunStatus, Source};
use ppc_sweep::{ExecOptions, Trajectory, execute_map};

pub use derive::{Derivation, JointPlan, Poses, derive_at, poses};
pub use robot::{LoadedRobot, RobotArg, RobotError, RobotKind};

/// Why `ppc init` cannot write a scenario.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InitError {
    /// The robot does not load (the message names the flag).
    #[error("{0}")]
    Robot(#[from] RobotError),
    /// The robot loads, but no safe scenario can be made for it: why, and what to do.
    #[error("cannot write a safe scenario: {0}")]
    Unsafe(String),
    /// The scenario written does not validate or run: a bug of the rules.
    #[error("internal error: {0}")]
    Internal(String),
    /// Ctrl-C.
    #[error("interrupted")]
    Interrupted,
}

/// How many of the best-scoring poses `ppc init` tries, in order, before it keeps the best
/// one whose run holds the funnel (or, if none does, the best-scoring one).
pub const POSE_TRIALS: usize = 8;

/// How `ppc init` derives and checks a scenario.
#[derive(Debug, Clone)]
pub struct InitOptions {
    /// The scenario's horizon \[s\] (the trial runs' too).
    pub t_end: f64,
    /// The most poses tried.
    pub trials: usize,
    /// Ctrl-C.
    pub cancel: Option<Arc<AtomicBool>>,
}

impl Default for InitOptions {
    fn default() -> Self {
        InitOptions {
            t_end: derive::T_END,
            trials: POSE_TRIALS,
            cancel: None,
        }
    }
}

/// One pose tried: its rank, and how its run went.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// Rank by score.
    pub rank: usize,
    /// Index among the candidates (0: the limits' midpoint).
    pub candidate: usize,
    /// The run.
    pub run: FirstRun,
}

impl Trial {
    /// One line: the pose and the run's outcome.
    pub fn sentence(&self) -> String {
        let m = &self.run.metrics;
        let how = if self.run.inside {
            "held the funnel".to_string()
        } else {
            let o = ppc_tune::classify(m);
            match o.exit {
                Some(e) => format!(
                    "left the funnel at t = {} s (joint {}, {} stage, by {})",
                    ppc_tune::margin::sig(e.t),
                    e.joint.map_or("-".into(), |j| j.to_string()),
                    e.stage,
                    e.by
                ),
                None => format!("ended {}", m.status),
            }
        };
        format!(
            "pose of rank {} (candidate {}): {how}, max |e|/lambda {:.3}",
            self.rank,
            self.candidate,
            self.run.max_ratio()
        )
    }
}

/// A derived scenario.
#[derive(Debug, Clone)]
pub struct Init {
    /// The robot.
    pub robot: LoadedRobot,
    /// Its derivation.
    pub derivation: Derivation,
    /// The scenario's name.
    pub name: String,
    /// The scenario file's text.
    pub text: String,
    /// The kept scenario's run.
    pub run: FirstRun,
    /// Every pose tried, in order.
    pub trials: Vec<Trial>,
    options: InitOptions,
    dir: std::path::PathBuf,
    command: String,
}

/// `name` made a portable scenario name (at most 80 characters of `[A-Za-z0-9._-]`, not
/// starting with `.` or `-`; other characters become `-`).
pub fn portable(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '-'
            }
        })
        .collect();
    let s = s.trim_start_matches(['.', '-']);
    let s = if s.is_empty() { "robot" } else { s };
    s.chars().take(80).collect()
}

impl Init {
    /// Loads the robot, derives its scenario around the best-scoring pose, runs it, and if it
    /// leaves the funnel tries the next poses (at most `options.trials`), keeping the first
    /// that holds it (else the best-scoring one). `dir` is the directory the file will be in
    /// (a URDF below it is named relative to it), `command` the command line (in the header).
    pub fn new(
        robot: &RobotArg,
        dir: &Path,
        command: &str,
        options: &InitOptions,
    ) -> Result<Init, InitError> {
        let robot = robot.load()?;
        let poses = poses(&robot.model)?;
        let name = format!("{}-delay1", portable(robot.model.name()));
        let mut trials = Vec::new();
        let mut kept: Option<(Derivation, FirstRun)> = None;
        for rank in 0..poses.len().min(options.trials.max(1)) {
            let d = derive_at(&robot.model, &poses, rank)?;
            let text = text::scenario_text(&robot, &d, &name, dir, command, options.t_end, &[]);
            let run = first_run(&text, dir, options.cancel.clone())?;
            trials.push(Trial {
                rank,
                candidate: d.candidate,
                run: run.clone(),
            });
            let inside = run.inside;
            if kept.is_none() || inside {
                kept = Some((d, run));
            }
            if inside {
                break;
            }
        }
        let (derivation, run) =
            kept.ok_or_else(|| InitError::Internal("no pose was tried".into()))?;
        let mut init = Init {
            robot,
            derivation,
            name,
            text: String::new(),
            run,
            trials,
            options: options.clone(),
            dir: dir.to_path_buf(),
            command: command.to_string(),
        };
        init.text = init.render(&[]);
        Ok(init)
    }

    /// The text of the kept derivation, with the trials and `notes` as comments.
    fn render(&self, notes: &[String]) -> String {
        let mut all: Vec<String> = self
            .trials
            .iter()
            .map(|t| format!("tried: {}", t.sentence()))
            .collect();
        all.extend_from_slice(notes);
        text::scenario_text(
            &self.robot,
            &self.derivation,
            &self.name,
            &self.dir,
            &self.command,
            self.options.t_end,
            &all,
        )
    }

    /// Replaces the gains (after tuning), notes where they came from, and runs the scenario
    /// again (`self.run`).
    pub fn with_gains(
        &mut self,
        k_position: &[f64],
        k_velocity: &[f64],
        note: &str,
    ) -> Result<(), InitError> {
        for (j, (kp, kv)) in self
            .derivation
            .joints
            .iter_mut()
            .zip(k_position.iter().zip(k_velocity))
        {
            j.k_position = *kp;
            j.k_velocity = *kv;
        }
        self.text = self.render(&[note.to_string()]);
        self.run = first_run(&self.text, &self.dir, self.options.cancel.clone())?;
        Ok(())
    }
}

/// The scenario text as a source whose relative paths resolve against `dir`.
pub fn source(text: &str, dir: &Path) -> Source {
    Source {
        name: "the scenario written by ppc init".to_string(),
        text: text.to_string(),
        overrides: Vec::new(),
        dir: Some(dir.to_path_buf()),
    }
}

/// The first run's summary.
#[derive(Debug, Clone, PartialEq)]
pub struct FirstRun {
    /// The run's status.
    pub status: RunStatus,
    /// Whether it held its funnel (`ppc_tune::classify`: completed, the true error inside).
    pub inside: bool,
    /// Its metrics.
    pub metrics: RunMetrics,
}

impl FirstRun {
    /// `max_i max_t |e_i| / lambda_i1`.
    pub fn max_ratio(&self) -> f64 {
        self.metrics
            .joints
            .iter()
            .map(|j| j.max_error_over_bound)
            .fold(0.0, f64::max)
    }
}

/// Validates and runs the scenario once (as `ppc run` does, without outputs).
pub fn first_run(
    text: &str,
    dir: &Path,
    cancel: Option<Arc<AtomicBool>>,
) -> Result<FirstRun, InitError> {
    let cfg = Config::load(&source(text, dir))
        .map_err(|e| InitError::Internal(format!("the scenario written does not validate: {e}")))?;
    let exec = ExecOptions {
        jobs: 1,
        progress: None,
        cancel,
    };
    let mut runs = execute_map(&[cfg], &exec, Trajectory::EndsOnly, |_, _, r| Ok(r.metrics));
    match runs.pop().flatten() {
        None => Err(InitError::Interrupted),
        Some(Err(e)) => Err(InitError::Internal(format!("the first run failed: {e}"))),
        Some(Ok(metrics)) => Ok(FirstRun {
            status: metrics.status,
            inside: ppc_tune::classify(&metrics).inside(),
            metrics,
        }),
    }
}

/// The tuning cases of `ppc init --tune`: Delay 1, and each delay raised to 12 ms (the state
/// delay's, and the input delay's within its bound of 15 ms), so that tuned gains hold the
/// funnel with room around the paper's delays.
pub fn tune_cases() -> ppc_tune::tune::CaseFile {
    let case = |name: &str, set: &[&str]| ppc_tune::tune::CaseSpec {
        name: name.to_string(),
        set: set.iter().map(|s| s.to_string()).collect(),
    };
    ppc_tune::tune::CaseFile {
        horizon: None,
        weight: None,
        rates: None,
        case: vec![
            case("delay1", &[]),
            case("state delay 12 ms", &["delay.state.offset=0.012"]),
            case("input delay 12 ms", &["delay.input.offset=0.012"]),
        ],
        holdout: vec![case(
            "both delays 10 ms",
            &["delay.state.offset=0.010", "delay.input.offset=0.010"],
        )],
    }
}
