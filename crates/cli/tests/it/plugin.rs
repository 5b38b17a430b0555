//! `controller.kind = "plugin"` end to end through `ppc`: a C law compiled by the test
//! (`examples/plugin-law-c/pd_gravity.c`) gives the built-in `pd_gravity` run's
//! `trajectory.csv` bit for bit; a sweep and a margin search take it like any law; a missing
//! library, a library without the entry point, a wrong ABI version and a refused parameter
//! exit 2 naming the library and writing nothing; a law that fails mid-run is a run status
//! (`controller_failed`, exit 0) with the law's message.
//!
//! Without a C compiler the tests print SKIPPED (`PPC_REQUIRE_CC=1` makes that a failure).

use crate::common;

use std::path::{Path, PathBuf};

use common::{ppc, repo, text};
use ppc_testkit::cc;

/// Compiles `source` (relative to the repository) with `flags` into `dir/lib<name>.so`.
fn law(dir: &Path, name: &str, source: &str, flags: &[&str]) -> Option<PathBuf> {
    let cc = cc::compiler()?;
    let out = dir.join(format!("lib{name}.so"));
    cc::shared_library(
        &cc,
        &[&repo().join(source)],
        &[Path::new(ppc_plugin::INCLUDE_DIR)],
        flags,
        &out,
    );
    Some(out)
}

const PD: &str = "examples/plugin-law-c/pd_gravity.c";
const FAULTY: &str = "crates/plugin/tests/c/faulty.c";

/// A plugin scenario (Delay 1, 1 s) in `dir` for the library at `lib` with `params`.
fn scenario(dir: &Path, lib: &Path, params: &str) -> PathBuf {
    let path = dir.join("plugin.toml");
    std::fs::write(
        &path,
        format!(
            r#"name = "plugin-run"
[controller]
kind = "plugin"
library = "{}"
params = {{ {params} }}
[delay.state]
kind = "constant"
offset = 0.008
[delay.input]
kind = "constant"
offset = 0.008
bound = 0.015
[sim]
t_end = 1.0
"#,
            lib.file_name().unwrap().to_string_lossy()
        ),
    )
    .unwrap();
    path
}

#[test]
fn a_c_pd_gravity_plugin_gives_the_built_in_trajectory_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let Some(lib) = law(dir.path(), "pd", PD, &[]) else {
        return;
    };
    let file = scenario(dir.path(), &lib, "kp = 100.0, kd = 20.0");
    let s = file.display().to_string();
    let o = ppc(&["run", &s, "--out", "plugin", "--no-plots"], dir.path());
    assert!(o.status.success(), "{}", text(&o.stderr));
    let o = ppc(
        &[
            "run",
            &s,
            "--out",
            "builtin",
            "--no-plots",
            "--set",
            "controller.kind=pd_gravity",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let a = std::fs::read(dir.path().join("plugin/trajectory.csv")).unwrap();
    let b = std::fs::read(dir.path().join("builtin/trajectory.csv")).unwrap();
    assert!(a.len() > 1000);
    assert!(
        a == b,
        "the plugin's trajectory differs from the built-in law's"
    );
    // The resolved scenario names the library by its absolute path: it reruns from anywhere.
    let resolved = std::fs::read_to_string(dir.path().join("plugin/scenario.toml")).unwrap();
    assert!(
        resolved.contains(&format!("library = \"{}\"", lib.display())),
        "{resolved}"
    );
    let elsewhere = tempfile::tempdir().unwrap();
    let again = dir
        .path()
        .join("plugin/scenario.toml")
        .display()
        .to_string();
    let o = ppc(
        &["run", &again, "--out", "again", "--no-plots"],
        elsewhere.path(),
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let c = std::fs::read(elsewhere.path().join("again/trajectory.csv")).unwrap();
    assert!(a == c, "the rerun of the resolved scenario differs");
}

#[test]
fn a_sweep_and_a_margin_search_take_a_plugin_law() {
    let dir = tempfile::tempdir().unwrap();
    let Some(lib) = law(dir.path(), "pd", PD, &[]) else {
        return;
    };
    let file = scenario(dir.path(), &lib, "");
    std::fs::write(
        dir.path().join("sweep.toml"),
        format!(
            "base = \"{}\"\n[[axis]]\nkey = \"controller.params.kp\"\nvalues = [50.0, 100.0]\n",
            file.display()
        ),
    )
    .unwrap();
    let o = ppc(
        &["sweep", "sweep.toml", "--out", "sw", "--jobs", "2"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let results = std::fs::read_to_string(dir.path().join("sw/results.csv")).unwrap();
    assert_eq!(results.lines().count(), 3, "{results}");
    assert!(
        results.lines().skip(1).all(|l| l.contains("completed")),
        "{results}"
    );
    let s = file.display().to_string();
    let o = ppc(
        &[
            "margin",
            &s,
            "--over",
            "delay.input.offset",
            "--lo",
            "0",
            "--hi",
            "0.2",
            "--tol",
            "0.01",
            "--out",
            "mg",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}{}", text(&o.stdout), text(&o.stderr));
}

#[test]
fn bad_libraries_exit_2_naming_the_library_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let Some(wrong) = law(dir.path(), "wrong", FAULTY, &["-DABI=99"]) else {
        return;
    };
    let no_entry = law(dir.path(), "noentry", FAULTY, &["-DNO_ENTRY=1"]).unwrap();
    let faulty = law(dir.path(), "faulty", FAULTY, &[]).unwrap();
    let missing = dir.path().join("libmissing.so");
    let cases: [(&Path, &str, &str); 4] = [
        (&missing, "", "libmissing.so"),
        (&no_entry, "", "does not export `ppc_law_v1`"),
        (&wrong, "", "law ABI version 99"),
        (
            &faulty,
            "mode = \"refuse\"",
            "this law refuses its parameters",
        ),
    ];
    for (lib, params, want) in cases {
        let file = scenario(dir.path(), lib, params);
        let o = ppc(
            &["run", &file.display().to_string(), "--out", "never"],
            dir.path(),
        );
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(want), "{want}: {err}");
        assert!(err.contains("controller."), "names the key: {err}");
        assert!(!dir.path().join("never").exists());
    }
}

#[test]
fn a_law_that_fails_mid_run_is_a_status_with_its_message() {
    let dir = tempfile::tempdir().unwrap();
    let Some(lib) = law(dir.path(), "faulty", FAULTY, &[]) else {
        return;
    };
    for (params, want) in [
        (
            "mode = \"error\", at = 0.5",
            "gain schedule exhausted at t = 0.5",
        ),
        ("mode = \"nan\", at = 0.5", "joint 2 is NaN"),
    ] {
        let file = scenario(dir.path(), &lib, params);
        let o = ppc(
            &[
                "run",
                &file.display().to_string(),
                "--out",
                "r",
                "--no-plots",
                "--force",
            ],
            dir.path(),
        );
        assert!(o.status.success(), "{}", text(&o.stderr));
        let m: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join("r/metrics.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(m["status"], "controller_failed");
        assert!(m["message"].as_str().unwrap().contains(want), "{m}");
        assert!(
            text(&o.stdout).contains("controller_failed"),
            "{}",
            text(&o.stdout)
        );
    }
}
