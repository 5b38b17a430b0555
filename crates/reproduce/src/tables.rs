//! Tables 1-3 and the sampling study, ours beside the paper's.

use ppc_sim::{RunMetrics, RunResult};

use crate::ReproduceError;
use crate::paper;
use crate::runner::{Point, Results};

/// A table of text cells: written as CSV and shown in the report.
#[derive(Debug, Clone, PartialEq)]
pub struct TextTable {
    /// Column names.
    pub header: Vec<String>,
    /// Rows of cells.
    pub rows: Vec<Vec<String>>,
}

impl TextTable {
    fn new(header: &[&str]) -> TextTable {
        TextTable {
            header: header.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// CSV text (RFC 4180 quoting where needed).
    pub fn to_csv(&self) -> String {
        let mut w = csv::WriterBuilder::new().from_writer(Vec::new());
        let _ = w.write_record(&self.header);
        for r in &self.rows {
            let _ = w.write_record(r);
        }
        String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
    }
}

/// A number with 6 significant digits (tables for people; the CSVs of runs keep full precision).
pub fn num(x: f64) -> String {
    if !x.is_finite() {
        return "".into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let digits = (6 - 1 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}

/// Whether a run completed with the funnel held (the one place that reads a status).
pub fn completed(m: &RunMetrics) -> bool {
    m.status == ppc_sim::RunStatus::Completed
}

/// "completed", or "funnel_violated at t = 4.42 s (joint 2, velocity stage)", or "diverged ...".
pub fn status(m: &RunMetrics) -> String {
    match (&m.violation, m.status) {
        (Some(v), s) => format!(
            "{s} at t = {} s (joint {}, {} stage)",
            v.t, v.joint, v.stage
        ),
        (None, ppc_sim::RunStatus::Diverged) => format!("diverged at t = {} s", m.t_stop),
        (None, s) => s.to_string(),
    }
}

/// Table 1: each delay case, its formula, the applied range of tau_s and tau_u, and the bound.
pub fn table1(r: &Results) -> Result<TextTable, ReproduceError> {
    let mut t = TextTable::new(&[
        "delay",
        "tau_s [s]",
        "tau_u [s]",
        "taubar_u [s]",
        "tau_s applied min..max [s]",
        "tau_u applied min..max [s]",
        "max(tau_s + taubar_u) [s]",
    ]);
    let formulas = [
        ("Delay 1", "0.008", "0.008"),
        (
            "Delay 2",
            "0.004 (1 + sin(0.5 pi t))",
            "0.006 (1 + sin(0.5 pi t))",
        ),
        ("Delay 3", "0.004 (1 + sin(pi t))", "0.006 (1 + sin(pi t))"),
        (
            "Delay 4",
            "0.004 (1 + sin(2 pi t))",
            "0.006 (1 + sin(2 pi t))",
        ),
    ];
    for (k, (name, fs, fu)) in formulas.iter().enumerate() {
        let id = format!("delay{}", k + 1);
        let run = r.run(&id)?;
        let bound = r.config(&id)?.scenario().delay.input.bound.unwrap_or(0.0);
        let ts = run.recorder.column("tau_s").unwrap_or_default();
        let tu = run.recorder.column("tau_u").unwrap_or_default();
        let range = |v: &[f64]| {
            format!(
                "{}..{}",
                num(v.iter().copied().fold(f64::INFINITY, f64::min)),
                num(v.iter().copied().fold(f64::NEG_INFINITY, f64::max))
            )
        };
        let max_s = ts.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        t.rows.push(vec![
            name.to_string(),
            fs.to_string(),
            fu.to_string(),
            num(bound),
            range(&ts),
            range(&tu),
            num(max_s + bound),
        ]);
    }
    Ok(t)
}

/// Table 2: RMSE of the controllers (joint tracking) and the observers (estimation).
pub fn table2(r: &Results) -> Result<TextTable, ReproduceError> {
    let mut t = TextTable::new(&[
        "method", "paper_1", "paper_2", "ours_1", "ours_2", "ratio_1", "ratio_2", "status",
    ]);
    for (row, _, paper) in paper::TABLE2 {
        let (run, observer) = match row {
            "proposed_ppc" => (r.run("delay1")?, false),
            "bechlioulis_ppc" => (r.run("bechlioulis_delay1")?, false),
            "proposed_dob" => (r.run("delay1")?, true),
            _ => (r.run("chen_delay1")?, true),
        };
        let ours = rmse(run, observer);
        let mut st = status(&run.metrics);
        if run.metrics.violation.is_some() {
            st.push_str(&format!(
                "; RMSE over [0, {}] s, up to the violation",
                run.metrics.t_stop
            ));
        }
        t.rows.push(vec![
            row.to_string(),
            num(paper[0]),
            num(paper[1]),
            num(ours[0]),
            num(ours[1]),
            num(ours[0] / paper[0]),
            num(ours[1] / paper[1]),
            st,
        ]);
    }
    Ok(t)
}

/// Joint-tracking RMSE (or observer RMSE) of joints 1 and 2.
pub fn rmse(run: &RunResult, observer: bool) -> [f64; 2] {
    let g = |i: usize| {
        run.metrics
            .joints
            .get(i)
            .map(|j| {
                if observer {
                    j.observer_rmse.unwrap_or(f64::NAN)
                } else {
                    j.rmse
                }
            })
            .unwrap_or(f64::NAN)
    };
    [g(0), g(1)]
}

/// Mean and sample standard deviation of the joint-1 RMSE over the seeds of one point, and
/// how many of them completed.
pub fn seed_stats(points: &[&Point]) -> (f64, f64, usize) {
    let v: Vec<f64> = points.iter().map(|p| p.metrics.joints[0].rmse).collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let sd = if v.len() > 1 {
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    let ok = points.iter().filter(|p| completed(&p.metrics)).count();
    (mean, sd, ok)
}

/// Table 3: the joint-1 RMSE under noise variance 1e-6, one gain changed at a time.
pub fn table3(r: &Results, sweep_suffix: &str) -> Result<TextTable, ReproduceError> {
    let mut t = TextTable::new(&[
        "gain",
        "factor",
        "paper",
        "ours",
        "ours_std",
        "seeds_completed",
        "status",
    ]);
    for (gain, id, paper_row) in paper::TABLE3 {
        let sw = r.sweep(&format!("{id}{sweep_suffix}"))?;
        for ((k, (_, pts)), paper) in sw.groups().into_iter().enumerate().zip(paper_row) {
            let (mean, sd, ok) = seed_stats(&pts);
            let st = if ok == pts.len() {
                "completed".to_string()
            } else {
                let first = pts
                    .iter()
                    .filter_map(|p| p.metrics.violation.as_ref().map(|v| v.t))
                    .fold(f64::INFINITY, f64::min);
                format!(
                    "funnel_violated in {}/{} seeds, first at t = {} s",
                    pts.len() - ok,
                    pts.len(),
                    first
                )
            };
            t.rows.push(vec![
                gain.to_string(),
                format!("{}", paper::TABLE3_FACTORS[k]),
                paper.map(num).unwrap_or_else(|| "unstable".into()),
                num(mean),
                num(sd),
                format!("{ok}/{}", pts.len()),
                st,
            ]);
        }
    }
    Ok(t)
}

/// The sampling study: one row per controller period; and the largest period up to which
/// every run completed.
pub fn sampling(r: &Results, id: &str) -> Result<(TextTable, Option<f64>), ReproduceError> {
    let sw = r.sweep(id)?;
    let mut t = TextTable::new(&[
        "control_period [s]",
        "status",
        "t_stop [s]",
        "rmse_1",
        "rmse_2",
        "max_error_over_bound_1",
        "max_error_over_bound_2",
    ]);
    let mut largest = None;
    let mut all_ok = true;
    for p in &sw.points {
        let period: f64 = p.values[0].parse().unwrap_or(f64::NAN);
        let m = &p.metrics;
        all_ok &= completed(m);
        if all_ok {
            largest = Some(period);
        }
        t.rows.push(vec![
            p.values[0].clone(),
            status(m),
            num(m.t_stop),
            num(m.joints[0].rmse),
            num(m.joints.get(1).map(|j| j.rmse).unwrap_or(f64::NAN)),
            num(m.joints[0].max_error_over_bound),
            num(m
                .joints
                .get(1)
                .map(|j| j.max_error_over_bound)
                .unwrap_or(f64::NAN)),
        ]);
    }
    Ok((t, largest))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn six_significant_digits() {
        assert_eq!(num(0.0089921234), "0.00899212");
        assert_eq!(num(3.03), "3.03000");
        assert_eq!(num(123456.7), "123457");
        assert_eq!(num(f64::NAN), "");
    }

    #[test]
    fn csv_quotes_cells_with_commas() {
        let mut t = TextTable::new(&["a", "b"]);
        t.rows.push(vec!["x, y".into(), "1".into()]);
        assert_eq!(t.to_csv(), "a,b\n\"x, y\",1\n");
    }
}
