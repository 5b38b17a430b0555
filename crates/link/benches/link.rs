//! Per-packet decision cost of the impairment models.
//!
//! `cargo bench -p ppc-link`

use divan::{Bencher, black_box};
use ppc_link::{Direction, Impairment, JitterDistribution, LinkParams, LossModel};

fn main() {
    divan::main();
}

fn params(name: &str) -> LinkParams {
    let mut p = LinkParams {
        delay: 0.008,
        jitter: 0.002,
        duplicate: 0.01,
        reorder: 0.01,
        corrupt: 0.001,
        ..LinkParams::default()
    };
    match name {
        "uniform_bernoulli" => p.loss = 0.05,
        "normal_bernoulli" => {
            p.distribution = Some(JitterDistribution::Normal);
            p.loss = 0.05;
        }
        "pareto_gilbert_elliott_rate" => {
            p.distribution = Some(JitterDistribution::Pareto);
            p.loss_model = Some(LossModel::GilbertElliott);
            p.ge_p = Some(0.01);
            p.ge_r = Some(0.3);
            p.rate_bps = Some(1e7);
        }
        _ => unreachable!(),
    }
    p
}

/// One `decide` call (10 ChaCha8 draws and the model's arithmetic).
#[divan::bench(args = ["uniform_bernoulli", "normal_bernoulli", "pareto_gilbert_elliott_rate"])]
fn decide(b: Bencher, name: &str) {
    let mut link = Impairment::new(&params(name), 7, Direction::State).unwrap();
    let mut t = 0.0;
    b.bench_local(|| {
        t += 0.001;
        black_box(link.decide(black_box(t), black_box(200)))
    });
}
