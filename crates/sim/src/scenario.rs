//! The scenario file: raw serde types, exactly the TOML a user writes.
//!
//! Every table rejects unknown keys. Omitted keys take the defaults of the paper's experiment
//! (SPEC section 3 and 6), so `[robot]` alone is the paper's arm. Per-joint quantities are
//! lists with one entry per joint; funnel parameters may also be a single number applied to
//! every joint. A scenario becomes typed, checked values through [`crate::Config::from_scenario`];
//! after validation every optional key is filled in, so serialising the scenario gives the
//! resolved file that reruns it exactly.

use ppc_control::StaGains;
use ppc_dynamics::TwoLinkParams;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::collections::BTreeMap;
use std::f64::consts::{FRAC_PI_2, PI};

/// A whole scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name; default output directory `runs/<name>`.
    #[serde(default = "default_name")]
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The true robot.
    #[serde(default)]
    pub robot: RobotSpec,
    /// The observer's nominal model; omitted keys copy the robot's.
    #[serde(default)]
    pub nominal: NominalSpec,
    /// Initial state `q(0), qd(0)`, held as the pre-history `t < 0`.
    #[serde(default)]
    pub initial: InitialSpec,
    /// The desired trajectory; omitted keys take the paper's values.
    #[serde(default = "paper_reference", deserialize_with = "reference_table")]
    pub reference: SinusoidSpec,
    /// The external disturbance `d(t)`; omitted keys take the paper's values.
    #[serde(
        default = "default_disturbance",
        deserialize_with = "disturbance_table"
    )]
    pub disturbance: SinusoidSpec,
    /// The two delays.
    #[serde(default)]
    pub delay: DelaysSpec,
    /// The controller.
    #[serde(default)]
    pub controller: ControllerSpec,
    /// The robot-side disturbance observer.
    #[serde(default)]
    pub observer: ObserverSpec,
    /// Seeded measurement and torque noise.
    #[serde(default)]
    pub noise: NoiseSpec,
    /// Time grid, recording and interpolation.
    #[serde(default)]
    pub sim: SimSpec,
}

fn default_name() -> String {
    "scenario".to_string()
}

/// `[robot]`: the true robot. Either the paper's planar two-link arm in closed form
/// (`kind = "two_link"`, SPEC section 6, with its `inertia`, `mass`, `length` and
/// `link_inertia` keys), a built-in URDF robot (`kind = "two_link_urdf"`, `"planar3"`, `"ur5"`,
/// `"panda"`; `robots/`), or any URDF serial chain (`kind = "urdf"`, `urdf = "path"`, the path
/// relative to the scenario file's directory), or a MuJoCo model (`kind = "mujoco"`,
/// `model = "file.xml"`: MuJoCo steps the robot; needs the `mujoco` feature and a `[nominal]`
/// model). The two-link keys are rejected for URDF and MuJoCo robots, `urdf` for the others,
/// `model` but for `kind = "mujoco"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// The robot: `"two_link"` (default; `"urdf"` when only `urdf` is given), a built-in URDF
    /// robot's name, or `"urdf"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    /// (`kind = "urdf"`) The URDF file, relative to the scenario file's directory. The resolved
    /// scenario holds it as an absolute path, so that it reruns from any directory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub urdf: Option<String>,
    /// (`kind = "mujoco"`) The MJCF file MuJoCo loads, relative to the scenario file's
    /// directory (absolute in the resolved scenario). Its gravity, damping, friction loss,
    /// armature, limits and contacts act as the file says; `g` and `mass_scale` are not used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// (URDF robots) The link the serial chain ends at, for a branching tree (e.g. the real
    /// Franka `panda.urdf`: `"panda_hand"`, its fingers locked). Omitted: inferred when the
    /// tree has one moving branch. The resolved scenario names it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip: Option<String>,
    /// (URDF robots) Joints locked at a value, `{ <joint name> = value }` (rad or m), as in a
    /// reduced model: every joint off the chain is locked anyway (at 0 clamped into its
    /// limits unless given here; a mimic joint follows its locked master), its subtree's mass
    /// kept. The resolved scenario lists every locked joint with its value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lock: Option<BTreeMap<String, f64>>,
    /// Gravitational acceleration \[m/s^2\]; 0 switches gravity off (SPEC 8, item 5). URDF robots
    /// get gravity `(0, 0, -g)` in their base frame; the two-link arm acts in its vertical plane.
    #[serde(default = "default_g")]
    pub g: f64,
    /// (`two_link`) `"standard"` or `"literal"` inertia cross terms (SPEC 8, item 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia: Option<InertiaSpec>,
    /// (`two_link`) Link masses \[kg\]; default `[0.8, 0.5]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<Vec<f64>>,
    /// (`two_link`) Link lengths \[m\]; default `[0.4, 0.2]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length: Option<Vec<f64>>,
    /// (`two_link`) Link inertias about their centres of mass \[kg m^2\]; default `[0.6, 0.4]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link_inertia: Option<Vec<f64>>,
    /// Mass scale per link, `{ <link name> = factor }`: the link's mass and rotational inertia
    /// are multiplied by `factor` (> 0, centre of mass unchanged), e.g. a payload. Link names
    /// are the model's movable links (URDF link names; `"link1"`, `"link2"` for `two_link`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_scale: Option<BTreeMap<String, f64>>,
    /// The drives' torque limits \[N m\], one number for every joint or one per joint (each
    /// finite and > 0): the applied torque `F` is saturated to `[-limit, limit]` (the drive
    /// saturates what it applies; the disturbance `d` acts outside the drive). Omitted: no
    /// limit (the paper's arm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_limit: Option<PerJoint>,
}

fn default_g() -> f64 {
    TwoLinkParams::PAPER.g
}

impl Default for RobotSpec {
    /// The paper's arm (`kind`, `inertia` and the parameters are filled in at validation).
    fn default() -> Self {
        RobotSpec {
            kind: None,
            urdf: None,
            model: None,
            tip: None,
            lock: None,
            g: default_g(),
            inertia: None,
            mass: None,
            length: None,
            link_inertia: None,
            mass_scale: None,
            torque_limit: None,
        }
    }
}

/// The paper's two-link masses \[kg\] (from [`TwoLinkParams::PAPER`]).
pub const TWO_LINK_MASS: [f64; 2] = [TwoLinkParams::PAPER.m1, TwoLinkParams::PAPER.m2];
/// The paper's two-link lengths \[m\].
pub const TWO_LINK_LENGTH: [f64; 2] = [TwoLinkParams::PAPER.l1, TwoLinkParams::PAPER.l2];
/// The paper's two-link inertias about the centres of mass \[kg m^2\].
pub const TWO_LINK_INERTIA: [f64; 2] = [TwoLinkParams::PAPER.i1, TwoLinkParams::PAPER.i2];

/// Reading of the two-link inertia cross terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InertiaSpec {
    /// With `m2` on the `cos q2` terms (physically consistent).
    #[default]
    Standard,
    /// As printed (no `m2` on the `cos q2` terms).
    Literal,
}

/// `[nominal]`: the model the observer and the model-based controllers use, which may differ
/// from the true robot. Omitted keys copy `[robot]`: with neither `kind` nor `urdf` the
/// nominal model is the robot's (with its own `g`, two-link parameters or `mass_scale` where
/// given); `kind` / `urdf` name another model, as for `[robot]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NominalSpec {
    /// Another model: `"two_link"`, a built-in URDF robot's name, or `"urdf"` (with `urdf`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    /// (`kind = "urdf"`) The nominal model's URDF file, relative to the scenario file's
    /// directory (absolute in the resolved scenario).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub urdf: Option<String>,
    /// (another URDF model) Its chain's tip link, as `robot.tip`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip: Option<String>,
    /// (another URDF model) Its locked joints, as `robot.lock`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lock: Option<BTreeMap<String, f64>>,
    /// Gravitational acceleration of the nominal model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub g: Option<f64>,
    /// (`two_link`) Inertia reading of the nominal model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia: Option<InertiaSpec>,
    /// (`two_link`) Link masses of the nominal model \[kg\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<Vec<f64>>,
    /// (`two_link`) Link lengths of the nominal model \[m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length: Option<Vec<f64>>,
    /// (`two_link`) Link inertias of the nominal model \[kg m^2\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link_inertia: Option<Vec<f64>>,
    /// Mass scale per link of the nominal model, as `robot.mass_scale`; it replaces the
    /// robot's (`{}` for none), e.g. `{ panda_link7 = 0.5 }` for a controller that does not
    /// know half of the last link's mass.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_scale: Option<BTreeMap<String, f64>>,
}

/// `[initial]`: `q(0)`, `qd(0)`, also the pre-history for `t < 0` (SPEC: `q = qd = 0` on
/// `[-0.03, 0)`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// Joint positions \[rad\].
    #[serde(default = "zeros2")]
    pub q: Vec<f64>,
    /// Joint velocities \[rad/s\].
    #[serde(default = "zeros2")]
    pub qd: Vec<f64>,
}

fn zeros2() -> Vec<f64> {
    vec![0.0, 0.0]
}

impl Default for InitialSpec {
    fn default() -> Self {
        InitialSpec {
            q: zeros2(),
            qd: zeros2(),
        }
    }
}

/// A per-joint sinusoid `x_i(t) = offset_i + amplitude_i sin(2 pi frequency_hz_i t + phase_i)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SinusoidSpec {
    /// Amplitudes.
    pub amplitude: Vec<f64>,
    /// Frequencies \[Hz\].
    pub frequency_hz: Vec<f64>,
    /// Phases \[rad\].
    pub phase: Vec<f64>,
    /// Offsets.
    pub offset: Vec<f64>,
}

/// A `[reference]` or `[disturbance]` table as written: every key optional.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PartialSinusoid {
    amplitude: Option<Vec<f64>>,
    frequency_hz: Option<Vec<f64>>,
    phase: Option<Vec<f64>>,
    offset: Option<Vec<f64>>,
}

impl PartialSinusoid {
    /// The table with its omitted keys taken from `default`.
    fn fill(self, default: SinusoidSpec) -> SinusoidSpec {
        SinusoidSpec {
            amplitude: self.amplitude.unwrap_or(default.amplitude),
            frequency_hz: self.frequency_hz.unwrap_or(default.frequency_hz),
            phase: self.phase.unwrap_or(default.phase),
            offset: self.offset.unwrap_or(default.offset),
        }
    }
}

fn reference_table<'de, D: Deserializer<'de>>(d: D) -> Result<SinusoidSpec, D::Error> {
    Ok(PartialSinusoid::deserialize(d)?.fill(paper_reference()))
}

fn disturbance_table<'de, D: Deserializer<'de>>(d: D) -> Result<SinusoidSpec, D::Error> {
    Ok(PartialSinusoid::deserialize(d)?.fill(default_disturbance()))
}

/// The paper's reference: `q_d1 = (pi/12) sin(0.2 pi t)`, `q_d2 = (pi/12) sin(0.2 pi t + pi/2)`:
/// the default of every `[reference]` key, the one place every front end takes it from (the
/// Python `Controller.ppc` too).
pub fn paper_reference() -> SinusoidSpec {
    SinusoidSpec {
        amplitude: vec![PI / 12.0, PI / 12.0],
        frequency_hz: vec![0.1, 0.1],
        phase: vec![0.0, FRAC_PI_2],
        offset: vec![0.0, 0.0],
    }
}

/// The paper's disturbance: `d1 = (pi/6) sin(0.2 pi t)`, `d2 = 0.2` \[N m\].
fn default_disturbance() -> SinusoidSpec {
    SinusoidSpec {
        amplitude: vec![PI / 6.0, 0.0],
        frequency_hz: vec![0.1, 0.0],
        phase: vec![0.0, 0.0],
        offset: vec![0.0, 0.2],
    }
}

/// `[delay]`: `delay.state` (`tau_s`, robot to controller) and `delay.input` (`tau_u`,
/// controller to robot).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DelaysSpec {
    /// `tau_s(t)`, known to the controller.
    #[serde(default)]
    pub state: DelaySpec,
    /// `tau_u(t)`, unknown to the controller, bounded by `bound`.
    #[serde(default)]
    pub input: DelaySpec,
}

/// One delay table, `[delay.state]` or `[delay.input]`. The continuous models give the delay
/// of the signal at every instant: `kind = "none"`, `"constant"` (value `offset`), or
/// `"sine"`: `tau(t) = offset + amplitude sin(2 pi frequency_hz t + phase)`. The packetised
/// models send one packet per control period, each with its own delay or lost: `"trace"`
/// (delays and losses replayed from a recorded `trace` file) and `"random"` (seeded,
/// netem-like, with the [`ppc_link::LinkParams`] field names). Every key is optional here; the
/// validator says which keys each kind uses and refuses the others (one flat table, so that
/// an unknown or misplaced key is reported at its own key path and line).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DelaySpec {
    /// The delay model.
    #[serde(default)]
    pub kind: DelayKind,
    /// (`constant`, `sine`) Constant part \[s\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<f64>,
    /// (`sine`) Amplitude \[s\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amplitude: Option<f64>,
    /// (`sine`) Frequency \[Hz\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency_hz: Option<f64>,
    /// (`sine`) Phase \[rad\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase: Option<f64>,
    /// `delay.input.bound`: `taubar_u`, known to the controller \[s\] (input delay only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bound: Option<f64>,
    /// (`trace`) The trace file, relative to the scenario file's directory: a `ppc net`
    /// recording (`direction,seq,sent,arrived`; the table's direction is read) or a `t,delay`
    /// table. The resolved scenario holds it as an absolute path.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trace: Option<String>,
    /// (`trace`, `random`) Seed of the link's draws; omitted: `noise.seed`. The direction's own
    /// ChaCha8 stream (16 state, 17 input) keeps them apart from the noise streams.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// (`delay.state`, `trace` and `random`) The controller's watchdog \[s\]: when the newest
    /// measurement it holds is older than this at a control instant, the run ends with status
    /// `link_lost`. Omitted: the largest age the link gives over the run (computed before the
    /// run), so the run never ends for that reason.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_age: Option<f64>,
    /// (`delay.state`, every kind) The extra age \[s\] the controller accepts above the largest
    /// `tau_s` of the model (the constant, the sine's peak, the link's largest age or
    /// `max_age`): its `max_state_delay` is that plus `tolerance`. A real link jitters: with a
    /// `constant` delay and no tolerance, a measurement older than the constant by 0.01 ms is
    /// refused (`STAMP_TOO_OLD`). Omitted: 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// (`random`) `ppc_link::LinkParams::delay`: base propagation delay \[s\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay: Option<f64>,
    /// (`random`) Scale of the random part of the delay \[s\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jitter: Option<f64>,
    /// (`random`) The jitter's law: `"uniform"`, `"normal"` or `"pareto"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distribution: Option<ppc_link::JitterDistribution>,
    /// (`random`, with `distribution = "pareto"`) The Pareto shape `alpha > 1`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pareto_shape: Option<f64>,
    /// (`random`) Bernoulli loss probability.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loss: Option<f64>,
    /// (`random`) `"bernoulli"` or `"gilbert_elliott"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loss_model: Option<ppc_link::LossModel>,
    /// (`random`, Gilbert-Elliott) Good to bad transition probability per packet.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ge_p: Option<f64>,
    /// (`random`, Gilbert-Elliott) Bad to good transition probability per packet.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ge_r: Option<f64>,
    /// (`random`, Gilbert-Elliott) Loss probability in the good state.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loss_good: Option<f64>,
    /// (`random`, Gilbert-Elliott) Loss probability in the bad state.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loss_bad: Option<f64>,
    /// (`trace`, `random`) Probability that a delivered packet is delivered twice.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duplicate: Option<f64>,
    /// (`trace`, `random`) Probability that a packet skips the propagation delay (overtakes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reorder: Option<f64>,
    /// (`trace`, `random`) Probability that one bit is flipped: in simulation the receiver's
    /// CRC check rejects the packet, so a corrupted packet is a lost one (counted apart).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corrupt: Option<f64>,
    /// (`trace`, `random`) Link rate \[bit/s\]: serialisation and queueing of the datagrams
    /// (sized as the `ppc net` wire format's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_bps: Option<f64>,
}

impl DelaySpec {
    /// The packetised table of one direction's link parameters, the inverse of what the
    /// validator reads from a table: `kind = "trace"` with a trace (which replaces the delay
    /// and loss keys), else `"random"`, with `seed`; `bound` and `max_age` are the caller's to
    /// set. What `ppc net` validates its link with, exactly as `ppc run` would.
    pub fn packets(p: &ppc_link::LinkParams, seed: u64) -> DelaySpec {
        let traced = p.trace.is_some();
        let drawn = |x: f64| (!traced).then_some(x);
        let drawn_opt = |x: Option<f64>| x.filter(|_| !traced);
        DelaySpec {
            kind: if traced {
                DelayKind::Trace
            } else {
                DelayKind::Random
            },
            trace: p.trace.as_ref().map(|t| t.display().to_string()),
            seed: Some(seed),
            delay: drawn(p.delay),
            jitter: drawn(p.jitter),
            distribution: p.distribution.filter(|_| !traced),
            pareto_shape: drawn_opt(p.pareto_shape),
            loss: drawn(p.loss),
            loss_model: p.loss_model.filter(|_| !traced),
            ge_p: drawn_opt(p.ge_p),
            ge_r: drawn_opt(p.ge_r),
            loss_good: drawn_opt(p.loss_good),
            loss_bad: drawn_opt(p.loss_bad),
            duplicate: Some(p.duplicate),
            reorder: Some(p.reorder),
            corrupt: Some(p.corrupt),
            rate_bps: p.rate_bps,
            ..DelaySpec::default()
        }
    }
}

/// Delay models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DelayKind {
    /// No delay.
    #[default]
    None,
    /// `tau = offset`.
    Constant,
    /// `tau(t) = offset + amplitude sin(2 pi frequency_hz t + phase)`.
    Sine,
    /// Packets with the delays and losses of a recorded trace file.
    Trace,
    /// Packets with seeded, netem-like random delays and losses.
    Random,
}

impl DelayKind {
    /// Whether the kind sends packets (`trace`, `random`) rather than delaying a continuous
    /// signal.
    pub fn is_packetised(self) -> bool {
        matches!(self, DelayKind::Trace | DelayKind::Random)
    }
}

/// `[controller]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// `"ppc"` (the proposed delay-compensating law), `"bechlioulis"` (the delay-unaware PPC
    /// baseline, SPEC 5.1), `"pd_gravity"` or `"computed_torque"` (model-based yardsticks).
    #[serde(default)]
    pub kind: ControllerKind,
    /// Position-stage gains `k_i1` (PPC kinds).
    #[serde(default = "default_k_position")]
    pub k_position: Vec<f64>,
    /// Velocity-stage gains `k_i2` (PPC kinds).
    #[serde(default = "default_k_velocity")]
    pub k_velocity: Vec<f64>,
    /// `lambda_i1`: the prescribed performance, also the yardstick of the true error for every
    /// kind of controller. Omitted parts (`start`, `end`, `rate`) take the paper's values.
    #[serde(
        default = "default_position_funnel",
        deserialize_with = "position_funnel_table"
    )]
    pub position_funnel: FunnelSpec,
    /// `lambda_i2`; omitted parts take the paper's values, as for `position_funnel`.
    #[serde(
        default = "default_velocity_funnel",
        deserialize_with = "velocity_funnel_table"
    )]
    pub velocity_funnel: FunnelSpec,
    /// `s = sgn((M^-1)*)`: +1 for any robot.
    #[serde(default = "one")]
    pub sign: f64,
    // Kind-specific keys below are ignored by the other kinds (and dropped from the resolved
    // scenario), so that one file can be rerun as another kind with `--set controller.kind=...`.
    /// (`ppc`) Reference in `z_i1`: `"stamp"` (x_d(theta_s), as printed) or `"current"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_time: Option<TimeBaseSpec>,
    /// (`ppc`) `"scaled"` (eq. 13 as printed) or `"plain"` (`u = -k T(sigma)`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_law: Option<VelocityLawSpec>,
    /// (`ppc`) Whether the integral of past outputs enters `sigma` (the delay compensation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integral: Option<bool>,
    /// (`bechlioulis`) `"b1"` (same structure as the proposed law) or `"b2"` (`u = -k T(xi)`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub variant: Option<VariantSpec>,
    /// (`pd_gravity`, `computed_torque`) Proportional gains.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kp: Option<Vec<f64>>,
    /// (`pd_gravity`, `computed_torque`) Derivative gains.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kd: Option<Vec<f64>>,
    /// `"stop"` the run when a normalised error reaches +-1, or `"clamp"` it and continue.
    #[serde(default)]
    pub on_violation: OnViolationSpec,
    /// (`ppc`, `bechlioulis`, with `on_violation = "clamp"`) The largest `|z|`, `|sigma|` the
    /// law admits, in `(0, 1)`: it bounds the command by `2 k_i2 T(c) / (lambda_i2,min (1 -
    /// c^2))`. Default `ppc_control::DEFAULT_CLAMP_AT` (0.94); ignored, and dropped from the
    /// resolved scenario, under `"stop"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clamp_at: Option<f64>,
    /// (`plugin`) The law's shared library, relative to the scenario file (absolute in the
    /// resolved scenario).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub library: Option<String>,
    /// (`plugin`) A free table handed to the law as TOML text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub params: Option<toml::Table>,
    /// (`user`) The name of the law given by code.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law: Option<String>,
}

/// Bechlioulis's variants (SPEC 5.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VariantSpec {
    /// `u = -2 k T(xi) / (lambda (1 - xi^2))`, the proposed law's structure.
    #[default]
    B1,
    /// `u = -k T(xi)`, the literal Automatica form.
    B2,
}

/// `[noise]`: seeded Gaussian noise, one independent stream per source (SPEC 8, item 4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    /// Seed of every stream.
    #[serde(default)]
    pub seed: u64,
    /// Standard deviation on the positions the controller receives \[rad\].
    #[serde(default = "zero_per_joint")]
    pub position_std: PerJoint,
    /// Standard deviation on the velocities the controller receives \[rad/s\].
    #[serde(default = "zero_per_joint")]
    pub velocity_std: PerJoint,
    /// Standard deviation of additive torque noise at the robot \[N m\].
    #[serde(default = "zero_per_joint")]
    pub torque_std: PerJoint,
}

fn zero_per_joint() -> PerJoint {
    PerJoint::Scalar(0.0)
}

impl Default for NoiseSpec {
    fn default() -> Self {
        NoiseSpec {
            seed: 0,
            position_std: zero_per_joint(),
            velocity_std: zero_per_joint(),
            torque_std: zero_per_joint(),
        }
    }
}

fn default_k_position() -> Vec<f64> {
    vec![2.0, 0.25]
}
fn default_k_velocity() -> Vec<f64> {
    vec![25.0, 10.0]
}
fn default_position_funnel() -> FunnelSpec {
    FunnelSpec {
        start: PerJoint::Scalar(2.0),
        end: PerJoint::Scalar(0.05),
        rate: PerJoint::Scalar(3.0),
    }
}
fn default_velocity_funnel() -> FunnelSpec {
    FunnelSpec {
        start: PerJoint::Scalar(4.0),
        end: PerJoint::Scalar(2.0),
        rate: PerJoint::Scalar(2.0),
    }
}
fn one() -> f64 {
    1.0
}

/// A funnel as written: every part optional.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PartialFunnel {
    start: Option<PerJoint>,
    end: Option<PerJoint>,
    rate: Option<PerJoint>,
}

impl PartialFunnel {
    fn fill(self, default: FunnelSpec) -> FunnelSpec {
        FunnelSpec {
            start: self.start.unwrap_or(default.start),
            end: self.end.unwrap_or(default.end),
            rate: self.rate.unwrap_or(default.rate),
        }
    }
}

fn position_funnel_table<'de, D: Deserializer<'de>>(d: D) -> Result<FunnelSpec, D::Error> {
    Ok(PartialFunnel::deserialize(d)?.fill(default_position_funnel()))
}

fn velocity_funnel_table<'de, D: Deserializer<'de>>(d: D) -> Result<FunnelSpec, D::Error> {
    Ok(PartialFunnel::deserialize(d)?.fill(default_velocity_funnel()))
}

impl Default for ControllerSpec {
    fn default() -> Self {
        ControllerSpec {
            kind: ControllerKind::default(),
            k_position: default_k_position(),
            k_velocity: default_k_velocity(),
            position_funnel: default_position_funnel(),
            velocity_funnel: default_velocity_funnel(),
            sign: 1.0,
            reference_time: None,
            velocity_law: None,
            integral: None,
            variant: None,
            kp: None,
            kd: None,
            on_violation: OnViolationSpec::default(),
            clamp_at: None,
            library: None,
            params: None,
            law: None,
        }
    }
}

/// Controllers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// The proposed delay-compensating PPC.
    #[default]
    Ppc,
    /// Bechlioulis's delay-unaware PPC (reference and funnels at `t`, no integral).
    Bechlioulis,
    /// PD + gravity compensation, delay-unaware.
    PdGravity,
    /// Computed torque, delay-unaware.
    ComputedTorque,
    /// A law in a shared library (`controller.library`, the C ABI of `ppc_law.h`), configured
    /// by the free `controller.params` table.
    Plugin,
    /// A law given by code (Rust, `ppc.run(..., controller=...)` in Python); recorded in a
    /// resolved scenario with its name (`controller.law`), not loadable from a file.
    User,
}

impl ControllerKind {
    /// The kind's name in a scenario file.
    pub fn as_str(self) -> &'static str {
        match self {
            ControllerKind::Ppc => "ppc",
            ControllerKind::Bechlioulis => "bechlioulis",
            ControllerKind::PdGravity => "pd_gravity",
            ControllerKind::ComputedTorque => "computed_torque",
            ControllerKind::Plugin => "plugin",
            ControllerKind::User => "user",
        }
    }
}

/// Where the reference is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeBaseSpec {
    /// At the measurement's stamp `theta_s`.
    #[default]
    Stamp,
    /// At the current time `t`.
    Current,
}

/// The velocity-stage law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocityLawSpec {
    /// `u = -s 2 k T(sigma) / (lambda_2 (1 - sigma^2))`.
    #[default]
    Scaled,
    /// `u = -s k T(sigma)`.
    Plain,
}

/// Behaviour at the funnel boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OnViolationSpec {
    /// Stop the run and report the violation.
    #[default]
    Stop,
    /// Hold `|z|`, `|sigma|` at `clamp_at` (the command stays bounded), flag the run and
    /// continue.
    Clamp,
}

/// A funnel `lambda(t) = (start - end) exp(-rate t) + end`, each parameter one number or one
/// per joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FunnelSpec {
    /// `lambda_0`.
    pub start: PerJoint,
    /// `lambda_inf`.
    pub end: PerJoint,
    /// `phi` \[1/s\].
    pub rate: PerJoint,
}

/// One number for every joint, or one per joint.
#[derive(Debug, Clone, PartialEq)]
pub enum PerJoint {
    /// The same value for every joint.
    Scalar(f64),
    /// One value per joint.
    Vector(Vec<f64>),
}

impl PerJoint {
    /// The value for joint `i` (`None` past the end of a vector).
    pub fn get(&self, i: usize) -> Option<f64> {
        match self {
            PerJoint::Scalar(x) => Some(*x),
            PerJoint::Vector(v) => v.get(i).copied(),
        }
    }
}

impl Serialize for PerJoint {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            PerJoint::Scalar(x) => s.serialize_f64(*x),
            PerJoint::Vector(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for PerJoint {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = PerJoint;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or a list of numbers (one per joint)")
            }
            fn visit_f64<E>(self, x: f64) -> Result<PerJoint, E> {
                Ok(PerJoint::Scalar(x))
            }
            fn visit_i64<E>(self, x: i64) -> Result<PerJoint, E> {
                Ok(PerJoint::Scalar(x as f64))
            }
            fn visit_u64<E>(self, x: u64) -> Result<PerJoint, E> {
                Ok(PerJoint::Scalar(x as f64))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut a: A,
            ) -> Result<PerJoint, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = a.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(PerJoint::Vector(v))
            }
        }
        d.deserialize_any(V)
    }
}

/// `[observer]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObserverSpec {
    /// `"super_twisting"` (the paper's), `"chen"` (SPEC 5.2) or `"none"`.
    #[serde(default)]
    pub kind: ObserverKind,
    /// Super-twisting `alpha_1` (square-root injection). Defaults: [`StaGains::PAPER`].
    #[serde(default = "sta_alpha1")]
    pub alpha1: f64,
    /// Super-twisting `alpha_2` (linear injection).
    #[serde(default = "sta_alpha2")]
    pub alpha2: f64,
    /// Super-twisting `alpha_3` (discontinuous integral).
    #[serde(default = "sta_alpha3")]
    pub alpha3: f64,
    /// Super-twisting `alpha_4` (linear integral).
    #[serde(default = "sta_alpha4")]
    pub alpha4: f64,
    /// Super-twisting `alpha_5` (leakage).
    #[serde(default = "sta_alpha5")]
    pub alpha5: f64,
    /// Super-twisting `beta`.
    #[serde(default = "sta_beta")]
    pub beta: f64,
    /// Chen's gain `c` in `Y` \[1/s per unit inertia\].
    #[serde(default = "default_chen_c")]
    pub c: f64,
    /// Chen's `Y`: `"identity"` (`c I`) or `"lower_triangular"` (`c [[1, 0], [1, 1]]`).
    #[serde(default)]
    pub y: ChenYSpec,
}

fn sta_alpha1() -> f64 {
    StaGains::PAPER.alpha1
}
fn sta_alpha2() -> f64 {
    StaGains::PAPER.alpha2
}
fn sta_alpha3() -> f64 {
    StaGains::PAPER.alpha3
}
fn sta_alpha4() -> f64 {
    StaGains::PAPER.alpha4
}
fn sta_alpha5() -> f64 {
    StaGains::PAPER.alpha5
}
fn sta_beta() -> f64 {
    StaGains::PAPER.beta
}
/// Chen's gain default: the paper does not give it (SPEC 5.2). `c = 5` puts the observer's
/// slowest pole, `c / lambda_max(M)`, near 3.5 rad/s on the paper's arm: faster than the
/// 0.1 Hz disturbance, comparable to the STA observer's linear gains.
fn default_chen_c() -> f64 {
    5.0
}

impl Default for ObserverSpec {
    fn default() -> Self {
        ObserverSpec {
            kind: ObserverKind::default(),
            alpha1: StaGains::PAPER.alpha1,
            alpha2: StaGains::PAPER.alpha2,
            alpha3: StaGains::PAPER.alpha3,
            alpha4: StaGains::PAPER.alpha4,
            alpha5: StaGains::PAPER.alpha5,
            beta: StaGains::PAPER.beta,
            c: default_chen_c(),
            y: ChenYSpec::default(),
        }
    }
}

/// Observers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObserverKind {
    /// The paper's super-twisting observer.
    #[default]
    SuperTwisting,
    /// Chen's nonlinear disturbance observer.
    Chen,
    /// No observer (`d_hat = 0`).
    None,
}

/// Chen's `Y` structure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ChenYSpec {
    /// `Y = c I`.
    #[default]
    Identity,
    /// `Y = c [[1, 0], [1, 1]]`.
    LowerTriangular,
}

/// `[sim]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimSpec {
    /// Final time \[s\], a whole number of steps.
    #[serde(default = "default_t_end")]
    pub t_end: f64,
    /// Plant step \[s\].
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Controller period \[s\]: a whole multiple of `dt`; omitted = every plant step. With a
    /// longer period the controller output is held (zero-order hold).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control_period: Option<f64>,
    /// Record every this many steps in `trajectory.csv` (the last step always).
    #[serde(default = "default_record_every")]
    pub record_every: u64,
    /// Whether the observer is sampled too (SPEC 8, item 8): it then updates only at control
    /// instants, over one control period, and its estimate is held in between.
    #[serde(default)]
    pub sampled_observer: bool,
    /// How the controller reads delayed measurements: `"linear"` or `"zoh"`.
    #[serde(default)]
    pub state_interpolation: InterpolationSpec,
    /// How the robot reads delayed commands: `"linear"` or `"zoh"`.
    #[serde(default)]
    pub command_interpolation: InterpolationSpec,
}

fn default_t_end() -> f64 {
    10.0
}
fn default_dt() -> f64 {
    1e-4
}
fn default_record_every() -> u64 {
    10
}

impl Default for SimSpec {
    fn default() -> Self {
        SimSpec {
            t_end: default_t_end(),
            dt: default_dt(),
            control_period: None,
            record_every: default_record_every(),
            sampled_observer: false,
            state_interpolation: InterpolationSpec::default(),
            command_interpolation: InterpolationSpec::default(),
        }
    }
}

/// Delay-line interpolation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InterpolationSpec {
    /// Linear between the neighbouring samples.
    #[default]
    Linear,
    /// Zero-order hold: the latest sample at or before the query.
    Zoh,
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario {
            name: default_name(),
            description: String::new(),
            robot: RobotSpec::default(),
            nominal: NominalSpec::default(),
            initial: InitialSpec::default(),
            reference: paper_reference(),
            disturbance: default_disturbance(),
            delay: DelaysSpec::default(),
            controller: ControllerSpec::default(),
            observer: ObserverSpec::default(),
            noise: NoiseSpec::default(),
            sim: SimSpec::default(),
        }
    }
}
