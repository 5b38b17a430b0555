//! MuJoCo against our plant (the `mujoco` feature; run tools/fetch-mujoco.sh first): one
//! robot-side plant step of the paper's arm (MuJoCo's RK4 on scenarios/mujoco/two_link.xml
//! against our closed-form RK4), and the whole 10 s Delay-1 run (100k steps) on each.
//!
//! `cargo bench -p ppc-sim --features mujoco --bench mujoco`

use std::path::PathBuf;

use divan::{Bencher, black_box};
use ppc_mujoco::MujocoPlant;
use ppc_sim::{Config, Plant, RigidBodyPlant, Source};

fn main() {
    divan::main();
}

fn scenario(path: &str) -> Config {
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path);
    Config::load(&Source::from_file(&file).unwrap()).unwrap()
}

/// One MuJoCo step (`mj_step`, RK4) of the 2-link arm through `Plant`.
#[divan::bench]
fn mujoco_step(b: Bencher) {
    let cfg = scenario("scenarios/mujoco/delay1.toml");
    let mut plant = MujocoPlant::load(&cfg.mujoco().unwrap().path).unwrap();
    plant.set_state(&[0.1, 0.2], &[0.0, 0.0]).unwrap();
    b.bench_local(|| black_box(Plant::step(&mut plant, 1e-4, black_box(&[4.0, 0.5]))));
}

/// One step of our plant (closed-form RK4) of the same arm through `Plant`.
#[divan::bench]
fn ours_step(b: Bencher) {
    let cfg = scenario("scenarios/paper/delay1.toml");
    let mut plant = RigidBodyPlant::new(cfg.robot().clone(), &[0.1, 0.2], &[0.0, 0.0]);
    b.bench_local(|| black_box(Plant::step(&mut plant, 1e-4, black_box(&[4.0, 0.5]))));
}

/// The whole 10 s Delay-1 run on MuJoCo (`simulate`: recording and metrics).
#[divan::bench(sample_count = 5)]
fn mujoco_delay1_run(b: Bencher) {
    let cfg = scenario("scenarios/mujoco/delay1.toml");
    b.bench_local(|| black_box(ppc_sim::simulate(&cfg).unwrap()));
}

/// The same run on our plant.
#[divan::bench(sample_count = 5)]
fn ours_delay1_run(b: Bencher) {
    let cfg = scenario("scenarios/paper/delay1.toml");
    b.bench_local(|| black_box(ppc_sim::simulate(&cfg).unwrap()));
}
