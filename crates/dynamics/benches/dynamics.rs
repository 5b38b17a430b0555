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

/// `M(q) v` by the O(n) recursion (`Model::mass_times`), what the super-twisting observer
/// calls every tick.
#[divan::bench(args = ROBOTS)]
fn mass_times(b: Bencher, robot: &str) {
    let m = Model::builtin(robot).unwrap();
    let mut d = m.new_data();
    let (q, _, v) = state(m.dof());
    let mut out = vec![0.0; m.dof()];
    b.bench_local(|| {
        m.mass_times(&mut d, black_box(&q), black_box(&v), &mut out);
        black_box(out[0]);
    });
}

/// `M(q) v` the old way: CRBA, then the dense product (for comparison with `mass_times`).
#[divan::bench(args = ROBOTS)]
fn crba_then_mat_vec(b: Bencher, robot: &str) {
    let m = Model::builtin(robot).unwrap();
    let mut d = m.new_data();
    let (q, _, v) = state(m.dof());
    let mut out = vec![0.0; m.dof()];
    b.bench_local(|| {
        m.compute_mass_matrix(&mut d, black_box(&q));
        ppc_dynamics::linalg::mat_vec(&d.mass, black_box(&v), &mut out);
        black_box(out[0]);
    });
}

/// The method of `tools/pinocchio_bench.cpp`, for a like-for-like comparison with Pinocchio's
/// C++: each call takes the next of 64 states drawn uniformly in `[-1, 1]` (configuration,
/// velocity and acceleration or torque), cycling.
mod like_pinocchio {
    use super::{Bencher, Model, aba, black_box, rnea};

    const STATES: usize = 64;
    const ROBOTS: [&str; 3] = ["two_link_urdf", "ur5", "panda"];

    fn states(n: usize) -> Vec<[Vec<f64>; 3]> {
        let mut x = 0x9E37_79B9_7F4A_7C15_u64;
        let mut u = move || {
            x ^= x >> 12;
            x ^= x << 25;
            x ^= x >> 27;
            let r = x.wrapping_mul(0x2545_F491_4F6C_DD1D);
            2.0 * ((r >> 11) as f64 / (1u64 << 53) as f64) - 1.0
        };
        (0..STATES)
            .map(|_| {
                [
                    (0..n).map(|_| u()).collect(),
                    (0..n).map(|_| u()).collect(),
                    (0..n).map(|_| u()).collect(),
                ]
            })
            .collect()
    }

    #[divan::bench(args = ROBOTS)]
    fn crba(b: Bencher, robot: &str) {
        let m = Model::builtin(robot).unwrap();
        let mut d = m.new_data();
        let s = states(m.dof());
        let mut k = 0;
        b.bench_local(|| {
            k = (k + 1) % STATES;
            m.compute_mass_matrix(&mut d, black_box(&s[k][0]));
            black_box(d.mass[0]);
        });
    }

    #[divan::bench(args = ROBOTS)]
    fn mass_times(b: Bencher, robot: &str) {
        let m = Model::builtin(robot).unwrap();
        let mut d = m.new_data();
        let s = states(m.dof());
        let mut out = vec![0.0; m.dof()];
        let mut k = 0;
        b.bench_local(|| {
            k = (k + 1) % STATES;
            m.mass_times(&mut d, black_box(&s[k][0]), black_box(&s[k][2]), &mut out);
            black_box(out[0]);
        });
    }

    #[divan::bench(args = ROBOTS)]
    fn rnea_inverse_dynamics(b: Bencher, robot: &str) {
        let m = Model::builtin(robot).unwrap();
        let mut d = m.new_data();
        let s = states(m.dof());
        let mut k = 0;
        b.bench_local(|| {
            k = (k + 1) % STATES;
            black_box(rnea(&m, &mut d, black_box(&s[k][0]), &s[k][1], &s[k][2])[0]);
        });
    }

    #[divan::bench(args = ROBOTS)]
    fn aba_forward_dynamics(b: Bencher, robot: &str) {
        let m = Model::builtin(robot).unwrap();
        let mut d = m.new_data();
        let s = states(m.dof());
        let mut k = 0;
        b.bench_local(|| {
            k = (k + 1) % STATES;
            black_box(aba(&m, &mut d, black_box(&s[k][0]), &s[k][1], &s[k][2])[0]);
        });
    }
}
