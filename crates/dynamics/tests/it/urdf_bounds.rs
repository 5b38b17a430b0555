//! Hostile input: non-finite and malformed numbers in every element the loader reads, files
//! that are too large or not regular files, too many links, joints or degrees of freedom,
//! semi-definite inertias and mass matrices that are not positive definite.

use ppc_dynamics::{
    MAX_DOF, MAX_URDF_BYTES, MAX_URDF_JOINTS, MAX_URDF_LINKS, Model, ModelError, UrdfOptions,
};

fn err(text: &str) -> ModelError {
    Model::from_urdf_str(text, "test.urdf").unwrap_err()
}

fn assert_mentions(e: &ModelError, words: &[&str]) {
    let msg = e.to_string();
    for w in words {
        assert!(msg.contains(w), "`{msg}` should mention `{w}`");
    }
}

/// Every number the loader reads, each as a placeholder `@k@`, with its good value.
const TEMPLATE: &str = r#"<?xml version="1.0"?><robot name="t">
<link name="base"/>
<link name="link1"><inertial><origin xyz="@0@" rpy="@1@"/><mass value="@2@"/>
  <inertia ixx="@3@" ixy="@4@" ixz="@5@" iyy="@6@" iyz="@7@" izz="@8@"/></inertial>
  <visual><origin xyz="nan nan nan"/><geometry><box size="1 1 1"/></geometry></visual></link>
<link name="link2"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
<joint name="panda_joint3" type="revolute"><parent link="base"/><child link="link1"/>
  <origin xyz="@9@" rpy="@10@"/><axis xyz="@11@"/>
  <limit lower="@12@" upper="@13@" effort="@14@" velocity="@15@"/>
  <dynamics damping="@16@" friction="@17@"/></joint>
<joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/><axis xyz="0 0 1"/>
  <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
<joint name="j2m" type="fixed"><parent link="link2"/><child link="tip"/><mimic joint="j2" multiplier="@18@" offset="@19@"/></joint>
<link name="tip"/>
</robot>"#;

/// `(placeholder, good value, element as named in the error, count)`.
const SLOTS: [(&str, &str, usize); 20] = [
    ("0.1 0 0", "link \"link1\" <inertial><origin xyz>", 3),
    ("0 0 0", "link \"link1\" <inertial><origin rpy>", 3),
    ("1.5", "link \"link1\" <inertial><mass value>", 1),
    ("0.01", "link \"link1\" <inertial><inertia ixx>", 1),
    ("0", "link \"link1\" <inertial><inertia ixy>", 1),
    ("0", "link \"link1\" <inertial><inertia ixz>", 1),
    ("0.02", "link \"link1\" <inertial><inertia iyy>", 1),
    ("0", "link \"link1\" <inertial><inertia iyz>", 1),
    ("0.02", "link \"link1\" <inertial><inertia izz>", 1),
    ("0 0 0.3", "joint \"panda_joint3\" <origin xyz>", 3),
    ("0 0.2 0", "joint \"panda_joint3\" <origin rpy>", 3),
    ("0 0 1", "joint \"panda_joint3\" <axis xyz>", 3),
    ("-1", "joint \"panda_joint3\" <limit lower>", 1),
    ("1", "joint \"panda_joint3\" <limit upper>", 1),
    ("10", "joint \"panda_joint3\" <limit effort>", 1),
    ("2", "joint \"panda_joint3\" <limit velocity>", 1),
    ("0.1", "joint \"panda_joint3\" <dynamics damping>", 1),
    ("0.05", "joint \"panda_joint3\" <dynamics friction>", 1),
    ("2", "joint \"j2m\" <mimic multiplier>", 1),
    ("0.5", "joint \"j2m\" <mimic offset>", 1),
];

fn fill(bad: Option<(usize, &str)>) -> String {
    let mut t = TEMPLATE.to_string();
    for (k, (good, _, _)) in SLOTS.iter().enumerate() {
        let v = match bad {
            Some((b, v)) if b == k => v,
            _ => good,
        };
        t = t.replace(&format!("@{k}@"), v);
    }
    t
}

#[test]
fn the_template_loads_and_ignores_numbers_it_does_not_read() {
    // The visual origin holds nan: not read by the loader, so not an error.
    let m = Model::from_urdf_str(&fill(None), "test.urdf").unwrap();
    assert_eq!(m.dof(), 2);
    assert_eq!(m.damping()[0], 0.1);
}

#[test]
fn every_non_finite_or_malformed_number_is_refused_naming_the_element_and_value() {
    for (k, (good, element, count)) in SLOTS.iter().enumerate() {
        let mut bads: Vec<(String, String)> = vec![
            ("nan".into(), "`nan` is not finite".into()),
            ("inf".into(), "`inf` is not finite".into()),
            ("-1e400".into(), "`-1e400` is not finite".into()),
            ("1.0.0".into(), "`1.0.0` is not a number".into()),
            ("0x10".into(), "`0x10` is not a number".into()),
        ];
        if *count == 3 {
            // One token replaced by garbage (the URDF parser would drop it silently), one short.
            bads.push(("0 abc 0 1".into(), "`abc` is not a number".into()));
            bads.push((
                "0 0".into(),
                "expected 3 numbers separated by spaces, found 2".into(),
            ));
            bads.push(("0 0 NaN".into(), "`NaN` is not finite".into()));
        } else {
            bads.push((format!("{good} 1"), "expected one number, found 2".into()));
        }
        for (value, why) in &bads {
            let e = err(&fill(Some((k, value))));
            assert!(
                matches!(e, ModelError::BadNumber { .. }),
                "{element} = {value}: {e:?}"
            );
            assert_mentions(
                &e,
                &[
                    "test.urdf",
                    element,
                    &format!("\"{value}\""),
                    why,
                    "finite decimal",
                ],
            );
        }
    }
}

#[test]
fn a_zero_or_tiny_axis_is_refused_naming_the_joint() {
    for axis in ["0 0 0", "0 1e-14 0"] {
        let text = fill(None).replace(
            r#"<axis xyz="0 0 1"/>"#,
            &format!(r#"<axis xyz="{axis}"/>"#),
        );
        let e = err(&text);
        assert!(matches!(e, ModelError::BadAxis { .. }), "{e:?}");
        assert_mentions(&e, &["joint `panda_joint3`", "non-zero"]);
    }
}

#[test]
fn a_long_value_is_quoted_shortened() {
    let long = format!("{}x", "1".repeat(500));
    let e = err(&fill(Some((2, &long))));
    let msg = e.to_string();
    assert!(msg.contains("...") && msg.len() < 600, "{msg}");
}

fn chain(n: usize) -> String {
    let mut s = String::from(r#"<?xml version="1.0"?><robot name="long"><link name="l0"/>"#);
    for i in 1..=n {
        s += &format!(
            r#"<link name="l{i}"><inertial><origin xyz="0.05 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
<joint name="j{i}" type="revolute"><parent link="l{}"/><child link="l{i}"/><origin xyz="0.1 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#,
            i - 1
        );
    }
    s + "</robot>"
}

#[test]
fn the_reviews_20000_joint_chain_is_refused_with_the_count_and_the_limit() {
    let text = chain(20_000);
    assert!(text.len() < MAX_URDF_BYTES as usize);
    let e = err(&text);
    assert!(
        matches!(
            e,
            ModelError::TooManyElements {
                element: "link",
                count: 20_001,
                limit: MAX_URDF_LINKS,
                ..
            }
        ),
        "{e:?}"
    );
    assert_mentions(&e, &["20001 <link> elements", "limit of 1000"]);
    // Joints are counted too (links within the limit).
    let joints_only = format!(
        r#"<robot name="j"><link name="a"/>{}</robot>"#,
        (0..=MAX_URDF_JOINTS)
            .map(|i| format!(
                r#"<joint name="x{i}" type="fixed"><parent link="a"/><child link="a"/></joint>"#
            ))
            .collect::<String>()
    );
    let e = err(&joints_only);
    assert!(
        matches!(
            e,
            ModelError::TooManyElements {
                element: "joint",
                count: 1001,
                ..
            }
        ),
        "{e:?}"
    );
}

#[test]
fn a_chain_over_max_dof_is_refused_and_an_earlier_tip_loads() {
    let text = chain(MAX_DOF + 1);
    let e = err(&text);
    assert!(
        matches!(
            e,
            ModelError::TooManyDof {
                dof: 65,
                limit: 64,
                ..
            }
        ),
        "{e:?}"
    );
    assert_mentions(
        &e,
        &[
            "chain to `l65` has 65 moving joints",
            "limit of 64",
            "robot.tip",
        ],
    );
    let m = Model::from_urdf_str_with(&text, "x", &UrdfOptions::default().with_tip("l64")).unwrap();
    assert_eq!(m.dof(), MAX_DOF);
    let m = Model::from_urdf_str_with(&text, "x", &UrdfOptions::default().with_locked("j3", 0.5))
        .unwrap();
    assert_eq!(m.dof(), MAX_DOF);
}

#[test]
fn a_text_over_the_size_limit_is_refused() {
    let text = " ".repeat(MAX_URDF_BYTES as usize + 1);
    let e = err(&text);
    assert!(matches!(e, ModelError::TooLarge { .. }), "{e:?}");
    assert_mentions(&e, &["33554433 bytes", "33554432"]);
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("ppc-dynamics-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_file_over_the_size_limit_is_refused_before_reading() {
    let dir = temp_dir("large");
    let path = dir.join("huge.urdf");
    // Sparse: the size check must come from metadata, not from reading 32 MiB of zeros.
    let f = std::fs::File::create(&path).unwrap();
    f.set_len(MAX_URDF_BYTES + 1).unwrap();
    let e = Model::from_urdf_file(&path).unwrap_err();
    assert!(
        matches!(e, ModelError::TooLarge { bytes, .. } if bytes == MAX_URDF_BYTES + 1),
        "{e:?}"
    );
    assert_mentions(&e, &["huge.urdf", "size limit"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn directories_devices_and_fifos_are_refused_without_blocking() {
    let dir = temp_dir("special");
    let e = Model::from_urdf_file(&dir).unwrap_err();
    assert!(
        matches!(
            e,
            ModelError::NotRegularFile {
                kind: "directory",
                ..
            }
        ),
        "{e:?}"
    );
    assert_mentions(&e, &["not a regular file"]);
    #[cfg(unix)]
    {
        let e = Model::from_urdf_file("/dev/zero").unwrap_err();
        assert!(
            matches!(
                e,
                ModelError::NotRegularFile {
                    kind: "character device",
                    ..
                }
            ),
            "{e:?}"
        );
        let fifo = dir.join("pipe.urdf");
        ppc_testkit::mkfifo(&fifo).unwrap();
        // Opening a FIFO for reading blocks until a writer appears: the check comes first.
        let e = Model::from_urdf_file(&fifo).unwrap_err();
        assert!(
            matches!(
                e,
                ModelError::NotRegularFile {
                    kind: "FIFO (named pipe)",
                    ..
                }
            ),
            "{e:?}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_file_within_the_limits_loads_as_its_text() {
    let dir = temp_dir("ok");
    let path = dir.join("chain.urdf");
    std::fs::write(&path, chain(3)).unwrap();
    let a = Model::from_urdf_file(&path).unwrap();
    let b = Model::from_urdf_str(&chain(3), "x").unwrap();
    assert_eq!(a.dof(), 3);
    let (mut da, mut db) = (a.new_data(), b.new_data());
    a.compute_mass_matrix(&mut da, &[0.1, 0.2, 0.3]);
    b.compute_mass_matrix(&mut db, &[0.1, 0.2, 0.3]);
    assert_eq!(da.mass, db.mass);
    // Invalid UTF-8 is an I/O error naming the file.
    std::fs::write(&path, [0x3c, 0xff, 0xfe]).unwrap();
    let e = Model::from_urdf_file(&path).unwrap_err();
    assert!(matches!(e, ModelError::Io { .. }), "{e:?}");
    assert_mentions(&e, &["chain.urdf"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// One revolute joint about z carrying link `l1` with the given inertial.
fn one_link(inertial: &str) -> String {
    format!(
        r#"<robot name="t"><link name="base"/><link name="l1">{inertial}</link>
        <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#
    )
}

fn inertial(xyz: &str, tensor: &str) -> String {
    format!(r#"<inertial><origin xyz="{xyz}"/><mass value="1"/><inertia {tensor}/></inertial>"#)
}

#[test]
fn semi_definite_inertias_are_accepted_within_the_tolerance() {
    for tensor in [
        // A rod along z (as finger_edu's lower link): izz = 0.
        r#"ixx="0.00012" ixy="0" ixz="0" iyy="0.00012" iyz="0" izz="0""#,
        // A point mass.
        r#"ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0""#,
        // A flat plate: izz = ixx + iyy exactly (triangle equality).
        r#"ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03""#,
        // Rounding: a moment of -1e-9 against a trace of 0.02 (tolerance 2e-8).
        r#"ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="-0.000000001""#,
        // Rounding: the triangle inequality exceeded by 1e-9.
        r#"ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.030000001""#,
    ] {
        let m = Model::from_urdf_str(&one_link(&inertial("0.1 0 0", tensor)), "t")
            .unwrap_or_else(|e| panic!("{tensor}: {e}"));
        // Off the axis: M = izz + m 0.1^2 > 0.
        let mut d = m.new_data();
        assert!(
            m.is_mass_matrix_positive_definite(&mut d, &[0.3]),
            "{tensor}"
        );
        let qdd = m.forward_dynamics(&mut d, &[0.3], &[0.0], &[1.0])[0];
        assert!(qdd.is_finite() && qdd > 0.0, "{tensor}: {qdd}");
    }
}

#[test]
fn a_mass_matrix_that_is_singular_is_reported_not_positive_definite() {
    // A rod along the joint axis, its centre of mass on the axis: nothing resists rotation.
    let rod = one_link(&inertial(
        "0 0 0.1",
        r#"ixx="0.00012" ixy="0" ixz="0" iyy="0.00012" iyz="0" izz="0""#,
    ));
    let m = Model::from_urdf_str(&rod, "rod").unwrap();
    let mut d = m.new_data();
    assert_eq!(m.mass_matrix_min_pivot(&mut d, &[0.4]), 0.0);
    assert_eq!(d.mass, [0.0]);
    assert!(!m.is_mass_matrix_positive_definite(&mut d, &[0.4]));
    // Forward dynamics then divides by zero: the reason for the check.
    assert!(!m.forward_dynamics(&mut d, &[0.4], &[0.0], &[1.0])[0].is_finite());
    // Every built-in robot is positive definite at random states.
    let mut rng = 7u64;
    for name in ppc_dynamics::builtin_names() {
        let m = Model::builtin(name).unwrap();
        let mut d = m.new_data();
        for _ in 0..50 {
            let q: Vec<f64> = (0..m.dof())
                .map(|_| {
                    rng = rng
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    ((rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 6.0
                })
                .collect();
            assert!(
                m.is_mass_matrix_positive_definite(&mut d, &q),
                "{name} at {q:?}"
            );
            assert!(m.mass_matrix_min_pivot(&mut d, &q) > 0.0);
        }
    }
}
