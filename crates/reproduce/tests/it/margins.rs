//! The "Margins and convergence" section is computed from its results: editing a margin or a
//! refined outcome changes the sentences.

use ppc_reproduce::margins::{self, MarginResults, unstable};
use ppc_reproduce::report::Doc;
use ppc_tune::OutcomeKind;
use ppc_tune::refine::RefineReport;

/// The shared quick reproduction's margins and refinements (a copy, to edit).
fn results() -> MarginResults {
    crate::shared::quick().margins.clone()
}

fn md(r: &MarginResults) -> String {
    let mut doc = Doc::default();
    margins::section(r, &mut doc).unwrap();
    doc.markdown()
}

/// Sets the outcome of the finest level of claim `id` and recomputes its verdict.
fn set_finest(r: &mut MarginResults, id: &str, inside: bool) {
    let c = r.claims.iter_mut().find(|c| c.id == id).unwrap();
    let mut levels = c.refine.levels.clone();
    let last = levels.last_mut().unwrap();
    if inside {
        last.outcome = OutcomeKind::Inside;
        last.exit = None;
    } else {
        last.outcome = OutcomeKind::LeftFunnel;
        last.exit = Some(ppc_tune::Exit {
            t: 1.5,
            joint: Some(2),
            stage: "velocity".into(),
            by: "controller",
        });
    }
    c.refine = RefineReport::from_levels(&c.refine.scenario, levels);
}

#[test]
fn the_sentences_follow_the_results() {
    let mut r = results();
    // Every single run of the manifest is a claim, with the base level the report's run.
    assert!(r.claims.iter().any(|c| c.id == "bechlioulis_delay2"));
    assert!(r.claims.iter().any(|c| c.id == "pd_gravity_delay1"));
    assert_eq!(r.margins.len(), 6);
    for c in &r.claims {
        assert_eq!(c.refine.levels.len(), 3, "{}", c.id);
        assert_eq!(c.refine.levels[0].grid.dt, 1e-4);
        assert_eq!(c.refine.levels[2].grid.dt, 2.5e-5);
    }
    let text = md(&r);
    let stable = r.claims.iter().filter(|c| c.refine.stable).count();
    assert!(
        text.contains(&format!(
            "{stable} of {} verdicts are stable",
            r.claims.len()
        )),
        "{text}"
    );

    // A refined outcome that changes: the claim is listed as step-dependent, and the
    // Bechlioulis sentence says so; made stable again, it is not.
    set_finest(&mut r, "bechlioulis_delay2", true);
    let base_inside = r
        .claims
        .iter()
        .find(|c| c.id == "bechlioulis_delay2")
        .unwrap()
        .refine
        .levels[0]
        .outcome
        == OutcomeKind::Inside;
    let text = md(&r);
    if base_inside {
        assert!(text.contains("under Delay 2 it keeps the funnel"), "{text}");
    } else {
        assert!(
            text.contains("under Delay 2 it no longer leaves the funnel"),
            "{text}"
        );
        assert!(
            unstable(&r)
                .iter()
                .any(|u| u.starts_with("`bechlioulis_delay2`"))
        );
    }
    set_finest(&mut r, "bechlioulis_delay2", false);
    let text2 = md(&r);
    assert_ne!(text, text2);
    if base_inside {
        assert!(
            text2.contains("under Delay 2 it leaves the funnel only"),
            "{text2}"
        );
        assert!(
            unstable(&r)
                .iter()
                .any(|u| u.starts_with("`bechlioulis_delay2`"))
        );
    } else {
        assert!(
            text2.contains("under Delay 2 it still leaves the funnel"),
            "{text2}"
        );
    }
    // Every claim stable: no step-dependent verdict.
    for i in 0..r.claims.len() {
        let c = &mut r.claims[i];
        let mut levels = c.refine.levels.clone();
        let first = levels[0].clone();
        for l in levels.iter_mut().skip(1) {
            l.outcome = first.outcome;
            l.exit = first.exit.clone();
        }
        c.refine = RefineReport::from_levels(&c.refine.scenario, levels);
    }
    let text3 = md(&r);
    assert!(
        text3.contains("No verdict of the report depends on the step size."),
        "{text3}"
    );
    assert!(text3.contains(&format!("{0} of {0} verdicts are stable", r.claims.len())));

    // The margins: Bechlioulis's input margin moved below and above Delay 1's 8 ms.
    let b = r
        .margins
        .iter_mut()
        .find(|m| m.run == "bechlioulis_delay1" && m.what.starts_with("input"))
        .unwrap();
    b.report.margin = Some(0.004);
    let text4 = md(&r);
    assert!(
        text4.contains("For Bechlioulis's PPC, Delay 1's input delay of 8 ms is beyond its margin"),
        "{text4}"
    );
    let p = r
        .margins
        .iter()
        .find(|m| m.run == "delay1" && m.what.starts_with("input"))
        .unwrap()
        .report
        .margin
        .unwrap();
    assert!(
        text4.contains(&format!(
            "the proposed PPC's is {}x the delay-unaware Bechlioulis PPC's",
            ppc_tune::margin::sig(p / 0.004)
        )),
        "{text4}"
    );
    let b = r
        .margins
        .iter_mut()
        .find(|m| m.run == "bechlioulis_delay1" && m.what.starts_with("input"))
        .unwrap();
    b.report.margin = Some(0.0105);
    let text5 = md(&r);
    assert!(
        text5.contains("For Bechlioulis's PPC, Delay 1's input delay of 8 ms is within its margin (2.5 ms of headroom)"),
        "{text5}"
    );
    // The CSVs carry the same numbers.
    let (m, t) = margins::tables(&r);
    assert_eq!(m.rows.len(), 6);
    assert!(m.rows.iter().any(|row| row[5] == "0.0105"));
    assert_eq!(t.rows.len(), r.claims.len());
}
