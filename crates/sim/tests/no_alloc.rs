//! The real-time path allocates nothing after construction: the controller step, the
//! observers' estimate and advance, and the whole simulator tick (with the recorder and the
//! metrics probes attached), each over more than 10k steps, under a counting allocator.
#![allow(unsafe_code)]

mod common;
#[path = "common/counting.rs"]
mod counting;

use counting::allocations;

use ppc_control::{
    ChenGain, ChenObserver, ControlInput, Observer, Ppc, StaGains, StepStatus,
    SuperTwistingObserver,
};

#[global_allocator]
static ALLOC: counting::Counting = counting::Counting;

#[test]
fn counting_allocator_counts() {
    assert!(allocations(|| drop(std::hint::black_box(vec![1u8; 64]))) >= 1);
}

#[test]
fn controller_step_does_not_allocate() {
    let cfg = common::load("delay3", &[]);
    let mut ppc = Ppc::new(cfg.ppc().unwrap().clone()).unwrap();
    let mut u = [0.0; 2];
    let mut ok = 0;
    let n = allocations(|| {
        for k in 0..20_000u32 {
            let t = k as f64 * 1e-4;
            let stamp = t - 0.004 * (1.0 + (std::f64::consts::PI * t).sin());
            let r = [0.01 * t.sin(), 0.2 * t.cos()];
            let q = [r[0] + 0.01, r[1] - 0.01];
            let input = ControlInput {
                t,
                stamp,
                q: &q,
                qd: &[0.0, 0.0],
                q_ref: &r,
                qd_ref: &[0.0; 2],
                qdd_ref: &[0.0; 2],
            };
            if ppc.step(&input, &mut u) == StepStatus::Ok {
                ok += 1;
            }
        }
    });
    assert_eq!(n, 0, "controller step allocated");
    assert_eq!(ok, 20_000, "every step must compute an output");
}

#[test]
fn observer_steps_do_not_allocate() {
    let cfg = common::load("delay1", &[]);
    let mut observers = [
        Observer::SuperTwisting(
            SuperTwistingObserver::new(cfg.nominal.clone(), StaGains::PAPER).unwrap(),
        ),
        Observer::Chen(ChenObserver::new(cfg.nominal.clone(), ChenGain::Identity(5.0)).unwrap()),
        Observer::Chen(
            ChenObserver::new(cfg.nominal.clone(), ChenGain::LowerTriangular(5.0)).unwrap(),
        ),
    ];
    for obs in observers.iter_mut() {
        let n = allocations(|| {
            for k in 0..20_000u32 {
                let t = k as f64 * 1e-4;
                let (q, qd) = ([0.1 * t.sin(), 0.2], [0.1 * t.cos(), 0.0]);
                let f = [obs.estimate(&q, &qd)[0] + 1.0, 0.5];
                obs.advance(1e-4, &q, &qd, &f);
            }
        });
        assert_eq!(n, 0, "observer allocated");
    }
}

#[test]
fn simulator_tick_with_probes_does_not_allocate() {
    for (name, sets) in [
        ("delay4", vec![]),
        (
            "delay1",
            vec!["sim.control_period=0.002", "observer.kind=chen"],
        ),
    ] {
        let cfg = common::load(name, &sets);
        let (n, ended, count) = counting::tick_allocations(&cfg, 50_000);
        assert!(!ended, "{name}: the run must last the 50k ticks");
        assert_eq!(n, 0, "{name}: the tick allocated");
        assert_eq!(count, 50_000);
    }
}
