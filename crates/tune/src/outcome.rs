//! One criterion for every command of this crate: a run **holds its funnel** when it
//! completes its horizon (`status = "completed"`, not clamped) and the TRUE tracking error of
//! every joint stays inside `lambda_i1` (`bound_exceeded_at` null on every joint). It applies
//! to every controller kind: the PPC laws stop when their (delayed) normalised error reaches
//! +-1, PD + gravity and computed torque never stop, and under delay the true error can leave
//! the funnel before the controller's view of it does.

use ppc_sim::RunMetrics;
use serde::Serialize;

/// How a run ended, by the criterion above.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OutcomeKind {
    /// Completed with the true error inside the funnel.
    Inside,
    /// Left the funnel (the controller's normalised error reached +-1, or the true error
    /// reached `lambda_i1`).
    LeftFunnel,
    /// The state became non-finite.
    Diverged,
}

impl OutcomeKind {
    /// `inside`, `left_funnel`, `diverged`.
    pub fn as_str(self) -> &'static str {
        match self {
            OutcomeKind::Inside => "inside",
            OutcomeKind::LeftFunnel => "left_funnel",
            OutcomeKind::Diverged => "diverged",
        }
    }
}

/// The first event that ended "inside": when, which joint, which stage, and by what.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Exit {
    /// Time \[s\].
    pub t: f64,
    /// Joint, 1-based (`None` for a divergence).
    pub joint: Option<usize>,
    /// `"position"` or `"velocity"` (the controller's stage), `"position"` for the true error,
    /// `"-"` for a divergence.
    pub stage: String,
    /// `"controller"` (its normalised error reached +-1), `"true_error"` (`|e_i|` reached
    /// `lambda_i1` first) or `"divergence"`.
    pub by: &'static str,
}

/// The outcome of a run and its first exit event.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Outcome {
    /// The kind.
    pub kind: OutcomeKind,
    /// The first exit event (`None` when inside).
    pub exit: Option<Exit>,
}

impl Outcome {
    /// Whether the run held its funnel.
    pub fn inside(&self) -> bool {
        self.kind == OutcomeKind::Inside
    }

    /// The exit time, if any.
    pub fn exit_time(&self) -> Option<f64> {
        self.exit.as_ref().map(|e| e.t)
    }
}

/// Classifies a run's metrics (the criterion of the module docs).
pub fn classify(m: &RunMetrics) -> Outcome {
    if m.status == ppc_sim::RunStatus::Diverged {
        return Outcome {
            kind: OutcomeKind::Diverged,
            exit: Some(Exit {
                t: m.t_stop,
                joint: None,
                stage: "-".to_string(),
                by: "divergence",
            }),
        };
    }
    // The first violation, as the metrics fold found it: the earliest true-error exceedance
    // or the controller's violation, the controller's on the same tick.
    let exit = m.until_violation.as_ref().map(|u| Exit {
        t: u.t,
        joint: Some(u.joint),
        stage: u.stage.to_string(),
        by: u.by,
    });
    let inside = m.status == ppc_sim::RunStatus::Completed && !m.clamped && exit.is_none();
    Outcome {
        kind: if inside {
            OutcomeKind::Inside
        } else {
            OutcomeKind::LeftFunnel
        },
        exit,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ppc_sim::{Config, Source, simulate};

    #[test]
    fn a_short_paper_run_is_inside_and_case_b_is_not() {
        let src = Source::builtin().with_overrides(&["sim.t_end=0.5".into()]);
        let run = simulate(&Config::load(&src).unwrap()).unwrap();
        assert!(classify(&run.metrics).inside());
        // Figure 6 case b on both joints leaves the funnel near 0.33 s (the README).
        let src = Source::builtin().with_overrides(&[
            "sim.t_end=1".into(),
            "controller.position_funnel.end=0.1".into(),
            "controller.position_funnel.rate=8.0".into(),
        ]);
        let run = simulate(&Config::load(&src).unwrap()).unwrap();
        let o = classify(&run.metrics);
        assert_eq!(o.kind, OutcomeKind::LeftFunnel);
        let e = o.exit.unwrap();
        assert!(e.t > 0.2 && e.t < 0.5, "{e:?}");
        assert_eq!(e.joint, Some(2));
    }

    #[test]
    fn a_true_error_exit_counts_even_when_the_run_completes() {
        // Delay 1 with the input delay at 11.13 ms, its bound tied (the README's first failing
        // margin point): the true error of joint 2 leaves its funnel at t = 9.9719 s, 8 ms
        // before the controller's delayed view of it; the run ends between the two.
        let src = Source::builtin().with_overrides(&[
            "delay.input.offset=0.01113".into(),
            "delay.input.bound=0.01113".into(),
            "sim.t_end=9.975".into(),
        ]);
        let m = simulate(&Config::load(&src).unwrap()).unwrap().metrics;
        assert_eq!(
            (m.status, &m.violation),
            (ppc_sim::RunStatus::Completed, &None)
        );
        let o = classify(&m);
        assert_eq!(o.kind, OutcomeKind::LeftFunnel);
        let e = o.exit.as_ref().unwrap();
        assert_eq!((e.by, e.joint), ("true_error", Some(2)));
        assert_eq!(o.exit_time(), m.joints[1].bound_exceeded_at);
    }
}
