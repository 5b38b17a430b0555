//! `ppc sweep`.

use std::path::PathBuf;

use crate::Failure;

/// Arguments of `ppc sweep`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Sweep file (TOML): a base scenario and the axes to vary.
    sweep: PathBuf,
    /// Output directory [default: runs/sweep-<name or file stem>].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Allow more than the run limit, and an output directory with other content.
    #[arg(long)]
    force: bool,
    /// Also write each run's metrics.json, trajectory.csv and scenario.toml under DIR/runs/NNNN/.
    #[arg(long)]
    save_runs: bool,
}

pub(crate) fn sweep(args: &Args) -> Result<(), Failure> {
    let _ = (
        &args.sweep,
        &args.out,
        args.jobs,
        args.force,
        args.save_runs,
    );
    Err(Failure::internal("ppc sweep is not implemented yet"))
}
