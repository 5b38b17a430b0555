//! The robustness section is computed from the runs: its table against a second reading of
//! the raw points, and its sentences change when the runs' results are edited.

use ppc_reproduce::report::Doc;
use ppc_reproduce::robustness::{self, Burst};
use ppc_reproduce::runner::Results;

/// The shared quick reproduction's results (the manifest's three robustness sweeps among
/// them, 2 s each; a copy, to edit).
fn results() -> Results {
    crate::shared::quick().results.clone()
}

fn section(r: &Results) -> (String, Vec<String>) {
    let studies = robustness::studies(r).unwrap();
    let mut doc = Doc::default();
    let v = robustness::section(&studies, &mut doc, Vec::new());
    (doc.markdown(), v)
}

/// Marks every point of `sweep` whose state link matches `pick` as kept or lost.
fn set(r: &mut Results, sweep: &str, pick: impl Fn(&[String], &[String]) -> bool, keep: bool) {
    let sw = r.sweeps.get_mut(sweep).unwrap();
    let keys = sw.keys.clone();
    let mut hit = 0;
    for p in &mut sw.points {
        if !pick(&keys, &p.values) {
            continue;
        }
        hit += 1;
        if keep {
            p.metrics.status = ppc_sim::RunStatus::Completed;
            p.metrics.violation = None;
            for j in &mut p.metrics.joints {
                j.max_error_over_bound = 0.5;
            }
        } else {
            p.metrics.status = ppc_sim::RunStatus::FunnelViolated;
        }
    }
    assert!(hit > 0, "no point picked in {sweep}");
}

fn value(keys: &[String], values: &[String], key: &str) -> f64 {
    values[keys.iter().position(|k| k == key).unwrap()]
        .parse()
        .unwrap()
}

#[test]
fn the_table_and_the_sentences_follow_the_runs() {
    let mut r = results();
    let studies = robustness::studies(&r).unwrap();
    assert_eq!(studies.len(), 3);
    // The grid read back: 4 jitters x 5 losses x 3 burstiness levels, 3 seeds each.
    let s = &studies[0];
    assert_eq!(s.jitters(), [0.0, 0.002, 0.005, 0.01]);
    assert_eq!(s.losses(), [0.0, 0.1, 0.2, 0.3, 0.5]);
    assert_eq!(
        s.bursts(),
        [Burst::Iid, Burst::Mean(5.0), Burst::Mean(20.0)]
    );
    assert!(s.cells.iter().all(|c| c.runs == 3));

    // A second reading of the raw points: the totals, and the largest i.i.d. loss rate at
    // zero jitter with every seed kept.
    for st in &studies {
        let sw = &r.sweeps[&st.id];
        let kept = sw
            .points
            .iter()
            .filter(|p| {
                p.metrics.status == ppc_sim::RunStatus::Completed
                    && p.metrics
                        .joints
                        .iter()
                        .all(|j| j.max_error_over_bound < 1.0)
            })
            .count();
        assert_eq!(st.totals(None), (sw.points.len(), kept));
        let mut largest = None;
        for loss in [0.0, 0.1, 0.2, 0.3, 0.5] {
            let ok = sw
                .points
                .iter()
                .filter(|p| {
                    let (j, gp, gr) = (
                        value(&sw.keys, &p.values, "delay.state.jitter"),
                        value(&sw.keys, &p.values, "delay.state.ge_p"),
                        value(&sw.keys, &p.values, "delay.state.ge_r"),
                    );
                    j == 0.0 && (gp + gr - 1.0).abs() < 1e-9 && (gp - loss).abs() < 1e-9
                })
                .all(|p| {
                    p.metrics.status == ppc_sim::RunStatus::Completed
                        && p.metrics
                            .joints
                            .iter()
                            .all(|j| j.max_error_over_bound < 1.0)
                });
            if !ok {
                break;
            }
            largest = Some(loss);
        }
        assert_eq!(st.largest_loss_at(Burst::Iid, 0.0), largest, "{}", st.label);
    }

    let (md, v) = section(&r);
    let (n, k) = studies[1].totals(None);
    assert!(
        md.contains(&format!("Bechlioulis's PPC {k} of {n}")),
        "{md}"
    );
    assert!(md.contains("| proposed PPC | i.i.d. loss |"), "{md}");

    // Every Bechlioulis run lost the funnel, then every one kept it: the totals, the table
    // and the comparison follow.
    set(&mut r, "robust_bechlioulis", |_, _| true, false);
    let (md_lost, v_lost) = section(&r);
    assert!(
        md_lost.contains(&format!("Bechlioulis's PPC 0 of {n}")),
        "{md_lost}"
    );
    assert!(
        md_lost.contains("| Bechlioulis's PPC | bursts of 20 | 0/60 | none | none | none |"),
        "{md_lost}"
    );
    let against = v_lost.iter().find(|s| s.starts_with("Against")).unwrap();
    let per_level: Vec<usize> = studies[0]
        .bursts()
        .iter()
        .map(|b| studies[0].totals(Some(*b)).1)
        .collect();
    if per_level.iter().all(|&k| k > 0) {
        assert!(
            against.contains("more runs under i.i.d. loss") && !against.contains("fewer"),
            "{against}"
        );
    }
    assert!(
        v_lost
            .iter()
            .any(|s| s.starts_with("Bechlioulis's PPC: no run kept the funnel")),
        "{v_lost:?}"
    );
    set(&mut r, "robust_bechlioulis", |_, _| true, true);
    let (md_kept, v_kept) = section(&r);
    assert_ne!(v_lost, v_kept);
    assert!(
        md_kept.contains(&format!("Bechlioulis's PPC {n} of {n}")),
        "{md_kept}"
    );
    assert!(
        md_kept.contains("| Bechlioulis's PPC | bursts of 20 | 60/60 | at least 50 % (the grid's largest) | at least 10 ms (the grid's largest) | at least 50 % (the grid's largest) |"),
        "{md_kept}"
    );
    let against = v_kept.iter().find(|s| s.starts_with("Against")).unwrap();
    assert!(!against.contains("more runs"), "{against}");
    let _ = (md, v);

    // The proposed PPC loses the ideal cell (no jitter, no loss, i.i.d.): no loss rate is
    // kept at zero jitter any more.
    set(
        &mut r,
        "robust_ppc",
        |k, v| {
            value(k, v, "delay.state.jitter") == 0.0
                && value(k, v, "delay.state.ge_p") == 0.0
                && value(k, v, "delay.state.ge_r") == 1.0
        },
        false,
    );
    let studies = robustness::studies(&r).unwrap();
    assert_eq!(studies[0].largest_loss_at(Burst::Iid, 0.0), None);
    let (md3, v3) = section(&r);
    assert!(
        md3.lines()
            .any(|l| l.starts_with("| proposed PPC | i.i.d. loss |") && l.contains("| none |")),
        "{md3}"
    );
    let burst_sentence = v3
        .iter()
        .find(|s| s.starts_with("proposed PPC: the largest loss rate"))
        .unwrap();
    assert!(
        burst_sentence.contains("is none with i.i.d. losses"),
        "{burst_sentence}"
    );
}
