//! Per-call timings of the dynamics algorithms (divan): `cargo bench -p ppc-dynamics`.
//!
//! Robots: the closed-form two-link arm (`two_link`), the same arm as a URDF chain
//! (`two_link_urdf`), the UR5-kind 6-DOF arm (`ur5`) and the Panda-kind 7-DOF arm (`panda`).
//! States are fixed, non-trivial values; each timed call writes into a pre-built `Data`.

use divan::{Bencher, black_box};
use ppc_dynamics::{Model, aba, crba_forward_dynamics, rnea};

fn main() {
    divan::main();
}

const ROBOTS: [&str; 4] = ["two_link", "two_link_urdf", "ur5", "panda"];

/// A fixed state of `n` joints: `(q, qd, qdd or tau)`.
fn state(n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let q = (0..n).map(|i| 0.3 + 0.41 * i as f64).collect();
    let qd = (0..n).map(|i| -0.7 + 0.29 * i as f64).collect();
    let x = (0..n).map(|i| 1.1 - 0.53 * i as f64).collect();
    (q, qd, x)
}

#[divan::bench(args = ROBOTS)]
fn rnea_inverse_dynamics(b: Bencher, robot: &str) {
    let m = Model::builtin(robot).unwrap();
    let mut d = m.new_data();
    let (q, qd, qdd) = state(m.dof());
    b.bench_local(|| {
        black_box(rnea(&m, &mut d, black_box(&q), black_box(&qd), black_box(&qdd))[0]);
    });
}

#[divan::bench(args = ROBOTS)]
fn crba_mass_matrix(b: Bencher, robot: &str) {
    let m = Model::builtin(robot).unwrap();
    let mut d = m.new_data();
    let (q, _, _) = state(m.dof());
    b.bench_local(|| {
        m.compute_mass_matrix(&mut d, black_box(&q));
        black_box(d.mass[0]);
    });
}

#[divan::bench(args = ROBOTS)]
fn aba_forward_dynamics(b: Bencher, robot: &str) {
    let m = Model::builtin(robot).unwrap();
    let mut d = m.new_data();
    let (q, qd, tau) = state(m.dof());
    b.bench_local(|| {
        black_box(aba(&m, &mut d, black_box(&q), black_box(&qd), black_box(&tau))[0]);
    });
}

#[divan::bench(args = ROBOTS)]
fn crba_cholesky_forward_dynamics(b: Bencher, robot: &str) {
    let m = Model::builtin(robot).unwrap();
    let mut d = m.new_data();
    let (q, qd, tau) = state(m.dof());
    b.bench_local(|| {
        black_box(
            crba_forward_dynamics(&m, &mut d, black_box(&q), black_box(&qd), black_box(&tau))[0],
        );
    });
}

#[divan::bench(args = ROBOTS)]
fn coriolis_matrix(b: Bencher, robot: &str) {
    let m = Model::builtin(robot).unwrap();
    let mut d = m.new_data();
    let (q, qd, _) = state(m.dof());
    b.bench_local(|| {
        m.compute_coriolis(&mut d, black_box(&q), black_box(&qd));
        black_box(d.coriolis[0]);
    });
}

#[divan::bench(args = ROBOTS)]
fn nle(b: Bencher, robot: &str) {
    let m = Model::builtin(robot).unwrap();
    let mut d = m.new_data();
    let (q, qd, _) = state(m.dof());
    b.bench_local(|| {
        m.compute_nle(&mut d, black_box(&q), black_box(&qd));
        black_box(d.nle[0]);
    });
}

#[divan::bench(args = ROBOTS)]
fn gravity(b: Bencher, robot: &str) {
    let m = Model::builtin(robot).unwrap();
    let mut d = m.new_data();
    let (q, _, _) = state(m.dof());
    b.bench_local(|| {
        m.compute_gravity(&mut d, black_box(&q));
        black_box(d.gravity[0]);
    });
}
