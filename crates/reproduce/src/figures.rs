//! Figures 2-12 of the paper (SPEC section 7), plus the applied delays (Table 1), the
//! sampling study and Chen's gain, from the runs' trajectories and metrics.

use ppc_plot::{Figure, Panel, Series, Style};
use ppc_sim::RunResult;

use crate::ReproduceError;
use crate::runner::Results;

/// One figure to render: file stem, figure, caption for the report.
pub struct FigureSpec {
    /// File stem, e.g. `fig02-joint-angles`.
    pub stem: String,
    /// The figure.
    pub figure: Figure,
    /// What it shows, for the report.
    pub caption: String,
}

fn col(run: &RunResult, name: &str) -> Result<Vec<f64>, ReproduceError> {
    run.recorder
        .column(name)
        .ok_or_else(|| ReproduceError::Internal(format!("no column `{name}` in a trajectory")))
}

fn joints(run: &RunResult) -> usize {
    run.metrics.joints.len()
}

const T: &str = "t [s]";

/// `q_i` against `q_ref_i` (or any quantity and its reference) for each joint.
fn tracking(
    run: &RunResult,
    title: &str,
    quantity: &str,
    reference: &str,
    unit: &str,
    sym: &str,
) -> Result<Figure, ReproduceError> {
    let t = col(run, "t")?;
    let mut fig = Figure::new(title);
    for i in 1..=joints(run) {
        fig = fig.with(
            Panel::new(format!("Joint {i}"), T, format!("{sym}{} [{unit}]", sub(i)))
                .with(Series::new(
                    format!("{sym}{}", sub(i)),
                    t.clone(),
                    col(run, &format!("{quantity}_{i}"))?,
                    Style::Solid(0),
                ))
                .with(Series::new(
                    format!("{sym}d{}", sub(i)),
                    t.clone(),
                    col(run, &format!("{reference}_{i}"))?,
                    Style::Dashed(1),
                )),
        );
    }
    Ok(fig)
}

/// Unicode subscript of a joint number.
pub fn sub(i: usize) -> String {
    i.to_string()
        .chars()
        .map(|c| char::from_u32(0x2080 + c.to_digit(10).unwrap_or(0)).unwrap_or(c))
        .collect()
}

fn neg(v: &[f64]) -> Vec<f64> {
    v.iter().map(|x| -x).collect()
}

fn diff(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

/// A symmetric y zoom on errors: 1.3 times the largest |value| of `errors`, at least 1.3 times
/// the smallest value of `bounds` (so that the steady funnel shows), where the funnel's wide
/// start would otherwise flatten every error to a line.
fn zoom(errors: &[&[f64]], bounds: &[&[f64]]) -> f64 {
    let e = errors
        .iter()
        .flat_map(|v| v.iter())
        .filter(|x| x.is_finite())
        .fold(0.0f64, |m, x| m.max(x.abs()));
    let b = bounds
        .iter()
        .flat_map(|v| v.iter())
        .filter(|x| x.is_finite())
        .fold(f64::INFINITY, |m, &x| m.min(x));
    1.3 * e.max(if b.is_finite() { b } else { 0.0 })
}

/// An error with its funnel: `e` against `+-bound`, zoomed on the error.
fn funnel_panel(
    title: String,
    y: String,
    t: &[f64],
    e: Vec<f64>,
    bound: Vec<f64>,
    label: &str,
    blabel: &str,
) -> Panel {
    let z = zoom(&[&e], &[&bound]);
    Panel::new(title, T, y)
        .with_y_limits(-z, z)
        .with(Series::new(label, t.to_vec(), e, Style::Solid(0)))
        .with(Series::new(blabel, t.to_vec(), bound.clone(), Style::Bound))
        .with(Series::new("", t.to_vec(), neg(&bound), Style::Bound))
}

/// Every figure of the reproduction.
pub fn all(r: &Results) -> Result<Vec<FigureSpec>, ReproduceError> {
    let mut out = Vec::new();
    let d1 = r.run("delay1")?;
    let mut push = |stem: &str, figure: Figure, caption: String| {
        out.push(FigureSpec {
            stem: stem.to_string(),
            figure,
            caption,
        });
    };

    push(
        "fig02-joint-angles",
        tracking(
            d1,
            "Figure 2. Tracking of the joint angles (Delay 1)",
            "q",
            "q_ref",
            "rad",
            "q",
        )?,
        "Joint angles q_i and the desired trajectories q_di, Delay 1 (tau_s = tau_u = 8 ms)."
            .into(),
    );
    push(
        "fig03-joint-velocities",
        tracking(
            d1,
            "Figure 3. Tracking of the joint velocities (Delay 1)",
            "qdot",
            "qdot_ref",
            "rad/s",
            "q̇",
        )?,
        "Joint velocities and the desired velocities, Delay 1.".into(),
    );

    let t = col(d1, "t")?;
    let mut f4 = Figure::new("Figure 4. Position errors inside the funnel ±λᵢ₁ (Delay 1)");
    let mut f5 = Figure::new("Figure 5. Velocity-stage errors inside ±λᵢ₂ (Delay 1)");
    for i in 1..=joints(d1) {
        let s = sub(i);
        f4 = f4.with(funnel_panel(
            format!("Joint {i}"),
            format!("e{s} [rad]"),
            &t,
            col(d1, &format!("e_{i}"))?,
            col(d1, &format!("bound_{i}"))?,
            &format!("e{s} = q{s} − qd{s}"),
            &format!("±λ{s}₁(t)"),
        ));
        f5 = f5.with(funnel_panel(
            format!("Joint {i}"),
            format!("velocity-stage error {s} [rad/s]"),
            &t,
            col(d1, &format!("ev_{i}"))?,
            col(d1, &format!("bound2_{i}"))?,
            &format!("x{s}₂(θs) + I{s} − μ{s}"),
            &format!("±λ{s}₂(θs)"),
        ));
    }
    push(
        "fig04-position-errors",
        f4,
        "True position errors q_i(t) - q_di(t) and the funnel ±lambda_i1(t), Delay 1.".into(),
    );
    push("fig05-velocity-errors", f5, "The controller's velocity-stage error x_i2(theta_s) + s I_i - mu_i = sigma_i lambda_i2 and ±lambda_i2(theta_s), Delay 1.".into());

    let cb = r.run("case_b")?;
    let tb = col(cb, "t")?;
    let c1 = r.run("switch_case_b_joint1_only")?;
    let t1 = col(c1, "t")?;
    let mut f6 =
        Figure::new("Figure 6. Tracking errors under two prescribed performances (Delay 1)");
    for i in 1..=joints(d1) {
        let s = sub(i);
        let ba = col(d1, &format!("bound_{i}"))?;
        let bb = col(cb, &format!("bound_{i}"))?;
        let (ea, eb, e1) = (
            col(d1, &format!("e_{i}"))?,
            col(cb, &format!("e_{i}"))?,
            col(c1, &format!("e_{i}"))?,
        );
        let z = zoom(&[&ea, &eb, &e1], &[&ba, &bb]);
        f6 = f6.with(
            Panel::new(format!("Joint {i}"), T, format!("e{s} [rad]"))
                .with_y_limits(-z, z)
                .with(Series::new("case a: e", t.clone(), ea, Style::Solid(0)))
                .with(Series::new(
                    "case b, both joints: e",
                    tb.clone(),
                    eb,
                    Style::Solid(1),
                ))
                .with(Series::new(
                    "case b, joint 1 only: e",
                    t1.clone(),
                    e1,
                    Style::Solid(2),
                ))
                .with(Series::new(
                    "±λ case a: 1.95e^(−3t)+0.05",
                    t.clone(),
                    ba.clone(),
                    Style::Bound,
                ))
                .with(Series::new("", t.clone(), neg(&ba), Style::Bound))
                .with(Series::new(
                    "±λ case b: 1.9e^(−8t)+0.1",
                    tb.clone(),
                    bb.clone(),
                    Style::Dashed(1),
                ))
                .with(Series::new("", tb.clone(), neg(&bb), Style::Dashed(1))),
        );
    }
    push(
        "fig06-funnel-cases",
        f6,
        format!(
            "Errors under case a (lambda_i1 = 1.95 e^-3t + 0.05) and case b (1.9 e^-8t + 0.1) applied to both joints ({}) or to joint 1 only ({}); the dashed case-b funnel is the both-joints one.",
            crate::tables::status(&cb.metrics),
            crate::tables::status(&c1.metrics)
        ),
    );

    let d0 = r.run("delay0")?;
    let u0: Vec<Vec<f64>> = (1..=joints(d0))
        .map(|i| col(d0, &format!("u_{i}")))
        .collect::<Result<_, _>>()?;
    let t0 = col(d0, "t")?;
    let mut f7 = Figure::new("Figure 7. Control input under each delay minus the no-delay input");
    for (i, u0i) in u0.iter().enumerate() {
        let j = i + 1;
        let mut p = Panel::new(
            format!("Joint {j}"),
            T,
            format!("u{}(t) − u{}ⁿᵒ ᵈᵉˡᵃʸ(t) [N m]", sub(j), sub(j)),
        );
        for k in 1..=4 {
            let run = r.run(&format!("delay{k}"))?;
            let uk = col(run, &format!("u_{j}"))?;
            let n = uk.len().min(u0i.len());
            p = p.with(Series::new(
                format!("Delay {k}"),
                t0[..n].to_vec(),
                diff(&uk[..n], &u0i[..n]),
                Style::Solid(k - 1),
            ));
        }
        f7 = f7.with(p);
    }
    push(
        "fig07-torque-differences",
        f7,
        "u_i(t) under Delays 1-4 minus u_i(t) without delay (same time grid).".into(),
    );

    let noise = r.sweep("noise")?;
    let mut f8 = Figure::new("Figure 8. Tracking errors under measurement noise (Delay 1)");
    for i in 1..=joints(d1) {
        let mut p = Panel::new(format!("Joint {i}"), T, format!("e{} [rad]", sub(i)));
        for (k, pt) in noise.points.iter().enumerate() {
            let rec = pt.recorder.as_ref().ok_or_else(|| {
                ReproduceError::Internal("noise sweep without trajectories".into())
            })?;
            let tt = rec.column("t").unwrap_or_default();
            let e = rec.column(&format!("e_{i}")).unwrap_or_default();
            let std: f64 = pt
                .values
                .first()
                .and_then(|v| v.parse().ok())
                .unwrap_or(0.0);
            p = p.with(Series::new(
                format!("σ² = {:.0e}", std * std),
                tt,
                e,
                Style::Solid(k),
            ));
        }
        f8 = f8.with(p);
    }
    push("fig08-noise-levels", f8, "Tracking errors with measurement noise N(0, sigma^2) on the q and qd the controller receives (variances 0, 1e-6, 1e-5, 1e-4; the paper does not give its levels).".into());

    let mut f9 =
        Figure::new("Figure 9. Proposed vs Bechlioulis's PPC: no, fixed and time-varying delay");
    for (case, label) in [
        ("delay0", "no delay"),
        ("delay1", "Delay 1, fixed"),
        ("delay3", "Delay 3, time-varying"),
    ] {
        let a = r.run(case)?;
        let b = r.run(&format!("bechlioulis_{case}"))?;
        let (ta, tb) = (col(a, "t")?, col(b, "t")?);
        for i in 1..=joints(a) {
            let s = sub(i);
            let bound = col(a, &format!("bound_{i}"))?;
            let mut title = format!("{label}: joint {i}");
            if let Some(v) = &b.metrics.violation {
                title.push_str(&format!(
                    " (Bechlioulis leaves the funnel at t = {} s)",
                    v.t
                ));
            }
            let (ea, eb) = (col(a, &format!("e_{i}"))?, col(b, &format!("e_{i}"))?);
            let z = zoom(&[&ea, &eb], &[&bound]);
            f9 = f9.with(
                Panel::new(title, T, format!("e{s} [rad]"))
                    .with_y_limits(-z, z)
                    .with(Series::new("proposed", ta.clone(), ea, Style::Solid(0)))
                    .with(Series::new("Bechlioulis", tb.clone(), eb, Style::Solid(1)))
                    .with(Series::new("±λ₁", ta.clone(), bound.clone(), Style::Bound))
                    .with(Series::new("", ta.clone(), neg(&bound), Style::Bound)),
            );
        }
    }
    push("fig09-controller-comparison", f9, "Tracking errors of the proposed law and of Bechlioulis's delay-unaware law (B1); a run that leaves the funnel stops there.".into());

    let mut f10 = Figure::new("Figure 10. Super-twisting observer: estimation error (Delay 1)");
    for i in 1..=joints(d1) {
        let s = sub(i);
        let e = diff(
            &col(d1, &format!("d_hat_{i}"))?,
            &col(d1, &format!("d_{i}"))?,
        );
        f10 =
            f10.with(
                Panel::new(format!("Joint {i}"), T, format!("d̂{s} − d{s} [N m]")).with(
                    Series::new(format!("d̂{s} − d{s}"), t.clone(), e, Style::Solid(0)),
                ),
            );
    }
    push(
        "fig10-observer-error",
        f10,
        "d_hat_i - d_i of the super-twisting observer, Delay 1.".into(),
    );

    let chen = r.run("chen_delay1")?;
    let tc = col(chen, "t")?;
    for (i, stem) in [(1usize, "fig11-observer-d1"), (2, "fig12-observer-d2")] {
        if i > joints(d1) {
            continue;
        }
        let s = sub(i);
        let sta = diff(
            &col(d1, &format!("d_hat_{i}"))?,
            &col(d1, &format!("d_{i}"))?,
        );
        let ch = diff(
            &col(chen, &format!("d_hat_{i}"))?,
            &col(chen, &format!("d_{i}"))?,
        );
        let fig = Figure::new(format!(
            "Figure {}. Observer error for d{s}: super-twisting vs Chen",
            10 + i
        ))
        .with(
            Panel::new(format!("d{s}"), T, format!("d̂{s} − d{s} [N m]"))
                .with(Series::new(
                    "super-twisting (proposed)",
                    t.clone(),
                    sta,
                    Style::Solid(0),
                ))
                .with(Series::new(
                    "Chen, Y = 5 I",
                    tc.clone(),
                    ch,
                    Style::Solid(1),
                )),
        );
        push(
            stem,
            fig,
            format!(
                "Estimation error for d_{i}: the proposed observer and Chen's (Y = c I, c = 5; the paper does not give c)."
            ),
        );
    }

    let mut ft = Figure::new("Table 1. The delays as applied");
    for k in 1..=4 {
        let run = r.run(&format!("delay{k}"))?;
        let tt = col(run, "t")?;
        let ms = |v: Vec<f64>| v.into_iter().map(|x| 1e3 * x).collect::<Vec<f64>>();
        ft = ft.with(
            Panel::new(format!("Delay {k}"), T, "delay [ms]")
                .with(Series::new(
                    "τs (state)",
                    tt.clone(),
                    ms(col(run, "tau_s")?),
                    Style::Solid(0),
                ))
                .with(Series::new(
                    "τu (input)",
                    tt.clone(),
                    ms(col(run, "tau_u")?),
                    Style::Solid(1),
                ))
                .with(Series::new(
                    "τ̄u (bound)",
                    vec![tt[0], *tt.last().unwrap_or(&0.0)],
                    vec![
                        1e3 * r
                            .config(&format!("delay{k}"))?
                            .scenario()
                            .delay
                            .input
                            .bound
                            .unwrap_or(0.0);
                        2
                    ],
                    Style::Bound,
                )),
        );
    }
    push(
        "table1-delays",
        ft,
        "tau_s(t) and tau_u(t) as applied in the runs of Delays 1-4, with the bound taubar_u."
            .into(),
    );

    let mut fs = Figure::new("Sampling period: how long each run stays inside the funnel");
    let mut p = Panel::new(
        "Controller behind a zero-order hold, λᵢ₁(∞) = 0.1",
        "controller period [ms]",
        "time inside the funnel [s]",
    );
    for (k, (id, label)) in [
        ("sampling", "default"),
        ("sampling_sampled_observer", "observer sampled too"),
        ("sampling_zoh_state", "ZOH reads of x and u"),
        ("sampling_g0", "no gravity"),
        ("sampling_no_integral", "no integral term"),
    ]
    .iter()
    .enumerate()
    {
        if let Ok(sw) = r.sweep(id) {
            let x: Vec<f64> = sw
                .points
                .iter()
                .map(|p| 1e3 * p.values[0].parse::<f64>().unwrap_or(f64::NAN))
                .collect();
            let y: Vec<f64> = sw.points.iter().map(|p| p.metrics.t_stop).collect();
            p = p.with(Series::new(
                *label,
                x,
                y,
                if k == 0 {
                    Style::Solid(0)
                } else {
                    Style::Dashed(k)
                },
            ));
        }
    }
    push("sampling-study", fs.clone().with(p), "Time each run lasted (t_end if it completed) against the controller period; the paper reports instability from 8 ms.".into());
    fs = Figure::new("Chen's observer: RMSE against its gain c (Delay 1)");
    if let Ok(sw) = r.sweep("chen_gain") {
        let c: Vec<f64> = sw
            .points
            .iter()
            .map(|p| p.values[0].parse::<f64>().unwrap_or(f64::NAN))
            .collect();
        for (i, paper) in [
            (0usize, crate::paper::TABLE2[3].2[0]),
            (1, crate::paper::TABLE2[3].2[1]),
        ] {
            let y: Vec<f64> = sw
                .points
                .iter()
                .map(|p| {
                    p.metrics
                        .joints
                        .get(i)
                        .and_then(|j| j.observer_rmse)
                        .unwrap_or(f64::NAN)
                })
                .collect();
            let s = sub(i + 1);
            fs = fs.with(
                Panel::new(format!("d{s}"), "c", "RMSE [N m]")
                    .with(Series::new(
                        format!("ours, d{s}"),
                        c.clone(),
                        y,
                        Style::Solid(i),
                    ))
                    .with(Series::new(
                        "paper (Table 2)",
                        vec![c[0], *c.last().unwrap_or(&1.0)],
                        vec![paper; 2],
                        Style::Bound,
                    )),
            );
        }
        push(
            "chen-gain",
            fs,
            "RMSE of Chen's observer against c (Y = c I) beside the paper's Table 2 values.".into(),
        );
    }
    Ok(out)
}
