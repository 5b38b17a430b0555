//! Plugin laws in C, compiled by the test with the system's compiler against
//! `include/ppc_law.h`, loaded and run through the controller component:
//!
//! - `examples/plugin-law-c/pd_gravity.c` gives the built-in `pd_gravity` command bit for bit
//!   (the same expression in the same order; C without fused multiply-add);
//! - `tests/c/faulty.c` exercises every failure path (a NaN command, the law's own error code
//!   and message, a refused configuration) and the host services (the command history's
//!   integral against its closed form, the nominal model);
//! - wrong ABI versions, a missing entry point, a missing file are refused with messages that
//!   name the library.
//!
//! Without a C compiler the tests print SKIPPED (`PPC_REQUIRE_CC=1` makes that a failure).

use std::f64::consts::{FRAC_PI_2, PI};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use ppc_control::{
    ControllerComponent, ControllerComponentConfig, Funnel, LawConfig, LawSetup, Measurement,
    ModelBasedLaw, Sinusoids, UpdateStatus, UserLaw,
};
use ppc_dynamics::{Model, TwoLinkParams};
use ppc_plugin::{PluginError, PluginFactory};
use ppc_testkit::{CountingAllocator, allocations_during, cc};

#[global_allocator]
static ALLOC: CountingAllocator = CountingAllocator;

const POS: Funnel = Funnel {
    start: 2.0,
    end: 0.05,
    rate: 3.0,
};
const VEL: Funnel = Funnel {
    start: 4.0,
    end: 2.0,
    rate: 2.0,
};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The compiled libraries, once per test binary: name -> path (`None`: no compiler).
fn libraries() -> Option<&'static [(String, PathBuf)]> {
    static LIBS: OnceLock<Option<Vec<(String, PathBuf)>>> = OnceLock::new();
    LIBS.get_or_init(|| {
        let cc = cc::compiler()?;
        let dir = Box::leak(Box::new(tempfile::tempdir().unwrap()))
            .path()
            .to_path_buf();
        let include = Path::new(ppc_plugin::INCLUDE_DIR);
        let faulty = repo().join("crates/plugin/tests/c/faulty.c");
        let pd = repo().join("examples/plugin-law-c/pd_gravity.c");
        let builds: [(&str, &Path, &[&str]); 4] = [
            ("pd_gravity", &pd, &[]),
            ("faulty", &faulty, &[]),
            ("wrong_version", &faulty, &["-DABI=99"]),
            ("no_entry", &faulty, &["-DNO_ENTRY=1"]),
        ];
        Some(
            builds
                .iter()
                .map(|(name, src, flags)| {
                    let out = dir.join(format!("lib{name}.so"));
                    cc::shared_library(&cc, &[src], &[include], flags, &out);
                    (name.to_string(), out)
                })
                .collect(),
        )
    })
    .as_deref()
}

fn library(name: &str) -> Option<PathBuf> {
    libraries().map(|l| l.iter().find(|(n, _)| n == name).unwrap().1.clone())
}

fn two_link() -> Model {
    Model::two_link(TwoLinkParams::PAPER).unwrap()
}

fn reference() -> Sinusoids {
    Sinusoids::new(
        vec![PI / 12.0; 2],
        vec![0.1; 2],
        vec![0.0, FRAC_PI_2],
        vec![0.0; 2],
    )
}

fn user_law(lib: &Path, params: &str) -> LawConfig {
    LawConfig::User(UserLaw {
        factory: PluginFactory::open(lib).unwrap().into_factory(),
        dof: 2,
        input_delay_bound: 0.015,
        position_funnel: vec![POS; 2],
        velocity_funnel: vec![VEL; 2],
        nominal: Some(two_link()),
        params: params.to_string(),
    })
}

fn component(law: LawConfig) -> Result<ControllerComponent, ppc_control::ConfigErrors> {
    let mut c = ControllerComponent::configure(ControllerComponentConfig {
        law,
        reference: reference(),
        max_state_delay: 0.008,
        min_period: 1e-3,
        stamp_tolerance: 0.0,
    })?;
    c.activate();
    Ok(c)
}

/// A prescribed measurement at update `k` (1 ms apart, stamped 8 ms earlier).
fn measurement(k: usize) -> (f64, f64, [f64; 2], [f64; 2]) {
    let t = k as f64 * 1e-3;
    let s = t - 0.008;
    (
        t,
        s,
        [0.2 * (1.3 * s).sin(), -0.1 + 0.05 * s],
        [0.26 * (1.3 * s).cos(), 0.05],
    )
}

fn update(c: &mut ControllerComponent, k: usize) -> UpdateStatus {
    let (t, stamp, q, qd) = measurement(k);
    c.update(
        t,
        &Measurement {
            stamp,
            q: &q,
            qd: &qd,
        },
    )
}

#[test]
fn the_c_pd_gravity_law_gives_the_built_in_command_bit_for_bit() {
    let Some(lib) = library("pd_gravity") else {
        return;
    };
    let mut plugin = component(user_law(&lib, "kp = 100.0\nkd = 20.0\n")).unwrap();
    let mut builtin = component(LawConfig::ModelBased {
        law: ModelBasedLaw::PdGravity,
        kp: vec![100.0; 2],
        kd: vec![20.0; 2],
        model: two_link(),
    })
    .unwrap();
    assert_eq!(plugin.law().name(), "pd_gravity (C plugin)");
    for k in 0..2000 {
        assert_eq!(update(&mut plugin, k), UpdateStatus::Ok, "k {k}");
        assert_eq!(update(&mut builtin, k), UpdateStatus::Ok, "k {k}");
        let (a, b) = (plugin.command(), builtin.command());
        assert!(
            a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
            "k {k}: {a:?} vs {b:?}"
        );
    }
    // Its own parameter check: a bad gain is the law's reason, at `law`.
    let e = component(user_law(&lib, "kp = -1.0\n")).unwrap_err();
    assert!(e.has("law", None), "{e}");
    assert!(
        e.to_string()
            .contains("controller.params.kp must be a number > 0"),
        "{e}"
    );
}

#[test]
fn a_nan_command_is_a_status_naming_the_joint_and_the_command_is_held() {
    let Some(lib) = library("faulty") else {
        return;
    };
    let mut c = component(user_law(&lib, "mode = \"nan\"\nat = 0.5\n")).unwrap();
    for k in 0..500 {
        assert_eq!(update(&mut c, k), UpdateStatus::Ok, "k {k}");
    }
    let st = update(&mut c, 500);
    assert!(
        matches!(st, UpdateStatus::NonFiniteCommand { joint: 1, value } if value.is_nan()),
        "{st:?}"
    );
    assert_eq!(
        st.record().code,
        ppc_control::status::code::NON_FINITE_COMMAND
    );
    assert_eq!(
        st.verdict(),
        ppc_control::Verdict::Ends(ppc_control::EndCause::ControllerFailed)
    );
    assert_eq!(c.command(), &[0.0, 0.0], "the previous command is held");
    assert!(st.describe("x").contains("joint 2"), "{}", st.describe("x"));
}

#[test]
fn the_laws_own_error_is_a_status_with_its_code_and_message() {
    let Some(lib) = library("faulty") else {
        return;
    };
    let mut c = component(user_law(&lib, "mode = \"error\"\nat = 0.25\n")).unwrap();
    for k in 0..250 {
        assert_eq!(update(&mut c, k), UpdateStatus::Ok);
    }
    assert_eq!(update(&mut c, 250), UpdateStatus::LawFailed { code: -7 });
    assert_eq!(
        c.failure(),
        Some("gain schedule exhausted at t = 0.25"),
        "the law's last_error"
    );
}

#[test]
fn a_refused_configuration_names_the_library_and_gives_the_laws_reason() {
    let Some(lib) = library("faulty") else {
        return;
    };
    let e = component(user_law(&lib, "mode = \"refuse\"\n")).unwrap_err();
    let text = e.to_string();
    assert!(e.has("law", None), "{text}");
    assert!(text.contains("this law refuses its parameters"), "{text}");
    assert!(text.contains(&lib.display().to_string()), "{text}");
}

#[test]
fn the_host_serves_the_integral_of_the_held_commands_and_the_nominal_model() {
    let Some(lib) = library("faulty") else {
        return;
    };
    // The law checks the integral against c min(w, t) itself and fails with -3 otherwise.
    let mut c = component(user_law(&lib, "mode = \"hold\"\nwindow = 0.02\n")).unwrap();
    assert!(
        c.history_capacity() > 0,
        "the table's history_window sizes a history"
    );
    for k in 0..300 {
        let st = update(&mut c, k);
        assert_eq!(st, UpdateStatus::Ok, "k {k}: {:?}", c.failure());
    }
    // After a new activation the past commands are forgotten (u = 0 before): the closed
    // form holds again from t = 0.
    c.activate();
    for k in 0..100 {
        assert_eq!(update(&mut c, k), UpdateStatus::Ok, "{:?}", c.failure());
    }
    let mut m = component(user_law(&lib, "mode = \"model\"\n")).unwrap();
    for k in 0..50 {
        assert_eq!(update(&mut m, k), UpdateStatus::Ok, "{:?}", m.failure());
    }
}

#[test]
fn an_update_through_a_plugin_allocates_nothing() {
    let Some(lib) = library("pd_gravity") else {
        return;
    };
    let mut c = component(user_law(&lib, "")).unwrap();
    let (t, stamp, q, qd) = measurement(10);
    let n = allocations_during(|| {
        let _ = c.update(
            t,
            &Measurement {
                stamp,
                q: &q,
                qd: &qd,
            },
        );
    });
    assert_eq!(n, 0);
}

#[test]
fn bad_libraries_are_refused_with_a_message_naming_them() {
    let Some(wrong) = library("wrong_version") else {
        return;
    };
    match PluginFactory::open(&wrong) {
        Err(PluginError::BadTable { path, why }) => {
            assert_eq!(path, wrong);
            assert!(
                why.contains("ABI version 99") && why.contains("speaks version 1"),
                "{why}"
            );
        }
        other => panic!("{other:?}"),
    }
    let no_entry = library("no_entry").unwrap();
    let e = PluginFactory::open(&no_entry).unwrap_err();
    assert!(matches!(e, PluginError::NoEntry { .. }), "{e:?}");
    assert!(e.to_string().contains("ppc_law_v1"), "{e}");
    let missing = no_entry.with_file_name("libmissing.so");
    let e = PluginFactory::open(&missing).unwrap_err();
    assert!(matches!(e, PluginError::Load { .. }), "{e:?}");
    assert!(e.to_string().contains("libmissing.so"), "{e}");
    // A file that is not a shared library.
    let text = no_entry.with_file_name("not-a-library.so");
    std::fs::write(&text, "this is text").unwrap();
    let e = PluginFactory::open(&text).unwrap_err();
    assert!(matches!(e, PluginError::Load { .. }), "{e:?}");
}

#[test]
fn one_library_builds_independent_instances() {
    let Some(lib) = library("faulty") else {
        return;
    };
    let f = PluginFactory::open(&lib).unwrap();
    let setup = |params: &'static str| LawSetup {
        dof: 2,
        min_period: 1e-3,
        max_state_delay: 0.008,
        input_delay_bound: 0.015,
        nominal: None,
        position_funnel: &[POS; 2],
        velocity_funnel: &[VEL; 2],
        params,
    };
    let a = f.instantiate(&setup("mode = \"nan\"\n")).unwrap();
    let b = f.instantiate(&setup("mode = \"zero\"\n")).unwrap();
    drop(a);
    drop(b);
    // Without a nominal model the model services say so (the law fails with -5).
    let mut c = component(LawConfig::User(UserLaw {
        factory: f.clone().into_factory(),
        dof: 2,
        input_delay_bound: 0.0,
        position_funnel: vec![POS; 2],
        velocity_funnel: vec![VEL; 2],
        nominal: None,
        params: "mode = \"model\"\n".into(),
    }))
    .unwrap();
    assert_eq!(update(&mut c, 0), UpdateStatus::LawFailed { code: -5 });
    assert_eq!(c.failure(), Some("a model service is unavailable"));
}
