//! The algorithms as each other's oracles, on every shipped robot and the test chain:
//! CRBA columns from RNEA differences, ABA vs RNEA and vs CRBA + Cholesky, `Mdot = C + C^T`,
//! `C` equal to the Christoffel symbols of a finite-differenced `M`, `G = dV/dq`,
//! `nle = C qd + G`, energy conservation, the URDF two-link arm equal to the closed form, and
//! the effect of mass scaling and of the gravity setting.

use crate::common;
use common::{Rng, all_models, assert_close, chains};
use ppc_dynamics::{Data, Model, TwoLinkParams, aba, crba_forward_dynamics, rnea};

#[test]
fn each_mass_matrix_column_is_an_rnea_difference() {
    // M e_i = rnea(q, 0, e_i) - rnea(q, 0, 0)
    let mut rng = Rng(1);
    for m in all_models() {
        let n = m.dof();
        let mut d = m.new_data();
        for _ in 0..20 {
            let q = rng.vec(n, -3.0, 3.0);
            let zero = vec![0.0; n];
            m.compute_mass_matrix(&mut d, &q);
            let g = rnea(&m, &mut d, &q, &zero, &zero).to_vec();
            for i in 0..n {
                let mut e = zero.clone();
                e[i] = 1.0;
                let col: Vec<f64> = rnea(&m, &mut d, &q, &zero, &e)
                    .iter()
                    .zip(&g)
                    .map(|(a, b)| a - b)
                    .collect();
                let want: Vec<f64> = (0..n).map(|r| d.mass[r * n + i]).collect();
                assert_close(&format!("{} M column {i}", m.name()), &col, &want, 1e-12);
            }
        }
    }
}

#[test]
fn mass_times_equals_the_mass_matrix_times_the_vector() {
    // The O(n) recursion against CRBA's M(q) times v, on every model (the closed form
    // included) and every real file of tests/fixtures/real.
    let mut rng = Rng(5);
    let mut models: Vec<Model> = all_models();
    models.extend(common::real_cases().into_iter().map(|c| c.2));
    for m in models {
        let n = m.dof();
        let mut d = m.new_data();
        let (mut out, mut want) = (vec![0.0; n], vec![0.0; n]);
        for _ in 0..50 {
            let (q, v) = (rng.vec(n, -3.0, 3.0), rng.vec(n, -5.0, 5.0));
            m.compute_mass_matrix(&mut d, &q);
            ppc_dynamics::linalg::mat_vec(&d.mass, &v, &mut want);
            m.mass_times(&mut d, &q, &v, &mut out);
            assert_close(&format!("{} mass_times", m.name()), &out, &want, 1e-12);
        }
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let mut rng = Rng(2);
    for m in all_models() {
        let n = m.dof();
        let mut d = m.new_data();
        let mut out = vec![0.0; n];
        for _ in 0..50 {
            let q = rng.vec(n, -3.0, 3.0);
            let v = rng.vec(n, -1.0, 1.0);
            m.compute_mass_matrix(&mut d, &q);
            for i in 0..n {
                for j in 0..n {
                    assert_eq!(d.mass[i * n + j], d.mass[j * n + i], "{}", m.name());
                }
            }
            m.mass_times(&mut d, &q, &v, &mut out);
            let vmv: f64 = out.iter().zip(&v).map(|(a, b)| a * b).sum();
            assert!(vmv > 0.0, "{}: v^T M v = {vmv}", m.name());
        }
    }
}

#[test]
fn forward_dynamics_inverts_inverse_dynamics() {
    let mut rng = Rng(3);
    for m in all_models() {
        let n = m.dof();
        let mut d = m.new_data();
        for _ in 0..50 {
            let (q, qd, qdd) = (
                rng.vec(n, -3.0, 3.0),
                rng.vec(n, -2.0, 2.0),
                rng.vec(n, -5.0, 5.0),
            );
            let tau = rnea(&m, &mut d, &q, &qd, &qdd).to_vec();
            let a = m.forward_dynamics(&mut d, &q, &qd, &tau).to_vec();
            assert_close(&format!("{} aba(rnea)", m.name()), &a, &qdd, 1e-9);
            let b = crba_forward_dynamics(&m, &mut d, &q, &qd, &tau).to_vec();
            assert_close(&format!("{} crba_fd(rnea)", m.name()), &b, &qdd, 1e-9);
        }
    }
}

#[test]
fn aba_agrees_with_crba_and_cholesky() {
    let mut rng = Rng(4);
    for m in all_models() {
        let n = m.dof();
        let mut d = m.new_data();
        for _ in 0..50 {
            let (q, qd, tau) = (
                rng.vec(n, -3.0, 3.0),
                rng.vec(n, -2.0, 2.0),
                rng.vec(n, -20.0, 20.0),
            );
            let a = aba(&m, &mut d, &q, &qd, &tau).to_vec();
            let b = crba_forward_dynamics(&m, &mut d, &q, &qd, &tau).to_vec();
            assert_close(&format!("{} aba vs crba+cholesky", m.name()), &a, &b, 1e-9);
            // and the documented equivalent: mass_solve(tau - nle)
            m.compute_nle(&mut d, &q, &qd);
            let rhs: Vec<f64> = tau.iter().zip(&d.nle).map(|(t, h)| t - h).collect();
            let mut c = vec![0.0; n];
            m.mass_solve(&mut d, &q, &rhs, &mut c);
            assert_close(&format!("{} aba vs mass_solve", m.name()), &a, &c, 1e-9);
        }
    }
}

#[test]
fn nle_is_c_qd_plus_g_and_both_are_rnea_special_cases() {
    let mut rng = Rng(5);
    for m in all_models() {
        let n = m.dof();
        let mut d = m.new_data();
        let zero = vec![0.0; n];
        for _ in 0..50 {
            let (q, qd) = (rng.vec(n, -3.0, 3.0), rng.vec(n, -2.0, 2.0));
            m.compute_coriolis(&mut d, &q, &qd);
            m.compute_gravity(&mut d, &q);
            m.compute_nle(&mut d, &q, &qd);
            let cqg: Vec<f64> = (0..n)
                .map(|i| (0..n).map(|j| d.coriolis[i * n + j] * qd[j]).sum::<f64>() + d.gravity[i])
                .collect();
            assert_close(&format!("{} nle = C qd + G", m.name()), &d.nle, &cqg, 1e-10);
            let (nle, g) = (d.nle.clone(), d.gravity.clone());
            assert_close(
                "nle = rnea(q, qd, 0)",
                rnea(&m, &mut d, &q, &qd, &zero),
                &nle,
                1e-12,
            );
            assert_close(
                "G = rnea(q, 0, 0)",
                rnea(&m, &mut d, &q, &zero, &zero),
                &g,
                1e-12,
            );
        }
    }
}

fn mass_at(m: &Model, d: &mut Data, q: &[f64]) -> Vec<f64> {
    m.compute_mass_matrix(d, q);
    d.mass.clone()
}

#[test]
fn mdot_equals_c_plus_c_transpose() {
    // Central difference of M along q(t) = q + t qd: Mdot = sum_k dM/dq_k qd_k.
    let mut rng = Rng(6);
    let h = 1e-6;
    for m in all_models() {
        let n = m.dof();
        let mut d = m.new_data();
        for _ in 0..20 {
            let (q, qd) = (rng.vec(n, -3.0, 3.0), rng.vec(n, -2.0, 2.0));
            let qp: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + h * b).collect();
            let qm: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a - h * b).collect();
            let (mp, mm) = (mass_at(&m, &mut d, &qp), mass_at(&m, &mut d, &qm));
            m.compute_coriolis(&mut d, &q, &qd);
            let mdot: Vec<f64> = mp
                .iter()
                .zip(&mm)
                .map(|(a, b)| (a - b) / (2.0 * h))
                .collect();
            let cct: Vec<f64> = (0..n * n)
                .map(|k| d.coriolis[k] + d.coriolis[(k % n) * n + k / n])
                .collect();
            assert_close(&format!("{} Mdot = C + C^T", m.name()), &cct, &mdot, 1e-7);
        }
    }
}

#[test]
fn coriolis_matrix_is_the_christoffel_matrix_of_m() {
    // C_ij = sum_k (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) qd_k / 2, with dM/dq_k by central
    // differences. This pins the particular C (not just any C with C qd right).
    let mut rng = Rng(7);
    let h = 1e-6;
    for m in all_models() {
        let n = m.dof();
        let mut d = m.new_data();
        for _ in 0..5 {
            let (q, qd) = (rng.vec(n, -3.0, 3.0), rng.vec(n, -2.0, 2.0));
            let dm: Vec<Vec<f64>> = (0..n)
                .map(|k| {
                    let (mut qp, mut qm) = (q.clone(), q.clone());
                    qp[k] += h;
                    qm[k] -= h;
                    let (a, b) = (mass_at(&m, &mut d, &qp), mass_at(&m, &mut d, &qm));
                    a.iter().zip(&b).map(|(x, y)| (x - y) / (2.0 * h)).collect()
                })
                .collect();
            let mut want = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    want[i * n + j] = (0..n)
                        .map(|k| {
                            0.5 * (dm[k][i * n + j] + dm[j][i * n + k] - dm[i][j * n + k]) * qd[k]
                        })
                        .sum();
                }
            }
            m.compute_coriolis(&mut d, &q, &qd);
            assert_close(
                &format!("{} C = Christoffel", m.name()),
                &d.coriolis,
                &want,
                1e-7,
            );
        }
    }
}

#[test]
fn gravity_is_the_gradient_of_potential_energy() {
    let mut rng = Rng(8);
    let h = 1e-6;
    for m in all_models() {
        let n = m.dof();
        let mut d = m.new_data();
        for _ in 0..10 {
            let q = rng.vec(n, -3.0, 3.0);
            m.compute_gravity(&mut d, &q);
            let fd: Vec<f64> = (0..n)
                .map(|k| {
                    let (mut qp, mut qm) = (q.clone(), q.clone());
                    qp[k] += h;
                    qm[k] -= h;
                    (m.potential_energy(&qp) - m.potential_energy(&qm)) / (2.0 * h)
                })
                .collect();
            assert_close(&format!("{} G = dV/dq", m.name()), &d.gravity, &fd, 1e-7);
        }
    }
}

/// One classical Runge-Kutta step of the free arm (`tau = 0`).
fn rk4(m: &Model, d: &mut Data, q: &mut [f64], qd: &mut [f64], dt: f64) {
    let n = q.len();
    let zero = vec![0.0; n];
    let mut f = |x: &[f64], v: &[f64]| m.forward_dynamics(d, x, v, &zero).to_vec();
    let add = |x: &[f64], k: &[f64], s: f64| -> Vec<f64> {
        x.iter().zip(k).map(|(a, b)| a + s * b).collect()
    };
    let (x0, v0) = (q.to_vec(), qd.to_vec());
    let a1 = f(&x0, &v0);
    let (x1, v1) = (add(&x0, &v0, dt / 2.0), add(&v0, &a1, dt / 2.0));
    let a2 = f(&x1, &v1);
    let (x2, v2) = (add(&x0, &v1, dt / 2.0), add(&v0, &a2, dt / 2.0));
    let a3 = f(&x2, &v2);
    let (x3, v3) = (add(&x0, &v2, dt), add(&v0, &a3, dt));
    let a4 = f(&x3, &v3);
    for i in 0..n {
        q[i] = x0[i] + dt / 6.0 * (v0[i] + 2.0 * v1[i] + 2.0 * v2[i] + v3[i]);
        qd[i] = v0[i] + dt / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
    }
}

fn energy(m: &Model, d: &mut Data, q: &[f64], qd: &[f64]) -> f64 {
    m.kinetic_energy(d, q, qd) + m.potential_energy(q)
}

/// Largest relative energy error over `steps` RK4 steps of `dt` from a seeded state.
fn energy_drift(m: &Model, dt: f64, steps: usize) -> f64 {
    let n = m.dof();
    let mut d = m.new_data();
    let mut rng = Rng(9);
    let mut q = rng.vec(n, -1.0, 1.0);
    let mut qd = rng.vec(n, -1.0, 1.0);
    let e0 = energy(m, &mut d, &q, &qd);
    let scale = m.kinetic_energy(&mut d, &q, &qd).max(e0.abs());
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        rk4(m, &mut d, &mut q, &mut qd, dt);
        worst = worst.max((energy(m, &mut d, &q, &qd) - e0).abs() / scale);
    }
    worst
}

#[test]
fn energy_is_conserved_in_free_gravity_free_motion() {
    // tau = 0, g = 0, no damping: the kinetic energy is constant. RK4 at dt = 1e-3 over 3 s;
    // the bound 1e-10 (relative) is about 20x the largest drift observed (5e-12, UR5); a wrong
    // velocity-product term in the forward dynamics drifts by orders of magnitude more.
    for m in chains() {
        let m = m.with_gravity([0.0, 0.0, 0.0]).unwrap();
        let worst = energy_drift(&m, 1e-3, 3000);
        assert!(
            worst < 1e-10,
            "{}: relative energy drift {worst:e}",
            m.name()
        );
    }
}

#[test]
fn energy_error_under_gravity_is_rk4_truncation_only() {
    // With gravity the arms swing fast and RK4's O(dt^4) error shows (up to 7e-6 relative
    // at dt = 1e-3 over 3 s for the light planar3). Energy is still conserved by the true
    // dynamics iff the error converges at fourth order: halving dt must shrink it by about
    // 16 (we require > 8); an inconsistent G or C would leave an O(1) error.
    for m in chains() {
        let coarse = energy_drift(&m, 1e-3, 1000);
        let fine = energy_drift(&m, 5e-4, 2000);
        assert!(coarse < 1e-5, "{}: drift {coarse:e}", m.name());
        assert!(
            fine < 1e-12 || coarse / fine > 8.0,
            "{}: drift {coarse:e} -> {fine:e}",
            m.name()
        );
    }
}

#[test]
fn urdf_two_link_equals_the_closed_form() {
    let closed = Model::two_link(TwoLinkParams::PAPER).unwrap();
    let urdf = Model::builtin("two_link_urdf").unwrap();
    assert_eq!(urdf.dof(), 2);
    let (mut dc, mut du) = (closed.new_data(), urdf.new_data());
    let mut rng = Rng(10);
    for _ in 0..200 {
        let (q, qd, x) = (
            rng.vec(2, -6.0, 6.0),
            rng.vec(2, -5.0, 5.0),
            rng.vec(2, -10.0, 10.0),
        );
        closed.compute_mass_matrix(&mut dc, &q);
        urdf.compute_mass_matrix(&mut du, &q);
        assert_close("M", &du.mass, &dc.mass, 1e-12);
        closed.compute_coriolis(&mut dc, &q, &qd);
        urdf.compute_coriolis(&mut du, &q, &qd);
        assert_close("C", &du.coriolis, &dc.coriolis, 1e-12);
        closed.compute_gravity(&mut dc, &q);
        urdf.compute_gravity(&mut du, &q);
        assert_close("G", &du.gravity, &dc.gravity, 1e-12);
        closed.compute_nle(&mut dc, &q, &qd);
        urdf.compute_nle(&mut du, &q, &qd);
        assert_close("nle", &du.nle, &dc.nle, 1e-12);
        let a = closed.forward_dynamics(&mut dc, &q, &qd, &x).to_vec();
        assert_close(
            "qdd",
            urdf.forward_dynamics(&mut du, &q, &qd, &x),
            &a,
            1e-12,
        );
        let t = rnea(&closed, &mut dc, &q, &qd, &x).to_vec();
        assert_close("rnea", rnea(&urdf, &mut du, &q, &qd, &x), &t, 1e-12);
        let v = closed.potential_energy(&q);
        assert!((urdf.potential_energy(&q) - v).abs() < 1e-12, "V");
    }
}

#[test]
fn scaling_every_link_scales_m_c_and_g() {
    // The dynamics are linear in the inertial parameters: scaling every moving link by s
    // scales M, C and G by s.
    let s = 1.7;
    let mut rng = Rng(11);
    for m in all_models() {
        let mut scaled = m.clone();
        for l in m.movable_link_names() {
            scaled = scaled.with_mass_scale(&l, s).unwrap();
        }
        let n = m.dof();
        let (mut d, mut ds) = (m.new_data(), scaled.new_data());
        let (q, qd) = (rng.vec(n, -3.0, 3.0), rng.vec(n, -2.0, 2.0));
        m.compute_mass_matrix(&mut d, &q);
        scaled.compute_mass_matrix(&mut ds, &q);
        let want: Vec<f64> = d.mass.iter().map(|x| s * x).collect();
        assert_close(&format!("{} s M", m.name()), &ds.mass, &want, 1e-12);
        m.compute_coriolis(&mut d, &q, &qd);
        scaled.compute_coriolis(&mut ds, &q, &qd);
        let want: Vec<f64> = d.coriolis.iter().map(|x| s * x).collect();
        assert_close(&format!("{} s C", m.name()), &ds.coriolis, &want, 1e-12);
        m.compute_gravity(&mut d, &q);
        scaled.compute_gravity(&mut ds, &q);
        let want: Vec<f64> = d.gravity.iter().map(|x| s * x).collect();
        assert_close(&format!("{} s G", m.name()), &ds.gravity, &want, 1e-12);
        // Body scaling of every body is the same thing.
        let mut by_body = m.clone();
        for b in 0..n {
            by_body = by_body.with_body_mass_scale(b, s).unwrap();
        }
        let mut db = by_body.new_data();
        by_body.compute_mass_matrix(&mut db, &q);
        scaled.compute_mass_matrix(&mut ds, &q);
        assert_close(
            &format!("{} body scale", m.name()),
            &db.mass,
            &ds.mass,
            1e-12,
        );
    }
}

#[test]
fn scaling_one_link_changes_only_its_body_mass() {
    let m = Model::builtin("planar3").unwrap();
    let before: Vec<f64> = (0..3).map(|i| m.body_mass(i)).collect();
    assert!(
        (before[2] - (0.6 + 0.25)).abs() < 1e-15,
        "tool merged into link3: {before:?}"
    );
    let s = m.clone().with_mass_scale("tool", 3.0).unwrap();
    assert_eq!(s.body_mass(0), before[0]);
    assert_eq!(s.body_mass(1), before[1]);
    assert!((s.body_mass(2) - (0.6 + 0.75)).abs() < 1e-15);
    assert_ne!(s, m);
    // The closed form scales m_i and I_i.
    let c = Model::builtin("two_link")
        .unwrap()
        .with_mass_scale("link2", 2.0)
        .unwrap();
    let p = c.two_link_params().unwrap();
    assert_eq!((p.m2, p.i2), (1.0, 0.8));
    assert_eq!((p.m1, p.i1), (0.8, 0.6));
}

#[test]
fn bad_mass_scale_requests_are_refused() {
    let m = Model::builtin("ur5").unwrap();
    let err = m
        .clone()
        .with_mass_scale("no_such_link", 2.0)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("no_such_link") && err.contains("wrist_3_link"),
        "{err}"
    );
    // A link fixed to the base does not move: not scalable.
    let err = m
        .clone()
        .with_mass_scale("base_link", 2.0)
        .unwrap_err()
        .to_string();
    assert!(err.contains("base_link"), "{err}");
    for f in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = m
            .clone()
            .with_mass_scale("forearm_link", f)
            .unwrap_err()
            .to_string();
        assert!(err.contains("mass scale factor"), "{err}");
    }
    let err = m.with_body_mass_scale(6, 2.0).unwrap_err().to_string();
    assert!(err.contains("body index"), "{err}");
}

#[test]
fn gravity_setting_scales_and_rotates_g() {
    let mut rng = Rng(12);
    for m in chains() {
        assert_eq!(m.gravity_vector(), [0.0, 0.0, -9.81]);
        let n = m.dof();
        let q = rng.vec(n, -3.0, 3.0);
        let mut d = m.new_data();
        m.compute_gravity(&mut d, &q);
        let g0 = d.gravity.clone();
        let off = m.clone().with_gravity([0.0, 0.0, 0.0]).unwrap();
        off.compute_gravity(&mut d, &q);
        assert!(
            d.gravity.iter().all(|x| *x == 0.0),
            "{}: {:?}",
            m.name(),
            d.gravity
        );
        let up = m.clone().with_gravity([0.0, 0.0, 2.0 * 9.81]).unwrap();
        assert_eq!(up.gravity_vector(), [0.0, 0.0, 19.62]);
        up.compute_gravity(&mut d, &q);
        let want: Vec<f64> = g0.iter().map(|x| -2.0 * x).collect();
        assert_close(
            &format!("{} reversed gravity", m.name()),
            &d.gravity,
            &want,
            1e-12,
        );
        assert!(m.with_gravity([f64::NAN, 0.0, 0.0]).is_err());
    }
    // The closed form takes gravity along -y only.
    let c = Model::builtin("two_link").unwrap();
    let c2 = c.clone().with_gravity([0.0, -1.62, 0.0]).unwrap();
    assert_eq!(c2.two_link_params().unwrap().g, 1.62);
    assert_eq!(c2.gravity_vector(), [0.0, -1.62, 0.0]);
    let err = c.with_gravity([0.0, 0.0, -9.81]).unwrap_err().to_string();
    assert!(err.contains("-y"), "{err}");
}

#[test]
fn builtin_names_all_load_and_unknown_names_list_them() {
    for name in ppc_dynamics::builtin_names() {
        let m = Model::builtin(name).unwrap();
        assert!(m.dof() >= 2, "{name}");
    }
    let dofs: Vec<usize> = ppc_dynamics::builtin_names()
        .iter()
        .map(|n| Model::builtin(n).unwrap().dof())
        .collect();
    assert_eq!(dofs, [2, 2, 3, 6, 7]);
    let err = Model::builtin("ur10").unwrap_err().to_string();
    assert!(
        err.contains("ur10") && err.contains("panda") && err.contains("two_link"),
        "{err}"
    );
}
