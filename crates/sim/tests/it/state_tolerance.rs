//! `delay.state.tolerance` (a real link's jitter): it widens the controller's
//! `max_state_delay` for every kind, is refused on `delay.input`, and a measurement older than
//! the constant delay by 0.01 ms is refused without it and accepted with it. Also the errors
//! that lead somewhere: a per-joint default on a robot of other than two joints suggests
//! `ppc init`, and `--set` of a delay's kind over a file that keeps the old kind's keys says
//! to replace the whole table.

use ppc_control::{Measurement, UpdateStatus};
use ppc_sim::{Config, Source};

fn load(set: &[&str]) -> Result<Config, ppc_sim::ScenarioError> {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    Config::load(&Source::builtin().with_overrides(&set))
}

#[test]
fn the_tolerance_widens_max_state_delay_for_every_kind() {
    let base = load(&[]).unwrap();
    assert_eq!(base.controller().max_state_delay, 0.008);
    let c = load(&["delay.state.tolerance=0.002"]).unwrap();
    assert!((c.controller().max_state_delay - 0.010).abs() < 1e-15);
    // A sine: its peak plus the tolerance.
    let s = load(&[
        "delay.state={ kind = \"sine\", offset = 0.004, amplitude = 0.004, frequency_hz = 0.5, tolerance = 0.001 }",
    ])
    .unwrap();
    assert!((s.controller().max_state_delay - 0.009).abs() < 1e-12);
    // None: the tolerance alone.
    let n = load(&["delay.state={ kind = \"none\", tolerance = 0.003 }"]).unwrap();
    assert_eq!(n.controller().max_state_delay, 0.003);
    // A random link: its largest age plus the tolerance.
    let r0 = load(&["delay.state={ kind = \"random\", delay = 0.008 }"]).unwrap();
    let r1 =
        load(&["delay.state={ kind = \"random\", delay = 0.008, tolerance = 0.002 }"]).unwrap();
    let d = r1.controller().max_state_delay - r0.controller().max_state_delay;
    assert!((d - 0.002).abs() < 1e-15, "{d}");
}

#[test]
fn a_measurement_jittered_past_the_constant_is_refused_without_the_tolerance() {
    let z = [0.0; 2];
    let late = |cfg: &Config| {
        let mut c = ppc_control::ControllerComponent::configure(cfg.controller().clone()).unwrap();
        c.activate();
        let at = |stamp: f64| Measurement {
            stamp,
            q: &z,
            qd: &z,
        };
        assert!(c.update(0.0, &at(-0.008)).wrote_command());
        c.update(0.01, &at(0.01 - 0.00801))
    };
    assert!(matches!(
        late(&load(&[]).unwrap()),
        UpdateStatus::StampTooOld { .. }
    ));
    let status = late(&load(&["delay.state.tolerance=0.0001"]).unwrap());
    assert!(status.wrote_command(), "{status:?}");
    // The status's text names the key to raise.
    let text = UpdateStatus::StampTooOld {
        tau_s: 0.00801,
        max: 0.008,
    }
    .record()
    .message();
    assert!(
        text.starts_with("STAMP_TOO_OLD") && text.contains("delay.state.tolerance"),
        "{text}"
    );
}

#[test]
fn bad_tolerances_are_refused_with_a_fix() {
    for (set, key) in [
        ("delay.state.tolerance=-0.001", "delay.state.tolerance"),
        ("delay.state.tolerance=inf", "delay.state.tolerance"),
        ("delay.input.tolerance=0.001", "delay.input.tolerance"),
    ] {
        let e = load(&[set]).unwrap_err();
        let p = e
            .problems()
            .iter()
            .find(|p| p.key == key)
            .unwrap_or_else(|| panic!("{e}"));
        assert!(p.fix.is_some(), "{p}");
    }
}

#[test]
fn a_default_of_the_papers_two_joints_suggests_ppc_init() {
    let src = Source {
        name: "planar3.toml".into(),
        text: "[robot]\nkind = \"planar3\"\n".into(),
        overrides: vec![],
        dir: None,
    };
    let e = Config::load(&src).unwrap_err();
    let p = e
        .problems()
        .iter()
        .find(|p| p.key == "controller.k_position")
        .unwrap_or_else(|| panic!("{e}"));
    assert!(
        p.message.contains("paper's value for its two-joint arm"),
        "{p}"
    );
    assert!(p.fix.as_deref().unwrap().contains("ppc init"), "{p}");
}

#[test]
fn setting_a_delays_kind_over_the_files_keys_says_to_replace_the_whole_table() {
    // The file (Delay 1) has delay.input.offset; --set changes the kind to random.
    let e = load(&["delay.input.kind=random", "delay.input.delay=0.004"]).unwrap_err();
    let p = e
        .problems()
        .iter()
        .find(|p| p.key == "delay.input.offset")
        .unwrap_or_else(|| panic!("{e}"));
    let fix = p.fix.as_deref().unwrap();
    assert!(
        fix.contains("--set 'delay.input={ kind = \"random\", ... }'"),
        "{fix}"
    );
    // The kind unchanged, a key of another kind given: the ordinary fix.
    let e = load(&["delay.input.amplitude=0.001"]).unwrap_err();
    let p = e
        .problems()
        .iter()
        .find(|p| p.key == "delay.input.amplitude")
        .unwrap_or_else(|| panic!("{e}"));
    assert!(p.fix.as_deref().unwrap().starts_with("remove it"), "{p}");
}
