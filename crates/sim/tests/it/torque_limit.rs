//! `robot.torque_limit`: the drive saturates the applied torque `F = u_applied - d_hat` (the
//! disturbance acts outside the drive), against a closed form and a hand check of every tick.

use crate::common;
use ppc_sim::{Config, Source, simulate};

fn load(text: &str) -> Config {
    let source = Source {
        name: "test.toml".into(),
        text: text.into(),
        overrides: Vec::new(),
        dir: None,
    };
    Config::load(&source).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn a_saturated_pendulum_follows_the_constant_torque_closed_form() {
    // The URDF two-link arm with joint 2 locked, no gravity: one joint of constant inertia M
    // and no Coriolis term. PD towards q = 1 rad with kp = 400 asks for ~400 N m; the drive
    // gives L = 2 N m throughout, so from rest q(t) = L t^2 / (2 M) exactly (RK4 is exact for
    // a constant acceleration).
    let cfg = load(
        r#"
[robot]
kind = "two_link_urdf"
lock = { joint2 = 0.0 }
g = 0.0
torque_limit = 2.0
[initial]
q = [0.0]
qd = [0.0]
[reference]
amplitude = [0.0]
frequency_hz = [0.0]
phase = [0.0]
offset = [1.0]
[disturbance]
amplitude = [0.0]
frequency_hz = [0.0]
phase = [0.0]
offset = [0.0]
[controller]
kind = "pd_gravity"
kp = [400.0]
kd = [1.0]
k_position = [2.0]
k_velocity = [25.0]
[observer]
kind = "none"
[sim]
t_end = 0.2
record_every = 1
"#,
    );
    let model = cfg.robot();
    let mut data = model.new_data();
    model.compute_mass_matrix(&mut data, &[0.0]);
    let inertia = data.mass[0];
    assert!(inertia > 0.5, "{inertia}");
    let run = simulate(&cfg).unwrap();
    let (t, q, u, f) = (
        run.recorder.column("t").unwrap(),
        run.recorder.column("q_1").unwrap(),
        run.recorder.column("u_1").unwrap(),
        run.recorder.column("f_1").unwrap(),
    );
    for k in 0..t.len() {
        let closed = 2.0 * t[k] * t[k] / (2.0 * inertia);
        assert!(
            (q[k] - closed).abs() < 1e-12,
            "t = {}: q = {}, closed form {closed}",
            t[k],
            q[k]
        );
        assert!(u[k] > 300.0, "the law asks for much more: {}", u[k]);
        assert_eq!(f[k], 2.0, "the drive applies its limit");
    }
    // 2000 integrated steps of 1e-4 s, all saturated.
    let j = &run.metrics.joints[0];
    assert!((j.saturated_time.unwrap() - 0.2).abs() < 1e-12, "{j:?}");
    assert_eq!(j.max_abs_torque, 2.0);
    assert!(j.max_abs_command > 300.0);
}

#[test]
fn the_drive_saturates_u_applied_minus_d_hat_at_every_tick() {
    // The paper's Delay 1 (8 ms both ways, so u_applied(t) = u(t - 8 ms), the command row 80
    // ticks back), the observer on, limits of 5 and 0.5 N m: the PPC asks for more early on.
    let cfg = common::load(
        "delay1",
        &[
            "robot.torque_limit=[5.0, 0.5]",
            "sim.t_end=1",
            "sim.record_every=1",
        ],
    );
    let run = simulate(&cfg).unwrap();
    let limit = [5.0, 0.5];
    let rows = run.recorder.rows();
    let last_integrated = rows - 1; // the last row does not integrate
    for (i, &l) in limit.iter().enumerate() {
        let j = i + 1;
        let col = |c: &str| run.recorder.column(&format!("{c}_{j}")).unwrap();
        let (u, f, d_hat) = (col("u"), col("f"), col("d_hat"));
        let mut saturated = 0u64;
        for k in 0..rows {
            let applied = if k >= 80 { u[k - 80] } else { 0.0 };
            let demand = applied - d_hat[k];
            assert_eq!(f[k], demand.clamp(-l, l), "joint {j} tick {k}");
            if demand.abs() > l && k < last_integrated {
                saturated += 1;
            }
        }
        let m = &run.metrics.joints[i];
        assert!(saturated > 0, "joint {j} never saturated");
        assert!(
            (m.saturated_time.unwrap() - saturated as f64 * 1e-4).abs() < 1e-12,
            "joint {j}: {:?} vs {saturated} ticks",
            m.saturated_time
        );
        assert!(m.max_abs_torque <= l);
    }
    // Without the limit the same scenario applies more torque and reports no saturation.
    let free = simulate(&common::load(
        "delay1",
        &["sim.t_end=1", "sim.record_every=1"],
    ))
    .unwrap();
    assert!(free.metrics.joints[0].max_abs_torque > 5.0);
    assert_eq!(free.metrics.joints[0].saturated_time, None);
}
