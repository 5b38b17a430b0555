//! The clamp policy at the funnel's edge (`controller.on_violation = "clamp"`, `clamp_at`):
//! a step disturbance drives joint 2's error to its funnel (`scenarios/paper/delay1-step.toml`),
//! the command stays within the bound the README states, computed here from its formula, and
//! the run goes on; a clamp too close to 1 diverges, and its metrics say which ticks they
//! cover. The README's comparison of the clamped and the stopped run is written by
//! [`comparison`] from the runs (`PPC_BLESS=1` rewrites it; otherwise the test checks it).

use crate::common;

use ppc_sim::{Config, RunMetrics, RunResult, RunStatus, simulate};

/// `T(c) = ln((1 + c) / (1 - c))`.
fn t_of(c: f64) -> f64 {
    ((1.0 + c) / (1.0 - c)).ln()
}

/// The bound on `|u_i|` under the clamp, from the scenario's own numbers: the scaled law's
/// `2 k_i2 T(c) / (lambda_i2,min (1 - c^2))`, `lambda_i2,min` the velocity funnel's `end`
/// (its smallest value over the run, `start >= end`).
fn command_bound(cfg: &Config) -> Vec<f64> {
    let p = cfg.ppc().expect("a PPC law");
    let c = p.clamp_at;
    p.k_velocity
        .iter()
        .zip(&p.velocity_funnel)
        .map(|(k2, f)| 2.0 * k2 * t_of(c) / (f.end * (1.0 - c * c)))
        .collect()
}

fn step(sets: &[&str]) -> (Config, RunResult) {
    let cfg = common::load("delay1-step", sets);
    let run = simulate(&cfg).unwrap();
    (cfg, run)
}

#[test]
fn a_step_disturbance_at_the_funnels_edge_keeps_the_clamped_command_within_its_bound_and_the_run_goes_on()
 {
    // Stopped: the run ends where joint 2's normalised position error reaches 1.
    let (_, stopped) = step(&["controller.on_violation=stop"]);
    let v = stopped
        .outcome
        .violation
        .expect("the step reaches the funnel");
    assert_eq!(
        (v.joint, stopped.outcome.status),
        (1, RunStatus::FunnelViolated)
    );
    assert!(v.value.abs() >= 1.0 && v.t > 0.5 && v.t < 0.8, "{v:?}");
    assert_eq!(stopped.metrics.t_stop, v.t);
    for c in [0.5, 0.9, 0.94, 0.99] {
        let set = format!("controller.clamp_at={c}");
        let (cfg, run) = step(&[&set]);
        let bound = command_bound(&cfg);
        let m = &run.metrics;
        // The same error reaches the funnel (the clamp acts from |sigma| or |z| = c on, so
        // the runs part a little before it) ...
        let cv = run
            .outcome
            .violation
            .expect("the clamped run reaches the funnel too");
        assert!(
            run.outcome.clamped && cv.joint == 1 && (cv.t - v.t).abs() < 0.02,
            "{c}: {cv:?}"
        );
        // ... and the run goes on to its horizon: no divergence, no other end.
        assert_eq!(m.status, RunStatus::FunnelViolated, "{c}: {}", m.summary);
        assert_eq!((m.t_stop, m.steps), (cfg.t_end(), cfg.steps()), "{c}");
        assert!(m.message.is_none(), "{c}: {:?}", m.message);
        // The command stays within the bound at every tick (max_abs_command folds every
        // tick; the recorded rows are checked as well).
        for (i, j) in m.joints.iter().enumerate() {
            assert!(
                j.max_abs_command <= bound[i],
                "{c}, joint {}: {} > {}",
                i + 1,
                j.max_abs_command,
                bound[i]
            );
            let u = run.recorder.column(&format!("u_{}", i + 1)).unwrap();
            assert!(
                u.iter().all(|x| x.abs() <= bound[i]),
                "{c}, joint {}",
                i + 1
            );
        }
        let rec = &run.recorder;
        assert!((0..rec.rows()).all(|r| rec.row(r).iter().all(|x| x.is_finite())));
    }
    // The bound of the default, as the README states it: 746.6 and 298.6 N m.
    let (cfg, _) = step(&[]);
    let b = command_bound(&cfg);
    assert!(
        (b[0] - 746.58).abs() < 0.01 && (b[1] - 298.63).abs() < 0.01,
        "{b:?}"
    );
}

#[test]
fn a_diverging_clamped_run_reports_metrics_up_to_the_violation_and_over_the_whole_run() {
    // The old margin, 1 - 1e-9: the gain r = 2 / (1 - c^2) ~ 1e9 throws the arm.
    let (cfg, run) = step(&["controller.clamp_at=0.999999999"]);
    let m = &run.metrics;
    assert_eq!(m.status, RunStatus::Diverged, "{}", m.summary);
    let u = m
        .until_violation
        .as_ref()
        .expect("metrics up to the violation");
    // The first violation: the true error of joint 2, before the controller's delayed view.
    let exit = m.joints[1].bound_exceeded_at.unwrap();
    assert_eq!(
        (u.t, u.by, u.joint, u.stage),
        (exit, "true_error", 2, "position")
    );
    assert!(u.t < m.violation.as_ref().unwrap().t && u.t < m.t_stop);
    // Up to the violation: numbers of a tracking run; over the whole run: astronomic.
    for (a, w) in u.joints.iter().zip(&m.joints) {
        assert!(
            a.rmse < 1.0 && a.max_error_over_bound < 1.01 && a.max_abs_command < 100.0,
            "{a:?}"
        );
        assert!(
            w.rmse.is_nan() || w.rmse >= 1e6,
            "the whole run includes the divergence: {w:?}"
        );
    }
    assert!(u.joints[1].max_error_over_bound >= 1.0);
    assert!(
        m.summary.starts_with(&format!(
            "diverged at t = {} s; metrics up to the violation at t = {} s (the true error of joint 2 reached lambda_21)",
            m.t_stop, u.t
        )),
        "{}",
        m.summary
    );
    // A second algorithm: the same scenario run only to that tick (the runs are identical
    // up to it) has, over its whole run, exactly the metrics up to the violation.
    let short = format!("sim.t_end={}", u.t);
    let cut = simulate(&common::load(
        "delay1-step",
        &["controller.clamp_at=0.999999999", &short],
    ))
    .unwrap();
    assert_eq!(cut.metrics.joints, u.joints);
    assert_eq!(u.ticks, cut.metrics.steps + 1);
    // Before the controller's own violation this clamp never acted: up to the first
    // violation the run is the stopped one (the README says so).
    let (_, stopped) = step(&["controller.on_violation=stop"]);
    assert_eq!(
        stopped.metrics.until_violation.as_ref().unwrap().joints,
        u.joints
    );
    // metrics.json: both sets, labelled, every number finite or null.
    let json: serde_json::Value = serde_json::to_value(m).unwrap();
    assert_eq!(json["until_violation"]["by"], "true_error");
    assert_eq!(
        json["until_violation"]["joints"][1]["rmse"],
        serde_json::json!(u.joints[1].rmse)
    );
    assert!(json["joints"][1]["rmse"].as_f64().is_none_or(|x| x > 1e6));
    assert!(
        json["summary"]
            .as_str()
            .unwrap()
            .contains("over the whole run in joints (the divergence included)")
    );
    // The bound holds here too, but at 1 - 1e-9 it is 1.1e11 N m: no bound a drive knows.
    assert_eq!(cfg.ppc().unwrap().clamp_at, 0.999999999);
    let b = command_bound(&cfg);
    let u = m.joints[1].max_abs_command;
    assert!(u > 1e9 && u <= b[1] && b[1] > 1e11, "{u} {b:?}");
}

#[test]
fn a_run_that_stops_at_its_first_violation_has_the_same_metrics_both_ways() {
    // k_11 ten times the paper's: joint 1's velocity stage reaches 1 while the true errors are
    // inside their funnels; the run stops at that tick, its last.
    let cfg = common::load("delay1", &["controller.k_position=[20, 2.5]"]);
    let run = simulate(&cfg).unwrap();
    let m = &run.metrics;
    let u = m.until_violation.as_ref().unwrap();
    assert_eq!(m.status, RunStatus::FunnelViolated);
    assert_eq!((u.by, u.joint, u.stage), ("controller", 1, "velocity"));
    assert_eq!(u.t, m.t_stop);
    assert_eq!(u.joints, m.joints);
    assert!(m.before_the_end().is_none());
    assert!(
        m.summary.ends_with("reached +-1), the run's last tick"),
        "{}",
        m.summary
    );
    // A run inside the funnel has none.
    let inside = simulate(&common::load("delay1", &["sim.t_end=1"])).unwrap();
    assert!(inside.metrics.until_violation.is_none());
    assert_eq!(
        inside.metrics.summary,
        "completed at t = 1 s; metrics over the whole run"
    );
}

/// One clamped run, as [`comparison`] reads it.
struct Clamped<'a> {
    metrics: &'a RunMetrics,
    clamp_at: f64,
    /// The bound on `|u_i|` ([`command_bound`]).
    bound: Vec<f64>,
    /// The first recorded time from which the true error of the joint that left its funnel is
    /// inside it to the end (`None`: outside at the end).
    back_inside: Option<f64>,
}

impl<'a> Clamped<'a> {
    fn of(cfg: &Config, run: &'a RunResult) -> Clamped<'a> {
        let joint = run.metrics.until_violation.as_ref().map_or(1, |u| u.joint);
        let rec = &run.recorder;
        let (e, b) = (
            rec.column(&format!("e_{joint}")).unwrap(),
            rec.column(&format!("bound_{joint}")).unwrap(),
        );
        let t = rec.column("t").unwrap();
        let last_out = (0..t.len()).rev().find(|&r| e[r].abs() >= b[r]);
        let back_inside = match last_out {
            None => Some(0.0),
            Some(r) if r + 1 < t.len() => Some(t[r + 1]),
            Some(_) => None,
        };
        Clamped {
            metrics: &run.metrics,
            clamp_at: cfg.ppc().unwrap().clamp_at,
            bound: command_bound(cfg),
            back_inside,
        }
    }
}

/// Four significant digits.
fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}

fn pair(x: &[f64]) -> String {
    x.iter().map(|v| sig(*v)).collect::<Vec<_>>().join(", ")
}

/// The README's sentence: what the stopped run and the clamped one (the default clamp) did.
fn sentence(stopped: &RunMetrics, clamped: &Clamped<'_>) -> String {
    let first = match (&stopped.violation, &stopped.until_violation) {
        (Some(v), Some(u)) if u.by == "true_error" && u.t < v.t => format!(
            "Stopped, the run ends at t = {} s, when the controller's normalised {} error of joint {} reaches {:.6} (its true error left lambda_{}1 at t = {} s)",
            stopped.t_stop, v.stage, v.joint, v.value, u.joint, u.t
        ),
        (Some(v), _) => format!(
            "Stopped, the run ends at t = {} s, when the controller's normalised {} error of joint {} reaches {:.6}",
            stopped.t_stop, v.stage, v.joint, v.value
        ),
        (None, _) => format!(
            "Stopped, the run is {} at t = {} s",
            stopped.status, stopped.t_stop
        ),
    };
    let m = clamped.metrics;
    let ran = if m.status == RunStatus::Diverged {
        format!("diverges at t = {} s", m.t_stop)
    } else if m.t_stop == m.t_end {
        format!("runs the full {} s", m.t_end)
    } else {
        format!("ends ({}) at t = {} s", m.status, m.t_stop)
    };
    let joint = m.until_violation.as_ref().map_or(2, |u| u.joint);
    let inside = match clamped.back_inside {
        Some(t) => format!(
            "the true error of joint {joint} is back inside lambda_{joint}1 from t = {t} s to the end"
        ),
        None => {
            format!("the true error of joint {joint} is still outside lambda_{joint}1 at the end")
        }
    };
    let u: Vec<f64> = m.joints.iter().map(|j| j.max_abs_command).collect();
    let within = u.iter().zip(&clamped.bound).all(|(u, b)| u <= b);
    let command = format!(
        "the command {} {} N m (the clamp's bound: {} N m)",
        if within { "stays within" } else { "reaches" },
        pair(&u).replace(", ", " and "),
        pair(&clamped.bound).replace(", ", " and ")
    );
    let rmse = format!(
        "joint {joint}'s RMSE over the whole run is {} rad ({} rad for the stopped run's {} s)",
        sig(m.joints[joint - 1].rmse),
        sig(stopped.joints[joint - 1].rmse),
        stopped.t_stop
    );
    format!(
        "{first}; clamped at clamp_at = {}, it {ran}: {inside}, {command}, and {rmse}.",
        clamped.clamp_at
    )
}

/// The README block: a table of the stopped run and clamped runs, then [`sentence`] for the
/// stopped run and the default clamp (the first of `clamped` at `DEFAULT_CLAMP_AT`).
fn comparison(stopped: &RunMetrics, clamped: &[Clamped<'_>]) -> String {
    let mut out = String::from(
        "| run | status, t_stop | RMSE j1, j2 up to the violation [rad] | RMSE j1, j2 whole run [rad] | max \\|u\\| j1, j2 [N m] | bound on \\|u\\| [N m] |\n|---|---|---|---|---|---|\n",
    );
    let row = |label: String, m: &RunMetrics, bound: String| {
        let until = m.until_violation.as_ref().map_or("-".to_string(), |u| {
            pair(&u.joints.iter().map(|j| j.rmse).collect::<Vec<_>>())
        });
        format!(
            "| {label} | {}, {} s | {until} | {} | {} | {bound} |\n",
            m.status,
            m.t_stop,
            pair(&m.joints.iter().map(|j| j.rmse).collect::<Vec<_>>()),
            pair(
                &m.joints
                    .iter()
                    .map(|j| j.max_abs_command)
                    .collect::<Vec<_>>()
            ),
        )
    };
    out += &row("`stop`".into(), stopped, "-".into());
    for c in clamped {
        let label = if c.clamp_at == ppc_control::DEFAULT_CLAMP_AT {
            format!("`clamp`, clamp_at = {} (default)", c.clamp_at)
        } else {
            format!("`clamp`, clamp_at = {}", c.clamp_at)
        };
        out += &row(label, c.metrics, pair(&c.bound));
    }
    let default = clamped
        .iter()
        .find(|c| c.clamp_at == ppc_control::DEFAULT_CLAMP_AT)
        .expect("the default clamp");
    out + "\n" + &sentence(stopped, default) + "\n"
}

const BEGIN: &str = "<!-- clamp-vs-stop: written by crates/sim/tests/it/clamp.rs (PPC_BLESS=1 cargo test -p ppc-sim --test it clamp) -->\n";
const END: &str = "<!-- clamp-vs-stop: end -->";

#[test]
fn the_readme_compares_the_clamped_and_the_stopped_run_with_numbers_from_the_runs() {
    let (_, stopped) = step(&["controller.on_violation=stop"]);
    let runs: Vec<(Config, RunResult)> = [0.9, 0.94, 0.99, 0.999]
        .iter()
        .map(|c| step(&[&format!("controller.clamp_at={c}")]))
        .collect();
    let clamped: Vec<Clamped<'_>> = runs
        .iter()
        .map(|(cfg, run)| Clamped::of(cfg, run))
        .collect();
    let block = comparison(&stopped.metrics, &clamped);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md");
    let readme = std::fs::read_to_string(&path).unwrap();
    let (Some(b), Some(e)) = (readme.find(BEGIN), readme.find(END)) else {
        panic!("README.md lacks the markers {BEGIN:?} ... {END:?}");
    };
    let current = &readme[b + BEGIN.len()..e];
    if std::env::var_os("PPC_BLESS").is_some() {
        let text = format!("{}{BEGIN}{block}{}", &readme[..b], &readme[e..]);
        std::fs::write(&path, text).unwrap();
        return;
    }
    assert_eq!(
        current, block,
        "README.md's comparison differs from the runs' (PPC_BLESS=1 cargo test -p ppc-sim --test clamp rewrites it)"
    );
}

#[test]
fn the_sentence_follows_the_runs() {
    let (_, stopped) = step(&["controller.on_violation=stop"]);
    let (cfg, run) = step(&[]);
    let c = Clamped::of(&cfg, &run);
    let s = sentence(&stopped.metrics, &c);
    assert!(s.contains("clamp_at = 0.94, it runs the full 10 s"), "{s}");
    assert!(s.contains("back inside lambda_21 from t = "), "{s}");
    assert!(s.contains("the command stays within"), "{s}");
    // Other inputs, another sentence: a run that diverged, ended outside, and commanded more
    // than its bound.
    let mut m = run.metrics.clone();
    m.status = RunStatus::Diverged;
    m.t_stop = 0.7;
    m.joints[1].max_abs_command = 1e4;
    m.joints[1].rmse = 12.5;
    let other = Clamped {
        metrics: &m,
        clamp_at: 0.999,
        bound: c.bound.clone(),
        back_inside: None,
    };
    let s2 = sentence(&stopped.metrics, &other);
    assert_ne!(s, s2);
    for part in [
        "clamp_at = 0.999, it diverges at t = 0.7 s",
        "still outside lambda_21 at the end",
        "the command reaches",
        "10000 N m",
        "RMSE over the whole run is 12.50 rad",
    ] {
        assert!(s2.contains(part), "{part:?} not in {s2}");
    }
    // The stopped run's part reads its violation.
    let mut st = stopped.metrics.clone();
    st.t_stop = 0.5;
    st.violation.as_mut().unwrap().t = 0.5;
    st.until_violation = None;
    let s3 = sentence(&st, &c);
    assert!(
        s3.starts_with("Stopped, the run ends at t = 0.5 s, when"),
        "{s3}"
    );
    assert!(!s3.contains("its true error left"), "{s3}");
}
