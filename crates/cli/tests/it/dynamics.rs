//! `ppc dynamics` end to end: its JSON against the committed Pinocchio fixtures
//! (`crates/dynamics/tests/fixtures/*.json`, 1e-9 relative), the closed-form arm's hand values,
//! negative numbers in the lists, and every kind of bad input (exit code 2, a message naming
//! what is wrong, nothing on stdout).

use crate::common;
use common::repo;

use std::process::{Command, Output};

use serde_json::Value;

fn ppc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ppc"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("ppc runs")
}

/// Runs `ppc dynamics` and parses its JSON.
fn dynamics(args: &[&str]) -> Value {
    let mut all = vec!["dynamics"];
    all.extend_from_slice(args);
    let o = ppc(&all);
    assert!(
        o.status.success(),
        "ppc {all:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("stdout is JSON")
}

/// Runs `ppc dynamics` expecting bad input: exit code 2, no stdout; returns stderr.
fn bad(args: &[&str]) -> String {
    let mut all = vec!["dynamics"];
    all.extend_from_slice(args);
    let o = ppc(&all);
    assert_eq!(o.status.code(), Some(2), "ppc {all:?} must exit 2");
    assert!(o.stdout.is_empty(), "ppc {all:?} printed {:?}", o.stdout);
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn list(v: &Value) -> String {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| format!("{}", x.as_f64().unwrap()))
        .collect::<Vec<_>>()
        .join(",")
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not a list: {v}"))
        .iter()
        .flat_map(|x| match x {
            Value::Array(_) => floats(x),
            _ => vec![x.as_f64().unwrap()],
        })
        .collect()
}

/// `|a - b| <= tol max(|b|, 1)` elementwise, same length.
fn close(what: &str, got: &Value, want: &Value, tol: f64) {
    let (a, b) = (floats(got), floats(want));
    assert_eq!(a.len(), b.len(), "{what}: {got} vs {want}");
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        assert!(
            (x - y).abs() <= tol * y.abs().max(1.0),
            "{what}[{i}]: {x} vs {y}"
        );
    }
}

fn fixture(robot: &str) -> Value {
    let path = repo().join(format!("crates/dynamics/tests/fixtures/{robot}.json"));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn matches_the_pinocchio_fixtures() {
    for (robot, states) in [
        ("ur5", 0..3),
        ("panda", 0..3),
        ("planar3", 0..1),
        ("two_link_urdf", 0..1),
    ] {
        let fx = fixture(if robot == "two_link_urdf" {
            "two_link"
        } else {
            robot
        });
        let n = fx["joint_names"].as_array().unwrap().len();
        for k in states {
            let s = &fx["states"][k];
            let (q, qd, tau) = (list(&s["q"]), list(&s["qd"]), list(&s["tau_in"]));
            let out = dynamics(&[
                robot,
                &format!("--q={q}"),
                &format!("--qd={qd}"),
                &format!("--tau={tau}"),
            ]);
            assert_eq!(out["n"], n, "{robot}");
            assert_eq!(out["M"].as_array().unwrap().len(), n);
            let what = |key: &str| format!("{robot} state {k} {key}");
            close(&what("M"), &out["M"], &s["M"], 1e-9);
            close(&what("C"), &out["C"], &s["C"], 1e-9);
            close(&what("nle"), &out["nle"], &s["nle"], 1e-9);
            close(&what("g"), &out["g"], &s["g"], 1e-9);
            close(&what("qdd"), &out["qdd"], &s["qdd_aba"], 1e-9);
            assert_eq!(out["gravity"], serde_json::json!([0.0, 0.0, -9.81]));
        }
    }
}

#[test]
fn a_urdf_path_gives_the_same_model_as_its_built_in_name() {
    let q = "--q=0.1,-0.2,0.3,-1.5,0.5,1.2,0.7";
    let qd = "--qd=0.5,0.4,-0.3,0.2,-0.1,0.0,1.0";
    let by_name = dynamics(&["panda", q, qd]);
    let path = repo().join("robots/panda.urdf");
    let by_path = dynamics(&[path.to_str().unwrap(), q, qd]);
    assert_eq!(by_name, by_path);
    // Without --tau there is no forward dynamics.
    assert!(by_name.get("qdd").is_none() && by_name.get("tau").is_none());
    assert_eq!(by_name["robot"], "panda");
}

#[test]
fn the_closed_form_arm_at_rest_has_the_papers_values() {
    let out = dynamics(&[
        "two_link",
        "--q",
        "0,0",
        "--qd",
        "0,0",
        "--tau",
        "4.0221,0.4905",
    ]);
    assert_eq!(out["n"], 2);
    assert_eq!(out["robot"], "two_link");
    let m = serde_json::json!([[1.157, 0.425], [0.425, 0.405]]);
    close("M", &out["M"], &m, 1e-12);
    close("g", &out["g"], &serde_json::json!([4.0221, 0.4905]), 1e-12);
    close("nle", &out["nle"], &out["g"], 1e-15);
    close(
        "C",
        &out["C"],
        &serde_json::json!([[0.0, 0.0], [0.0, 0.0]]),
        1e-15,
    );
    close("qdd", &out["qdd"], &serde_json::json!([0.0, 0.0]), 1e-12);
    // --g 0 switches gravity off.
    let out = dynamics(&["two_link", "--q", "0.3,0.2", "--qd", "0,0", "--g", "0"]);
    close("g", &out["g"], &serde_json::json!([0.0, 0.0]), 0.0);
    // The URDF model of the same arm agrees.
    let urdf = dynamics(&["two_link_urdf", "--q", "0,0", "--qd", "0,0"]);
    close("M", &urdf["M"], &m, 1e-12);
    close("g", &urdf["g"], &serde_json::json!([4.0221, 0.4905]), 1e-12);
}

#[test]
fn negative_numbers_are_values_not_options() {
    let a = dynamics(&["ur5", "--q=-0.1,0.2,-0.3,0,0,0", "--qd=-1,0,0,0,0,0"]);
    let b = dynamics(&["ur5", "--q", "-0.1,0.2,-0.3,0,0,0", "--qd", "-1,0,0,0,0,0"]);
    assert_eq!(a, b);
    assert_eq!(a["q"], serde_json::json!([-0.1, 0.2, -0.3, 0.0, 0.0, 0.0]));
    let c = dynamics(&[
        "two_link", "--q", "-0.1,0.2", "--qd", "0,0", "--tau", "-1,-2", "--g", "-9.81",
    ]);
    assert_eq!(c["tau"], serde_json::json!([-1.0, -2.0]));
    assert_eq!(c["gravity"], serde_json::json!([0.0, 9.81, 0.0]));
}

#[test]
fn bad_input_exits_2_with_a_message() {
    // Wrong list lengths name the flag, the count and the robot's joints.
    let e = bad(&["panda", "--q", "0,0", "--qd", "0,0,0,0,0,0,0"]);
    assert!(
        e.contains("--q 0,0") && e.contains("2 values") && e.contains("7 joints"),
        "{e}"
    );
    let e = bad(&["two_link", "--q", "0,0", "--qd", "0,0", "--tau", "1,2,3"]);
    assert!(e.contains("--tau") && e.contains("3 values"), "{e}");
    // Entries that are not finite numbers.
    let e = bad(&["two_link", "--q", "0,x", "--qd", "0,0"]);
    assert!(e.contains("entry 2 `x` is not a number"), "{e}");
    let e = bad(&["two_link", "--q", "0,", "--qd", "0,0"]);
    assert!(e.contains("entry 2 `` is not a number"), "{e}");
    let e = bad(&["two_link", "--q", "0,0", "--qd", "nan,0"]);
    assert!(e.contains("must be finite"), "{e}");
    let e = bad(&["two_link", "--q", "0,0", "--qd", "0,0", "--g", "inf"]);
    assert!(e.contains("--g"), "{e}");
    // An unknown robot lists the built-in names.
    let e = bad(&["pnda", "--q", "0", "--qd", "0"]);
    for name in [
        "pnda",
        "two_link",
        "two_link_urdf",
        "planar3",
        "ur5",
        "panda",
    ] {
        assert!(e.contains(name), "{e}");
    }
    // A URDF that does not load names the file and the reason.
    let dir = std::env::temp_dir().join(format!("ppc-cli-dynamics-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("broken.urdf");
    std::fs::write(&file, "<robot name=\"x\"><link name=\"a\"/></robot>").unwrap();
    let e = bad(&[file.to_str().unwrap(), "--q", "0", "--qd", "0"]);
    assert!(
        e.contains("broken.urdf") && e.contains("no moving joint"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
    // Missing arguments: clap's usage error, also code 2.
    let e = bad(&["panda", "--q", "0,0,0,0,0,0,0"]);
    assert!(e.contains("--qd"), "{e}");
}

#[test]
fn the_output_is_a_contract() {
    let out = dynamics(&[
        "planar3",
        "--q",
        "0.1,0.2,0.3",
        "--qd",
        "0.3,-0.2,0.1",
        "--tau",
        "1,2,3",
    ]);
    let keys: Vec<&str> = out
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    for key in [
        "n", "M", "C", "nle", "g", "qdd", "q", "qd", "tau", "gravity", "robot",
    ] {
        assert!(keys.contains(&key), "{key} in {keys:?}");
    }
    // nle = C qd + G, from the printed matrices.
    let (c, qd, g, nle) = (
        &out["C"],
        floats(&out["qd"]),
        floats(&out["g"]),
        floats(&out["nle"]),
    );
    for i in 0..3 {
        let row = floats(&c[i]);
        let cqd: f64 = row.iter().zip(&qd).map(|(a, b)| a * b).sum();
        assert!((cqd + g[i] - nle[i]).abs() < 1e-12, "row {i}");
    }
}

/// `--tip` and `--lock` cut the real Franka file as the scenario keys do: the output equals
/// Pinocchio's reduced model (the fixture `panda_hand_open`: tip `panda_hand`, the fingers
/// locked 3 cm open), and bad values get the scenario's errors in the flags' words.
#[test]
fn tip_and_lock_load_the_real_franka_as_in_a_scenario() {
    let urdf = repo().join("crates/dynamics/tests/fixtures/real/panda.urdf");
    let urdf = urdf.to_str().unwrap();
    let path = repo().join("crates/dynamics/tests/fixtures/real/panda_hand_open.json");
    let fx: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    for k in 0..2 {
        let s = &fx["states"][k];
        let (q, qd, tau) = (list(&s["q"]), list(&s["qd"]), list(&s["tau_in"]));
        let out = dynamics(&[
            urdf,
            "--tip",
            "panda_hand",
            "--lock",
            "panda_finger_joint1=0.03",
            &format!("--q={q}"),
            &format!("--qd={qd}"),
            &format!("--tau={tau}"),
        ]);
        assert_eq!(out["n"], 7);
        assert_eq!(out["tip"], "panda_hand");
        close(&format!("state {k} M"), &out["M"], &s["M"], 1e-9);
        close(&format!("state {k} nle"), &out["nle"], &s["nle"], 1e-9);
        close(&format!("state {k} qdd"), &out["qdd"], &s["qdd_aba"], 1e-9);
    }
    // Without --tip the tree branches: the scenario's error, naming the flag and the tips.
    let zeros = "0,0,0,0,0,0,0";
    let e = bad(&[urdf, "--q", zeros, "--qd", zeros]);
    assert!(e.contains("--tip") && e.contains("panda_hand"), "{e}");
    let e = bad(&[urdf, "--tip", "panda_hnd", "--q", zeros, "--qd", zeros]);
    assert!(e.contains("--tip") && e.contains("panda_hnd"), "{e}");
    let e = bad(&[
        urdf,
        "--tip",
        "panda_hand",
        "--lock",
        "panda_finger_joint1=open",
        "--q",
        zeros,
        "--qd",
        zeros,
    ]);
    assert!(e.contains("--lock") && e.contains("number"), "{e}");
    let e = bad(&[
        urdf,
        "--tip",
        "panda_hand",
        "--lock",
        "panda_finger_joint1",
        "--q",
        zeros,
        "--qd",
        zeros,
    ]);
    assert!(e.contains("--lock") && e.contains("JOINT=VALUE"), "{e}");
    let e = bad(&[
        urdf,
        "--tip",
        "panda_hand",
        "--lock",
        "no_such_joint=0",
        "--q",
        zeros,
        "--qd",
        zeros,
    ]);
    assert!(e.contains("--lock") && e.contains("no_such_joint"), "{e}");
    // A value outside the joint's limits: the loader's rule.
    let e = bad(&[
        urdf,
        "--tip",
        "panda_hand",
        "--lock",
        "panda_finger_joint1=0.5",
        "--q",
        zeros,
        "--qd",
        zeros,
    ]);
    assert!(e.contains("--lock"), "{e}");
}
