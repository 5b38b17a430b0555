//! The scenario file `ppc init` writes: TOML with a comment beside every derived value, and a
//! digest line that tells an unedited output of `ppc init` (replaced without `--force`) from
//! a user's file.

use std::fmt::Write as _;
use std::path::Path;

use crate::derive::*;
use crate::robot::{LoadedRobot, RobotKind};

/// The first line of every file `ppc init` writes.
pub const HEADER: &str = "# Written by `ppc init`";
/// The prefix of the last line: the FNV-1a 64 digest of everything before it.
pub const DIGEST_PREFIX: &str = "# ppc-init-digest: ";

/// FNV-1a, 64 bits.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// `text` with its digest line appended.
pub fn seal(text: &str) -> String {
    format!("{text}{DIGEST_PREFIX}{:016x}\n", fnv1a(text.as_bytes()))
}

/// Whether `bytes` are a file `ppc init` wrote and nobody edited: its header, and a last line
/// whose digest matches the rest.
pub fn is_unedited(bytes: &[u8]) -> bool {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return false;
    };
    let Some(body_end) = text.trim_end_matches('\n').rfind('\n').map(|i| i + 1) else {
        return false;
    };
    let (body, last) = text.split_at(body_end);
    body.starts_with(HEADER)
        && last
            .trim_end()
            .strip_prefix(DIGEST_PREFIX)
            .is_some_and(|d| d == format!("{:016x}", fnv1a(body.as_bytes())))
}

/// `x` rounded to 4 significant digits, as TOML.
pub fn num(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return ppc_tune::keys::toml_number(if x.is_finite() { 0.0 } else { x });
    }
    let digits = 3 - x.abs().log10().floor() as i32;
    let rounded = if digits > 0 {
        let p = 10f64.powi(digits);
        (x * p).round() / p
    } else {
        x
    };
    let s = format!("{rounded}");
    let s = if s.len() > 12 {
        format!("{rounded:e}")
    } else {
        s
    };
    if s.contains(['.', 'e']) {
        s
    } else {
        format!("{s}.0")
    }
}

fn list(v: impl IntoIterator<Item = f64>) -> String {
    let items: Vec<String> = v.into_iter().map(num).collect();
    format!("[{}]", items.join(", "))
}

/// The TOML string `s`.
fn quoted(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// The path of `urdf` as the scenario at `dir` names it: relative when it lies under `dir`
/// (the scenario then moves with the robot's files), else absolute.
fn urdf_path(urdf: &Path, dir: &Path) -> String {
    let dir = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
    match urdf.strip_prefix(&dir) {
        Ok(rel) => rel.display().to_string(),
        Err(_) => urdf.display().to_string(),
    }
}

/// The `[robot]` table.
fn robot_table(out: &mut String, robot: &LoadedRobot, dir: &Path) {
    out.push_str("[robot]\n");
    match &robot.kind {
        RobotKind::Builtin(name) => {
            let _ = writeln!(out, "kind = {}", quoted(name));
        }
        RobotKind::Urdf(path) => {
            out.push_str("kind = \"urdf\"\n");
            let _ = writeln!(
                out,
                "urdf = {}     # relative to this file's directory",
                quoted(&urdf_path(path, dir))
            );
        }
    }
    if let Some(tip) = robot.model.tip_link() {
        let _ = writeln!(out, "tip = {}", quoted(tip));
    }
    if !robot.lock.is_empty() {
        let items: Vec<String> = robot
            .lock
            .iter()
            .map(|(k, v)| format!("{} = {}", quoted(k), ppc_tune::keys::toml_number(*v)))
            .collect();
        let _ = writeln!(out, "lock = {{ {} }}", items.join(", "));
    }
    let locked: Vec<String> = robot
        .model
        .locked_joints()
        .iter()
        .filter(|(name, _)| !robot.lock.contains_key(name))
        .map(|(name, v)| format!("{name} = {}", num(*v)))
        .collect();
    if !locked.is_empty() {
        let _ = writeln!(
            out,
            "# locked at their defaults (off the chain, or mimic joints): {}",
            locked.join(", ")
        );
    }
    let _ = writeln!(out, "g = {}\n", ppc_tune::keys::toml_number(robot.g));
}

/// The header: what the file is and the model's bounds per joint.
fn header(out: &mut String, robot: &LoadedRobot, d: &Derivation, command: &str) {
    let m = &robot.model;
    let _ = writeln!(out, "{HEADER} for `{}` ({} joints):", m.name(), m.dof());
    let _ = writeln!(out, "#   {command}");
    out.push_str(
        "# Every per-joint value is derived from the robot's model by the rules of `ppc init`\n\
         # (crates/init/src/lib.rs); the comments say how. Run it with `ppc run FILE`; improve its\n\
         # gains with `ppc init ... --tune` or `ppc tune FILE`. Edited, this file is yours: ppc init\n\
         # replaces it again only with --force (moving it aside first).\n#\n",
    );
    out.push_str(
        "# joint: limits | velocity limit | reference q0 +- A (A limited by) | M_ii over the\n\
         #        reference | max |G_i| | max |tau_ref,i| (inverse dynamics along the reference)\n",
    );
    for (i, j) in d.joints.iter().enumerate() {
        let limits = if j.lower.is_finite() {
            format!("{} .. {} {}", num(j.lower), num(j.upper), j.unit)
        } else {
            "continuous".to_string()
        };
        let vel = j
            .velocity_limit
            .map(|v| format!("{} {}/s", num(v), j.unit))
            .unwrap_or_else(|| "none (the paper's speed)".into());
        let _ = writeln!(
            out,
            "# {} {}: {limits} | {vel} | {} +- {} ({}) | {} .. {} | {} | {}",
            i + 1,
            j.name,
            num(j.centre),
            num(j.amplitude),
            j.amplitude_by,
            num(j.m_ii.0),
            num(j.m_ii.1),
            num(j.gravity_max),
            num(j.torque_max)
        );
    }
    out.push('\n');
}

/// The whole scenario text (sealed with its digest). `dir` is the directory the file goes to
/// (relative URDF paths), `command` the command line that wrote it.
#[allow(clippy::too_many_arguments)]
pub fn scenario_text(
    robot: &LoadedRobot,
    d: &Derivation,
    name: &str,
    dir: &Path,
    command: &str,
    t_end: f64,
    notes: &[String],
) -> String {
    let n = d.joints.len();
    let j = &d.joints;
    let mut out = String::new();
    header(&mut out, robot, d, command);
    for note in notes {
        let _ = writeln!(out, "# {note}");
    }
    if !notes.is_empty() {
        out.push('\n');
    }
    let _ = writeln!(out, "name = {}", quoted(name));
    let _ = writeln!(
        out,
        "description = {}\n",
        quoted(&format!(
            "{} under the paper's Delay 1, written by ppc init",
            robot.model.name()
        ))
    );
    robot_table(&mut out, robot, dir);
    let _ = writeln!(
        out,
        "[initial]                     # at rest at the reference's centre q0 (also the pre-history)\n\
         # q0: the pose of rank {} (candidate {}; 0 is the midpoint) of {POSE_CANDIDATES} inside the limits' margins, ranked by\n\
         # max_i |G_i(q)| / K_d,i(q), the speed at which gravity makes a joint sag against the velocity\n\
         # loop's damper (K_d below, at that pose): {} rad/s; the best-ranked whose run held the funnel\n\
         # (see \"tried\" above); mode spread there {}\nq = {}\nqd = {}\n",
        d.rank,
        d.candidate,
        num(d.gravity_speed),
        num(d.spread),
        list(j.iter().map(|j| j.centre)),
        list(vec![0.0; n])
    );
    let _ = writeln!(
        out,
        "[reference]                   # q_d,i = q0_i + A_i sin(0.2 pi t)\n\
         # A_i = min({MAX_AMPLITUDE_REVOLUTE} rad ({MAX_AMPLITUDE_PRISMATIC} m prismatic), {AMPLITUDE_ROOM} of the range left by margins of {LIMIT_MARGIN} of the\n\
         # range at each limit, {VELOCITY_FRACTION} of the velocity limit / (0.2 pi)): inside the limits, clear of them\n\
         amplitude = {}\nfrequency_hz = {}\nphase = {}\noffset = {}\n",
        list(j.iter().map(|j| j.amplitude)),
        list(vec![REFERENCE_HZ; n]),
        list(vec![0.0; n]),
        list(j.iter().map(|j| j.centre))
    );
    let _ = writeln!(
        out,
        "[disturbance]                 # none. The paper's form, d_i = a_i sin(0.2 pi t) + b_i [N m], about\n\
         # 1 rad/s^2 on every joint (a_i = M_ii(q0), b_i = a_i / 2, as in scenarios/robots/):\n\
         # amplitude = {}\n# offset = {}\n\
         amplitude = {}\nfrequency_hz = {}\nphase = {}\noffset = {}\n",
        list(j.iter().map(|j| j.m_ii.1)),
        list(j.iter().map(|j| j.m_ii.1 / 2.0)),
        list(vec![0.0; n]),
        list(vec![REFERENCE_HZ; n]),
        list(vec![0.0; n]),
        list(vec![0.0; n])
    );
    let _ = writeln!(
        out,
        "[delay.state]                 # Delay 1 (the paper's Table 1): tau_s = 8 ms\n\
         kind = \"constant\"\noffset = {TAU_S}\n\
         # tolerance = 0.002           # on a real link: extra age accepted over the delay (jitter)\n\n\
         [delay.input]                 # tau_u = 8 ms, unknown to the controller, bounded by taubar_u\n\
         kind = \"constant\"\noffset = {TAU_U}\nbound = {TAU_U_BOUND}\n"
    );
    controller_table(&mut out, d);
    out.push_str(
        "[observer]                    # the paper's super-twisting observer and gains\n\
         kind = \"super_twisting\"\nalpha1 = 3.0\nalpha2 = 1.0\nalpha3 = 1.0\nalpha4 = 1.0\nalpha5 = 0.15\nbeta = 1.1\n\n",
    );
    let _ = writeln!(
        out,
        "[sim]\nt_end = {}              # one period of the reference: {T_END}\ndt = {DT}\n\
         control_period = {CONTROL_PERIOD}       # a real robot's 1 kHz loop\nrecord_every = 10",
        ppc_tune::keys::toml_number(t_end)
    );
    seal(&out)
}

/// The `[controller]` table with the gains' rule.
fn controller_table(out: &mut String, d: &Derivation) {
    let j = &d.joints;
    let same = |f: &dyn Fn(&JointPlan) -> f64| {
        let first = num(f(&j[0]));
        if j.iter().all(|x| num(f(x)) == first) {
            first
        } else {
            list(j.iter().map(f))
        }
    };
    let _ = writeln!(
        out,
        "[controller]\nkind = \"ppc\"\n\
         # Velocity stage: near sigma = 0 the law is a damper u ~ -K_d (x2 + I - mu), K_d = 4 k_i2 / lambda_i2^2.\n\
         # K_d,i = {} rad/s x max M_ii ({FASTEST_MODE_TIMES_DELAY} / (tau_s + taubar_u + T_c): every joint's own rate), then the modes\n\
         # of M(q)^-1 diag(K_d) over the reference faster than that shaved off the joints that make\n\
         # them (light joints coupled to heavy ones give up gain): modes {} .. {} rad/s (spread {} at q0).\n\
         # K_d = {}\n\
         # Position stage: mu_i = -k_i1 T(z_i) supplies the steady offset mu_i = max|qd_d,i| + max|tau_ref,i|\n\
         # (tau_s + taubar_u + 1 / K_d,i) (the reference's speed, the torque held by the damper and in\n\
         # the integral of past u) at |z_i| = {}: k_i1 = offset / T({}); offsets {}.\n\
         k_position = {}\nk_velocity = {}",
        num(d.fastest_mode),
        num(d.modes.0),
        num(d.modes.1),
        num(d.spread),
        list(j.iter().map(|j| j.damping)),
        num(Z_STEADY),
        num(Z_STEADY),
        list(j.iter().map(|j| j.offset)),
        list(j.iter().map(|j| j.k_position)),
        list(j.iter().map(|j| j.k_velocity)),
    );
    let _ = writeln!(
        out,
        "# lambda_i1 = (start - end) e^(-{POSITION_RATE} t) + end: end = max({POSITION_END_REVOLUTE} rad ({POSITION_END_PRISMATIC} m prismatic), {POSITION_END_TRAVEL} x the\n\
         # reference's travel over tau_s + T_c, min(2 k_i1 / ({POSITION_LOOP_FRACTION} K_d,i / max M_ii), {POSITION_END_CAP} A_i): the position loop\n\
         # at most {POSITION_LOOP_FRACTION} of the joint's velocity loop, the funnel at most {POSITION_END_CAP} x the motion), start = max({POSITION_START_RATIO} x\n\
         # {POSITION_END_REVOLUTE} rad, 2 end); lambda_i2 constant: max({VELOCITY_FUNNEL} rad/s, {VELOCITY_FUNNEL_MARGIN} x the larger of the joint's own excursion\n\
         # (its offset, or its first sag max|(M^-1 G)_i| (tau_s + taubar_u + T_c + 1 / {}) before the loop answers) and\n\
         # what the others' excursions induce, sum_j max |M_ij| / M_ii excursion_j)\n\
         position_funnel = {{ start = {}, end = {}, rate = {} }}\n\
         velocity_funnel = {{ start = {}, end = {}, rate = 2.0 }}\n\
         reference_time = \"stamp\"\nvelocity_law = \"scaled\"\nintegral = true\non_violation = \"stop\"\n",
        num(d.fastest_mode),
        same(&|x| x.position_funnel.0),
        same(&|x| x.position_funnel.1),
        same(&|x| x.position_funnel.2),
        same(&|x| x.velocity_funnel),
        same(&|x| x.velocity_funnel),
    );
}
