//! `ppc reproduce --quick` end to end: every file listed in the issue is written, the tables
//! have their documented rows and columns, and the report opens in a real browser (headless
//! Chromium) with every figure rendered and no errors.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The shared quick reproduction written once, for the tests of this file.
fn quick() -> &'static (tempfile::TempDir, ppc_reproduce::Summary) {
    static RUN: OnceLock<(tempfile::TempDir, ppc_reproduce::Summary)> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let opts = crate::shared::options(dir.path().join("out"));
        let summary =
            ppc_reproduce::write(&opts, crate::shared::quick()).unwrap_or_else(|e| panic!("{e}"));
        (dir, summary)
    })
}

fn out() -> PathBuf {
    quick().0.path().join("out")
}

const FIGURES: [&str; 11] = [
    "fig02-joint-angles",
    "fig03-joint-velocities",
    "fig04-position-errors",
    "fig05-velocity-errors",
    "fig06-funnel-cases",
    "fig07-torque-differences",
    "fig08-noise-levels",
    "fig09-controller-comparison",
    "fig10-observer-error",
    "fig11-observer-d1",
    "fig12-observer-d2",
];

#[test]
fn writes_every_figure_table_and_report() {
    let o = out();
    for f in FIGURES.iter().chain(&[
        "table1-delays",
        "sampling-study",
        "chen-gain",
        "robustness-funnel",
        "robustness-rmse",
    ]) {
        for ext in ["png", "svg"] {
            let p = o.join("figures").join(format!("{f}.{ext}"));
            assert!(
                p.metadata().map(|m| m.len() > 1000).unwrap_or(false),
                "{}",
                p.display()
            );
        }
    }
    for f in [
        "table1.csv",
        "table2.csv",
        "table3.csv",
        "sampling.csv",
        "robustness.csv",
        "robustness-limits.csv",
        "runs.csv",
        "report.md",
        "report.html",
    ] {
        assert!(o.join(f).is_file(), "{f}");
    }
    let md = std::fs::read_to_string(o.join("report.md")).unwrap();
    for needle in [
        "Differences from the paper",
        "Robustness to the link",
        "largest loss rate at every jitter",
        "What was run",
        "SPEC section 8 switches",
        "--quick",
        "delay1.toml",
    ] {
        assert!(md.contains(needle), "report.md lacks {needle:?}");
    }
}

#[test]
fn table2_has_the_documented_rows_and_columns() {
    let text = std::fs::read_to_string(out().join("table2.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("method,paper_1,paper_2,ours_1,ours_2,ratio_1,ratio_2,status")
    );
    let rows: Vec<&str> = lines.map(|l| l.split(',').next().unwrap()).collect();
    assert_eq!(
        rows,
        [
            "proposed_ppc",
            "bechlioulis_ppc",
            "proposed_dob",
            "chen_dob"
        ]
    );
    let t3 = std::fs::read_to_string(out().join("table3.csv")).unwrap();
    assert!(t3.starts_with("gain,factor,paper,ours,"));
    assert_eq!(t3.lines().count(), 1 + 20, "4 gains x 5 factors");
    assert!(t3.contains("k11,1.5,unstable"));
}

#[test]
fn the_summary_matches_the_files() {
    let (_, s) = quick();
    assert_eq!(s.table2.rows.len(), 4);
    // The robustness table: 3 controllers x 3 burstiness levels, as written.
    assert_eq!(s.robustness.rows.len(), 9);
    let csv = std::fs::read_to_string(out().join("robustness-limits.csv")).unwrap();
    assert_eq!(csv, s.robustness.to_csv());
    let cells = std::fs::read_to_string(out().join("robustness.csv")).unwrap();
    assert_eq!(
        cells.lines().count(),
        1 + 3 * 60,
        "3 controllers x 60 cells"
    );
    assert!(s.runs > 100);
    assert!(s.files.iter().all(|f| f.exists()));
}

#[test]
fn refuses_a_foreign_output_directory() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("notes.txt"), "mine").unwrap();
    let e = ppc_reproduce::check_out_dir(dir.path(), false).unwrap_err();
    assert!(e.to_string().contains("--force"), "{e}");
    assert!(ppc_reproduce::check_out_dir(dir.path(), true).is_ok());
}

/// Chromium for the browser test: `$PPC_CHROMIUM`, or Debian's `chromium`.
fn chromium() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("PPC_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    [
        "/usr/bin/chromium",
        "/usr/bin/chromium-browser",
        "/usr/bin/google-chrome",
    ]
    .iter()
    .map(PathBuf::from)
    .find(|p| p.exists())
}

fn dump_dom(chrome: &Path, page: &Path) -> (String, String) {
    let profile = tempfile::tempdir().unwrap();
    let o = Command::new(chrome)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--enable-logging=stderr",
            "--v=0",
            "--virtual-time-budget=20000",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg("--dump-dom")
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("chromium starts");
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn report_html_opens_in_headless_chromium_with_every_figure_rendered() {
    let Some(chrome) = chromium() else {
        if std::env::var("PPC_REQUIRE_BROWSER").is_ok_and(|v| v == "1") {
            panic!(
                "PPC_REQUIRE_BROWSER=1 but no Chromium found (install Debian's `chromium` or set PPC_CHROMIUM)"
            );
        }
        // Straight to the process's stderr: the test harness does not capture it, so the
        // line shows in CI's log.
        use std::io::Write as _;
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED report_html_opens_in_headless_chromium: no Chromium (install Debian's `chromium`, or set PPC_CHROMIUM); .ci/run installs it"
        );
        return;
    };
    let page = out().join("report.html");
    let (dom, log) = dump_dom(&chrome, &page);
    let check = dom
        .split("id=\"render-check\"")
        .nth(1)
        .and_then(|s| s.split('>').nth(1))
        .and_then(|s| s.split('<').next())
        .unwrap_or_else(|| panic!("no render check in the DOM; chromium said:\n{log}"));
    let html = std::fs::read_to_string(&page).unwrap();
    let n = html.matches("<img class=\"figure\"").count();
    assert!(n >= FIGURES.len(), "only {n} figures embedded");
    assert_eq!(
        check.trim(),
        format!("figures={n} rendered={n} errors=0"),
        "render check; chromium log:\n{log}"
    );
    let console_errors: Vec<&str> = log
        .lines()
        .filter(|l| l.contains("CONSOLE") && l.contains("ERROR"))
        .collect();
    assert!(
        console_errors.is_empty(),
        "console errors: {console_errors:?}"
    );
    // A broken page must fail the same check (the test can fail).
    let broken = quick().0.path().join("broken.html");
    std::fs::write(
        &broken,
        html.replacen("data:image/png;base64,", "data:image/png;base64,AAAA", 1),
    )
    .unwrap();
    let (dom, _) = dump_dom(&chrome, &broken);
    assert!(
        !dom.contains(&format!("rendered={n} errors=0")),
        "a corrupted figure must be detected"
    );
}
