//! Every per-joint value of a new robot's scenario, derived from its model (the rules are in
//! the crate's docs, [`crate`]; each constant here is one of them).

use std::f64::consts::PI;

use nalgebra::{DMatrix, SymmetricEigen};
use ppc_dynamics::{JointKind, Model};

use crate::InitError;

/// The plant step \[s\] (the paper's scenarios').
pub const DT: f64 = 1e-4;
/// The control period \[s\]: a real robot's 1 kHz loop.
pub const CONTROL_PERIOD: f64 = 1e-3;
/// The horizon \[s\]: one period of the reference.
pub const T_END: f64 = 10.0;
/// The reference's frequency \[Hz\] (the paper's `0.2 pi t`).
pub const REFERENCE_HZ: f64 = 0.1;
/// Delay 1 of the paper (Table 1): `tau_s` \[s\].
pub const TAU_S: f64 = 0.008;
/// Delay 1: `tau_u` \[s\].
pub const TAU_U: f64 = 0.008;
/// Delay 1: the known bound `taubar_u` \[s\].
pub const TAU_U_BOUND: f64 = 0.015;
/// The largest reference amplitude of a revolute joint \[rad\] (the paper's is `pi/12`).
pub const MAX_AMPLITUDE_REVOLUTE: f64 = 0.2;
/// The largest reference amplitude of a prismatic joint \[m\].
pub const MAX_AMPLITUDE_PRISMATIC: f64 = 0.02;
/// The reference keeps clear of each position limit by this fraction of the joint's range.
pub const LIMIT_MARGIN: f64 = 0.1;
/// The reference's amplitude is at most this fraction of the room left between the margins
/// (so that its centre can move).
pub const AMPLITUDE_ROOM: f64 = 0.25;
/// The reference's peak speed is at most this fraction of the joint's velocity limit.
pub const VELOCITY_FRACTION: f64 = 0.25;
/// The peak speed of the paper's reference, `(pi/12)(0.2 pi)` \[rad/s\]: the cap of a joint
/// whose URDF gives no velocity limit.
pub const PAPER_REFERENCE_SPEED: f64 = PI / 12.0 * 0.2 * PI;
/// Candidate centres of the reference searched (the limits' midpoint first).
pub const POSE_CANDIDATES: usize = 256;
/// Reference samples over one period for the model's bounds.
pub const REFERENCE_SAMPLES: usize = 64;
/// The smallest velocity funnel `lambda_2` \[rad/s\] (the paper's steady value, held from t = 0).
pub const VELOCITY_FUNNEL: f64 = 2.0;
/// `lambda_i2 = max(VELOCITY_FUNNEL, VELOCITY_FUNNEL_MARGIN mu_i)`: the velocity stage's
/// error `x2 + s I - mu` is of the size of the offset `mu_i` in a transient.
pub const VELOCITY_FUNNEL_MARGIN: f64 = 2.0;
/// The position funnel's smallest steady bound `lambda_1(inf)` of a revolute joint \[rad\] (the
/// paper's).
pub const POSITION_END_REVOLUTE: f64 = 0.05;
/// The same for a prismatic joint \[m\].
pub const POSITION_END_PRISMATIC: f64 = 0.005;
/// `lambda_1(inf)` is at least this many times the reference's travel over one delayed
/// control period, `max |qd_d| (tau_s + T_c)`.
pub const POSITION_END_TRAVEL: f64 = 20.0;
/// The position loop's rule for `lambda_1(inf)` is capped at this many times the reference's
/// amplitude (a funnel much wider than the motion would prescribe nothing).
pub const POSITION_END_CAP: f64 = 3.0;
/// `lambda_1(0) = max(POSITION_START_RATIO lambda_floor, 2 lambda_1(inf))`.
pub const POSITION_START_RATIO: f64 = 10.0;
/// The position funnel's rate \[1/s\] (the paper's).
pub const POSITION_RATE: f64 = 3.0;
/// The fastest velocity-loop mode is `FASTEST_MODE_TIMES_DELAY / (tau_s + taubar_u + T_c)`.
pub const FASTEST_MODE_TIMES_DELAY: f64 = 1.5;
/// The normalised position error that supplies the steady offset `mu_i` (`|z_i| <= Z_STEADY`
/// while tracking).
pub const Z_STEADY: f64 = 1.0 / 3.0;
/// The position loop `2 k_i1 / lambda_1(inf)` is at most this fraction of the joint's own
/// velocity-loop rate `K_d,i / max M_ii`.
pub const POSITION_LOOP_FRACTION: f64 = 0.5;

/// One joint's derived values.
#[derive(Debug, Clone, PartialEq)]
pub struct JointPlan {
    /// URDF joint name.
    pub name: String,
    /// `"rad"` or `"m"`.
    pub unit: &'static str,
    /// Position limits (`-inf`, `inf` for a continuous joint).
    pub lower: f64,
    /// Upper position limit.
    pub upper: f64,
    /// Velocity limit (`None` when the URDF gives none).
    pub velocity_limit: Option<f64>,
    /// The reference's centre `q0` (its offset; also the initial pose).
    pub centre: f64,
    /// Its amplitude.
    pub amplitude: f64,
    /// What limited the amplitude: `"cap"`, `"range"` or `"velocity"`.
    pub amplitude_by: &'static str,
    /// `min, max` of `M_ii(q)` over the reference.
    pub m_ii: (f64, f64),
    /// `max |G_i(q)|` over the reference.
    pub gravity_max: f64,
    /// `max |tau_ref,i|` over the reference (inverse dynamics along it).
    pub torque_max: f64,
    /// The velocity-loop damping `K_d,i = c m_i` \[N m s/rad\].
    pub damping: f64,
    /// `k_i1`.
    pub k_position: f64,
    /// `k_i2`.
    pub k_velocity: f64,
    /// `lambda_i1`: start, end, rate.
    pub position_funnel: (f64, f64, f64),
    /// The steady offset `mu_i` the position stage supplies \[rad/s\]: `max |qd_d,i| + max
    /// |tau_ref,i| (tau_s + taubar_u + 1 / K_d,i)`.
    pub offset: f64,
    /// `lambda_i2`, constant \[rad/s\].
    pub velocity_funnel: f64,
}

/// The derivation for one robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Derivation {
    /// One plan per joint.
    pub joints: Vec<JointPlan>,
    /// The velocity loop's modes over the reference, `min` and `max` of the eigenvalues of
    /// `M(q)^-1 diag(K_d)` \[rad/s\].
    pub modes: (f64, f64),
    /// The fastest mode asked for \[rad/s\].
    pub fastest_mode: f64,
    /// The spread `max/min` of the velocity loop's modes at the chosen centre.
    pub spread: f64,
    /// The pose score at the centre, `max_i |G_i| / K_d,i` \[rad/s\].
    pub gravity_speed: f64,
    /// Which candidate centre was chosen (0: the limits' midpoint).
    pub candidate: usize,
    /// Its rank by score (0: the best).
    pub rank: usize,
    /// Joints whose URDF gives no velocity limit (their speed is the paper's).
    pub no_velocity_limit: Vec<String>,
}

/// A joint's admissible reference: the interval its centre may take, and its amplitude.
struct Room {
    lo: f64,
    hi: f64,
    amplitude: f64,
    by: &'static str,
}

/// The reference's room per joint; refuses a joint without position limits (but continuous
/// ones) or with an empty range.
fn rooms(model: &Model) -> Result<(Vec<Room>, Vec<String>), InitError> {
    let omega = 2.0 * PI * REFERENCE_HZ;
    let mut out = Vec::new();
    let mut no_velocity = Vec::new();
    for j in model.joints() {
        let cap = match j.kind {
            JointKind::Prismatic => MAX_AMPLITUDE_PRISMATIC,
            _ => MAX_AMPLITUDE_REVOLUTE,
        };
        let speed = if j.velocity.is_finite() && j.velocity > 0.0 {
            VELOCITY_FRACTION * j.velocity
        } else {
            no_velocity.push(j.name.clone());
            PAPER_REFERENCE_SPEED
        };
        let by_velocity = speed / omega;
        let (lo, hi, by_range) = if j.kind == JointKind::Continuous {
            (-PI, PI, f64::INFINITY)
        } else {
            if !(j.lower.is_finite() && j.upper.is_finite()) {
                return Err(InitError::Unsafe(format!(
                    "joint `{}` is {} but its URDF gives no position limits: a reference cannot be kept clear of limits it does not know; add <limit lower=\"...\" upper=\"...\"> to the joint, or lock it (--lock {}=VALUE)",
                    j.name,
                    if j.kind == JointKind::Prismatic {
                        "prismatic"
                    } else {
                        "revolute"
                    },
                    j.name
                )));
            }
            let range = j.upper - j.lower;
            let margin = LIMIT_MARGIN * range;
            let room = range - 2.0 * margin;
            if room.is_nan() || room <= 0.0 {
                return Err(InitError::Unsafe(format!(
                    "joint `{}` has an empty range ({} .. {}); lock it (--lock {}=VALUE)",
                    j.name, j.lower, j.upper, j.name
                )));
            }
            (j.lower + margin, j.upper - margin, AMPLITUDE_ROOM * room)
        };
        let (amplitude, by) = [(cap, "cap"), (by_range, "range"), (by_velocity, "velocity")]
            .into_iter()
            .fold((f64::INFINITY, "cap"), |a, b| if b.0 < a.0 { b } else { a });
        out.push(Room {
            lo: lo + amplitude,
            hi: hi - amplitude,
            amplitude,
            by,
        });
    }
    Ok((out, no_velocity))
}

/// The least inertia a joint must move, `M_ii` \[kg m^2 or kg\]: below it the joint moves no
/// mass (a model's relative positive-definiteness test passes a chain whose every inertia is
/// 1e-35).
pub const MIN_INERTIA: f64 = 1e-9;

/// `M(q)` as a matrix, if it is positive definite and every joint moves [`MIN_INERTIA`].
fn mass(model: &Model, data: &mut ppc_dynamics::Data, q: &[f64]) -> Option<DMatrix<f64>> {
    let n = model.dof();
    if !model.is_mass_matrix_positive_definite(data, q) {
        return None;
    }
    let m = DMatrix::from_row_slice(n, n, &data.mass);
    (0..n).all(|i| m[(i, i)] >= MIN_INERTIA).then_some(m)
}

/// Iterations of `shaved_damping`.
pub const SHAVE_STEPS: usize = 100;

/// The velocity loop's damping per joint, `K_d,i`: every joint's own rate `K_d,i / max M_ii`
/// at `fastest`, then the modes faster than `fastest` shaved: while some sample's
/// `M^-1 diag(K_d)` has an eigenvalue `lambda > fastest` (eigenvector `v`, `|v| = 1`), each
/// `ln K_d,i` is lowered by `v_i^2 ln(lambda / fastest)` (to first order, `d ln(lambda) /
/// d ln K_d,i = v_i^2`: the joints that make the mode lose the gain it has too much). Heavy
/// joints keep their damping; the light joints that couple into a fast mode give theirs up.
fn shaved_damping(m_max: &[f64], minvs: &[DMatrix<f64>], fastest: f64) -> Vec<f64> {
    let n = m_max.len();
    let mut x: Vec<f64> = m_max.iter().map(|m| (fastest * m).ln()).collect();
    for _ in 0..SHAVE_STEPS {
        let mut worst: Option<(f64, Vec<f64>)> = None;
        for minv in minvs {
            let s = DMatrix::from_fn(n, n, |i, j| (0.5 * (x[i] + x[j])).exp() * minv[(i, j)]);
            let e = SymmetricEigen::new(s);
            let k = e.eigenvalues.imax();
            if worst.as_ref().is_none_or(|w| e.eigenvalues[k] > w.0) {
                worst = Some((
                    e.eigenvalues[k],
                    (0..n).map(|i| e.eigenvectors[(i, k)].powi(2)).collect(),
                ));
            }
        }
        let Some((lambda, v)) = worst else { break };
        if lambda <= fastest * (1.0 + 1e-3) {
            break;
        }
        // A little more than the first-order step, so that it converges from above.
        let cut = 1.1 * (lambda / fastest).ln();
        for (x, v) in x.iter_mut().zip(&v) {
            *x -= cut * v;
        }
    }
    x.iter().map(|x| x.exp()).collect()
}

/// Eigenvalues of `M^-1 diag(k)` (those of the symmetric `diag(k)^1/2 M^-1 diag(k)^1/2`).
fn modes(minv: &DMatrix<f64>, k: &[f64]) -> (f64, f64) {
    let n = minv.nrows();
    let s = DMatrix::from_fn(n, n, |i, j| k[i].sqrt() * minv[(i, j)] * k[j].sqrt());
    let e = SymmetricEigen::new(s).eigenvalues;
    (e.min(), e.max())
}

/// The `k`-th point of the additive recurrence of Roberts (the `R_n` sequence) in `[0, 1)^n`.
fn low_discrepancy(k: usize, n: usize) -> Vec<f64> {
    // phi_n: the unique positive root of x^(n+1) = x + 1.
    let mut phi = 2.0_f64;
    for _ in 0..64 {
        phi = (1.0 + phi).powf(1.0 / (n as f64 + 1.0));
    }
    (0..n)
        .map(|i| (0.5 + k as f64 / phi.powi(i as i32 + 1)).fract())
        .collect()
}

/// Reference samples of the pose score (of [`REFERENCE_SAMPLES`], evenly spaced).
pub const SCORE_SAMPLES: usize = 8;

/// The pose score: `max_i max_t |G_i(q(t))| / K_d,i` \[rad/s\] over [`SCORE_SAMPLES`] samples
/// of the reference around `q` (lower is better): the speed at which gravity makes a joint
/// sag against the velocity loop's damper, with `K_d = c w`, `w` the balanced scale at `q`
/// and `c` putting the fastest mode over the samples at `fastest`; with the spread of the
/// modes at `q`. `None` if `M` is not positive definite at a sample.
fn score(
    model: &Model,
    data: &mut ppc_dynamics::Data,
    q: &[f64],
    a: &[f64],
    fastest: f64,
) -> Option<(f64, f64)> {
    let n = q.len();
    let mut minvs = Vec::new();
    let mut m_max = vec![0.0_f64; n];
    let mut gravity = vec![0.0_f64; n];
    for k in 0..SCORE_SAMPLES {
        let (qk, _, _) = sample(q, a, k * REFERENCE_SAMPLES / SCORE_SAMPLES);
        let m = mass(model, data, &qk)?;
        minvs.push(m.clone().cholesky()?.inverse());
        for i in 0..n {
            m_max[i] = m_max[i].max(m[(i, i)]);
        }
        model.compute_gravity(data, &qk);
        for (g, gk) in gravity.iter_mut().zip(&data.gravity) {
            *g = g.max(gk.abs());
        }
    }
    let kd = shaved_damping(&m_max, &minvs, fastest);
    let (lo, hi) = modes(&minvs[0], &kd);
    let speed = gravity
        .iter()
        .zip(&kd)
        .map(|(g, k)| g / k)
        .fold(0.0, f64::max);
    (speed.is_finite() && lo > 0.0).then_some((speed, hi / lo))
}

/// A candidate centre of the reference: the pose, its index among the candidates, its score
/// and the spread of its modes.
type Candidate = (Vec<f64>, usize, f64, f64);

/// The candidate centres of the reference, best score first: the limits' midpoint and
/// [`POSE_CANDIDATES`]` - 1` low-discrepancy points of the admissible box.
fn centres(model: &Model, rooms: &[Room], fastest: f64) -> Result<Vec<Candidate>, InitError> {
    let n = model.dof();
    let mut data = model.new_data();
    let mut all: Vec<Candidate> = Vec::new();
    for k in 0..POSE_CANDIDATES {
        let u = if k == 0 {
            vec![0.5; n]
        } else {
            low_discrepancy(k, n)
        };
        let q: Vec<f64> = rooms
            .iter()
            .zip(&u)
            .map(|(r, u)| {
                if r.hi > r.lo {
                    r.lo + u * (r.hi - r.lo)
                } else {
                    0.5 * (r.lo + r.hi)
                }
            })
            .collect();
        let a: Vec<f64> = rooms.iter().map(|r| r.amplitude).collect();
        if let Some((speed, spread)) = score(model, &mut data, &q, &a, fastest) {
            all.push((q, k, speed, spread));
        }
    }
    all.sort_by(|a, b| a.2.total_cmp(&b.2).then(a.1.cmp(&b.1)));
    if all.is_empty() {
        return Err(InitError::Unsafe(format!(
            "the mass matrix of `{}` is not positive definite, or some joint's inertia M_ii is below {MIN_INERTIA} kg m^2, at every one of {POSE_CANDIDATES} poses inside its limits: a joint moves no mass (a zero-mass chain); give its links <inertial> masses and inertias",
            model.name()
        )));
    }
    Ok(all)
}

/// The reference at sample `k` of [`REFERENCE_SAMPLES`]: `q`, `qd`, `qdd`.
fn sample(c: &[f64], a: &[f64], k: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let w = 2.0 * PI * REFERENCE_HZ;
    let t = k as f64 / (REFERENCE_SAMPLES as f64 * REFERENCE_HZ);
    let (s, co) = (w * t).sin_cos();
    (
        c.iter().zip(a).map(|(c, a)| c + a * s).collect(),
        a.iter().map(|a| a * w * co).collect(),
        a.iter().map(|a| -a * w * w * s).collect(),
    )
}

/// Bounds of the model over the reference: per joint `M_ii` (min, max), the balanced inertia
/// scale at the centre, `|G_i|` and `|tau_ref,i|` (max); and the inverse mass matrices of the samples.
struct Bounds {
    m_ii: Vec<(f64, f64)>,
    gravity: Vec<f64>,
    torque: Vec<f64>,
    sag: Vec<f64>,
    /// `max |M_ij| / M_ii` over the reference (`i != j`; 0 on the diagonal).
    coupling: DMatrix<f64>,
    minv: Vec<DMatrix<f64>>,
}

fn bounds(model: &Model, c: &[f64], a: &[f64]) -> Result<Bounds, InitError> {
    let n = model.dof();
    let mut data = model.new_data();
    let mut b = Bounds {
        m_ii: vec![(f64::INFINITY, 0.0); n],
        gravity: vec![0.0; n],
        torque: vec![0.0; n],
        sag: vec![0.0; n],
        coupling: DMatrix::zeros(n, n),
        minv: Vec::new(),
    };
    for k in 0..REFERENCE_SAMPLES {
        let (q, qd, qdd) = sample(c, a, k);
        let Some(m) = mass(model, &mut data, &q) else {
            return Err(InitError::Unsafe(format!(
                "the mass matrix of `{}` is not positive definite, or a joint's inertia is below {MIN_INERTIA}, along the reference (at q = {q:?}): a joint moves no mass",
                model.name()
            )));
        };
        let minv = m.clone().cholesky().map(|c| c.inverse()).ok_or_else(|| {
            InitError::Unsafe(format!("M(q) of `{}` cannot be inverted", model.name()))
        })?;
        model.compute_gravity(&mut data, &q);
        let g = data.gravity.clone();
        let sag = &minv * nalgebra::DVector::from_column_slice(&g);
        let tau = ppc_dynamics::rnea(model, &mut data, &q, &qd, &qdd).to_vec();
        for i in 0..n {
            let (lo, hi) = b.m_ii[i];
            b.m_ii[i] = (lo.min(m[(i, i)]), hi.max(m[(i, i)]));
            b.gravity[i] = b.gravity[i].max(g[i].abs());
            b.torque[i] = b.torque[i].max(tau[i].abs());
            b.sag[i] = b.sag[i].max(sag[i].abs());
            for j in (0..n).filter(|j| *j != i) {
                b.coupling[(i, j)] = b.coupling[(i, j)].max(m[(i, j)].abs() / m[(i, i)]);
            }
        }
        b.minv.push(minv);
    }
    Ok(b)
}

/// `T(eta) = ln((1 + eta) / (1 - eta))`.
fn t_of(eta: f64) -> f64 {
    ((1.0 + eta) / (1.0 - eta)).ln()
}

/// The poses [`derive_at`] may centre the reference on, best score first (see the crate
/// docs), with the joints that have no velocity limit; refuses a robot without position
/// limits or whose mass matrix is nowhere positive definite.
pub fn poses(model: &Model) -> Result<Poses, InitError> {
    let (rooms, no_velocity_limit) = rooms(model)?;
    let fastest_mode = FASTEST_MODE_TIMES_DELAY / (TAU_S + TAU_U_BOUND + CONTROL_PERIOD);
    let candidates = centres(model, &rooms, fastest_mode)?;
    Ok(Poses {
        amplitude: rooms.iter().map(|r| r.amplitude).collect(),
        amplitude_by: rooms.iter().map(|r| r.by).collect(),
        candidates,
        fastest_mode,
        no_velocity_limit,
    })
}

/// The ranked candidate centres of a robot's reference ([`poses`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Poses {
    amplitude: Vec<f64>,
    amplitude_by: Vec<&'static str>,
    candidates: Vec<Candidate>,
    fastest_mode: f64,
    no_velocity_limit: Vec<String>,
}

impl Poses {
    /// How many candidates there are (those where `M` is positive definite).
    pub fn len(&self) -> usize {
        self.candidates.len()
    }

    /// Whether there is none (never: [`poses`] refuses that).
    pub fn is_empty(&self) -> bool {
        self.candidates.is_empty()
    }
}

/// Derives every per-joint value of the scenario of `model` around the candidate pose of
/// rank `rank` (0: the best score) of `poses` (see the crate docs).
pub fn derive_at(model: &Model, poses: &Poses, rank: usize) -> Result<Derivation, InitError> {
    let (c, candidate, gravity_speed, spread) = poses
        .candidates
        .get(rank)
        .cloned()
        .ok_or_else(|| InitError::Internal(format!("no pose of rank {rank}")))?;
    let fastest_mode = poses.fastest_mode;
    let no_velocity_limit = poses.no_velocity_limit.clone();
    let a = poses.amplitude.clone();
    let b = bounds(model, &c, &a)?;
    // K_d = scale * w: the fastest mode over the reference at `fastest_mode`.
    let m_max: Vec<f64> = b.m_ii.iter().map(|m| m.1).collect();
    let damping = shaved_damping(&m_max, &b.minv, fastest_mode);
    let (lo, hi) = b
        .minv
        .iter()
        .map(|minv| modes(minv, &damping))
        .fold((f64::INFINITY, 0.0_f64), |acc, m| {
            (acc.0.min(m.0), acc.1.max(m.1))
        });
    let omega = 2.0 * PI * REFERENCE_HZ;
    let react = TAU_S + TAU_U_BOUND + CONTROL_PERIOD + 1.0 / fastest_mode;
    let n = model.dof();
    // The steady offset the position stage supplies: the reference's speed, and the torque
    // held against the damper (tau / K_d) and in the integral (tau (tau_s + taubar_u)).
    let offset: Vec<f64> = (0..n)
        .map(|i| a[i] * omega + b.torque[i] * (TAU_S + TAU_U_BOUND + 1.0 / damping[i]))
        .collect();
    // A joint's own velocity-stage excursion: that offset, or the first sag (gravity unopposed
    // until the loop answers); and what the other joints' excursions induce through the
    // inertial coupling, sum_j max |M_ij| / M_ii excursion_j.
    let own: Vec<f64> = (0..n).map(|i| offset[i].max(b.sag[i] * react)).collect();
    let joints = model
        .joints()
        .iter()
        .enumerate()
        .map(|(i, j)| {
            let prismatic = j.kind == JointKind::Prismatic;
            let floor = if prismatic {
                POSITION_END_PRISMATIC
            } else {
                POSITION_END_REVOLUTE
            };
            let k_position = offset[i] / t_of(Z_STEADY);
            let rate = damping[i] / b.m_ii[i].1;
            let travel = a[i] * omega * (TAU_S + CONTROL_PERIOD);
            let end = floor.max(POSITION_END_TRAVEL * travel).max(
                (2.0 * k_position / (POSITION_LOOP_FRACTION * rate))
                    .min(POSITION_END_CAP * a[i].max(floor)),
            );
            let start = (POSITION_START_RATIO * floor).max(2.0 * end);
            let induced: f64 = (0..n).map(|k| b.coupling[(i, k)] * own[k]).sum();
            let velocity_funnel = VELOCITY_FUNNEL.max(VELOCITY_FUNNEL_MARGIN * own[i].max(induced));
            JointPlan {
                name: j.name.clone(),
                unit: if prismatic { "m" } else { "rad" },
                lower: j.lower,
                upper: j.upper,
                velocity_limit: (j.velocity.is_finite() && j.velocity > 0.0).then_some(j.velocity),
                centre: c[i],
                amplitude: a[i],
                amplitude_by: poses.amplitude_by[i],
                m_ii: b.m_ii[i],
                gravity_max: b.gravity[i],
                torque_max: b.torque[i],
                damping: damping[i],
                k_position,
                k_velocity: damping[i] * velocity_funnel * velocity_funnel / 4.0,
                position_funnel: (start, end, POSITION_RATE),
                offset: offset[i],
                velocity_funnel,
            }
        })
        .collect();
    Ok(Derivation {
        joints,
        modes: (lo, hi),
        fastest_mode,
        spread,
        gravity_speed,
        candidate,
        rank,
        no_velocity_limit,
    })
}
