//! The refinement check on a stable case and on cases that move: one constructed (an
//! observer whose explicit Euler step is unstable at the coarse dt only) and one of the
//! report's (Bechlioulis's PPC under Delay 1, whose exit time moves with dt).

use std::path::PathBuf;

use ppc_sim::{Config, Source, simulate};
use ppc_sweep::ExecOptions;
use ppc_tune::OutcomeKind;
use ppc_tune::refine::{EXIT_TIME_TOLERANCE, refine, refine_sources};

fn delay1(set: &[&str]) -> (Source, Config) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper/delay1.toml");
    let src = Source::from_file(&path)
        .unwrap()
        .with_overrides(&set.iter().map(|s| s.to_string()).collect::<Vec<_>>());
    let cfg = Config::load(&src).unwrap();
    (src, cfg)
}

fn exec() -> ExecOptions {
    ExecOptions {
        jobs: 0,
        progress: None,
        cancel: None,
    }
}

#[test]
fn levels_keep_time_quantities_and_halve_dt() {
    let (src, cfg) = delay1(&["sim.t_end=0.5", "sim.control_period=0.002"]);
    let levels = refine_sources(&src, &cfg, 3).unwrap();
    assert_eq!(levels.len(), 3);
    for (j, (g, c)) in levels.iter().enumerate() {
        let f = (1u64 << (j + 1)) as f64;
        assert_eq!(g.level as usize, j + 1);
        assert_eq!(c.dt(), 1e-4 / f);
        assert_eq!(c.t_end(), 0.5);
        assert!((c.control_period() - 0.002).abs() < 1e-15);
        assert_eq!(c.control_every(), 20 * f as u64);
        assert_eq!(c.steps(), 5000 * f as u64);
        assert_eq!(c.record_every(), 10 * f as u64);
    }
    assert!(refine_sources(&src, &cfg, 0).is_err());
    assert!(refine_sources(&src, &cfg, 9).is_err());
}

#[test]
fn a_converged_run_is_stable() {
    let (src, cfg) = delay1(&["sim.t_end=1"]);
    let r = refine(&src, &cfg, 2, None, &exec()).unwrap();
    assert_eq!(r.levels.len(), 3);
    assert!(r.levels.iter().all(|l| l.outcome == OutcomeKind::Inside));
    assert!(
        r.stable && r.outcome_stable && r.metrics_converged,
        "{}",
        r.verdict
    );
    assert!(
        r.verdict.starts_with("stable under refinement: inside"),
        "{}",
        r.verdict
    );
    // The base level given (as ppc run passes its own run) is the same as run here.
    let m0 = simulate(&cfg).unwrap().metrics;
    let r2 = refine(&src, &cfg, 2, Some(&m0), &exec()).unwrap();
    assert_eq!(r, r2);
    // The RMSE moves less than 1% from dt/2 to dt/4 (RK4 with linear delay reads).
    assert!(r.changes[1].rmse_relative < 0.01, "{:?}", r.changes);
}

#[test]
fn an_outcome_that_only_the_coarse_step_gives_is_not_stable() {
    // Chen's observer with c = 500 integrates by explicit Euler at every plant step: at
    // dt = 1 ms its estimate oscillates and the arm leaves the funnel within tens of ms; at
    // 0.5 ms and below it converges and the run holds.
    let (src, cfg) = delay1(&[
        "sim.dt=1e-3",
        "sim.t_end=1",
        "sim.record_every=1",
        "observer.kind=chen",
        "observer.c=500",
    ]);
    let r = refine(&src, &cfg, 2, None, &exec()).unwrap();
    assert_eq!(r.levels[0].outcome, OutcomeKind::LeftFunnel);
    assert!(r.levels[0].exit.as_ref().unwrap().t < 0.2);
    assert_eq!(r.levels[1].outcome, OutcomeKind::Inside);
    assert_eq!(r.levels[2].outcome, OutcomeKind::Inside);
    assert!(!r.stable && !r.outcome_stable);
    assert!(r.changes[0].outcome_changed && !r.changes[1].outcome_changed);
    assert!(r.verdict.starts_with("NOT STABLE"), "{}", r.verdict);
    assert!(r.verdict.contains("at dt = 5e-4"), "{}", r.verdict);
    // The same observer gain at a fine step is stable.
    let (src, cfg) = delay1(&["sim.t_end=1", "observer.kind=chen", "observer.c=500"]);
    assert!(refine(&src, &cfg, 1, None, &exec()).unwrap().stable);
}

#[test]
fn the_bechlioulis_exit_under_delay_1_moves_with_the_step() {
    // The report's claim: Bechlioulis's PPC leaves the funnel under Delay 1 (at 4.42 s at
    // dt = 1e-4). It still leaves at dt/2 and dt/4, but later, by more than the tolerance.
    let (src, cfg) = delay1(&["controller.kind=bechlioulis", "sim.t_end=6"]);
    let r = refine(&src, &cfg, 2, None, &exec()).unwrap();
    assert!(r.outcome_stable, "{}", r.verdict);
    assert!(
        r.levels
            .iter()
            .all(|l| l.outcome == OutcomeKind::LeftFunnel)
    );
    let t: Vec<f64> = r
        .levels
        .iter()
        .map(|l| l.exit.as_ref().unwrap().t)
        .collect();
    assert!((t[0] - 4.4203).abs() < 1e-3, "{t:?}");
    let spread = r.exit_time_spread.unwrap();
    assert_eq!(
        spread,
        t.iter().copied().fold(f64::MIN, f64::max) - t.iter().copied().fold(f64::MAX, f64::min)
    );
    assert!(spread > EXIT_TIME_TOLERANCE, "{t:?}");
    assert!(!r.stable);
    assert!(
        r.verdict.starts_with("exit time NOT STABLE"),
        "{}",
        r.verdict
    );
    assert_eq!(r.changes[0].exit_time.unwrap(), t[1] - t[0]);
}
