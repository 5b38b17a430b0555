//! Simulator benchmarks: the 10 s Delay-1 scenario (100k steps) with the default recording
//! and metrics against the hand-written C-style loop of the same arithmetic that records
//! nothing (`baseline.rs`, bit-identical final state: `tests/it/baseline.rs`), the same run with
//! metrics only and without probes, the controller and observer components' updates alone,
//! one plant step against a tight hand-written step, and single ticks (2-link and Panda);
//! packetised delays against continuous ones: one tick with random links both ways (a packet
//! sent and received every step) against the continuous Delay-1 tick, and the whole 10 s run
//! with Delay 1's 8 ms as constant traces against the continuous constant model.
//!
//! `cargo bench -p ppc-sim`

mod baseline;

use divan::{Bencher, black_box};
use ppc_control::{
    ControllerComponent, ControllerComponentConfig, LawConfig, Measurement, ObserverComponent,
    ObserverComponentConfig, ObserverLaw,
};
use ppc_sim::{Config, MetricsProbe, Recorder, RigidBodyPlant, Simulator, Source};

fn main() {
    divan::main();
}

fn delay1() -> Config {
    Config::load(&Source::builtin()).unwrap()
}

/// The whole 10 s run with the default recording (every 10th step) and metrics: `simulate`.
#[divan::bench(sample_count = 20)]
fn run_delay1_default_recording(b: Bencher) {
    let cfg = delay1();
    b.bench(|| black_box(ppc_sim::simulate(black_box(&cfg)).unwrap()));
}

/// The same closed loop hand-written on arrays, recording nothing (the yardstick).
#[divan::bench(sample_count = 20)]
fn run_delay1_hand_written_baseline(b: Bencher) {
    let setup = baseline::Setup::delay1();
    b.bench(|| black_box(baseline::run(black_box(&setup))));
}

/// The whole 10 s run, metrics only (recording off).
#[divan::bench(sample_count = 20)]
fn run_delay1_no_recording(b: Bencher) {
    let cfg = delay1();
    b.bench(|| {
        let mut sim = Simulator::new(&cfg).unwrap();
        let mut m = MetricsProbe::new(2);
        black_box(sim.run(&mut [&mut m], None))
    });
}

/// One controller component update (the paper's PPC, Delay 3: time-varying delays).
#[divan::bench]
fn controller_update(b: Bencher) {
    let cfg = Config::load(
        &Source::from_file(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../scenarios/paper/delay3.toml"
        )))
        .unwrap(),
    )
    .unwrap();
    let mut c = ControllerComponent::configure(ControllerComponentConfig {
        law: LawConfig::Ppc(cfg.ppc().unwrap().clone()),
        reference: cfg.reference().clone(),
        max_state_delay: 0.008,
        min_period: 1e-4,
        stamp_tolerance: 0.0,
    })
    .unwrap();
    c.activate();
    let mut k = 0u64;
    b.bench_local(|| {
        let t = k as f64 * 1e-4;
        k += 1;
        let stamp = t - 0.004 * (1.0 + (std::f64::consts::PI * t).sin());
        let m = Measurement {
            stamp,
            q: &[0.0, 0.25],
            qd: &[0.0, 0.0],
        };
        black_box(c.update(t, black_box(&m)))
    });
}

/// One observer component update (the super-twisting observer over the paper's arm).
#[divan::bench]
fn observer_update(b: Bencher) {
    let cfg = delay1();
    let mut obs = ObserverComponent::configure(ObserverComponentConfig {
        law: ObserverLaw::SuperTwisting {
            model: cfg.nominal().clone(),
            gains: ppc_control::StaGains::PAPER,
        },
        period: 1e-4,
        period_tolerance: 1e-6,
    })
    .unwrap();
    obs.activate();
    let mut k = 0u64;
    b.bench_local(|| {
        let t = k as f64 / 1e4;
        k += 1;
        let q = [0.1 + 1e-3 * (t * 3.0).sin(), 0.2];
        black_box(obs.update(t, black_box(&q), &[0.01, 0.0], &[1.0, 0.5]))
    });
}

/// One RK4 step of the 2-link plant through `Plant` and `Model`.
#[divan::bench]
fn plant_step(b: Bencher) {
    let cfg = delay1();
    let mut plant = RigidBodyPlant::new(cfg.robot().clone(), &[0.1, 0.2], &[0.0, 0.0]);
    b.bench_local(|| black_box(plant.step(1e-4, black_box(&[4.0, 0.5]))));
}

/// The same RK4 step written out by hand on arrays: the closed-form 2x2 solve inline.
#[divan::bench]
fn plant_step_hand_written_baseline(b: Bencher) {
    // Parameters come from memory (black_box), as they do in the model: no constant folding.
    let (m1, m2, l1, l2, i1, i2, g) = black_box((0.8, 0.5, 0.4, 0.2, 0.6, 0.4, 9.81));
    let f = move |q: [f64; 2], v: [f64; 2], tau: [f64; 2]| -> [f64; 2] {
        let (s2, c2) = q[1].sin_cos();
        let m22 = i2 + m2 * l2 * l2 / 4.0;
        let m12 = m22 + 0.5 * m2 * l1 * l2 * c2;
        let m11 = i1 + m22 + l1 * l1 * (m1 / 4.0 + m2) + m2 * l1 * l2 * c2;
        let h = 0.5 * m2 * l1 * l2 * s2;
        let c1 = q[0].cos();
        let c12 = (q[0] + q[1]).cos();
        let g2 = 0.5 * m2 * g * l2 * c12;
        let g1 = 0.5 * m1 * g * l1 * c1 + m2 * g * l1 * c1 + g2;
        let n1 = -h * v[1] * v[0] - h * (v[0] + v[1]) * v[1] + g1;
        let n2 = h * v[0] * v[0] + g2;
        let (b1, b2) = (tau[0] - n1, tau[1] - n2);
        let det = m11 * m22 - m12 * m12;
        [(m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det]
    };
    let mut q = [0.1, 0.2];
    let mut v = [0.0, 0.0];
    let dt = 1e-4;
    b.bench_local(|| {
        let tau = black_box([4.0, 0.5]);
        let a1 = f(q, v, tau);
        let (q2, v2) = (
            [q[0] + 0.5 * dt * v[0], q[1] + 0.5 * dt * v[1]],
            [v[0] + 0.5 * dt * a1[0], v[1] + 0.5 * dt * a1[1]],
        );
        let a2 = f(q2, v2, tau);
        let (q3, v3) = (
            [q[0] + 0.5 * dt * v2[0], q[1] + 0.5 * dt * v2[1]],
            [v[0] + 0.5 * dt * a2[0], v[1] + 0.5 * dt * a2[1]],
        );
        let a3 = f(q3, v3, tau);
        let (q4, v4) = (
            [q[0] + dt * v3[0], q[1] + dt * v3[1]],
            [v[0] + dt * a3[0], v[1] + dt * a3[1]],
        );
        let a4 = f(q4, v4, tau);
        for i in 0..2 {
            q[i] += dt / 6.0 * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            v[i] += dt / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        }
        black_box((q, v))
    });
}

/// One whole simulator tick (Delay 1) with the recorder and metrics attached.
#[divan::bench]
fn tick_with_probes(b: Bencher) {
    // A horizon the benchmark never reaches (an ended run's tick does nothing).
    let cfg = Config::load(&Source::builtin().with_overrides(&[
        "sim.t_end=10000".to_string(),
        // The trajectory's size limit: the bench records nothing anyway.
        "sim.record_every=100000".to_string(),
    ]))
    .unwrap();
    let mut sim = Simulator::new(&cfg).unwrap();
    let mut m = MetricsProbe::new(2);
    let mut rec = Recorder::new(2, 1_000_000, cfg.steps());
    b.bench_local(|| black_box(sim.tick(&mut [&mut rec, &mut m])));
    assert!(!sim.is_finished());
}

/// One whole simulator tick of the Panda scenario (`scenarios/robots/panda.toml`: 7 joints,
/// ABA four times in the plant's RK4, the super-twisting observer over the nominal chain,
/// Delay 3) with the recorder and metrics attached. 100 x 500 ticks: 5 s of the scenario,
/// which must not end inside the benchmark (an ended run's tick does nothing).
#[divan::bench(sample_count = 100, sample_size = 500)]
fn tick_panda(b: Bencher) {
    let path = std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/robots/panda.toml"
    ));
    let cfg = Config::load(&Source::from_file(path).unwrap().with_overrides(&[
        "sim.t_end=2000".to_string(),
        // The trajectory's size limit: the bench records nothing anyway.
        "sim.record_every=1000".to_string(),
    ]))
    .unwrap();
    let mut sim = Simulator::new(&cfg).unwrap();
    let mut m = MetricsProbe::new(cfg.dof());
    let mut rec = Recorder::new(cfg.dof(), 1_000_000, cfg.steps());
    let mut ended = false;
    b.bench_local(|| {
        let end = sim.tick(&mut [&mut rec, &mut m]);
        ended |= end.is_some();
        black_box(end)
    });
    assert!(!ended, "the Panda run ended inside the benchmark");
}

/// The whole 10 s run without probes (no metrics, no recording): the cost of the loop itself.
#[divan::bench(sample_count = 20)]
fn run_delay1_no_probes(b: Bencher) {
    let cfg = delay1();
    b.bench(|| {
        let mut sim = Simulator::new(&cfg).unwrap();
        black_box(sim.run(&mut [], None))
    });
}

/// Delay 1 with both delays replaced by random links (a packet every plant step each way:
/// Pareto jitter, Gilbert-Elliott loss, duplicates, reordering), horizon `t_end`.
fn random_links(t_end: &str) -> Config {
    Config::load(&Source::builtin().with_overrides(&[
        "delay.state={ kind = \"random\", delay = 0.006, jitter = 0.002, distribution = \"pareto\", loss_model = \"gilbert_elliott\", ge_p = 0.02, ge_r = 0.3, duplicate = 0.01, reorder = 0.01 }".to_string(),
        "delay.input={ kind = \"random\", delay = 0.006, jitter = 0.002, distribution = \"pareto\", loss_model = \"gilbert_elliott\", ge_p = 0.02, ge_r = 0.3, duplicate = 0.01, reorder = 0.01, bound = 0.015 }".to_string(),
        format!("sim.t_end={t_end}"),
    ]))
    .unwrap()
}

/// One tick, probes attached, with packetised delays both ways (a packet sent and received
/// every step each way): against [`tick_continuous_same_count`].
#[divan::bench(sample_count = 100, sample_size = 2000)]
fn tick_packetised_random_links(b: Bencher) {
    let cfg = random_links("100");
    let mut sim = Simulator::new(&cfg).unwrap();
    let mut m = MetricsProbe::new(2);
    let mut rec = Recorder::new(2, 1_000_000, cfg.steps());
    b.bench_local(|| black_box(sim.tick(&mut [&mut rec, &mut m])));
    assert!(!sim.is_finished());
}

/// The continuous Delay-1 tick with the same sample counts as the packetised one.
#[divan::bench(sample_count = 100, sample_size = 2000)]
fn tick_continuous_same_count(b: Bencher) {
    let cfg =
        Config::load(&Source::builtin().with_overrides(&["sim.t_end=100".to_string()])).unwrap();
    let mut sim = Simulator::new(&cfg).unwrap();
    let mut m = MetricsProbe::new(2);
    let mut rec = Recorder::new(2, 1_000_000, cfg.steps());
    b.bench_local(|| black_box(sim.tick(&mut [&mut rec, &mut m])));
    assert!(!sim.is_finished());
}

/// The whole 10 s Delay-1 run (default recording and metrics) with its 8 ms delays as
/// constant traces: packets every step, against [`run_delay1_default_recording`].
#[divan::bench(sample_count = 20)]
fn run_delay1_constant_traces(b: Bencher) {
    let dir = tempfile::tempdir().unwrap();
    let table: String = std::iter::once("t,delay\n".to_string())
        .chain((0..=10).map(|k| format!("{k},0.008\n")))
        .collect();
    let trace = dir.path().join("constant.csv");
    std::fs::write(&trace, table).unwrap();
    let t = trace.display();
    let cfg = Config::load(&Source::builtin().with_overrides(&[
        format!("delay.state={{ kind = \"trace\", trace = \"{t}\" }}"),
        format!("delay.input={{ kind = \"trace\", trace = \"{t}\", bound = 0.015 }}"),
    ]))
    .unwrap();
    b.bench(|| black_box(ppc_sim::simulate(black_box(&cfg)).unwrap()));
}

/// Validation of the random-link scenario over 10 s: parsing, every check, and the two dry
/// runs of 100k ticks that size the links.
#[divan::bench(sample_count = 20)]
fn load_random_links_10s(b: Bencher) {
    b.bench(|| black_box(random_links("10")));
}
