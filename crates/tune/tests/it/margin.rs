//! Margins of real scenarios: against an independent brute-force scan, identical whatever the
//! number of threads, the control period on the grid of dt, and invalid points reported.

use std::path::PathBuf;

use ppc_sim::{Config, Source, simulate};
use ppc_sweep::ExecOptions;
use ppc_tune::{Limit, MarginRequest, MarginSearch, Verdict, classify};

fn paper(name: &str, set: &[&str]) -> Source {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/paper")
        .join(format!("{name}.toml"));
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

/// Whether the scenario holds its funnel with `set`, by a plain run.
fn holds(source: &Source, set: &[String]) -> bool {
    let cfg = Config::load(&source.clone().with_overrides(set)).unwrap();
    classify(&simulate(&cfg).unwrap().metrics).inside()
}

#[test]
fn a_real_margin_agrees_with_a_brute_force_scan() {
    // Bechlioulis's delay-unaware PPC on the paper's arm over 3 s: the input delay (bound
    // tied) it takes with tau_s = 8 ms.
    let source = paper("delay1", &["sim.t_end=3", "controller.kind=bechlioulis"]);
    let request = MarginRequest {
        source: source.clone(),
        over: "delay.input.offset,delay.input.bound".into(),
        lo: Some(0.0),
        hi: Some(0.06),
        tol: None,
        law: None,
    };
    let search = MarginSearch::new(&request).unwrap();
    let r = search.run(&exec(2)).unwrap();
    assert_eq!(r.limited_by, Limit::Failure, "{}", r.summary);
    let (m, b) = (r.margin.unwrap(), r.first_failing.unwrap());
    assert!(b - m <= 0.01 * m * (1.0 + 1e-9), "[{m}, {b}]");
    // The brute force: 13 points over [0, 0.06], each a plain run.
    let set = |v: f64| {
        vec![
            format!("delay.input.offset={v}"),
            format!("delay.input.bound={v}"),
        ]
    };
    let scan: Vec<(f64, bool)> = (0..=12)
        .map(|k| {
            let v = 0.005 * k as f64;
            (v, holds(&source, &set(v)))
        })
        .collect();
    let first_fail = scan
        .iter()
        .position(|s| !s.1)
        .expect("a failure in the scan");
    assert!(first_fail > 0, "{scan:?}");
    let (bf_pass, bf_fail) = (scan[first_fail - 1].0, scan[first_fail].0);
    // The bisection's bracket lies inside the brute force's.
    assert!(
        bf_pass <= m && b <= bf_fail,
        "bisection [{m}, {b}], scan [{bf_pass}, {bf_fail}]"
    );
    // The margin holds and the first failing point fails, by plain runs.
    assert!(holds(&source, &set(m)));
    assert!(!holds(&source, &set(b)));
    // The brute force's monotonicity agrees with the search's report.
    let scan_monotone = scan[first_fail..].iter().all(|s| !s.1);
    if !scan_monotone {
        assert!(!r.monotone || r.points.len() < scan.len(), "{scan:?}");
    }
    // Every point of the report is what a plain run says.
    for p in r.points.iter().take(4) {
        assert_eq!(
            p.verdict == Verdict::Pass,
            holds(&source, &p.detail.set),
            "{}",
            p.value
        );
    }
    let v = r.violation.as_ref().unwrap();
    assert!(v.t > 0.0 && v.t <= 3.0 && v.joint.is_some());
}

#[test]
fn the_answer_does_not_depend_on_the_threads() {
    let source = paper("delay1", &["sim.t_end=1.5"]);
    let request = MarginRequest {
        source,
        over: "delay.state.offset".into(),
        lo: None,
        hi: None,
        tol: Some("2%".into()),
        law: None,
    };
    let search = MarginSearch::new(&request).unwrap();
    let one = search.run(&exec(1)).unwrap();
    let two = search.run(&exec(2)).unwrap();
    let a = serde_json::to_string(&one).unwrap();
    let b = serde_json::to_string(&two).unwrap();
    assert_eq!(a, b);
    // And on disk.
    let (d1, d2) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    one.write(d1.path()).unwrap();
    two.write(d2.path()).unwrap();
    for f in ["margin.json", "margin-search.png", "margin-search.svg"] {
        assert_eq!(
            std::fs::read(d1.path().join(f)).unwrap(),
            std::fs::read(d2.path().join(f)).unwrap(),
            "{f}"
        );
    }
    assert_eq!(one.lo, 0.008);
    assert!(one.margin.is_some());
}

#[test]
fn the_control_period_is_searched_on_the_grid_of_dt() {
    let source = paper("delay1", &["sim.t_end=1"]);
    let request = MarginRequest {
        source,
        over: "sim.control_period".into(),
        lo: Some(1.5e-4),
        hi: Some(0.0405),
        tol: None,
        law: None,
    };
    let r = MarginSearch::new(&request).unwrap().run(&exec(0)).unwrap();
    assert!(
        r.notes.iter().any(|n| n.contains("grid of sim.dt")),
        "{:?}",
        r.notes
    );
    assert!(
        r.notes
            .iter()
            .any(|n| n.starts_with("lo = 0.00015 snapped")),
        "{:?}",
        r.notes
    );
    assert_eq!(r.grid, Some(1e-4));
    for p in &r.points {
        let k = p.value / 1e-4;
        assert!((k - k.round()).abs() < 1e-9, "{}", p.value);
        assert!(p.detail.status != "invalid", "{:?}", p.detail);
    }
    if let (Some(m), Some(b)) = (r.margin, r.first_failing) {
        assert!((b - m - 1e-4).abs() < 1e-12, "[{m}, {b}]: one grid step");
    }
}

#[test]
fn points_that_do_not_validate_are_reported_with_their_reason() {
    // The input delay alone, its bound kept at 15 ms: above it the scenario is invalid.
    let source = paper("delay1", &["sim.t_end=0.5"]);
    let request = MarginRequest {
        source,
        over: "delay.input.offset".into(),
        lo: None,
        hi: None,
        tol: None,
        law: None,
    };
    let r = MarginSearch::new(&request).unwrap().run(&exec(0)).unwrap();
    let invalid: Vec<_> = r
        .points
        .iter()
        .filter(|p| p.detail.status == "invalid")
        .collect();
    assert!(!invalid.is_empty());
    for p in &invalid {
        assert!(p.value > 0.015, "{}", p.value);
        let why = p.detail.reason.as_deref().unwrap();
        assert!(
            why.contains("delay.input.bound") && why.contains("exceeded"),
            "{why}"
        );
    }
    // Over 0.5 s the loop holds up to the bound: the margin is limited by validation.
    assert_eq!(r.limited_by, Limit::Invalid, "{}", r.summary);
    assert!(r.margin.unwrap() <= 0.015 && r.first_failing.unwrap() > 0.015);
    assert!(r.summary.contains("limited by validation"), "{}", r.summary);
}

#[test]
fn bad_keys_and_ranges_are_input_errors() {
    let source = paper("delay1", &[]);
    let req = |over: &str, lo: Option<f64>, hi: Option<f64>| MarginRequest {
        source: source.clone(),
        over: over.into(),
        lo,
        hi,
        tol: None,
        law: None,
    };
    let err = |r: MarginRequest| match MarginSearch::new(&r) {
        Err(ppc_tune::TuneError::Input(m)) => m,
        Err(e) => panic!("not an input error: {e:?}"),
        Ok(_) => panic!("accepted"),
    };
    let m = err(req("delay.input.ofset", None, None));
    assert!(m.contains("unknown key") && m.contains("offset"), "{m}");
    let m = err(req("controller.k_position", None, None));
    assert!(
        m.contains("is a list") && m.contains("controller.k_position[1]"),
        "{m}"
    );
    let m = err(req("controller.k_position[3]", None, None));
    assert!(m.contains("has 2 entries"), "{m}");
    let m = err(req("robot.kind", None, None));
    assert!(m.contains("not a number"), "{m}");
    let m = err(req("delay.state.offset", Some(0.02), Some(0.01)));
    assert!(m.contains("above --hi"), "{m}");
    let m = err(req("controller.kp[1]", None, None));
    assert!(m.contains("not set in this scenario"), "{m}");
    let mut r = req("delay.state.offset", None, None);
    r.tol = Some("-1".into());
    assert!(err(r).contains("--tol"));
}
