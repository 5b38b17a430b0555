//! The cost of the open door: one controller component update with the built-in `pd_gravity`
//! law (dispatched statically), with the same law behind a `Box<dyn ControlLaw>` (a user's
//! Rust law through `Config::with_law`), and with the C plugin of the same law
//! (`examples/plugin-law-c/pd_gravity.c`, compiled here, `controller.kind = "plugin"`). The
//! three give the same command bit for bit (checked before timing); the differences are the
//! cost of a trait-object call and of the plugin's C call per control instant.
//!
//! `cargo bench -p ppc-sim --bench law`
//!
//! Without a C compiler the plugin bench prints SKIPPED and times nothing.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use divan::{Bencher, black_box};
use ppc_control::{
    ControlLaw, ControllerComponent, LawFactory, LawSetup, Measurement, ModelBased, ModelBasedLaw,
    UpdateStatus,
};
use ppc_sim::{Config, Source};

fn main() {
    divan::main();
}

/// Delay 1 with `[controller]` replaced by `controller` (TOML lines), 1 s.
fn scenario(controller: &str) -> Config {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper/delay1.toml");
    let text = std::fs::read_to_string(&base).unwrap();
    let head = text.split("[controller]").next().unwrap();
    let tail = text.split("[observer]").nth(1).unwrap();
    let text = format!("{head}[controller]\n{controller}\n[observer]{tail}");
    let dir = std::env::temp_dir();
    Config::load(&Source {
        name: "bench".into(),
        text,
        overrides: vec!["sim.t_end=1".into()],
        dir: Some(dir),
    })
    .unwrap()
}

fn builtin() -> Config {
    scenario("kind = \"pd_gravity\"\nkp = [100.0, 100.0]\nkd = [20.0, 20.0]")
}

/// The built-in law behind a `Box<dyn ControlLaw>`.
fn boxed() -> Config {
    let factory = LawFactory::from_fn("boxed pd_gravity", |s: &LawSetup<'_>| {
        let law = ModelBased::new(
            ModelBasedLaw::PdGravity,
            vec![100.0; s.dof],
            vec![20.0; s.dof],
            s.nominal.unwrap().clone(),
        )
        .map_err(|e| e.to_string())?;
        Ok(Box::new(law) as Box<dyn ControlLaw>)
    });
    builtin().with_law(factory).unwrap()
}

/// The C plugin, compiled once into a temporary directory (`None` without a C compiler).
fn plugin() -> Option<Config> {
    static LIB: OnceLock<Option<(tempfile::TempDir, PathBuf)>> = OnceLock::new();
    let (_, lib) = LIB
        .get_or_init(|| {
            let cc = ppc_testkit::cc::compiler()?;
            let dir = tempfile::tempdir().unwrap();
            let out = dir.path().join("libpd_gravity.so");
            let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
            ppc_testkit::cc::shared_library(
                &cc,
                &[&root.join("examples/plugin-law-c/pd_gravity.c")],
                &[Path::new(ppc_plugin::INCLUDE_DIR)],
                &[],
                &out,
            );
            Some((dir, out))
        })
        .as_ref()?;
    Some(scenario(&format!(
        "kind = \"plugin\"\nlibrary = \"{}\"\nparams = {{ kp = 100.0, kd = 20.0 }}",
        lib.display()
    )))
}

/// A component of `cfg`, activated, and its update at the `k`-th control instant of Delay 1
/// (`t = k 1 ms`, the measurement 8 ms old, a slowly moving arm).
struct Loop {
    c: ControllerComponent,
    k: u64,
}

impl Loop {
    fn new(cfg: &Config) -> Loop {
        let mut c = ControllerComponent::configure(cfg.controller().clone()).unwrap();
        c.activate();
        Loop { c, k: 1000 }
    }

    fn step(&mut self) -> f64 {
        let t = self.k as f64 * 1e-3;
        self.k += 1;
        let q = [0.2 * (0.5 * t).sin(), 0.1 * (0.3 * t).cos()];
        let m = Measurement {
            stamp: t - 0.008,
            q: &q,
            qd: &[0.1, -0.05],
        };
        let s = self.c.update(t, black_box(&m));
        assert!(matches!(s, UpdateStatus::Ok), "{s:?}");
        self.c.command()[0]
    }
}

/// The three laws give the same commands (else the timing compares different work).
fn same_commands(a: &Config, b: &Config) {
    let (mut x, mut y) = (Loop::new(a), Loop::new(b));
    for _ in 0..100 {
        assert_eq!(x.step().to_bits(), y.step().to_bits());
    }
}

/// The built-in law, dispatched statically (the enum of the component).
#[divan::bench]
fn update_builtin_pd_gravity(b: Bencher) {
    let mut l = Loop::new(&builtin());
    b.bench_local(|| black_box(l.step()));
}

/// The same law as a user's Rust law (`Box<dyn ControlLaw>`, `Config::with_law`).
#[divan::bench]
fn update_trait_object_pd_gravity(b: Bencher) {
    same_commands(&builtin(), &boxed());
    let mut l = Loop::new(&boxed());
    b.bench_local(|| black_box(l.step()));
}

/// The C plugin of the same law (`controller.kind = "plugin"`).
#[divan::bench]
fn update_plugin_pd_gravity(b: Bencher) {
    let Some(cfg) = plugin() else {
        return;
    };
    same_commands(&builtin(), &cfg);
    let mut l = Loop::new(&cfg);
    b.bench_local(|| black_box(l.step()));
}
