//! The quick reproduction the tests share: simulated once per test binary.

use std::path::PathBuf;
use std::sync::OnceLock;

/// `scenarios/paper/reproduce.toml`.
pub fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper/reproduce.toml")
}

/// The options of the shared quick reproduction, writing into `out`.
pub fn options(out: PathBuf) -> ppc_reproduce::Options {
    let mut opts = ppc_reproduce::Options::new(manifest(), out);
    opts.quick = true;
    opts.progress = false;
    opts
}

/// Every simulation of `ppc reproduce --quick` (the manifest's runs and sweeps at 2 s, the
/// margins and the refinements), once.
pub fn quick() -> &'static ppc_reproduce::Simulated {
    static SIM: OnceLock<ppc_reproduce::Simulated> = OnceLock::new();
    SIM.get_or_init(|| {
        let dir = std::env::temp_dir();
        ppc_reproduce::simulate(&options(dir.join("unused"))).unwrap_or_else(|e| panic!("{e}"))
    })
}
