//! Oracles for the closed-form two-link model: hand-computed values, finite differences,
//! the skew-symmetry of `Mdot - 2C`, `G = dV/dq`, and energy conservation.

use super::*;

/// Small deterministic generator for test states (xorshift64*), uniform in `[lo, hi)`.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        lo + (hi - lo) * ((x >> 11) as f64 / (1u64 << 53) as f64)
    }
}

fn paper() -> Model {
    Model::two_link(TwoLinkParams::PAPER).unwrap()
}

#[test]
fn spec_check_values_at_zero() {
    let m = paper();
    let mut d = m.new_data();
    m.compute_mass_matrix(&mut d, &[0.3, 0.0]);
    let want = [1.157, 0.425, 0.425, 0.405];
    for (a, b) in d.mass.iter().zip(want) {
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }
    m.compute_gravity(&mut d, &[0.0, 0.0]);
    assert!((d.gravity[0] - 4.0221).abs() < 1e-12);
    assert!((d.gravity[1] - 0.4905).abs() < 1e-12);
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let m = paper();
    let mut d = m.new_data();
    let mut rng = Rng(7);
    for _ in 0..1000 {
        let q = [rng.uniform(-6.0, 6.0), rng.uniform(-6.0, 6.0)];
        m.compute_mass_matrix(&mut d, &q);
        let (a, b, c, e) = (d.mass[0], d.mass[1], d.mass[2], d.mass[3]);
        assert_eq!(b, c);
        assert!(a > 0.0 && a * e - b * c > 0.0, "not PD at {q:?}");
    }
}

#[test]
fn mdot_minus_two_c_is_skew_symmetric() {
    // Mdot by central difference along q(t) = q + t qd: dM/dt = sum_k dM/dq_k qd_k.
    let m = paper();
    let mut d = m.new_data();
    let mut rng = Rng(11);
    let h = 1e-6;
    for _ in 0..200 {
        let q = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
        let qd = [rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)];
        m.compute_mass_matrix(&mut d, &[q[0] + h * qd[0], q[1] + h * qd[1]]);
        let plus = d.mass.clone();
        m.compute_mass_matrix(&mut d, &[q[0] - h * qd[0], q[1] - h * qd[1]]);
        let minus = d.mass.clone();
        m.compute_coriolis(&mut d, &q, &qd);
        let mut s = [0.0; 4];
        for k in 0..4 {
            s[k] = (plus[k] - minus[k]) / (2.0 * h) - 2.0 * d.coriolis[k];
        }
        assert!(s[0].abs() < 1e-8 && s[3].abs() < 1e-8, "diagonal {s:?}");
        assert!((s[1] + s[2]).abs() < 1e-8, "not skew: {s:?}");
    }
}

#[test]
fn literal_inertia_breaks_skew_symmetry() {
    // The switch must change something observable: with the literal reading the printed C is
    // no longer the Christoffel matrix of M.
    let p = TwoLinkParams {
        inertia: InertiaConvention::Literal,
        ..TwoLinkParams::PAPER
    };
    let m = Model::two_link(p).unwrap();
    let mut d = m.new_data();
    let (q, qd, h) = ([0.4, 0.9], [1.0, 2.0], 1e-6);
    m.compute_mass_matrix(&mut d, &[q[0] + h * qd[0], q[1] + h * qd[1]]);
    let plus = d.mass.clone();
    m.compute_mass_matrix(&mut d, &[q[0] - h * qd[0], q[1] - h * qd[1]]);
    let minus = d.mass.clone();
    m.compute_coriolis(&mut d, &q, &qd);
    let s0 = (plus[0] - minus[0]) / (2.0 * h) - 2.0 * d.coriolis[0];
    assert!(s0.abs() > 1e-3, "literal M11 should not match C: {s0}");
}

#[test]
fn nle_equals_c_qd_plus_g() {
    let m = paper();
    let mut d = m.new_data();
    let mut rng = Rng(3);
    for _ in 0..100 {
        let q = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
        let qd = [rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)];
        m.compute_coriolis(&mut d, &q, &qd);
        m.compute_gravity(&mut d, &q);
        m.compute_nle(&mut d, &q, &qd);
        for i in 0..2 {
            let cq = d.coriolis[2 * i] * qd[0] + d.coriolis[2 * i + 1] * qd[1];
            assert!((d.nle[i] - cq - d.gravity[i]).abs() < 1e-12);
        }
    }
}

#[test]
fn gravity_is_the_gradient_of_potential_energy() {
    let m = paper();
    let mut d = m.new_data();
    let (q, h) = ([0.7, -1.2], 1e-6);
    m.compute_gravity(&mut d, &q);
    for k in 0..2 {
        let mut qp = q;
        let mut qm = q;
        qp[k] += h;
        qm[k] -= h;
        let fd = (m.potential_energy(&qp) - m.potential_energy(&qm)) / (2.0 * h);
        assert!(
            (fd - d.gravity[k]).abs() < 1e-8,
            "joint {k}: {fd} vs {}",
            d.gravity[k]
        );
    }
}

#[test]
fn forward_dynamics_inverts_inverse_dynamics_and_mass_solve_agrees() {
    let m = paper();
    let mut d = m.new_data();
    let mut rng = Rng(5);
    for _ in 0..100 {
        let q = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
        let qd = [rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)];
        let qdd = [rng.uniform(-10.0, 10.0), rng.uniform(-10.0, 10.0)];
        // tau = M qdd + nle
        let mut tau = [0.0; 2];
        m.mass_times(&mut d, &q, &qdd, &mut tau);
        m.compute_nle(&mut d, &q, &qd);
        tau[0] += d.nle[0];
        tau[1] += d.nle[1];
        let a = m.forward_dynamics(&mut d, &q, &qd, &tau).to_vec();
        let mut b = [0.0; 2];
        let rhs = [tau[0] - d.nle[0], tau[1] - d.nle[1]];
        m.mass_solve(&mut d, &q, &rhs, &mut b);
        for i in 0..2 {
            assert!((a[i] - qdd[i]).abs() < 1e-10, "{a:?} vs {qdd:?}");
            assert!((b[i] - qdd[i]).abs() < 1e-10, "{b:?} vs {qdd:?}");
        }
    }
}

/// One classical Runge-Kutta step of the free arm (`tau = 0`).
fn rk4(m: &Model, d: &mut Data, q: &mut [f64; 2], qd: &mut [f64; 2], dt: f64) {
    let mut f = |q: [f64; 2], v: [f64; 2]| {
        let a = m.forward_dynamics(d, &q, &v, &[0.0, 0.0]);
        [a[0], a[1]]
    };
    let add = |x: [f64; 2], k: [f64; 2], s: f64| [x[0] + s * k[0], x[1] + s * k[1]];
    let (x0, v0) = (*q, *qd);
    let a1 = f(x0, v0);
    let (x1, v1) = (add(x0, v0, dt / 2.0), add(v0, a1, dt / 2.0));
    let a2 = f(x1, v1);
    let (x2, v2) = (add(x0, v1, dt / 2.0), add(v0, a2, dt / 2.0));
    let a3 = f(x2, v2);
    let (x3, v3) = (add(x0, v2, dt), add(v0, a3, dt));
    let a4 = f(x3, v3);
    for i in 0..2 {
        q[i] = x0[i] + dt / 6.0 * (v0[i] + 2.0 * v1[i] + 2.0 * v2[i] + v3[i]);
        qd[i] = v0[i] + dt / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
    }
}

#[test]
fn energy_is_conserved_in_free_motion() {
    // tau = d = 0: with and without gravity, kinetic + potential stays constant. The bound
    // (1e-9 relative over 20 s at dt = 1e-3) is the RK4 truncation error, O(dt^4); a wrong
    // Coriolis term drifts by orders of magnitude more.
    for g in [0.0, 9.81] {
        let m = Model::two_link(TwoLinkParams {
            g,
            ..TwoLinkParams::PAPER
        })
        .unwrap();
        let mut d = m.new_data();
        let (mut q, mut qd) = ([0.3, -0.8], [2.0, -3.0]);
        let e0 = m.kinetic_energy(&mut d, &q, &qd) + m.potential_energy(&q);
        let mut worst: f64 = 0.0;
        for _ in 0..20_000 {
            rk4(&m, &mut d, &mut q, &mut qd, 1e-3);
            let e = m.kinetic_energy(&mut d, &q, &qd) + m.potential_energy(&q);
            worst = worst.max((e - e0).abs() / e0.abs());
        }
        assert!(worst < 1e-9, "g = {g}: relative energy drift {worst:e}");
    }
}

#[test]
fn bad_parameters_are_refused_with_their_name() {
    let p = TwoLinkParams {
        m2: -0.5,
        ..TwoLinkParams::PAPER
    };
    let err = Model::two_link(p).unwrap_err();
    assert!(err.to_string().contains("m2"), "{err}");
}
