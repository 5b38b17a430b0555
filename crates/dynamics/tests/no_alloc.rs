//! After `Model::new_data`, no algorithm allocates: a counting global allocator (per thread,
//! so that parallel tests do not interfere) sees zero allocations over 10,000 calls of each
//! algorithm on every model.

mod common;

use ppc_dynamics::{aba, crba_forward_dynamics, rnea};
use ppc_testkit::{CountingAllocator, allocations_during, is_counting};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

const CALLS: usize = 10_000;

#[test]
fn the_allocator_counts() {
    // The oracle for the oracle: a Vec allocation is seen.
    assert!(is_counting());
}

#[test]
fn mass_times_allocates_nothing_on_the_real_files() {
    // The observer's path: d_hat = beta M(q) phi_hat by the O(n) recursion.
    for (case, _, m) in common::real_cases() {
        let n = m.dof();
        let mut d = m.new_data();
        let mut rng = common::Rng(3);
        let (q, v) = (rng.vec(n, -3.0, 3.0), rng.vec(n, -1.0, 1.0));
        let mut out = vec![0.0; n];
        let mut sink = 0.0;
        let used = allocations_during(|| {
            for _ in 0..CALLS {
                m.mass_times(&mut d, &q, &v, &mut out);
                sink += out[0];
            }
        });
        assert_eq!(
            used, 0,
            "{case}: mass_times allocated {used} times in {CALLS} calls"
        );
        assert!(sink.is_finite());
    }
}

#[test]
fn no_algorithm_allocates_after_new_data() {
    for m in common::all_models() {
        let n = m.dof();
        let mut d = m.new_data();
        let mut rng = common::Rng(21);
        let (q, qd, x) = (
            rng.vec(n, -3.0, 3.0),
            rng.vec(n, -2.0, 2.0),
            rng.vec(n, -5.0, 5.0),
        );
        let mut out = vec![0.0; n];
        let mut sink = 0.0;
        type Step<'a> = (
            &'a str,
            Box<dyn Fn(&mut ppc_dynamics::Data, &mut [f64]) -> f64 + 'a>,
        );
        let steps: Vec<Step> = vec![
            (
                "compute_mass_matrix",
                Box::new(|d, _| {
                    m.compute_mass_matrix(d, &q);
                    d.mass[0]
                }),
            ),
            (
                "compute_coriolis",
                Box::new(|d, _| {
                    m.compute_coriolis(d, &q, &qd);
                    d.coriolis[0]
                }),
            ),
            (
                "compute_gravity",
                Box::new(|d, _| {
                    m.compute_gravity(d, &q);
                    d.gravity[0]
                }),
            ),
            (
                "compute_nle",
                Box::new(|d, _| {
                    m.compute_nle(d, &q, &qd);
                    d.nle[0]
                }),
            ),
            (
                "forward_dynamics",
                Box::new(|d, _| m.forward_dynamics(d, &q, &qd, &x)[0]),
            ),
            ("aba", Box::new(|d, _| aba(&m, d, &q, &qd, &x)[0])),
            (
                "crba_forward_dynamics",
                Box::new(|d, _| crba_forward_dynamics(&m, d, &q, &qd, &x)[0]),
            ),
            ("rnea", Box::new(|d, _| rnea(&m, d, &q, &qd, &x)[0])),
            (
                "mass_times",
                Box::new(|d, o| {
                    m.mass_times(d, &q, &x, o);
                    o[0]
                }),
            ),
            (
                "mass_solve",
                Box::new(|d, o| {
                    m.mass_solve(d, &q, &x, o);
                    o[0]
                }),
            ),
            (
                "kinetic_energy",
                Box::new(|d, _| m.kinetic_energy(d, &q, &qd)),
            ),
            ("potential_energy", Box::new(|_, _| m.potential_energy(&q))),
            (
                "is_mass_matrix_positive_definite",
                Box::new(|d, _| f64::from(u8::from(m.is_mass_matrix_positive_definite(d, &q)))),
            ),
            (
                "mass_matrix_min_pivot",
                Box::new(|d, _| m.mass_matrix_min_pivot(d, &q)),
            ),
        ];
        for (name, step) in &steps {
            let used = allocations_during(|| {
                for _ in 0..CALLS {
                    sink += step(&mut d, &mut out);
                }
            });
            assert_eq!(
                used,
                0,
                "{}: {name} allocated {used} times in {CALLS} calls",
                m.name()
            );
        }
        assert!(sink.is_finite());
    }
}
