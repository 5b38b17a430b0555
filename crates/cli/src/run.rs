//! `ppc run`, `ppc check` and `ppc plot`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use ppc_sim::{Config, RunResult, Source};

use crate::Failure;

pub(crate) fn source(path: Option<&Path>, set: &[String]) -> Result<Source, Failure> {
    let src = match path {
        Some(p) => Source::from_file(p)?,
        None => Source::builtin(),
    };
    Ok(src.with_overrides(set))
}

/// `runs/<name>` with the name made safe as a single path component.
pub(crate) fn default_out(name: &str) -> PathBuf {
    let safe: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    Path::new("runs").join(if safe.is_empty() {
        "scenario".into()
    } else {
        safe
    })
}

pub(crate) fn run(
    path: Option<&Path>,
    out: Option<PathBuf>,
    set: &[String],
    plots: bool,
) -> Result<(), Failure> {
    let src = source(path, set)?;
    let cfg = Config::load(&src)?;
    let out = out.unwrap_or_else(|| default_out(&cfg.scenario.name));
    if out.exists() && !out.is_dir() {
        return Err(Failure::input(format!(
            "--out {}: exists and is not a directory; choose another path",
            out.display()
        )));
    }
    let started = Instant::now();
    let run = ppc_sim::simulate(&cfg).map_err(Failure::internal)?;
    let sim_time = started.elapsed();
    let mut written = ppc_sim::write_run(&out, &cfg, &run)
        .map_err(|e| Failure::internal(format!("writing {}: {e}", out.display())))?;
    if plots {
        written.extend(render_plots(&run, cfg.dof(), &out)?);
    }
    print_summary(
        &src,
        &cfg,
        &run,
        sim_time,
        started.elapsed(),
        &out,
        written.len(),
    );
    Ok(())
}

pub(crate) fn render_plots(run: &RunResult, n: usize, out: &Path) -> Result<Vec<PathBuf>, Failure> {
    let rec = &run.recorder;
    let columns: Vec<Vec<f64>> = (0..rec.width())
        .map(|j| (0..rec.rows()).map(|r| rec.row(r)[j]).collect())
        .collect();
    let table = ppc_plot::Table::from_columns(rec.columns(), columns).map_err(Failure::internal)?;
    ppc_plot::render_run(&table, n, out).map_err(Failure::internal)
}

fn print_summary(
    src: &Source,
    cfg: &Config,
    run: &RunResult,
    sim: std::time::Duration,
    total: std::time::Duration,
    out: &Path,
    files: usize,
) {
    let m = &run.metrics;
    println!("scenario {} ({})", cfg.scenario.name, src.name);
    let ended = match &m.violation {
        Some(v) if m.clamped => format!(
            "{}: funnel reached at t = {} s (joint {}, {} stage, value {:.6}); continued with clamped errors",
            m.status, v.t, v.joint, v.stage, v.value
        ),
        Some(v) => format!(
            "{}: the controller's normalised error reached +-1 at t = {} s (joint {}, {} stage, value {:.6}); run stopped there",
            m.status, v.t, v.joint, v.stage, v.value
        ),
        None => m.status.to_string(),
    };
    println!("status  {ended}");
    if let Some(msg) = &m.message {
        println!("        {msg}");
    }
    println!(
        "time    t = {} of {} s, {} steps of {} s; simulated in {:.3} s, {:.3} s with outputs",
        m.t_stop,
        m.t_end,
        m.steps,
        cfg.dt,
        sim.as_secs_f64(),
        total.as_secs_f64()
    );
    println!("joint   rmse [rad]   max|e| [rad]  max|e|/lambda  observer rmse [N m]  max|F| [N m]");
    for (i, j) in m.joints.iter().enumerate() {
        let obs = j
            .observer_rmse
            .map(|x| format!("{x:.6}"))
            .unwrap_or_else(|| "-".into());
        let mark = if j.bound_exceeded_at.is_some() {
            " (true error left the funnel)"
        } else {
            ""
        };
        println!(
            "{:<7} {:<12.6} {:<13.6} {:<14.4} {:<20} {:.4}{mark}",
            i + 1,
            j.rmse,
            j.max_abs_error,
            j.max_error_over_bound,
            obs,
            j.max_abs_torque
        );
    }
    println!("wrote   {files} files to {}", out.display());
}

pub(crate) fn check(path: &Path, set: &[String]) -> Result<(), Failure> {
    let src = source(Some(path), set)?;
    let cfg = Config::load(&src)?;
    let text = toml::to_string(&cfg.scenario).map_err(Failure::internal)?;
    println!("# {}: valid. Resolved scenario:", src.name);
    print!("{text}");
    println!(
        "# {} joints, {} steps of {} s (t_end = {} s), controller every {} step(s); histories: {} state, {} command samples",
        cfg.dof(),
        cfg.steps,
        cfg.dt,
        cfg.t_end(),
        cfg.control_every,
        cfg.state_history,
        cfg.command_history
    );
    Ok(())
}

pub(crate) fn plot(dir: &Path) -> Result<(), Failure> {
    let csv = dir.join("trajectory.csv");
    if !csv.is_file() {
        return Err(Failure::input(format!(
            "{}: no trajectory.csv here; give a directory written by `ppc run`",
            dir.display()
        )));
    }
    let table = ppc_plot::Table::read_csv(&csv).map_err(Failure::input)?;
    let n = (1..)
        .take_while(|i| table.column(&format!("q_{i}")).is_some())
        .count();
    if n == 0 {
        return Err(Failure::input(format!(
            "{}: no q_1 column; not a ppc trajectory",
            csv.display()
        )));
    }
    if table.n_rows() == 0 {
        return Err(Failure::input(format!(
            "{}: has a header but no rows; nothing to plot (rerun the scenario with `ppc run`)",
            csv.display()
        )));
    }
    let written = ppc_plot::render_run(&table, n, dir).map_err(|e| match e {
        ppc_plot::PlotError::MissingColumn { .. }
        | ppc_plot::PlotError::Invalid(_)
        | ppc_plot::PlotError::Csv { .. }
        | ppc_plot::PlotError::NotNumeric { .. } => Failure::input(format!(
            "{e}; `ppc plot` needs a trajectory.csv written by `ppc run` (columns: {})",
            ppc_sim::column_names(n).join(", ")
        )),
        other => Failure::internal(other),
    })?;
    println!("redrew {} plot files in {}", written.len(), dir.display());
    Ok(())
}
