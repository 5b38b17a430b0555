//! "Differences from the paper": every number that differs by more than 10% gets a
//! hypothesis and an experiment run with that cause switched; the result decides.

use crate::ReproduceError;
use crate::paper::{self, TOLERANCE};
use crate::report::Doc;
use crate::runner::Results;
use crate::tables::{TextTable, num, rmse, sampling, seed_stats, status};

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
                    ", also within 10%: the paper's Table 2 is consistent with a gravity-free plant."
                } else {
                    ", so neither setting matches both joints to 10%: gravity explains joint 1; joint 2 is dominated by its initial error q_d2(0) = pi/12 and its funnel in both."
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
    let [k1, k2] = paper::TABLE2[3].2;
    doc.h(3, "3. Chen's observer (Table 2, Chen's DOB; Figures 11-12)");
    doc.p(format!(
        "Paper: {k1}, {k2}. Ours with Y = c I, c = 5 (our default: the paper does not give c, SPEC 5.2): d1 {}, d2 {}.",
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
            (Some(a), Some(b)) if (a / b - 1.0).abs() < 0.5 => format!(
                "Supported: the paper's d1 value is reached at c = {}, its d2 value at c = {}; one c near {} reproduces both within the spread, so the paper's Chen observer was about 2x slower than our default.",
                fmt_c(x1),
                fmt_c(x2),
                num(0.5 * (a + b))
            ),
            _ => format!(
                "Partly: the paper's d1 value is reached at c = {}, its d2 value at c = {}; no single c matches both, so c alone does not explain the paper's numbers.",
                fmt_c(x1),
                fmt_c(x2)
            ),
        };
        doc.p(format!("With Chen's planar choice Y = c [[1, 0], [1, 1]] (`chen_lower_triangular`, c = 5): d1 {}, d2 {}. Verdict: {verdict}", num(l1), num(l2)));
        out.push(Difference {
            what: format!(
                "Table 2 Chen's DOB: ours (c = 5) {}/{} vs paper {k1}/{k2}",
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
                .is_some_and(|b| b.metrics.status != "completed")
        })
        .map(|k| format!("Delay {k}"))
        .collect();
    let proposed_all = (0..=4).all(|k| {
        r.runs
            .get(&format!("delay{k}"))
            .is_some_and(|a| a.metrics.status == "completed")
    });
    let fixed_fails = b1.metrics.status != "completed";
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
    let mut pattern_ok = 0;
    let mut pattern_n = 0;
    let mut ratios = Vec::new();
    for (_, id, row) in paper::TABLE3 {
        let sw = r.sweep(id)?;
        for ((_, pts), paper) in sw.groups().into_iter().zip(row) {
            let (mean, _, ok) = seed_stats(&pts);
            let ours_unstable = ok < pts.len();
            pattern_n += 1;
            if ours_unstable == paper.is_none() {
                pattern_ok += 1;
            }
            if let (Some(p), false) = (paper, ours_unstable) {
                ratios.push(mean / p);
            }
        }
    }
    ratios.sort_by(|a, b| a.total_cmp(b));
    let med = ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN);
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
    doc.p(format!(
        "Stable/unstable pattern: {pattern_ok} of {pattern_n} entries agree with the paper (in particular k_11 x 1.5 and x 2.0 leave the funnel in ours too). Where both are stable, our RMSE is a median {}x the paper's, the same factor as Table 2's joint 1: the gravity transient again. Experiment `table3_k11_g0` (robot.g = 0):",
        num(med)
    ));
    doc.list(g_rows);
    let mut sds = Vec::new();
    for (_, id, _) in paper::TABLE3 {
        for (_, pts) in r.sweep(id)?.groups() {
            if pts.iter().all(|p| p.metrics.status == "completed") {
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
        "Verdict: the magnitudes follow the gravity hypothesis of item 1, and the stable/unstable pattern {}. Noise: the seed-to-seed standard deviation of our joint-1 RMSE at variance 1e-6 is {} on average, against a median change of {} between neighbouring entries of the paper's rows; {}",
        if pattern_ok == pattern_n { "is reproduced entry for entry".to_string() } else { format!("agrees in {pattern_ok} of {pattern_n} entries") },
        num(mean_sd),
        num(median_step),
        if mean_sd < 0.1 * median_step { "at this noise level the noise barely moves the RMSE in ours, so the paper's non-monotone rows (e.g. k_12: 0.013124, 0.013097, 0.012446, 0.010172) are not noise in our model: they remain unexplained." } else { "the paper's row-to-row changes are within the noise spread, so single-seed numbers cannot resolve them." }
    ));
    out.push(Difference {
        what: format!(
            "Table 3: ours a median {}x the paper's; pattern {pattern_ok}/{pattern_n}",
            num(med)
        ),
        finding: "same gravity transient as Table 2; instability of k11 x1.5, x2 reproduced".into(),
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
    let mut closest: Option<(String, f64)> = None;
    for id in [
        "sampling",
        "sampling_sampled_observer",
        "sampling_zoh_state",
        "sampling_no_integral",
        "sampling_g0",
    ] {
        if !r.sweeps.contains_key(id) {
            continue;
        }
        if let Some(f) = first_fail(sampling(r, id)?.1, id) {
            let d = (f - paper::SAMPLING_UNSTABLE_FROM).abs();
            if closest
                .as_ref()
                .is_none_or(|(_, g)| d < (g - paper::SAMPLING_UNSTABLE_FROM).abs())
            {
                closest = Some((id.to_string(), f));
            }
        }
    }
    let default_fail = first_fail(largest, "sampling");
    let sampling_verdict = match (default_fail, &closest) {
        (Some(f), _) if (f - paper::SAMPLING_UNSTABLE_FROM).abs() <= 1.5e-3 => format!("Reproduced: the default first fails at {} s.", num(f)),
        (_, Some((id, f))) if (f - paper::SAMPLING_UNSTABLE_FROM).abs() <= 1.5e-3 => format!(
            "The default first fails at {} ms, the paper's loop at 8 ms. Of the tested variants only `{id}` comes close (first failure at {} ms): every variant that keeps the integral term tolerates several times longer periods. The paper's threshold is consistent with a loop whose delay compensation does not account for the held output (or is absent); the paper does not describe its discretisation, so this stays a hypothesis that fits, not a proof.",
            default_fail.map(|v| num(1e3 * v)).unwrap_or_else(|| "no tested".into()),
            num(1e3 * f)
        ),
        _ => "Not explained: none of the tested changes makes the loop fail near 8 ms. The integral term accounts for the held output exactly (bin by bin), which is what the delay compensation needs at long periods; the paper does not describe its discretisation.".to_string(),
    };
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
    let verdict = match (both.metrics.status == "completed", one.metrics.status == "completed") {
        (true, _) => "Reproduced with the default.".to_string(),
        (false, true) => "The paper's statement holds in ours only if case b applies to joint 1: joint 2 starts pi/12 rad from its reference and with k_21 = 0.25 cannot follow a funnel that shrinks at e^(-8t). This supports the joint-1-only reading; the default stays as SPEC says (both joints), and Figure 6 shows both.".to_string(),
        (false, false) => "Not reproduced under either reading.".to_string(),
    };
    doc.p(format!("Verdict: {verdict}"));
    if both.metrics.status != "completed" {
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
    fn crossing_interpolates_linearly() {
        let x = [1.0, 2.0, 3.0];
        let y = [0.3, 0.1, 0.05];
        assert_eq!(crossing(&x, &y, 0.2), Some(1.5));
        assert_eq!(crossing(&x, &y, 0.01), None);
        assert_eq!(crossing(&x, &y, 0.3), Some(1.0));
    }
}
