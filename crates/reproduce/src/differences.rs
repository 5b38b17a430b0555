//! "Differences from the paper": every number that differs by more than 10% gets a
//! hypothesis and an experiment run with that cause switched; the result decides.

use crate::ReproduceError;
use crate::paper::{self, TOLERANCE};
use crate::report::Doc;
use crate::runner::Results;
use crate::tables::{TextTable, completed, num, rmse, sampling, seed_stats, status};
use ppc_sim::config::fmt as short;

/// One difference, for the closing summary.
#[derive(Debug, Clone)]
pub struct Difference {
    /// What differs.
    pub what: String,
    /// The tested cause and its verdict.
    pub finding: String,
}

fn ratio_text(ours: f64, paper: f64) -> String {
    format!("{} (ours/paper = {})", num(ours), num(ours / paper))
}

fn within(ours: f64, paper: f64) -> bool {
    (ours / paper - 1.0).abs() <= TOLERANCE
}

/// Linear interpolation of the `x` at which the decreasing-or-increasing sampled curve `y(x)`
/// crosses `target` (first crossing), if it does.
fn crossing(x: &[f64], y: &[f64], target: f64) -> Option<f64> {
    for k in 1..x.len() {
        let (y0, y1) = (y[k - 1] - target, y[k] - target);
        if y0 == 0.0 {
            return Some(x[k - 1]);
        }
        if y0 * y1 < 0.0 {
            return Some(x[k - 1] + (x[k] - x[k - 1]) * y0 / (y0 - y1));
        }
    }
    None
}

/// The share of joint `joint`'s (1-based) summed squared tracking error that accumulates in
/// the first `seconds` of a run, from its recorded trajectory (`None` without one).
fn early_share(run: &ppc_sim::RunResult, joint: usize, seconds: f64) -> Option<f64> {
    let t = run.recorder.column("t")?;
    let e = run.recorder.column(&format!("e_{joint}"))?;
    let total: f64 = e.iter().map(|x| x * x).sum();
    let early: f64 = t
        .iter()
        .zip(&e)
        .filter(|(t, _)| **t < seconds)
        .map(|(_, x)| x * x)
        .sum();
    (total > 0.0).then(|| early / total)
}

/// `|q_d,j(0) - q_j(0)|` of joint `j` (0-based): how far a run starts from its reference.
fn initial_offset(cfg: &ppc_sim::Config, j: usize) -> f64 {
    let mut r = vec![0.0; cfg.dof()];
    cfg.reference().value(0.0, &mut r);
    (r[j] - cfg.q0()[j]).abs()
}

/// Table 3's stable/unstable pattern, ours against the paper's.
#[derive(Debug, Clone, PartialEq)]
pub struct Table3Pattern {
    /// Entries whose status agrees.
    pub agree: usize,
    /// Entries compared.
    pub total: usize,
    /// Entries unstable in both, e.g. `k11 x1.5`.
    pub unstable_both: Vec<String>,
    /// Entries that disagree, with which side is unstable.
    pub disagree: Vec<String>,
    /// Median of ours / paper over the entries stable in both.
    pub median_ratio: f64,
}

/// Compares every entry of Table 3: ours unstable when any seed left the funnel.
pub fn table3_pattern(r: &Results) -> Result<Table3Pattern, ReproduceError> {
    let mut p = Table3Pattern {
        agree: 0,
        total: 0,
        unstable_both: Vec::new(),
        disagree: Vec::new(),
        median_ratio: f64::NAN,
    };
    let mut ratios = Vec::new();
    for (gain, id, row) in paper::TABLE3 {
        let sw = r.sweep(id)?;
        for (((_, pts), paper), factor) in
            sw.groups().into_iter().zip(row).zip(paper::TABLE3_FACTORS)
        {
            let (mean, _, ok) = seed_stats(&pts);
            let ours_unstable = ok < pts.len();
            let entry = format!("{gain} x{}", num_short(factor));
            p.total += 1;
            match (ours_unstable, paper.is_none()) {
                (true, true) => {
                    p.agree += 1;
                    p.unstable_both.push(entry);
                }
                (false, false) => p.agree += 1,
                (true, false) => p.disagree.push(format!("{entry} (unstable in ours only)")),
                (false, true) => p
                    .disagree
                    .push(format!("{entry} (unstable in the paper only)")),
            }
            if let (Some(pv), false) = (paper, ours_unstable) {
                ratios.push(mean / pv);
            }
        }
    }
    ratios.sort_by(|a, b| a.total_cmp(b));
    p.median_ratio = ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN);
    Ok(p)
}

/// The closing summary's finding for Table 3, from the pattern.
pub fn table3_finding(t: &Table3Pattern, same_factor: bool) -> String {
    let mut parts = Vec::new();
    if same_factor {
        parts.push("the same gravity transient as Table 2".to_string());
    }
    if t.unstable_both.is_empty() {
        parts.push("no entry is unstable in both".to_string());
    } else {
        parts.push(format!(
            "instability of {} reproduced",
            t.unstable_both.join(", ")
        ));
    }
    if !t.disagree.is_empty() {
        parts.push(format!("status differs at {}", t.disagree.join(", ")));
    }
    parts.join("; ")
}

/// `prefix + items joined + suffix`, or nothing for no items.
fn listed(prefix: &str, items: &[String], suffix: &str) -> String {
    if items.is_empty() {
        String::new()
    } else {
        format!("{prefix}{}{suffix}", items.join(", "))
    }
}

/// A factor such as 1.25 as `1.25`, 2.0 as `2.0`.
fn num_short(x: f64) -> String {
    format!("{x:?}")
}

/// The sampling sweeps tried, default first; `sampling_no_integral` is the only one without
/// the integral term.
pub const SAMPLING_VARIANTS: [&str; 5] = [
    "sampling",
    "sampling_sampled_observer",
    "sampling_zoh_state",
    "sampling_no_integral",
    "sampling_g0",
];

/// How close a first failing period must come to the paper's 8 ms to count \[s\].
const SAMPLING_MATCH: f64 = 1.5e-3;

/// The sampling verdict from each variant's first failing period (`None`: none failed).
pub fn sampling_verdict(default_fail: Option<f64>, fails: &[(&str, Option<f64>)]) -> String {
    let paper = paper::SAMPLING_UNSTABLE_FROM;
    let close = |f: &Option<f64>| f.is_some_and(|f| (f - paper).abs() <= SAMPLING_MATCH);
    if close(&default_fail) {
        return format!(
            "Reproduced: the default first fails at {} ms.",
            short(1e3 * default_fail.unwrap_or(f64::NAN))
        );
    }
    let near: Vec<String> = fails
        .iter()
        .filter(|(_, f)| close(f))
        .map(|(id, f)| {
            format!(
                "`{id}` (first failure at {} ms)",
                short(1e3 * f.unwrap_or(f64::NAN))
            )
        })
        .collect();
    let default = default_fail
        .map(|v| format!("{} ms", short(1e3 * v)))
        .unwrap_or_else(|| "no tested period".into());
    if near.is_empty() {
        return format!(
            "Not explained: the default first fails at {default}, the paper's loop at 8 ms, and none of the tested changes makes the loop fail within {} ms of 8 ms. The integral term accounts for the held output exactly (bin by bin), which is what the delay compensation needs at long periods; the paper does not describe its discretisation.",
            short(1e3 * SAMPLING_MATCH)
        );
    }
    // The variants that keep the integral term: how much longer they hold than 8 ms.
    let with_integral: Vec<f64> = fails
        .iter()
        .filter(|(id, _)| *id != "sampling_no_integral")
        .filter_map(|(_, f)| *f)
        .collect();
    let integral_part = match (
        with_integral.iter().copied().reduce(f64::min),
        with_integral.iter().copied().reduce(f64::max),
    ) {
        (Some(lo), Some(hi)) if lo > paper + SAMPLING_MATCH => format!(
            " The variants that keep the integral term first fail at {}-{} ms, {}-{} times the paper's period.",
            short(1e3 * lo),
            short(1e3 * hi),
            short(lo / paper),
            short(hi / paper)
        ),
        _ => String::new(),
    };
    let without_integral = near.iter().all(|n| n.contains("sampling_no_integral"));
    format!(
        "The default first fails at {default}, the paper's loop at 8 ms. Of the tested variants, {} come{} within {} ms of 8 ms.{integral_part}{}",
        near.join(" and "),
        if near.len() == 1 { "s" } else { "" },
        short(1e3 * SAMPLING_MATCH),
        if without_integral {
            " The paper's threshold is consistent with a loop whose delay compensation does not account for the held output (or is absent); the paper does not describe its discretisation, so this stays a hypothesis that fits, not a proof."
        } else {
            " The paper does not describe its discretisation, so this stays a hypothesis that fits, not a proof."
        }
    )
}

/// Writes the section into `doc` and returns the list of differences.
pub fn section(r: &Results, doc: &mut Doc) -> Result<Vec<Difference>, ReproduceError> {
    let mut out = Vec::new();
    doc.h(2, "Differences from the paper");
    doc.p(format!(
        "Every reported number that differs from the paper's by more than {:.0}% is listed with a hypothesis and an experiment: the same run with the suspected cause switched, named by its id in `scenarios/paper/reproduce.toml`. No default was tuned to match a printed number.",
        100.0 * TOLERANCE
    ));

    // D1, D2: the proposed controller (Table 2, row 1).
    let d1 = r.run("delay1")?;
    let g0 = r.run("delay1_g0")?;
    let [o1, o2] = rmse(d1, false);
    let [g1, g2] = rmse(g0, false);
    let [p1, p2] = paper::TABLE2[0].2;
    doc.h(
        3,
        "1. Tracking RMSE of the proposed controller (Table 2, joints 1 and 2)",
    );
    doc.p(format!(
        "Paper: {p1} (joint 1), {p2} (joint 2). Ours (`delay1`): joint 1 {}, joint 2 {}.",
        ratio_text(o1, p1),
        ratio_text(o2, p2)
    ));
    if !within(o1, p1) {
        let sag = d1.metrics.joints[0].max_abs_error;
        doc.p(format!(
            "Hypothesis: the paper's simulation had no gravity on the arm (SPEC 8, item 5: the paper prints g = 9.81, but whether its simulated plant had gravity is not stated and cannot be checked from the text). With gravity, the model-free law only builds the holding torque G1(0) = 4.02 N m from error, so joint 1 sags (max |e1| = {} rad in our run) before the funnel pulls it back, and that transient dominates the RMSE. Experiment `delay1_g0` (robot.g = 0): joint 1 {}, joint 2 {}.",
            num(sag),
            ratio_text(g1, p1),
            ratio_text(g2, p2)
        ));
        let verdict = if within(g1, p1) {
            format!(
                "Supported for joint 1: without gravity our joint-1 RMSE is within {:.0}% of the paper's. Joint 2 then moves from {} to {} times the paper's value{}",
                100.0 * (g1 / p1 - 1.0).abs(),
                num(o2 / p2),
                num(g2 / p2),
                if within(g2, p2) {
                    ", also within 10%: the paper's Table 2 is consistent with a gravity-free plant.".to_string()
                } else {
                    match early_share(d1, 2, 1.0) {
                        Some(share) => format!(
                            ", so neither setting matches both joints to 10%: gravity explains joint 1. Joint 2 starts {} rad from its reference (q_d2(0) = pi/12, q2(0) = 0), and {:.0}% of its squared error accumulates in the first second of `delay1`: its RMSE measures that transient in both settings.",
                            num(d1.metrics.joints[1].max_abs_error),
                            100.0 * share
                        ),
                        None => ", so neither setting matches both joints to 10%: gravity explains joint 1; joint 2 is not explained.".to_string(),
                    }
                }
            )
        } else {
            "Not supported: removing gravity does not bring joint 1 within 10% of the paper."
                .to_string()
        };
        doc.p(format!("Verdict: {verdict}"));
        out.push(Difference {
            what: format!(
                "Table 2 proposed PPC joint 1: ours {} vs paper {p1}",
                num(o1)
            ),
            finding: format!(
                "gravity: with g = 0 ours is {} ({}x); {verdict}",
                num(g1),
                num(g1 / p1)
            ),
        });
    } else {
        doc.p("Within 10% for joint 1.");
    }
    if within(o2, p2) {
        doc.p(format!(
            "Joint 2 is within {:.0}% of the paper with gravity on.",
            100.0 * (o2 / p2 - 1.0).abs()
        ));
    }

    // D3: the observers (Table 2, rows 3, 4).
    let [s1, s2] = rmse(d1, true);
    let [q1, q2] = paper::TABLE2[2].2;
    doc.h(3, "2. The super-twisting observer (Table 2, proposed DOB)");
    doc.p(format!(
        "Paper: {q1}, {q2}. Ours: d1 {}, d2 {}.",
        ratio_text(s1, q1),
        ratio_text(s2, q2)
    ));
    if within(s1, q1) && within(s2, q2) {
        let [h1, h2] = rmse(g0, true);
        doc.p(format!("Both within 10%: no difference to explain. The observer runs on the robot's undelayed state, so its error hardly depends on the controller: with g = 0 it is {} and {}.", num(h1), num(h2)));
    } else {
        out.push(Difference {
            what: format!(
                "proposed DOB: ours {}/{} vs paper {q1}/{q2}",
                num(s1),
                num(s2)
            ),
            finding: "not explained".into(),
        });
    }

    let chen = r.run("chen_delay1")?;
    let [c1, c2] = rmse(chen, true);
    let chen_c = match r.config("chen_delay1")?.observer().law {
        ppc_control::ObserverLaw::Chen {
            gain: ppc_control::ChenGain::Identity(c) | ppc_control::ChenGain::LowerTriangular(c),
            ..
        } => c,
        _ => f64::NAN,
    };
    let [k1, k2] = paper::TABLE2[3].2;
    doc.h(3, "3. Chen's observer (Table 2, Chen's DOB; Figures 11-12)");
    doc.p(format!(
        "Paper: {k1}, {k2}. Ours with Y = c I, c = {} (our default: the paper does not give c, SPEC 5.2): d1 {}, d2 {}.",
        num(chen_c),
        ratio_text(c1, k1),
        ratio_text(c2, k2)
    ));
    if !(within(c1, k1) && within(c2, k2)) {
        let sw = r.sweep("chen_gain")?;
        let c: Vec<f64> = sw
            .points
            .iter()
            .map(|p| p.values[0].parse().unwrap_or(f64::NAN))
            .collect();
        let y1: Vec<f64> = sw
            .points
            .iter()
            .map(|p| p.metrics.joints[0].observer_rmse.unwrap_or(f64::NAN))
            .collect();
        let y2: Vec<f64> = sw
            .points
            .iter()
            .map(|p| p.metrics.joints[1].observer_rmse.unwrap_or(f64::NAN))
            .collect();
        let mut t = TextTable {
            header: vec!["c".into(), "RMSE d1".into(), "RMSE d2".into()],
            rows: Vec::new(),
        };
        for k in 0..c.len() {
            t.rows.push(vec![num(c[k]), num(y1[k]), num(y2[k])]);
        }
        let (x1, x2) = (crossing(&c, &y1, k1), crossing(&c, &y2, k2));
        let lower = r.run("chen_lower_triangular")?;
        let [l1, l2] = rmse(lower, true);
        doc.p("Hypothesis: the paper used a smaller gain c. Chen's error obeys d_hat' = c M^-1 (d - d_hat), so its lag behind the 0.1 Hz disturbance d1 and its transient on the constant d2 both shrink as c grows. Experiment `chen_gain` (observer.c from 1 to 20):");
        doc.table(t);
        let fmt_c = |x: Option<f64>| x.map(num).unwrap_or_else(|| "outside the range".into());
        let verdict = match (x1, x2) {
            (Some(a), Some(b)) if (a / b - 1.0).abs() < 0.5 => {
                let fit = 0.5 * (a + b);
                format!(
                    "Supported: the paper's d1 value is reached at c = {}, its d2 value at c = {}; one c near {} reproduces both within the spread, {} times our default c = {}: the paper's Chen observer was {}x slower than ours (its error decays like exp(-c M^-1 t)).",
                    fmt_c(x1),
                    fmt_c(x2),
                    num(fit),
                    num(fit / chen_c),
                    num(chen_c),
                    num(chen_c / fit)
                )
            }
            _ => format!(
                "Partly: the paper's d1 value is reached at c = {}, its d2 value at c = {}; no single c matches both, so c alone does not explain the paper's numbers.",
                fmt_c(x1),
                fmt_c(x2)
            ),
        };
        doc.p(format!("With Chen's planar choice Y = c [[1, 0], [1, 1]] (`chen_lower_triangular`, c = 5): d1 {}, d2 {}. Verdict: {verdict}", num(l1), num(l2)));
        out.push(Difference {
            what: format!(
                "Table 2 Chen's DOB: ours (c = {}) {}/{} vs paper {k1}/{k2}",
                num(chen_c),
                num(c1),
                num(c2)
            ),
            finding: verdict,
        });
    }

    // D4: Bechlioulis (Table 2 row 2, Figure 9).
    let b1 = r.run("bechlioulis_delay1")?;
    let [bo1, bo2] = rmse(b1, false);
    let [bp1, bp2] = paper::TABLE2[1].2;
    doc.h(3, "4. Bechlioulis's delay-unaware PPC (Table 2; Figure 9)");
    doc.p(format!(
        "Paper: {bp1}, {bp2}, and the claim that the baseline is slightly worse under a fixed delay and \"fails to maintain stability\" under time-varying delays. Ours under Delay 1: {}; RMSE up to the end of the run: joint 1 {}, joint 2 {}.",
        status(&b1.metrics),
        ratio_text(bo1, bp1),
        ratio_text(bo2, bp2)
    ));
    let mut t = TextTable {
        header: vec![
            "delay".into(),
            "proposed: status".into(),
            "Bechlioulis: status".into(),
            "Bechlioulis RMSE 1".into(),
            "Bechlioulis RMSE 2".into(),
            "Bechlioulis, g = 0".into(),
        ],
        rows: Vec::new(),
    };
    for k in 0..=4 {
        let a = r.run(&format!("delay{k}"))?;
        let b = r.run(&format!("bechlioulis_delay{k}"))?;
        let [x1, x2] = rmse(b, false);
        let g = r
            .runs
            .get(&format!("bechlioulis_delay{k}_g0"))
            .map(|g| status(&g.metrics))
            .unwrap_or_else(|| "-".into());
        t.rows.push(vec![
            if k == 0 {
                "none".into()
            } else {
                format!("Delay {k}")
            },
            status(&a.metrics),
            status(&b.metrics),
            num(x1),
            num(x2),
            g,
        ]);
    }
    doc.p("Hypothesis: the baseline's failure depends on how its delayed, uncompensated velocity stage meets the funnel, not on whether the delay varies. Experiment: the baseline under every delay of Table 1, and without gravity:");
    doc.table(t);
    let fails: Vec<String> = (1..=4)
        .filter(|k| {
            r.runs
                .get(&format!("bechlioulis_delay{k}"))
                .is_some_and(|b| !completed(&b.metrics))
        })
        .map(|k| format!("Delay {k}"))
        .collect();
    let proposed_all = (0..=4).all(|k| {
        r.runs
            .get(&format!("delay{k}"))
            .is_some_and(|a| completed(&a.metrics))
    });
    let fixed_fails = !completed(&b1.metrics);
    let verdict = format!(
        "Our baseline leaves the funnel under {}{}. {} {}",
        if fails.is_empty() {
            "none of the delays".to_string()
        } else {
            fails.join(" and ")
        },
        if fails.is_empty() {
            ""
        } else {
            " and keeps it under the others"
        },
        if proposed_all {
            "The proposed law keeps it under all five, so the paper's qualitative claim (the delay-unaware law loses the funnel, the proposed one does not) holds."
        } else {
            "The proposed law does not keep it under all five either."
        },
        if fixed_fails {
            "Which delays break it differs from the paper: in ours the constant 8 ms of Delay 1 already does, and its RMSE differs because our run stops at the violation (the paper does not say what its curve shows after one)."
        } else {
            ""
        }
    );
    doc.p(format!("Verdict: {verdict}"));
    out.push(Difference {
        what: format!(
            "Bechlioulis under Delay 1: ours {} vs paper completed with {bp1}/{bp2}",
            status(&b1.metrics)
        ),
        finding: verdict,
    });

    // D5: Table 3.
    doc.h(3, "5. Gain sensitivity under noise (Table 3)");
    let t3 = table3_pattern(r)?;
    let med = t3.median_ratio;
    let k11g = r.sweep("table3_k11_g0")?;
    let g_rows: Vec<String> = k11g
        .groups()
        .into_iter()
        .zip(paper::TABLE3[0].2)
        .map(|((v, pts), p)| {
            let (m, _, ok) = seed_stats(&pts);
            format!(
                "k_11 = {}: {} ({}/{} seeds completed; paper {})",
                v[0].trim_matches(|c| c == '[' || c == ']')
                    .split(',')
                    .next()
                    .unwrap_or(""),
                num(m),
                ok,
                pts.len(),
                p.map(num).unwrap_or_else(|| "unstable".into())
            )
        })
        .collect();
    let [o1, _] = rmse(d1, false);
    let table2_ratio = o1 / paper::TABLE2[0].2[0];
    let same_factor = (med / table2_ratio - 1.0).abs() <= 0.2;
    doc.p(format!(
        "Stable/unstable pattern: {} of {} entries agree with the paper{}{}. Where both are stable, our RMSE is a median {}x the paper's; Table 2's joint 1 is {}x{}. Experiment `table3_k11_g0` (robot.g = 0):",
        t3.agree,
        t3.total,
        listed(" (unstable in both: ", &t3.unstable_both, ")"),
        listed("; they differ at ", &t3.disagree, ""),
        num(med),
        num(table2_ratio),
        if same_factor { ": about the same factor, the gravity transient again" } else { "" }
    ));
    doc.list(g_rows);
    let mut sds = Vec::new();
    for (_, id, _) in paper::TABLE3 {
        for (_, pts) in r.sweep(id)?.groups() {
            if pts.iter().all(|p| completed(&p.metrics)) {
                sds.push(seed_stats(&pts).1);
            }
        }
    }
    let mean_sd = sds.iter().sum::<f64>() / sds.len().max(1) as f64;
    let paper_steps: Vec<f64> = paper::TABLE3
        .iter()
        .flat_map(|(_, _, row)| row.windows(2).filter_map(|w| Some((w[1]? - w[0]?).abs())))
        .collect();
    let median_step = {
        let mut v = paper_steps.clone();
        v.sort_by(|a, b| a.total_cmp(b));
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    };
    doc.p(format!(
        "Verdict: {}the stable/unstable pattern {}. Noise: the seed-to-seed standard deviation of our joint-1 RMSE at variance 1e-6 is {} on average, against a median change of {} between neighbouring entries of the paper's rows; {}",
        if same_factor { "the magnitudes follow the gravity hypothesis of item 1, and " } else { "" },
        if t3.agree == t3.total { "is reproduced entry for entry".to_string() } else { format!("agrees in {} of {} entries", t3.agree, t3.total) },
        num(mean_sd),
        num(median_step),
        if mean_sd < 0.1 * median_step { "at this noise level the noise barely moves the RMSE in ours, so the paper's non-monotone rows (e.g. k_12: 0.013124, 0.013097, 0.012446, 0.010172) are not noise in our model: they remain unexplained." } else { "the paper's row-to-row changes are within the noise spread, so single-seed numbers cannot resolve them." }
    ));
    out.push(Difference {
        what: format!(
            "Table 3: ours a median {}x the paper's; pattern {}/{}",
            num(med),
            t3.agree,
            t3.total
        ),
        finding: table3_finding(&t3, same_factor),
    });

    // D6: sampling.
    doc.h(3, "6. Sampling period (Section 3.2)");
    let (_, largest) = sampling(r, "sampling")?;
    let show = |x: Option<f64>| {
        x.map(|v| format!("{} s", num(v)))
            .unwrap_or_else(|| "none (even 1 ms fails)".into())
    };
    let mut t = TextTable {
        header: vec![
            "variant (sweep id)".into(),
            "largest period with every run up to it completed".into(),
        ],
        rows: Vec::new(),
    };
    for (id, label) in [
        (
            "sampling",
            "default: controller behind the ZOH, observer continuous",
        ),
        (
            "sampling_sampled_observer",
            "observer sampled at the same period (SPEC 8 item 8)",
        ),
        (
            "sampling_zoh_state",
            "zero-order-hold reads of x and u instead of interpolation",
        ),
        ("sampling_no_integral", "no integral term"),
        ("sampling_g0", "no gravity"),
    ] {
        if r.sweeps.contains_key(id) {
            t.rows
                .push(vec![format!("{label} (`{id}`)"), show(sampling(r, id)?.1)]);
        }
    }
    doc.p(format!(
        "Paper: with lambda_i1(inf) = 0.1, periods of 0.008 s and more oscillate and go unstable (so 0.007 s is the largest stable period on a 1 ms grid). Ours: {}. Hypothesis: the paper's zero-order hold sat elsewhere in the loop, or its integration was cruder. Experiments, each the whole sweep again with one change:",
        show(largest)
    ));
    doc.table(t);
    // The variant whose first failing period is closest to the paper's 8 ms.
    let first_fail = |l: Option<f64>, id: &str| -> Option<f64> {
        let sw = r.sweeps.get(id)?;
        let periods: Vec<f64> = sw
            .points
            .iter()
            .filter_map(|p| p.values[0].parse().ok())
            .collect();
        match l {
            None => periods.first().copied(),
            Some(v) => periods.into_iter().find(|&p| p > v + 1e-12),
        }
    };
    let mut fails: Vec<(&str, Option<f64>)> = Vec::new();
    for id in SAMPLING_VARIANTS {
        if r.sweeps.contains_key(id) {
            fails.push((id, first_fail(sampling(r, id)?.1, id)));
        }
    }
    let default_fail = first_fail(largest, "sampling");
    let sampling_verdict = sampling_verdict(default_fail, &fails);
    doc.p(format!("Verdict: {sampling_verdict}"));
    out.push(Difference {
        what: format!(
            "largest stable sampling period: ours {} vs paper < 0.008 s",
            show(largest)
        ),
        finding: sampling_verdict,
    });

    // D7: Figure 6 case b.
    let both = r.run("case_b")?;
    let one = r.run("switch_case_b_joint1_only")?;
    doc.h(3, "7. Figure 6, case b");
    doc.p(format!(
        "Paper: with lambda_i1 = 1.9 e^(-8t) + 0.1 \"the error still satisfies the prescribed performance requirements\". The paper does not say whether case b applies to both joints (SPEC 8 item 7, our default) or to joint 1 only. Ours, both joints (`case_b`): {}. Joint 1 only (`switch_case_b_joint1_only`): {}.",
        status(&both.metrics),
        status(&one.metrics)
    ));
    let verdict = match (completed(&both.metrics), completed(&one.metrics)) {
        (true, _) => "Reproduced with the default.".to_string(),
        (false, true) => format!(
            "The paper's statement holds in ours only if case b applies to joint 1{}. This supports the joint-1-only reading; the default stays as SPEC says (both joints), and Figure 6 shows both.",
            match &both.metrics.violation {
                Some(v) if v.joint == 2 => format!(
                    ": with both joints under it, joint 2 leaves at t = {} s ({} stage): it starts {} rad from its reference and with k_21 = {} cannot follow a funnel that shrinks at e^(-8t)",
                    num(v.t),
                    v.stage,
                    num(initial_offset(r.config("case_b")?, 1)),
                    num(r
                        .config("case_b")?
                        .ppc()
                        .map(|p| p.k_position[1])
                        .unwrap_or(f64::NAN))
                ),
                Some(v) => format!(
                    ": with both joints under it, joint {} leaves at t = {} s ({} stage)",
                    v.joint,
                    num(v.t),
                    v.stage
                ),
                None => String::new(),
            }
        ),
        (false, false) => "Not reproduced under either reading.".to_string(),
    };
    doc.p(format!("Verdict: {verdict}"));
    if !completed(&both.metrics) {
        out.push(Difference {
            what: format!(
                "Figure 6 case b (both joints): ours {}",
                status(&both.metrics)
            ),
            finding: verdict,
        });
    }
    Ok(out)
}

/// The SPEC 8 switches, one at a time, under Delay 1.
pub fn switches(r: &Results, doc: &mut Doc) -> Result<(), ReproduceError> {
    doc.h(2, "The SPEC section 8 switches");
    doc.p("Defaults first (as used everywhere above), then each switch alone under Delay 1. Items 1-8 of SPEC section 8.");
    let mut t = TextTable {
        header: vec![
            "switch (run id)".into(),
            "status".into(),
            "RMSE q1".into(),
            "RMSE q2".into(),
            "observer RMSE d1".into(),
            "observer RMSE d2".into(),
        ],
        rows: Vec::new(),
    };
    let rows = [
        (
            "delay1",
            "defaults: x_d(theta_s), scaled velocity law, standard inertia, measurement noise off, g = 9.81, STA observer, ZOH none",
        ),
        ("switch_reference_current", "1. reference x_d(t) in z"),
        ("switch_velocity_plain", "2. velocity law u = -k T(sigma)"),
        ("switch_inertia_literal", "3. literal inertia cross terms"),
        (
            "switch_noise_measurement",
            "4. measurement noise, variance 1e-6",
        ),
        ("switch_noise_torque", "4. torque noise, variance 1e-6"),
        ("delay1_g0", "5. gravity off"),
        (
            "chen_lower_triangular",
            "6. Chen observer, Y = c [[1, 0], [1, 1]]",
        ),
        (
            "switch_case_b_joint1_only",
            "7. Figure 6 case b on joint 1 only",
        ),
        ("case_b", "7. Figure 6 case b on both joints"),
        (
            "switch_zoh_controller_5ms",
            "8. ZOH 5 ms on the controller output",
        ),
        (
            "switch_zoh_both_5ms",
            "8. ZOH 5 ms on controller and observer",
        ),
    ];
    for (id, label) in rows {
        let run = r.run(id)?;
        let [a, b] = rmse(run, false);
        let [c, d] = rmse(run, true);
        t.rows.push(vec![
            format!("{label} (`{id}`)"),
            status(&run.metrics),
            num(a),
            num(b),
            num(c),
            num(d),
        ]);
    }
    doc.table(t);
    doc.h(2, "Horizon");
    doc.p("The paper does not give its horizon (SPEC 6: default 10 s, one reference period). Over 20 s the transient weighs half as much:");
    let mut t = TextTable {
        header: vec![
            "run".into(),
            "status".into(),
            "RMSE 1".into(),
            "RMSE 2".into(),
            "paper 1".into(),
            "paper 2".into(),
        ],
        rows: Vec::new(),
    };
    for (id, label, observer, p) in [
        ("delay1_20s", "proposed PPC", false, paper::TABLE2[0].2),
        (
            "bechlioulis_delay1_20s",
            "Bechlioulis's PPC",
            false,
            paper::TABLE2[1].2,
        ),
        ("delay1_20s", "proposed DOB", true, paper::TABLE2[2].2),
        ("chen_delay1_20s", "Chen's DOB", true, paper::TABLE2[3].2),
    ] {
        let run = r.run(id)?;
        let [a, b] = rmse(run, observer);
        t.rows.push(vec![
            format!("{label} (`{id}`)"),
            status(&run.metrics),
            num(a),
            num(b),
            num(p[0]),
            num(p[1]),
        ]);
    }
    doc.table(t);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sampling_verdict_follows_the_first_failures() {
        let variants = |d: f64, ni: f64| {
            vec![
                ("sampling", Some(d)),
                ("sampling_sampled_observer", Some(d + 0.001)),
                ("sampling_zoh_state", Some(d)),
                ("sampling_no_integral", Some(ni)),
                ("sampling_g0", Some(d - 0.001)),
            ]
        };
        // Only the variant without the integral is near 8 ms.
        let v = sampling_verdict(Some(0.03), &variants(0.03, 0.009));
        assert!(
            v.contains("`sampling_no_integral` (first failure at 9 ms)"),
            "{v}"
        );
        assert!(v.contains("comes within"), "{v}");
        assert!(v.contains("first fail at 29-31 ms, 3.625"), "{v}");
        assert!(v.contains("does not account for the held output"), "{v}");
        // Nothing near 8 ms: not explained, and no claim about the integral.
        let v = sampling_verdict(Some(0.03), &variants(0.03, 0.02));
        assert!(v.starts_with("Not explained"), "{v}");
        // The default itself near 8 ms: reproduced.
        let v = sampling_verdict(Some(0.0085), &variants(0.0085, 0.0085));
        assert!(
            v.starts_with("Reproduced: the default first fails at 8.5 ms"),
            "{v}"
        );
        // A variant with the integral near 8 ms: the integral sentence goes, and so does the
        // hypothesis about the held output.
        let mut f = variants(0.03, 0.02);
        f[2].1 = Some(0.008);
        let v = sampling_verdict(Some(0.03), &f);
        assert!(
            v.contains("`sampling_zoh_state`") && !v.contains("integral term first fail"),
            "{v}"
        );
        assert!(!v.contains("held output"), "{v}");
    }

    #[test]
    fn the_table3_finding_lists_what_the_runs_gave() {
        let mut t = Table3Pattern {
            agree: 20,
            total: 20,
            unstable_both: vec!["k11 x1.5".into(), "k11 x2.0".into()],
            disagree: Vec::new(),
            median_ratio: 2.1,
        };
        assert_eq!(
            table3_finding(&t, true),
            "the same gravity transient as Table 2; instability of k11 x1.5, k11 x2.0 reproduced"
        );
        t.unstable_both = vec!["k11 x2.0".into()];
        t.disagree = vec!["k11 x1.5 (unstable in the paper only)".into()];
        t.agree = 19;
        let f = table3_finding(&t, false);
        assert_eq!(
            f,
            "instability of k11 x2.0 reproduced; status differs at k11 x1.5 (unstable in the paper only)"
        );
    }

    #[test]
    fn crossing_interpolates_linearly() {
        let x = [1.0, 2.0, 3.0];
        let y = [0.3, 0.1, 0.05];
        assert_eq!(crossing(&x, &y, 0.2), Some(1.5));
        assert_eq!(crossing(&x, &y, 0.01), None);
        assert_eq!(crossing(&x, &y, 0.3), Some(1.0));
    }
}
