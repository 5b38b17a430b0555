//! Helpers shared by the integration tests.
#![allow(dead_code)]

use ppc_dynamics::Model;

/// Small deterministic generator for test states (xorshift64*), uniform in `[lo, hi)`.
pub struct Rng(pub u64);

impl Rng {
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        lo + (hi - lo) * ((x >> 11) as f64 / (1u64 << 53) as f64)
    }

    pub fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(lo, hi)).collect()
    }
}

/// The URDF chains: every shipped robot and the test chain.
pub fn chains() -> Vec<Model> {
    let mut v: Vec<Model> = ["two_link_urdf", "planar3", "ur5", "panda"]
        .iter()
        .map(|n| Model::builtin(n).unwrap())
        .collect();
    v.push(test_chain());
    v
}

/// Every model, the closed-form arm included.
pub fn all_models() -> Vec<Model> {
    let mut v = vec![Model::builtin("two_link").unwrap()];
    v.extend(chains());
    v
}

/// The test-only chain with unaligned, prismatic and fixed joints.
pub fn test_chain() -> Model {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/test_chain.urdf"
    );
    Model::from_urdf_file(path).unwrap()
}

/// `|a - b| <= tol * max(1, |b|)` element-wise, with a message naming `what`.
pub fn assert_close(what: &str, a: &[f64], b: &[f64], tol: f64) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= tol * y.abs().max(1.0),
            "{what}[{i}]: {x:e} vs {y:e} (diff {:e})",
            (x - y).abs()
        );
    }
}

/// The directory of the real robot files and their Pinocchio fixtures.
pub fn real_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/real")
}

/// The options a real-file fixture (`tests/fixtures/real/<case>.json`) was made with.
pub fn real_options(doc: &serde_json::Value) -> ppc_dynamics::UrdfOptions {
    let mut o = ppc_dynamics::UrdfOptions::default();
    if let Some(t) = doc["tip"].as_str() {
        o = o.with_tip(t);
    }
    if let Some(m) = doc["locked"].as_object() {
        for (k, v) in m {
            o = o.with_locked(k, v.as_f64().unwrap());
        }
    }
    o
}

/// Every real-file case: its name, its fixture document and the model loaded with its options.
pub fn real_cases() -> Vec<(String, serde_json::Value, Model)> {
    let mut paths: Vec<_> = std::fs::read_dir(real_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort();
    paths
        .into_iter()
        .filter_map(|p| {
            let doc: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
            let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../..")
                .join(doc["urdf"].as_str().unwrap());
            let case = doc["case"].as_str().unwrap().to_string();
            let urdf = match locate(&urdf) {
                Some(u) => u,
                None => {
                    skipped(&format!(
                        "{case}: {} is not in the repository (its licence forbids redistribution); set PPC_EXAMPLE_ROBOT_DATA to the `robots` directory of an installed example-robot-data to run it",
                        urdf.file_name().unwrap().to_string_lossy()
                    ));
                    return None;
                }
            };
            let model = Model::from_urdf_file_with(&urdf, &real_options(&doc))
                .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            Some((case, doc, model))
        })
        .collect()
}

/// The file in the repository, or the file of the same name under `$PPC_EXAMPLE_ROBOT_DATA`
/// (an installed example-robot-data's `robots` directory), searched a few levels deep.
pub fn locate(urdf: &std::path::Path) -> Option<std::path::PathBuf> {
    if urdf.is_file() {
        return Some(urdf.to_path_buf());
    }
    let name = urdf.file_name()?;
    let root = std::path::PathBuf::from(std::env::var_os("PPC_EXAMPLE_ROBOT_DATA")?);
    let mut stack = vec![(root, 0)];
    while let Some((dir, depth)) = stack.pop() {
        for e in std::fs::read_dir(&dir).ok()?.flatten() {
            let p = e.path();
            if p.is_dir() && depth < 4 {
                stack.push((p, depth + 1));
            } else if p.file_name() == Some(name) {
                return Some(p);
            }
        }
    }
    None
}

/// Says on the test log (not captured by the test harness) that a case did not run; a
/// failure with `PPC_REQUIRE_EXAMPLE_ROBOT_DATA=1` (CI, which fetches the files).
pub fn skipped(why: &str) {
    ppc_testkit::skip("PPC_REQUIRE_EXAMPLE_ROBOT_DATA", why)
}
