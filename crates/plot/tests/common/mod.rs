//! A synthetic trajectory table shaped like a simulator run.

use ppc_plot::Table;

/// Column names of a run with `n` joints (all columns the run figures use,
/// plus some they ignore).
pub fn run_columns(n: usize) -> Vec<String> {
    let mut names = vec!["t".to_string(), "tau_s".into(), "tau_u".into()];
    for base in [
        "q", "qdot", "q_ref", "qdot_ref", "e", "bound", "ev", "bound2", "z", "sigma", "u", "f",
        "d", "d_hat",
    ] {
        for i in 1..=n {
            names.push(format!("{base}_{i}"));
        }
    }
    names
}

/// A plausible `rows`-row, `n`-joint run over 10 s; columns in `skip` are left out.
pub fn run_table(rows: usize, n: usize, skip: &[&str]) -> Table {
    let names = run_columns(n);
    let dt = 10.0 / rows.max(2) as f64;
    let mut cols = Vec::new();
    let mut kept = Vec::new();
    for name in &names {
        if skip.contains(&name.as_str()) {
            continue;
        }
        let (base, joint) = match name.rsplit_once('_') {
            Some((b, j)) if j.chars().all(|c| c.is_ascii_digit()) => (b, j.parse::<f64>().unwrap()),
            _ => (name.as_str(), 0.0),
        };
        let col: Vec<f64> = (0..rows)
            .map(|k| {
                let t = k as f64 * dt;
                let bound = (1.0 - 0.05) * (-1.5 * t).exp() + 0.05;
                let e = 0.6 * bound * (3.0 * t + joint).cos() * (-0.3 * t).exp();
                match base {
                    "t" => t,
                    "tau_s" => 0.020 + 0.005 * (0.5 * t).sin(),
                    "tau_u" => 0.030,
                    "q" => (0.8 * t + joint).sin() + e,
                    "q_ref" => (0.8 * t + joint).sin(),
                    "qdot" | "qdot_ref" => 0.8 * (0.8 * t + joint).cos(),
                    "e" => e,
                    "bound" => bound,
                    "ev" => 2.0 * e * (5.0 * t).sin(),
                    "bound2" => 4.0 * bound,
                    "z" => e / bound,
                    "sigma" => 0.5 * e / bound,
                    "u" => 10.0 * joint * (0.8 * t).sin() + (40.0 * t).sin(),
                    "f" => 10.0 * joint * (0.8 * (t - 0.03)).sin() + (40.0 * (t - 0.03)).sin(),
                    "d" => 2.0 * (1.3 * t).sin() + if t > 5.0 { 1.0 } else { 0.0 },
                    "d_hat" => 2.0 * (1.3 * t - 0.2).sin() + if t > 5.3 { 1.0 } else { 0.0 },
                    _ => 0.0,
                }
            })
            .collect();
        kept.push(name.clone());
        cols.push(col);
    }
    Table::from_columns(kept, cols).unwrap()
}
