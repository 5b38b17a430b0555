//! `ppc init` end to end: it writes a scenario that `ppc run` runs, under the file analogue of
//! the output policy (a user's file is never overwritten without --force, and then moved
//! aside; an unedited output of ppc init is replaced; nothing is created around the file),
//! and it refuses, with the reason and exit code 2, a robot no safe scenario can be made for.

use crate::common;

use common::{ppc, text};

#[test]
fn init_writes_a_scenario_that_runs_and_never_overwrites_a_users_file() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("p3.toml");
    let f = file.to_str().unwrap();
    let o = ppc(&["init", "planar3", "--out", f], tmp.path());
    assert!(o.status.success(), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    assert!(
        out.contains("inside its funnel") && out.contains("RMSE") && out.contains("max |e|/lambda"),
        "{out}"
    );
    let written = std::fs::read_to_string(&file).unwrap();
    assert!(written.starts_with("# Written by `ppc init`") && written.contains("k_velocity = ["));
    // It runs as written.
    let run = tmp.path().join("run");
    let o = ppc(
        &[
            "run",
            f,
            "--no-plots",
            "--set",
            "sim.t_end=1",
            "--out",
            run.to_str().unwrap(),
        ],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    // Again: its own unedited output is replaced without --force.
    let o = ppc(&["init", "planar3", "--out", f], tmp.path());
    assert!(o.status.success(), "{}", text(&o.stderr));
    // Edited, the file is the user's: refused without --force, nothing changed.
    std::fs::write(&file, format!("{written}# my note\n")).unwrap();
    let o = ppc(&["init", "planar3", "--out", f], tmp.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("--force"), "{}", text(&o.stderr));
    assert!(
        std::fs::read_to_string(&file)
            .unwrap()
            .ends_with("# my note\n")
    );
    // With --force it is moved aside, never deleted.
    let o = ppc(&["init", "planar3", "--out", f, "--force"], tmp.path());
    assert!(o.status.success(), "{}", text(&o.stderr));
    let aside = tmp.path().join("p3.toml.replaced-1");
    assert!(
        std::fs::read_to_string(aside)
            .unwrap()
            .ends_with("# my note\n")
    );
    assert!(ppc_init::text::is_unedited(&std::fs::read(&file).unwrap()));
    // A directory that does not exist is not created; a directory is not a file.
    let o = ppc(
        &[
            "init",
            "planar3",
            "--out",
            tmp.path().join("no/such/x.toml").to_str().unwrap(),
        ],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("does not exist"),
        "{}",
        text(&o.stderr)
    );
    assert!(!tmp.path().join("no").exists());
    let o = ppc(
        &["init", "planar3", "--out", tmp.path().to_str().unwrap()],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    // Nothing but the files named was left in the directory (no temporary file).
    let mut names: Vec<String> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["p3.toml", "p3.toml.replaced-1", "run"]);
}

#[test]
fn init_refuses_a_robot_without_limits_with_the_reason() {
    let tmp = tempfile::tempdir().unwrap();
    let urdf = tmp.path().join("free.urdf");
    std::fs::write(
        &urdf,
        r#"<robot name="free"><link name="base"/>
<link name="arm"><inertial><origin xyz="0.3 0 0"/><mass value="1.0"/>
<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
<joint name="j1" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/></joint>
</robot>"#,
    )
    .unwrap();
    let out = tmp.path().join("free.toml");
    let o = ppc(
        &[
            "init",
            urdf.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    let e = text(&o.stderr);
    assert!(
        e.contains("cannot write a safe scenario") && e.contains("no position limits"),
        "{e}"
    );
    assert!(!out.exists());
    // --budget without --tune is refused.
    let o = ppc(&["init", "planar3", "--budget", "10"], tmp.path());
    assert_eq!(o.status.code(), Some(2));
}
