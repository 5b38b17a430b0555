//! Writes `scenarios/traces/example-link-5s.csv`: a synthetic `ppc net`-style recording
//! (`direction,seq,sent,arrived`, the `ppc_link::DelaysWriter` format) of 5 s of both
//! directions at 1 kHz, drawn once from `ppc_link`'s models with a fixed seed:
//!
//! - state: 6 ms plus a Pareto tail (scale 1 ms, shape 3), Gilbert-Elliott losses (p = 0.01,
//!   r = 0.25: about 4 % of the packets, in bursts of 4 on average), 1 % reordered;
//! - input: 4 ms plus a Pareto tail (scale 1 ms), Gilbert-Elliott (p = 0.005, r = 0.3), and a
//!   congestion episode from 2.0 s to 2.3 s that adds 12 ms to every command.
//!
//! Both directions send at the same instants (k ms), as the simulator's packets do, so that a
//! scenario with `sim.control_period = 0.001` replays each recorded packet exactly.
//!
//! `cargo run -p ppc-sim --example make_link_trace [OUT]`

use ppc_link::{
    DelayRow, DelaysWriter, Direction, Impairment, JitterDistribution, LinkParams, LossModel,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../scenarios/traces/example-link-5s.csv"
        )
        .into()
    });
    let state = LinkParams {
        delay: 0.006,
        jitter: 0.001,
        distribution: Some(JitterDistribution::Pareto),
        loss_model: Some(LossModel::GilbertElliott),
        ge_p: Some(0.01),
        ge_r: Some(0.25),
        reorder: 0.01,
        ..LinkParams::default()
    };
    let input = LinkParams {
        delay: 0.004,
        jitter: 0.001,
        distribution: Some(JitterDistribution::Pareto),
        loss_model: Some(LossModel::GilbertElliott),
        ge_p: Some(0.005),
        ge_r: Some(0.3),
        ..LinkParams::default()
    };
    let mut writer = DelaysWriter::new(std::io::BufWriter::new(std::fs::File::create(&out)?))?;
    for (direction, params, len) in [
        (Direction::State, state, 100),
        (Direction::Input, input, 92),
    ] {
        let mut link = Impairment::new(&params, 2025, direction)?;
        for k in 0..=5000u64 {
            let sent = k as f64 / 1000.0;
            let d = link.decide(sent, len);
            let congestion = if direction == Direction::Input && (2.0..2.3).contains(&sent) {
                0.012
            } else {
                0.0
            };
            // Microsecond stamps, as a recorder with a microsecond clock writes them.
            let arrived = (!d.lost).then(|| ((sent + d.delay + congestion) * 1e6).round() / 1e6);
            writer.write(&DelayRow {
                direction,
                seq: k + 1,
                sent,
                arrived,
            })?;
        }
    }
    writer.finish()?;
    println!("wrote {out}");
    Ok(())
}
