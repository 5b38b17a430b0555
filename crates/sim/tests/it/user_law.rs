#![allow(clippy::needless_range_loop)] // the laws index several per-joint slices by joint
//! A user's law through the open door (`Config::with_law`) and the one robot side:
//!
//! - the proposed PPC written again outside the crate, against `ControlLaw` and the
//!   component's `CommandHistory` only, gives the built-in run's whole trajectory bit for bit
//!   (Delay 1, and a random lossy link);
//! - a law that fails or writes NaN ends the run `controller_failed`, with the law's name,
//!   the joint and its reason in the message, and nothing non-finite in the trajectory;
//! - a `RobotSide` driven by the commands the simulator applied reproduces the simulator's
//!   state and torque bit for bit (the simulator's tick and `ppc robot` both are this code).

use crate::common;

use ppc_control::{
    CommandHistory, ControlInput, ControlLaw, Diagnostics, Funnel, LawFactory, LawSetup, Stage,
    StepStatus, Violation, transform,
};
use ppc_sim::{Config, Drive, Probe, RobotSide, RunResult, RunStatus, Source, TickView, simulate};

/// The proposed PPC of SPEC section 2, written from its equations:
///
/// ```text
/// z = (q(s) - x_d(s)) / lambda_1(s),  mu = -k1 T(z),  I = integral over [s - taubar_u, t] of u
/// sigma = (qd(s) + I - mu) / lambda_2(s),  u = -2 k2 T(sigma) / (lambda_2(s) (1 - sigma^2))
/// ```
struct MyPpc {
    k1: Vec<f64>,
    k2: Vec<f64>,
    pos: Vec<Funnel>,
    vel: Vec<Funnel>,
    taubar_u: f64,
    diag: Diagnostics,
}

impl ControlLaw for MyPpc {
    fn name(&self) -> &str {
        "my ppc"
    }
    fn dof(&self) -> usize {
        self.k1.len()
    }
    fn reference_time(&self, _t: f64, stamp: f64) -> f64 {
        stamp
    }
    fn uses_reference_derivatives(&self) -> bool {
        false
    }
    fn history_window(&self) -> Option<f64> {
        Some(self.taubar_u)
    }
    fn update(
        &mut self,
        x: &ControlInput<'_>,
        h: &mut CommandHistory,
        u: &mut [f64],
    ) -> StepStatus {
        let d = &mut self.diag;
        if let Err(e) = h.integral_since(x.stamp - self.taubar_u, &mut d.integral) {
            return StepStatus::History(e);
        }
        for i in 0..self.k1.len() {
            let (l1, l2) = (self.pos[i].value(x.stamp), self.vel[i].value(x.stamp));
            let z = (x.q[i] - x.q_ref[i]) / l1;
            d.position_bound[i] = l1;
            d.z[i] = z;
            let Some(tz) = transform(z) else {
                return StepStatus::FunnelLeft(Violation {
                    joint: i,
                    stage: Stage::Position,
                    value: z,
                });
            };
            let mu = -self.k1[i] * tz;
            let ev = x.qd[i] + 1.0 * d.integral[i] - mu;
            let sigma = ev / l2;
            d.velocity_bound[i] = l2;
            d.mu[i] = mu;
            d.velocity_error[i] = ev;
            d.sigma[i] = sigma;
            let Some(ts) = transform(sigma) else {
                return StepStatus::FunnelLeft(Violation {
                    joint: i,
                    stage: Stage::Velocity,
                    value: sigma,
                });
            };
            u[i] = -2.0 * self.k2[i] * ts / (l2 * (1.0 - sigma * sigma));
        }
        StepStatus::Ok
    }
    fn diagnostics(&self) -> Option<&Diagnostics> {
        Some(&self.diag)
    }
}

fn my_ppc(cfg: &Config) -> LawFactory {
    let p = cfg.ppc().expect("a PPC scenario").clone();
    LawFactory::from_fn("my ppc", move |s: &LawSetup<'_>| {
        Ok(Box::new(MyPpc {
            k1: p.k_position.clone(),
            k2: p.k_velocity.clone(),
            pos: s.position_funnel.to_vec(),
            vel: s.velocity_funnel.to_vec(),
            taubar_u: s.input_delay_bound,
            diag: Diagnostics::new(s.dof),
        }) as Box<dyn ControlLaw>)
    })
}

fn assert_same_trajectory(a: &RunResult, b: &RunResult) {
    assert_eq!(a.recorder.rows(), b.recorder.rows());
    let cols = a.recorder.columns();
    for r in 0..a.recorder.rows() {
        for (j, (x, y)) in a.recorder.row(r).iter().zip(b.recorder.row(r)).enumerate() {
            assert_eq!(x.to_bits(), y.to_bits(), "row {r}, {}: {x} vs {y}", cols[j]);
        }
    }
}

#[test]
fn the_proposed_ppc_written_outside_the_crate_is_the_built_in_run_bit_for_bit() {
    let builtin = common::load("delay1", &["sim.t_end=2"]);
    let user = builtin.with_law(my_ppc(&builtin)).unwrap();
    assert_eq!(user.scenario().controller.law.as_deref(), Some("my ppc"));
    let (a, b) = (simulate(&builtin).unwrap(), simulate(&user).unwrap());
    assert_eq!(a.metrics.status, RunStatus::Completed);
    assert_same_trajectory(&a, &b);
    assert_eq!(a.metrics.joints, b.metrics.joints);
}

#[test]
fn on_a_random_lossy_link_too() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("random.toml");
    std::fs::write(
        &path,
        r#"
name = "random-link"
[delay.state]
kind = "random"
delay = 0.004
jitter = 0.002
distribution = "pareto"
loss = 0.05
reorder = 0.05
[delay.input]
kind = "random"
delay = 0.003
jitter = 0.001
loss = 0.1
bound = 0.015
[sim]
t_end = 1.0
control_period = 0.001
"#,
    )
    .unwrap();
    let builtin = Config::load(&Source::from_file(&path).unwrap()).unwrap();
    let user = builtin.with_law(my_ppc(&builtin)).unwrap();
    let (a, b) = (simulate(&builtin).unwrap(), simulate(&user).unwrap());
    assert_same_trajectory(&a, &b);
    assert_eq!(a.metrics.link, b.metrics.link);
}

/// A law that is fine until `at`, then fails with `code` (or writes NaN on joint 2 when
/// `code == 0`).
struct Breaks {
    at: f64,
    code: i32,
}

impl ControlLaw for Breaks {
    fn name(&self) -> &str {
        "breaks"
    }
    fn dof(&self) -> usize {
        2
    }
    fn update(
        &mut self,
        x: &ControlInput<'_>,
        _: &mut CommandHistory,
        u: &mut [f64],
    ) -> StepStatus {
        // A stiff PD that keeps the arm near its reference until it breaks.
        for i in 0..2 {
            u[i] = -100.0 * (x.q[i] - x.q_ref[i]) - 20.0 * (x.qd[i] - x.qd_ref[i]);
        }
        if x.t >= self.at {
            if self.code == 0 {
                u[1] = f64::NAN;
            } else {
                return StepStatus::Failed { code: self.code };
            }
        }
        StepStatus::Ok
    }
    fn failure(&self) -> Option<&str> {
        (self.code != 0).then_some("the gain table ran out")
    }
}

#[test]
fn a_failing_or_nan_law_ends_the_run_with_a_status_and_its_reason() {
    let base = common::load("delay1", &["sim.t_end=1"]);
    for (code, want) in [(-3, "the gain table ran out"), (0, "joint 2 is NaN")] {
        let cfg = base
            .with_law(LawFactory::from_fn("breaks", move |_| {
                Ok(Box::new(Breaks { at: 0.5, code }) as Box<dyn ControlLaw>)
            }))
            .unwrap();
        let run = simulate(&cfg).unwrap();
        assert_eq!(
            run.metrics.status,
            RunStatus::ControllerFailed,
            "code {code}"
        );
        assert!(
            (run.metrics.t_stop - 0.5).abs() < 1e-12,
            "{}",
            run.metrics.t_stop
        );
        let m = run.metrics.message.clone().unwrap();
        assert!(m.contains("breaks") && m.contains(want), "{m}");
        for r in 0..run.recorder.rows() {
            assert!(run.recorder.row(r).iter().all(|x| x.is_finite()), "row {r}");
        }
    }
}

#[test]
fn a_law_whose_factory_refuses_is_a_configuration_error_naming_it() {
    let base = common::load("delay1", &["sim.t_end=1"]);
    let e = base
        .with_law(LawFactory::from_fn("picky", |_| {
            Err("needs 7 joints".into())
        }))
        .unwrap_err();
    assert!(
        e.to_string()
            .contains("picky could not be built: needs 7 joints"),
        "{e}"
    );
    let e = base
        .with_law(LawFactory::from_fn("three", |_| {
            Ok(Box::new(Breaks { at: 0.0, code: 1 }) as Box<dyn ControlLaw>)
        }))
        .map(|_| ());
    assert!(e.is_ok(), "a two-joint law fits the two-joint arm");
}

/// One tick as a probe saw it: (t, the applied command, q, the torque).
type Tick = (f64, Vec<f64>, Vec<f64>, Vec<f64>);

/// Keeps every tick's applied command, state and torque.
#[derive(Default)]
struct Ticks(Vec<Tick>);

impl Probe for Ticks {
    fn observe(&mut self, v: &TickView<'_>) {
        let x: Vec<f64> = v.q.iter().chain(v.qd).copied().collect();
        self.0.push((v.t, v.u_applied.to_vec(), x, v.f.to_vec()));
    }
}

#[test]
fn a_robot_side_driven_by_the_applied_commands_is_the_simulators_robot_bit_for_bit() {
    // With noise, a torque limit and a sampled observer: every part of the robot side.
    let cfg = common::load(
        "delay2",
        &[
            "sim.t_end=1",
            "sim.control_period=0.001",
            "sim.sampled_observer=true",
            "noise.torque_std=[0.01, 0.01]",
            "noise.seed=7",
            "robot.torque_limit=[5.0, 2.0]",
        ],
    );
    let mut sim = ppc_sim::Simulator::new(&cfg).unwrap();
    let mut ticks = Ticks::default();
    let outcome = sim.run(&mut [&mut ticks], None).unwrap();
    assert_eq!(outcome.status, RunStatus::Completed);
    let mut robot = RobotSide::new(&cfg).unwrap();
    for (k, (t, u, x, f)) in ticks.0.iter().enumerate() {
        let sensed = robot.sense();
        assert!(
            sensed
                .iter()
                .zip(x)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "k {k}: state {sensed:?} vs {x:?}"
        );
        assert!(robot.actuate(k as u64, *t, Drive::Command(u)).is_ok());
        assert!(
            robot
                .applied()
                .iter()
                .zip(f)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "k {k}: torque"
        );
        assert!(robot.integrate(cfg.dt()).is_ok());
    }
}
