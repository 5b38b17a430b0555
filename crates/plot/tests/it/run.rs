//! The standard run figures.

use crate::common;
use std::fs;

use ppc_plot::{PlotError, RUN_STEMS, render_run, run_figures};

#[test]
fn two_joint_run_gives_six_figures() {
    let table = common::run_table(500, 2, &[]);
    let figures = run_figures(&table, 2).unwrap();
    let stems: Vec<&str> = figures.iter().map(|(s, _)| s.as_str()).collect();
    assert_eq!(stems, RUN_STEMS);
    for (stem, fig) in &figures {
        let panels = if stem == "delays" { 1 } else { 2 };
        assert_eq!(fig.panels.len(), panels, "{stem}");
        for panel in &fig.panels {
            assert!(panel.x_label.contains("[s]"), "{stem}: {}", panel.x_label);
            assert!(
                panel.y_label.contains('['),
                "{stem}: no unit in {}",
                panel.y_label
            );
            assert!(panel.series.len() >= 2, "{stem}");
        }
    }
    let (_, pos) = &figures[1];
    assert!(pos.title.contains('λ'));
    // Funnel drawn on both sides.
    let bound = table.column("bound_2").unwrap();
    let lower = &pos.panels[1].series[2].y;
    assert_eq!(lower[7], -bound[7]);
    // Delays in milliseconds.
    let (_, delays) = &figures[5];
    assert_eq!(delays.panels[0].y_label, "delay [ms]");
    assert!((delays.panels[0].series[1].y[0] - 30.0).abs() < 1e-9);
}

#[test]
fn missing_column_is_named() {
    let table = common::run_table(50, 2, &["bound2_2"]);
    let err = run_figures(&table, 2).unwrap_err();
    assert!(
        matches!(&err, PlotError::MissingColumn { column, .. } if column == "bound2_2"),
        "{err:?}"
    );
    assert!(err.to_string().contains("bound2_2"), "{err}");

    let table = common::run_table(50, 2, &[]);
    let err = run_figures(&table, 3).unwrap_err();
    assert!(err.to_string().contains("q_3"), "{err}");
    assert!(run_figures(&table, 0).is_err());

    let table = common::run_table(50, 2, &["tau_u"]);
    assert!(
        run_figures(&table, 2)
            .unwrap_err()
            .to_string()
            .contains("tau_u")
    );
}

#[test]
fn disturbance_skipped_without_observer() {
    let table = common::run_table(50, 2, &["d_hat_1", "d_hat_2"]);
    let stems: Vec<String> = run_figures(&table, 2)
        .unwrap()
        .into_iter()
        .map(|(s, _)| s)
        .collect();
    assert_eq!(
        stems,
        [
            "tracking",
            "position_error",
            "velocity_error",
            "torque",
            "delays"
        ]
    );
    // With an observer but no true disturbance: an error, not a silent skip.
    let table = common::run_table(50, 2, &["d_1"]);
    assert!(
        run_figures(&table, 2)
            .unwrap_err()
            .to_string()
            .contains("d_1")
    );
}

#[test]
fn render_run_writes_all_files_from_a_csv() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("trajectory.csv");
    common::run_table(300, 2, &[]).write_csv(&csv).unwrap();
    let table = ppc_plot::Table::read_csv(&csv).unwrap();
    let out = dir.path().join("plots");
    fs::create_dir(&out).unwrap();
    let paths = render_run(&table, 2, &out).unwrap();
    assert_eq!(paths.len(), 12);
    for stem in RUN_STEMS {
        for ext in ["png", "svg"] {
            let p = out.join(format!("{stem}.{ext}"));
            assert!(paths.contains(&p), "{} not returned", p.display());
            assert!(fs::metadata(&p).unwrap().len() > 1000, "{}", p.display());
        }
    }
    assert_eq!(fs::read_dir(&out).unwrap().count(), 12, "stray files");
    // An absent output directory is an error naming it.
    let err = render_run(&table, 2, &dir.path().join("absent")).unwrap_err();
    assert!(err.to_string().contains("absent"), "{err}");
}
