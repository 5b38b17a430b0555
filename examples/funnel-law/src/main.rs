//! Runs the funnel controller of Hackl et al. (2013) and the paper's proposed PPC on the
//! paper's arm without delay and under Delays 1-4 (`scenarios/paper/delay{0..4}.toml`), each run written as
//! `ppc run` writes it (trajectory, metrics, scenario, plots) under `--out` (default
//! `runs/funnel-law`; `--set` overrides a key of every scenario, as `ppc run --set`), and prints the comparison as a Markdown table. With `--net` it also
//! runs Delay 1 with the funnel law over UDP on 127.0.0.1 (robot, delay proxy and controller
//! in three threads, in real time) and prints that run's status and RMSE.
//!
//! ```text
//! cargo run --release -p funnel-law -- [--out DIR] [--set KEY=VALUE]... [--net]
//! ```

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use funnel_law::{Gains, factory};
use ppc_net::controller::ControllerOptions;
use ppc_net::loopback::{LinkSetup, NetOptions, run_loopback, scenario_link};
use ppc_net::robot::RobotOptions;
use ppc_sim::{Config, RunMetrics, Source};

struct Args {
    out: PathBuf,
    set: Vec<String>,
    net: bool,
}

fn args() -> Result<Args, String> {
    let mut a = Args {
        out: PathBuf::from("runs/funnel-law"),
        set: Vec::new(),
        net: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        match arg.as_str() {
            "--out" => a.out = it.next().ok_or("--out needs a directory")?.into(),
            "--set" => a.set.push(it.next().ok_or("--set needs KEY=VALUE")?),
            "--net" => a.net = true,
            other => {
                return Err(format!(
                    "unknown argument {other} (use --out DIR, --set KEY=VALUE, --net)"
                ));
            }
        }
    }
    Ok(a)
}

/// The paper's scenario `delay<k>.toml` (run from the repository or the example's folder).
fn scenario(k: u32, set: &[String]) -> Result<Config, String> {
    let name = format!("scenarios/paper/delay{k}.toml");
    let path = [Path::new("."), Path::new("../..")]
        .iter()
        .map(|d| d.join(&name))
        .find(|p| p.is_file())
        .ok_or(format!("{name} not found: run from the repository's root"))?;
    let src = Source::from_file(&path)
        .map_err(|e| e.to_string())?
        .with_overrides(set);
    Config::load(&src).map_err(|e| e.to_string())
}

fn row(delay: u32, law: &str, m: &RunMetrics) -> String {
    let j = &m.joints;
    let status = match &m.violation {
        Some(v) => format!(
            "{} at t = {:.4} s (joint {}, {} stage)",
            m.status, v.t, v.joint, v.stage
        ),
        None => m.status.to_string(),
    };
    format!(
        "| Delay {delay} | {law} | {status} | {:.6} | {:.6} | {:.3} | {:.3} |",
        j[0].rmse, j[1].rmse, j[0].max_error_over_bound, j[1].max_error_over_bound
    )
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

fn run() -> Result<(), String> {
    let a = args()?;
    let gains = Gains::default();
    println!(
        "| scenario | law | status | RMSE joint 1 [rad] | RMSE joint 2 [rad] | max abs(e)/lambda joint 1 | joint 2 |"
    );
    println!("|---|---|---|---|---|---|---|");
    for k in 0..=4 {
        let ppc = scenario(k, &a.set)?;
        let funnel = ppc
            .with_law(factory(gains))
            .map_err(|e| format!("the funnel law: {e}"))?;
        for (law, cfg) in [("proposed PPC", &ppc), ("funnel (Hackl et al.)", &funnel)] {
            let dir = a.out.join(format!(
                "delay{k}-{}",
                if law == "proposed PPC" {
                    "ppc"
                } else {
                    "funnel"
                }
            ));
            let done = ppc_run::run(cfg, &ppc_run::RunOptions::new(&dir))
                .map_err(|e| format!("{}: {e}", dir.display()))?;
            println!("{}", row(k, law, &done.metrics));
        }
    }
    if a.net {
        let cfg = scenario(1, &a.set)?
            .with_law(factory(gains))
            .map_err(|e| e.to_string())?;
        let m = over_udp(&cfg, &a.out)?;
        println!();
        println!("over UDP on 127.0.0.1 (Delay 1 as link delays, real time):");
        println!("{}", row(1, "funnel (Hackl et al.)", &m));
    }
    Ok(())
}

/// The networked loop with the scenario's delays as the proxy's link delays.
fn over_udp(cfg: &Config, out: &Path) -> Result<RunMetrics, String> {
    let any = "127.0.0.1:0".parse().expect("an address");
    let robot = RobotOptions::new(cfg, any);
    let controller = ControllerOptions::new(cfg, any);
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let link = |d, name: &str| {
        scenario_link(d, cfg.t_end(), robot.lead + 0.5, 1e-3, &out.join(name))
            .map_err(|e| e.to_string())
    };
    let opts = NetOptions {
        link: Some(LinkSetup {
            state: link(cfg.tau_s(), "net-state-trace.csv")?,
            input: link(cfg.tau_u(), "net-input-trace.csv")?,
            seed: 0,
            spin: Duration::ZERO,
            nice: None,
        }),
        robot,
        controller,
        start_delay: 0.5,
    };
    let run = run_loopback(cfg, &opts, &AtomicBool::new(false)).map_err(|e| e.to_string())?;
    if let Some(e) = run.controller_error {
        return Err(format!("the controller could not start: {e}"));
    }
    Ok(ppc_net::record::run_metrics(
        cfg,
        &run.robot,
        run.controller.as_ref(),
        run.interrupted,
    ))
}
