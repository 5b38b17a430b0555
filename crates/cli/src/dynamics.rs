//! `ppc dynamics ROBOT --q Q --qd QD [--tau TAU] [--g G] [--tip LINK] [--lock JOINT=VALUE]...`:
//! a robot model's `M`, `C`, `G`, `C qd + G` and, with `--tau`, the forward dynamics at one
//! state, as JSON on stdout. The robot loads through the scenario's `[robot]` rules
//! (`ppc_init::RobotArg`: `--tip`, `--lock` and `--g` are `robot.tip`, `robot.lock` and
//! `robot.g`, parsed and checked by the same code).
//!
//! A tool for users to inspect their model, and a contract for tests: the output is
//!
//! ```text
//! {"robot": name, "n": n, "q": [n], "qd": [n], "gravity": [3],
//!  "M": [[n] x n], "C": [[n] x n], "nle": [n], "g": [n], "qdd": [n] (with --tau), "tau": [n]}
//! ```
//!
//! with `M` and `C` row-major nested lists, `nle = C(q, qd) qd + G(q)`, `g = G(q)` and
//! `qdd = M^-1 (tau - nle)` (the articulated body algorithm). Exit code 2 for bad input
//! (unknown robot, a URDF that does not load, lists of the wrong length or with entries that
//! are not finite numbers, or a state at which a result overflows: the message names the
//! argument).

use ppc_init::RobotArg;
use serde_json::json;

use crate::Failure;

/// Arguments of `ppc dynamics`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// A URDF file, or a built-in robot: two_link (the paper's arm, closed form),
    /// two_link_urdf, planar3, ur5, panda.
    robot: String,
    /// Joint positions, comma-separated (n values): --q 0.1,-0.2 or --q=-0.1,0.2.
    #[arg(long, value_name = "Q", allow_hyphen_values = true)]
    q: String,
    /// Joint velocities, comma-separated (n values).
    #[arg(long, value_name = "QD", allow_hyphen_values = true)]
    qd: String,
    /// Joint torques, comma-separated (n values): adds the forward dynamics `qdd`.
    #[arg(long, value_name = "TAU", allow_hyphen_values = true)]
    tau: Option<String>,
    /// Gravitational acceleration [m/s^2]: gravity (0, 0, -G) for URDF chains, along -y in the
    /// closed-form arm's vertical plane; 0 switches gravity off.
    #[arg(
        long = "g",
        value_name = "G",
        default_value_t = 9.81,
        allow_hyphen_values = true
    )]
    g: f64,
    /// The link the chain ends at, for a branching tree (the scenario's robot.tip).
    #[arg(long, value_name = "LINK")]
    tip: Option<String>,
    /// Lock a joint at a value, rad or m (the scenario's robot.lock); repeat for more joints.
    #[arg(long, value_name = "JOINT=VALUE", allow_hyphen_values = true)]
    lock: Vec<String>,
}

/// Parses a comma-separated list of `n` finite numbers given as `--{flag}`.
fn parse_list(flag: &str, text: &str, n: usize) -> Result<Vec<f64>, Failure> {
    let mut out = Vec::with_capacity(n);
    for (i, part) in text.split(',').enumerate() {
        let part = part.trim();
        let x: f64 = part.parse().map_err(|_| {
            Failure::input(format!(
                "--{flag} {text}: entry {} `{part}` is not a number; give {n} comma-separated numbers, e.g. --{flag} {}",
                i + 1,
                example(n)
            ))
        })?;
        if !x.is_finite() {
            return Err(Failure::input(format!(
                "--{flag} {text}: entry {} is {x}; every entry must be finite",
                i + 1
            )));
        }
        out.push(x);
    }
    if out.len() != n {
        return Err(Failure::input(format!(
            "--{flag} {text}: has {} values but the robot has {n} joints; give {n} comma-separated numbers, e.g. --{flag} {}",
            out.len(),
            example(n)
        )));
    }
    Ok(out)
}

fn example(n: usize) -> String {
    vec!["0"; n].join(",")
}

/// Row-major `n x n` slice as nested rows.
fn rows(m: &[f64], n: usize) -> Vec<Vec<f64>> {
    m.chunks(n).map(<[f64]>::to_vec).collect()
}

pub(crate) fn dynamics(args: &Args) -> Result<(), Failure> {
    if !args.g.is_finite() {
        return Err(Failure::input(format!(
            "--g {}: must be a finite number (m/s^2; 0 switches gravity off)",
            args.g
        )));
    }
    let robot = RobotArg {
        robot: args.robot.clone(),
        tip: args.tip.clone(),
        lock: args.lock.clone(),
        g: Some(args.g),
    };
    let model = robot.load().map_err(Failure::input)?.model;
    let n = model.dof();
    let q = parse_list("q", &args.q, n)?;
    let qd = parse_list("qd", &args.qd, n)?;
    let tau = args
        .tau
        .as_deref()
        .map(|t| parse_list("tau", t, n))
        .transpose()?;

    let mut data = model.new_data();
    model.compute_mass_matrix(&mut data, &q);
    model.compute_coriolis(&mut data, &q, &qd);
    model.compute_gravity(&mut data, &q);
    model.compute_nle(&mut data, &q, &qd);
    // A finite state can still overflow (e.g. qd = 1e200 squares in C qd): refuse it, naming
    // the argument that carries the overflow, rather than printing null.
    let finite = |x: &[f64]| x.iter().all(|v| v.is_finite());
    if !finite(&data.mass) || !finite(&data.gravity) {
        return Err(Failure::input(format!(
            "--q {}: M(q) or G(q) is not finite at this configuration; give joint positions of a physical size (radians, metres)",
            args.q
        )));
    }
    if !finite(&data.coriolis) || !finite(&data.nle) {
        return Err(Failure::input(format!(
            "--qd {}: the Coriolis terms C(q, qd) qd overflow at these velocities; give smaller joint velocities",
            args.qd
        )));
    }
    let mut out = json!({
        "robot": model.name(),
        "n": n,
        "joints": model.joints().iter().map(|j| j.name.clone()).collect::<Vec<_>>(),
        "tip": model.tip_link(),
        "locked": model.locked_joints().iter().map(|(k, v)| json!([k, v])).collect::<Vec<_>>(),
        "gravity": model.gravity_vector(),
        "q": q,
        "qd": qd,
        "M": rows(&data.mass, n),
        "C": rows(&data.coriolis, n),
        "nle": data.nle,
        "g": data.gravity,
    });
    if let Some(tau) = tau {
        let qdd = model.forward_dynamics(&mut data, &q, &qd, &tau).to_vec();
        if !finite(&qdd) {
            return Err(Failure::input(format!(
                "--tau {}: the forward dynamics M^-1 (tau - C qd - G) overflow; give smaller torques",
                args.tau.as_deref().unwrap_or("")
            )));
        }
        out["tau"] = json!(tau);
        out["qdd"] = json!(qdd);
    }
    let text = serde_json::to_string_pretty(&out).map_err(Failure::internal)?;
    println!("{text}");
    Ok(())
}
