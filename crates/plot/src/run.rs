//! The standard figures of one simulation run, built from its trajectory
//! table (see [`run_figures`] for the columns).

use std::path::{Path, PathBuf};

use crate::figure::{Figure, Panel, Series, Style, output_paths, render};
use crate::{PlotError, Table};

/// The file stems of [`run_figures`], in order (`disturbance` may be absent).
pub const RUN_STEMS: [&str; 6] = [
    "tracking",
    "position_error",
    "velocity_error",
    "torque",
    "disturbance",
    "delays",
];

const T_LABEL: &str = "t [s]";

/// Unicode subscript digits of `i` (e.g. `12` → `"₁₂"`).
fn sub(i: usize) -> String {
    i.to_string()
        .chars()
        .map(|c| char::from_u32(0x2080 + c.to_digit(10).unwrap_or(0)).unwrap_or(c))
        .collect()
}

/// The standard figures of a run, as `(file stem, figure)` pairs.
///
/// The table must have the columns below, joints numbered `i = 1..=n_joints`:
///
/// | column | meaning | unit |
/// |---|---|---|
/// | `t` | time | s |
/// | `tau_s`, `tau_u` | state-measurement and control-input delay | s |
/// | `q_i`, `q_ref_i` | joint angle and its reference | rad |
/// | `e_i`, `bound_i` | position error `q_i − q_ref_i` and funnel λ_i1 | rad |
/// | `ev_i`, `bound2_i` | velocity-stage error and funnel λ_i2 | rad/s |
/// | `u_i`, `f_i` | controller output and torque applied at the robot | N m |
/// | `d_i`, `d_hat_i` | true disturbance and observer estimate | N m |
///
/// Other columns (`qdot_i`, `qdot_ref_i`, `z_i`, `sigma_i`, ...) are
/// allowed and not used. The figures, one panel per joint unless noted:
///
/// * `tracking`: `q_i` and `q_ref_i` (dashed);
/// * `position_error`: `e_i` within `±bound_i`;
/// * `velocity_error`: `ev_i` within `±bound2_i`;
/// * `torque`: `u_i` and `f_i` (dashed);
/// * `disturbance`: `d_i` and `d_hat_i` (dashed) — **skipped** when the
///   table has no `d_hat_i` column at all (a run without an observer);
/// * `delays`: one panel with `tau_s` and `tau_u` (dashed) in milliseconds.
///
/// # Errors
/// [`PlotError::MissingColumn`] naming the first missing column,
/// [`PlotError::Invalid`] if `n_joints` is 0.
pub fn run_figures(table: &Table, n_joints: usize) -> Result<Vec<(String, Figure)>, PlotError> {
    if n_joints == 0 {
        return Err(PlotError::Invalid("n_joints must be at least 1".into()));
    }
    let t = table.require("t")?;
    let col = |name: &str, i: usize| table.require(&format!("{name}_{i}")).map(<[f64]>::to_vec);
    let joints = 1..=n_joints;
    let mut figures = Vec::with_capacity(6);

    // Joint tracking.
    let mut fig = Figure::new("Joint tracking");
    for i in joints.clone() {
        let s = sub(i);
        fig.panels.push(
            Panel::new(format!("Joint {i}"), T_LABEL, format!("q{s} [rad]"))
                .with(Series::new(
                    format!("q{s} actual"),
                    t.to_vec(),
                    col("q", i)?,
                    Style::Solid(0),
                ))
                .with(Series::new(
                    format!("q{s} reference"),
                    t.to_vec(),
                    col("q_ref", i)?,
                    Style::Dashed(1),
                )),
        );
    }
    figures.push(("tracking".to_string(), fig));

    // Funnels: the error within ±bound, per stage.
    struct Funnel {
        stem: &'static str,
        title: &'static str,
        error: &'static str,
        bound: &'static str,
        symbol: &'static str,
        unit: &'static str,
        stage: usize,
    }
    for f in [
        Funnel {
            stem: "position_error",
            title: "Position error and funnel ±λᵢ₁",
            error: "e",
            bound: "bound",
            symbol: "e",
            unit: "rad",
            stage: 1,
        },
        Funnel {
            stem: "velocity_error",
            title: "Velocity-stage error and funnel ±λᵢ₂",
            error: "ev",
            bound: "bound2",
            symbol: "eᵥ",
            unit: "rad/s",
            stage: 2,
        },
    ] {
        let mut fig = Figure::new(f.title);
        for i in joints.clone() {
            let s = sub(i);
            let upper = col(f.bound, i)?;
            let lower: Vec<f64> = upper.iter().map(|v| -v).collect();
            let error_legend = if f.stage == 1 {
                format!("e{s} = q{s} − q{s},ref")
            } else {
                format!("eᵥ{s} (as seen by the controller)")
            };
            fig.panels.push(
                Panel::new(
                    format!("Joint {i}"),
                    T_LABEL,
                    format!("{}{s} [{}]", f.symbol, f.unit),
                )
                .with(Series::new(
                    error_legend,
                    t.to_vec(),
                    col(f.error, i)?,
                    Style::Solid(0),
                ))
                .with(Series::new(
                    format!("±λ{s}{}", sub(f.stage)),
                    t.to_vec(),
                    upper,
                    Style::Bound,
                ))
                .with(Series::new("", t.to_vec(), lower, Style::Bound)),
            );
        }
        figures.push((f.stem.to_string(), fig));
    }

    // Torques.
    let mut fig = Figure::new("Controller output and applied torque");
    for i in joints.clone() {
        let s = sub(i);
        fig.panels.push(
            Panel::new(format!("Joint {i}"), T_LABEL, format!("τ{s} [N m]"))
                .with(Series::new(
                    format!("u{s} controller output"),
                    t.to_vec(),
                    col("u", i)?,
                    Style::Solid(0),
                ))
                .with(Series::new(
                    format!("f{s} applied at the robot"),
                    t.to_vec(),
                    col("f", i)?,
                    Style::Dashed(1),
                )),
        );
    }
    figures.push(("torque".to_string(), fig));

    // Disturbance (only with an observer).
    if joints
        .clone()
        .any(|i| table.column(&format!("d_hat_{i}")).is_some())
    {
        let mut fig = Figure::new("Disturbance and observer estimate");
        for i in joints.clone() {
            let s = sub(i);
            fig.panels.push(
                Panel::new(format!("Joint {i}"), T_LABEL, format!("d{s} [N m]"))
                    .with(Series::new(
                        format!("d{s} true"),
                        t.to_vec(),
                        col("d", i)?,
                        Style::Solid(0),
                    ))
                    .with(Series::new(
                        format!("d\u{302}{s} observer estimate"),
                        t.to_vec(),
                        col("d_hat", i)?,
                        Style::Dashed(1),
                    )),
            );
        }
        figures.push(("disturbance".to_string(), fig));
    }

    // Delays.
    let ms = |name: &str| -> Result<Vec<f64>, PlotError> {
        Ok(table.require(name)?.iter().map(|v| v * 1e3).collect())
    };
    let fig = Figure::new("Communication delays").with(
        Panel::new(
            "State-measurement delay τₛ and control-input delay τᵤ",
            T_LABEL,
            "delay [ms]",
        )
        .with(Series::new(
            "τₛ state measurement",
            t.to_vec(),
            ms("tau_s")?,
            Style::Solid(0),
        ))
        .with(Series::new(
            "τᵤ control input",
            t.to_vec(),
            ms("tau_u")?,
            Style::Dashed(1),
        )),
    );
    figures.push(("delays".to_string(), fig));
    Ok(figures)
}

/// Renders the figures of [`run_figures`] into the existing directory `dir`
/// as `<stem>.png` and `<stem>.svg`, and returns the paths written (PNG then
/// SVG for each figure, in figure order).
///
/// # Errors
/// Those of [`run_figures`] (before anything is written) and of [`render`]
/// (e.g. [`PlotError::Io`] when `dir` does not exist).
pub fn render_run(table: &Table, n_joints: usize, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let figures = run_figures(table, n_joints)?;
    let mut paths = Vec::with_capacity(2 * figures.len());
    for (stem, figure) in &figures {
        let stem = dir.join(stem);
        render(figure, &stem)?;
        let (png, svg) = output_paths(&stem);
        paths.push(png);
        paths.push(svg);
    }
    Ok(paths)
}
