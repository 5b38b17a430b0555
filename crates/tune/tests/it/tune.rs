//! Tuning a small problem (the 2-link arm, a tiny budget): the cost improves, the answer is
//! the same for a seed whatever the number of threads, the tuned scenario runs; bad case
//! files are input errors.

use std::path::{Path, PathBuf};

use ppc_sim::{Config, Source, simulate};
use ppc_sweep::ExecOptions;
use ppc_tune::TuneError;
use ppc_tune::tune::{CaseFile, PENALTY, TuneRequest, Tuner};

fn delay1(set: &[&str]) -> Source {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper/delay1.toml");
    Source::from_file(&path)
        .unwrap()
        .with_overrides(&set.iter().map(|s| s.to_string()).collect::<Vec<_>>())
}

fn exec(jobs: usize) -> ExecOptions {
    ExecOptions {
        jobs,
        progress: None,
        cancel: None,
    }
}

fn case_file(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("cases.toml");
    std::fs::write(&p, text).unwrap();
    p
}

const CASES: &str = r#"
horizon = 1.0
[[case]]
name = "delay1"
[[case]]
name = "state 12 ms"
set = ["delay.state.offset=0.012"]
[[holdout]]
name = "input 10 ms"
set = ["delay.input.offset=0.01"]
"#;

fn request(cases: Option<PathBuf>, budget: usize, seed: u64) -> TuneRequest {
    TuneRequest {
        source: delay1(&["sim.t_end=2"]),
        cases,
        budget,
        seed,
        horizon: None,
        weight: None,
        rates: false,
    }
}

#[test]
fn a_small_tuning_improves_its_cost_and_is_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let cases = case_file(dir.path(), CASES);
    let tuner = Tuner::new(&request(Some(cases.clone()), 14, 7)).unwrap();
    assert_eq!(tuner.parameters(), 4);
    let a = tuner.run(&exec(1), false).unwrap();
    let b = tuner.run(&exec(2), false).unwrap();
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap(),
        "the same seed gives the same tuning whatever the threads"
    );
    assert!(a.evaluations_used <= 14 && a.evaluations_used >= 5);
    assert!(
        a.best.cost < a.start.cost,
        "{} !< {}",
        a.best.cost,
        a.start.cost
    );
    assert_eq!(a.start.gains.k_position, vec![2.0, 0.25]);
    // The cost of every evaluation is the worst case of its cases; a case that held its
    // funnel costs less than the penalty, one that left costs more.
    for e in &a.evaluations {
        let worst = e
            .cases
            .iter()
            .map(|c| c.cost)
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(e.cost, worst);
        for c in &e.cases {
            assert_eq!(c.status == "inside", c.cost < PENALTY, "{c:?}");
        }
        // Every gain positive: the search is in log space.
        assert!(
            e.gains
                .k_position
                .iter()
                .chain(&e.gains.k_velocity)
                .all(|k| *k > 0.0)
        );
    }
    // The best is the smallest evaluated cost, and the first to reach it.
    let min = a
        .evaluations
        .iter()
        .map(|e| e.cost)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(a.best.cost, min);
    assert_eq!(
        a.best.index,
        a.evaluations.iter().position(|e| e.cost == min).unwrap()
    );
    // The comparison: both tuning cases and the held-out one, at the full horizon.
    assert_eq!(a.comparison.len(), 3);
    assert!(a.comparison[2].held_out && !a.comparison[0].held_out);
    assert_eq!(a.full_horizon, 2.0);
    assert_eq!(a.horizon, 1.0);
    // Another seed starts from another simplex.
    let c = Tuner::new(&request(Some(cases), 14, 8))
        .unwrap()
        .run(&exec(0), false)
        .unwrap();
    assert_ne!(c.evaluations[1].x, a.evaluations[1].x);
    assert_eq!(c.evaluations[0].x, a.evaluations[0].x);

    // The tuned scenario runs, with the best gains, and reproduces the comparison's cost
    // class on the first case (full horizon).
    let out = tempfile::tempdir().unwrap();
    tuner.write(&a, out.path()).unwrap();
    let text = std::fs::read_to_string(out.path().join("tuned.toml")).unwrap();
    let src = Source {
        name: "tuned.toml".into(),
        text,
        overrides: Vec::new(),
        dir: None,
    };
    let cfg = Config::load(&src).unwrap();
    assert_eq!(
        cfg.scenario().controller.k_position,
        a.best.gains.k_position
    );
    assert_eq!(
        cfg.scenario().controller.k_velocity,
        a.best.gains.k_velocity
    );
    let m = simulate(&cfg).unwrap().metrics;
    let inside = ppc_tune::classify(&m).inside();
    assert_eq!(inside, a.comparison[0].tuned.status == "inside");
    assert_eq!(
        m.joints[0].rmse,
        a.comparison[0].tuned.rmse.as_ref().unwrap()[0]
    );
    for f in ["tune.json", "convergence.png", "convergence.svg"] {
        assert!(out.path().join(f).is_file(), "{f}");
    }
}

fn input_error(r: Result<Tuner, TuneError>) -> String {
    match r {
        Err(TuneError::Input(m)) => m,
        Err(e) => panic!("not an input error: {e:?}"),
        Ok(_) => panic!("accepted"),
    }
}

#[test]
fn bad_case_files_are_input_errors_naming_the_case() {
    let dir = tempfile::tempdir().unwrap();
    let bad = |text: &str| {
        let p = case_file(dir.path(), text);
        input_error(Tuner::new(&request(Some(p), 20, 0)))
    };
    let m = bad("[[case]]\nname = \"a\"\nset = [\"delay.state.ofset=0.01\"]\n");
    assert!(m.contains("case `a`") && m.contains("unknown key"), "{m}");
    let m = bad("[[case]]\nname = \"a\"\nset = [\"delay.state.offset\"]\n");
    assert!(m.contains("case `a`") && m.contains("KEY=VALUE"), "{m}");
    let m = bad("[[case]]\nname = \"a\"\nset = [\"delay.state.offset=-1\"]\n");
    assert!(
        m.contains("case `a`") && m.contains("delay.state.offset"),
        "{m}"
    );
    let m = bad("[[case]]\nname = \"a\"\nset = [\"controller.k_position=[1, 1]\"]\n");
    assert!(m.contains("which the tuning searches"), "{m}");
    let m = bad("[[cases]]\nname = \"a\"\n");
    assert!(
        m.contains("cases.toml:1:") && m.contains("unknown field"),
        "{m}"
    );
    let m = bad("horizon = 1.0\n");
    assert!(m.contains("no [[case]]"), "{m}");
    let m = bad("[[case]]\nname = \"a\"\n[[holdout]]\nname = \"a\"\n");
    assert!(m.contains("two cases are named `a`"), "{m}");
    let m = bad("horizon = 5.0\n[[case]]\nname = \"a\"\n");
    assert!(m.contains("longer than the scenario's t_end"), "{m}");
    let m = bad("horizon = 0.00015\n[[case]]\nname = \"a\"\n");
    assert!(m.contains("tuning horizon") && m.contains("t_end"), "{m}");
    // A budget below the first simplex.
    let m = input_error(Tuner::new(&request(None, 5, 0)));
    assert!(m.contains("at least 6"), "{m}");
    // A controller without PPC gains.
    let mut r = request(None, 20, 0);
    r.source = delay1(&["controller.kind=pd_gravity"]);
    assert!(input_error(Tuner::new(&r)).contains("PPC laws"));
    assert!(CaseFile::parse("[[case]]\nname = 1\n", "x").is_err());
}
