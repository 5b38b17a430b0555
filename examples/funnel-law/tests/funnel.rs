//! The example law through ppc's trait: a golden value computed by hand (Python, from the
//! formulas of the crate docs), a funnel exit reported as the PPC reports one, and the closed
//! loops whose outcomes the example's README reports (shortened to 1 s: the delay-free run
//! stays inside every funnel, Delay 1 drives the law out of its derivative funnel).

use funnel_law::{Gains, factory};
use ppc_control::{ControllerComponent, Measurement, Stage, UpdateStatus};
use ppc_sim::{Config, RunStatus, Source, simulate};

fn paper(k: u32, t_end: f64) -> Config {
    let path = format!(
        "{}/../../scenarios/paper/delay{k}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let src = Source::from_file(std::path::Path::new(&path))
        .unwrap()
        .with_overrides(&[format!("sim.t_end={t_end}")]);
    Config::load(&src)
        .unwrap()
        .with_law(factory(Gains::default()))
        .unwrap()
}

#[test]
fn the_first_command_of_delay_1_is_the_hand_computed_one() {
    // q = qd = 0 stamped at -8 ms; x_d(-0.008) = (-0.001315942, 0.261796080),
    // x_d'(-0.008) = (0.164491329, 0.000826831), lambda_1 = 2.047366120, 5 lambda_2 = 20.161286854:
    // u = -100 k0^2 e - 20 k1 e' = (3.185124807, 34.435706572) (Python, double precision).
    let cfg = paper(1, 1.0);
    let mut c = ControllerComponent::configure(cfg.controller().clone()).unwrap();
    c.activate();
    let st = c.update(
        0.0,
        &Measurement {
            stamp: -0.008,
            q: &[0.0; 2],
            qd: &[0.0; 2],
        },
    );
    assert_eq!(st, UpdateStatus::Ok);
    let u = c.command();
    for (got, want) in u.iter().zip([3.185124807324564, 34.43570657214129]) {
        assert!((got - want).abs() < 1e-9 * want.abs(), "{u:?}");
    }
    assert_eq!(c.law().name(), "funnel (Hackl et al. 2013)");
    assert_eq!(
        cfg.scenario().controller.law.as_deref(),
        Some("funnel (Hackl et al. 2013)")
    );
}

#[test]
fn an_error_at_its_funnel_is_a_funnel_exit_with_joint_and_stage() {
    let cfg = paper(0, 1.0);
    let mut c = ControllerComponent::configure(cfg.controller().clone()).unwrap();
    c.activate();
    // lambda_1(0) = 2: a position error of 2.5 rad on joint 1 is outside.
    let st = c.update(
        0.0,
        &Measurement {
            stamp: 0.0,
            q: &[2.5, 0.0],
            qd: &[0.0; 2],
        },
    );
    match st {
        UpdateStatus::FunnelLeft(v) => {
            assert_eq!((v.joint, v.stage), (0, Stage::Position));
            assert!((v.value - 2.5 / 2.0).abs() < 1e-12, "{v:?}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn without_delay_it_keeps_every_funnel_and_under_delay_1_it_leaves_its_derivative_funnel() {
    let free = simulate(&paper(0, 1.0)).unwrap();
    assert_eq!(free.metrics.status, RunStatus::Completed);
    assert!(
        free.metrics
            .joints
            .iter()
            .all(|j| j.max_error_over_bound < 1.0)
    );
    let delayed = simulate(&paper(1, 1.0)).unwrap();
    assert_eq!(delayed.metrics.status, RunStatus::FunnelViolated);
    let v = delayed.metrics.violation.as_ref().unwrap();
    assert_eq!(v.stage, "velocity");
    // The true error stayed inside the certified position funnel until then.
    assert!(
        delayed
            .metrics
            .joints
            .iter()
            .all(|j| j.max_error_over_bound < 1.0)
    );
}
