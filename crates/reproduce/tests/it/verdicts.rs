//! Every verdict of the Differences section is computed from the runs: the section's content
//! is checked against the numbers, and editing the runs' results changes the sentences.

use ppc_reproduce::differences::{self, table3_pattern};
use ppc_reproduce::report::Doc;
use ppc_reproduce::runner::Results;

/// The shared quick reproduction's results (a copy, to edit).
fn results() -> Results {
    crate::shared::quick().results.clone()
}

fn section(r: &Results) -> (String, Vec<differences::Difference>) {
    let mut doc = Doc::default();
    let d = differences::section(r, &mut doc).unwrap();
    (doc.markdown(), d)
}

/// Sets the status of every seed of Table 3's k11 entry at factor `x` (1.5: k11 = 3.0).
fn set_k11(r: &mut Results, value: &str, completed: bool) {
    let sw = r.sweeps.get_mut("table3_k11").unwrap();
    let mut hit = 0;
    for p in &mut sw.points {
        if p.values[0].starts_with(&format!("[{value},")) {
            hit += 1;
            if completed {
                p.metrics.status = ppc_sim::RunStatus::Completed;
                p.metrics.violation = None;
            } else {
                p.metrics.status = ppc_sim::RunStatus::FunnelViolated;
                p.metrics.violation = Some(ppc_sim::metrics::ViolationJson {
                    t: 1.0,
                    joint: 1,
                    stage: "velocity",
                    value: 1.0,
                });
            }
        }
    }
    assert!(hit > 0, "no k11 = {value} points");
}

#[test]
fn the_table3_sentences_follow_the_runs() {
    let mut r = results();
    // k11 x1.5 (k11 = 3.0) unstable in ours: reproduced, as in the paper.
    set_k11(&mut r, "3.0", false);
    let t = table3_pattern(&r).unwrap();
    assert!(t.unstable_both.contains(&"k11 x1.5".to_string()), "{t:?}");
    let (md, d) = section(&r);
    assert!(
        md.contains(&format!(
            "Stable/unstable pattern: {} of {} entries agree with the paper",
            t.agree, t.total
        )),
        "{md}"
    );
    let finding = &d
        .iter()
        .find(|x| x.what.starts_with("Table 3"))
        .unwrap()
        .finding;
    assert!(finding.contains("k11 x1.5"), "{finding}");
    assert!(
        !finding.contains("k11 x1.5 (unstable in the paper only)"),
        "{finding}"
    );

    // Now stable in ours: the same sentence must say the status differs there.
    set_k11(&mut r, "3.0", true);
    let t2 = table3_pattern(&r).unwrap();
    assert_eq!(t2.agree + 1, t.agree);
    assert!(
        t2.disagree
            .contains(&"k11 x1.5 (unstable in the paper only)".to_string())
    );
    let (md2, d2) = section(&r);
    let finding2 = &d2
        .iter()
        .find(|x| x.what.starts_with("Table 3"))
        .unwrap()
        .finding;
    assert_ne!(finding, finding2);
    assert!(
        finding2.contains("status differs at k11 x1.5"),
        "{finding2}"
    );
    assert!(md2.contains("they differ at k11 x1.5"), "{md2}");
}

#[test]
fn the_other_sentences_quote_the_runs() {
    let mut r = results();
    let (md, _) = section(&r);
    // The Chen paragraph states the gain the run used, and the Bechlioulis verdict lists the
    // delays whose runs left the funnel.
    let c = match r.configs["chen_delay1"].observer().law {
        ppc_control::ObserverLaw::Chen {
            gain: ppc_control::ChenGain::Identity(c),
            ..
        } => c,
        ref o => panic!("{o:?}"),
    };
    assert!(
        md.contains(&format!("Y = c I, c = {}", ppc_reproduce::tables::num(c))),
        "{md}"
    );
    let fails: Vec<String> = (1..=4)
        .filter(|k| {
            r.runs[&format!("bechlioulis_delay{k}")].metrics.status != ppc_sim::RunStatus::Completed
        })
        .map(|k| format!("Delay {k}"))
        .collect();
    if fails.is_empty() {
        assert!(
            md.contains("leaves the funnel under none of the delays"),
            "{md}"
        );
    } else {
        assert!(
            md.contains(&format!("leaves the funnel under {}", fails.join(" and "))),
            "{md}"
        );
    }
    // Make the baseline keep the funnel under every delay: the verdict says so.
    for k in 0..=4 {
        let m = &mut r
            .runs
            .get_mut(&format!("bechlioulis_delay{k}"))
            .unwrap()
            .metrics;
        m.status = ppc_sim::RunStatus::Completed;
        m.violation = None;
    }
    let (md, _) = section(&r);
    assert!(
        md.contains("leaves the funnel under none of the delays"),
        "{md}"
    );
    assert!(!md.contains("already does"), "{md}");
}
