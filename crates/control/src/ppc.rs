//! The delay-compensating low-complexity prescribed performance controller (SPEC section 2),
//! and, as a preset of the same code, the delay-unaware baseline of Bechlioulis and
//! Rovithakis (SPEC section 5.1).
//!
//! Per joint `i`, at controller time `t`, with the measurement `x(theta_s)` stamped
//! `theta_s = t - tau_s(t)`:
//!
//! ```text
//! z_i     = (x_i1(theta_s) - x_di(t_r)) / lambda_i1(t_f)
//! mu_i    = -k_i1 T(z_i)                                                    (7)
//! I_i     = integral over [theta_s - taubar_u, t] of u_i(s) ds              (own past outputs)
//! sigma_i = (x_i2(theta_s) + s I_i - mu_i) / lambda_i2(t_f)                 (6)
//! u_i     = -s 2 k_i2 T(sigma_i) / (lambda_i2(t_f) (1 - sigma_i^2))         (5, 13)  [Scaled]
//! u_i     = -s k_i2 T(sigma_i)                                                       [Plain]
//! ```
//!
//! The proposed law uses `t_r = t_f = theta_s` (the reference and the funnels at the
//! measurement's stamp) and the integral; the Bechlioulis baseline uses `t_r = t_f = t`, no
//! integral, with `Scaled` (variant B1) or `Plain` (variant B2). With zero delays and
//! `taubar_u = 0`, both reduce to the delay-free law (Remark 5).

use crate::config_error::ConfigErrors;
use crate::funnel::{Funnel, transform};
use crate::law::{CommandHistory, ControlLaw};
use crate::status::{Stage, StepStatus, Violation};
use crate::{ControlInput, Diagnostics};

/// At which time a signal is evaluated (SPEC section 8, item 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TimeBase {
    /// At the measurement's stamp `theta_s = t - tau_s(t)` (the paper's law as printed).
    #[default]
    Stamp,
    /// At the controller's current time `t`.
    Current,
}

/// The velocity-stage law (SPEC section 8, item 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VelocityLaw {
    /// `u = -s 2 k T(sigma) / (lambda_2 (1 - sigma^2))`, i.e. `-s k r e` (eq. 13, printed).
    #[default]
    Scaled,
    /// `u = -s k T(sigma)` (the Automatica 2014 form).
    Plain,
}

/// What the step does when a normalised error reaches `+-1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OnViolation {
    /// Return [`StepStatus::FunnelLeft`] and leave the output unwritten.
    #[default]
    Stop,
    /// Hold every normalised error at `|eta| <= c` ([`PpcConfig::clamp_at`]): an error beyond
    /// `c` is replaced by `+-c`, the output is computed from it and the step returns
    /// [`StepStatus::Clamped`] (also between `c` and 1, where the funnel is not left yet).
    Clamp,
}

/// The default of [`PpcConfig::clamp_at`], `c = 0.94`.
///
/// With `|sigma| <= c` the law's local gain `du_i/d(velocity error)` is largest at the edge:
///
/// ```text
/// K_i(c) = 4 k_i2 (1 + c T(c)) / (lambda_i2,min^2 (1 - c^2)^2)      (scaled law, eq. 13)
/// ```
///
/// and a loop sampled every `h` can only follow gains with `h lambda_max(M^-1 K(c)) <= 2`
/// (the discrete velocity loop `e_{k+1} = (I - h M^-1 K) e_k` is stable; a delay only lowers
/// that limit). At the paper's gains (`k_i2 = 25, 10`, `lambda_i2,min = 2`), its arm at
/// `q = 0` and its step `h = 1e-4 s` the largest such `c` is 0.9410 (0.9410 to 0.9427 over
/// `q_2`); 0.94 is that value rounded down. The command is then at most
/// `2 k_i2 T(c) / (lambda_i2,min (1 - c^2))` = 747 and 299 N m, and the gain factor
/// `r = 2 / (1 - c^2)` at most 17.2 (8.6 times its value at `sigma = 0`). The test
/// `the_default_clamp_is_the_largest_gain_a_10_khz_loop_follows` recomputes it.
pub const DEFAULT_CLAMP_AT: f64 = 0.94;

/// Parameters of the PPC law ([`Ppc`]). Vectors have one entry per joint. The history the law
/// keeps is sized separately, from the timing contract ([`Ppc::new`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PpcConfig {
    /// Position-stage gains `k_i1 > 0`.
    pub k_position: Vec<f64>,
    /// Velocity-stage gains `k_i2 > 0`.
    pub k_velocity: Vec<f64>,
    /// Position funnels `lambda_i1`.
    pub position_funnel: Vec<Funnel>,
    /// Velocity funnels `lambda_i2`.
    pub velocity_funnel: Vec<Funnel>,
    /// `s = sgn((M^-1)*)`, `+1` or `-1` (`+1` for any robot).
    pub sign: f64,
    /// `taubar_u >= 0`, the known bound of the input delay \[s\].
    pub input_delay_bound: f64,
    /// Where the reference is evaluated.
    pub reference_time: TimeBase,
    /// Where the funnels are evaluated.
    pub funnel_time: TimeBase,
    /// The velocity-stage law.
    pub velocity_law: VelocityLaw,
    /// Whether the integral of past outputs enters `sigma` (off: the delay-unaware law).
    pub integral: bool,
    /// Behaviour at the funnel boundary.
    pub on_violation: OnViolation,
    /// The largest `|z_i|`, `|sigma_i|` the law admits under [`OnViolation::Clamp`], `c` in
    /// `(0, 1)` (unused by [`OnViolation::Stop`]). It bounds the law's output and virtual
    /// velocity whatever the error:
    ///
    /// ```text
    /// |mu_i| <= k_i1 T(c)
    /// |u_i|  <= 2 k_i2 T(c) / (lambda_i2,min (1 - c^2))     (scaled law; plain: k_i2 T(c))
    /// ```
    ///
    /// with `lambda_i2,min` the smallest value of `lambda_i2` (its `end`, as `start >= end`).
    /// Default [`DEFAULT_CLAMP_AT`].
    pub clamp_at: f64,
}

impl PpcConfig {
    /// The proposed controller with the paper's switches (reference and funnels at the stamp,
    /// scaled velocity law, integral on, stop at the boundary, `s = +1`).
    pub fn proposed(
        k_position: Vec<f64>,
        k_velocity: Vec<f64>,
        position_funnel: Vec<Funnel>,
        velocity_funnel: Vec<Funnel>,
        input_delay_bound: f64,
    ) -> PpcConfig {
        PpcConfig {
            k_position,
            k_velocity,
            position_funnel,
            velocity_funnel,
            sign: 1.0,
            input_delay_bound,
            reference_time: TimeBase::Stamp,
            funnel_time: TimeBase::Stamp,
            velocity_law: VelocityLaw::Scaled,
            integral: true,
            on_violation: OnViolation::Stop,
            clamp_at: DEFAULT_CLAMP_AT,
        }
    }

    /// Bechlioulis's delay-unaware PPC (SPEC 5.1): delayed samples used as if current, the
    /// reference and the funnels at `t`, no integral; `velocity_law` chooses B1 (`Scaled`) or
    /// B2 (`Plain`).
    pub fn bechlioulis(self, velocity_law: VelocityLaw) -> PpcConfig {
        PpcConfig {
            reference_time: TimeBase::Current,
            funnel_time: TimeBase::Current,
            integral: false,
            velocity_law,
            ..self
        }
    }

    /// Checks every parameter (paths `k_position`, `k_velocity`, `position_funnel*`,
    /// `velocity_funnel*`, `sign`, `input_delay_bound`, `clamp_at`); returns the joint count
    /// (`k_position`'s length).
    fn check(&self, errors: &mut ConfigErrors) -> usize {
        let n = self.k_position.len();
        if n == 0 {
            errors.push(
                "k_position",
                None,
                0.0,
                "needs one entry per joint (it is empty)",
                "give one gain per joint, e.g. k_position = [2, 0.25]",
            );
        }
        let fix_gain =
            "use a positive gain (the paper: k_position = [2, 0.25], k_velocity = [25, 10])";
        for (path, gains) in [
            ("k_position", &self.k_position),
            ("k_velocity", &self.k_velocity),
        ] {
            if errors.length(path, gains.len(), n) {
                for (i, &k) in gains.iter().enumerate() {
                    errors.positive(path, Some(i), k, fix_gain);
                }
            }
        }
        for (paths, funnels) in [
            (POSITION_FUNNEL_PATHS, &self.position_funnel),
            (VELOCITY_FUNNEL_PATHS, &self.velocity_funnel),
        ] {
            if errors.length(paths[0], funnels.len(), n) {
                for (i, f) in funnels.iter().enumerate() {
                    check_funnel(f, i, paths, errors);
                }
            }
        }
        if self.sign != 1.0 && self.sign != -1.0 {
            errors.push(
                "sign",
                None,
                self.sign,
                "must be +1 or -1",
                "use sign = 1 for any robot (M is positive definite)",
            );
        }
        errors.nonnegative(
            "input_delay_bound",
            self.input_delay_bound,
            "the known bound taubar_u of the input delay in seconds, e.g. 0.015",
        );
        // Checked under either policy: a value carried along must be usable when switched on.
        if !(self.clamp_at > 0.0 && self.clamp_at < 1.0) {
            errors.push(
                "clamp_at",
                None,
                self.clamp_at,
                "must lie strictly between 0 and 1 (the largest |z|, |sigma| the clamp admits)",
                "use e.g. clamp_at = 0.94 (the default): |u_i| <= 2 k_i2 T(c) / (lambda_i2,min (1 - c^2))",
            );
        }
        n
    }
}

const POSITION_FUNNEL_PATHS: [&str; 4] = [
    "position_funnel",
    "position_funnel.start",
    "position_funnel.end",
    "position_funnel.rate",
];
const VELOCITY_FUNNEL_PATHS: [&str; 4] = [
    "velocity_funnel",
    "velocity_funnel.start",
    "velocity_funnel.end",
    "velocity_funnel.rate",
];

/// A funnel's rules: finite, `end > 0`, `rate > 0`, `start >= end`.
fn check_funnel(f: &Funnel, joint: usize, paths: [&'static str; 4], errors: &mut ConfigErrors) {
    let [_, start, end, rate] = paths;
    let j = Some(joint);
    let end_ok = f.end > 0.0 && f.end.is_finite();
    if !end_ok {
        errors.push(
            end,
            j,
            f.end,
            "must be finite and > 0 (the steady-state bound)",
            "use e.g. end = 0.05",
        );
    }
    errors.positive(rate, j, f.rate, "use a convergence rate such as 3 [1/s]");
    if !f.start.is_finite() {
        errors.push(
            start,
            j,
            f.start,
            "must be finite",
            "the funnel starts wide and shrinks: start >= end",
        );
    } else if end_ok && f.start < f.end {
        errors.push(
            start,
            j,
            f.start,
            "must be >= end",
            "the funnel starts wide and shrinks: start >= end",
        );
    }
}

/// Most instants the output history of one controller may hold (2^22; with `min_period` =
/// 1e-4 s that serves delays of 419 s).
pub const MAX_HISTORY_SAMPLES: usize = 1 << 22;

/// Checks the timing contract shared by every law: `max_state_delay` finite `>= 0`,
/// `min_period` finite `> 0`.
pub(crate) fn check_timing(max_state_delay: f64, min_period: f64, errors: &mut ConfigErrors) {
    errors.nonnegative(
        "max_state_delay",
        max_state_delay,
        "the largest state delay tau_s = t - stamp that will be met, in seconds",
    );
    errors.positive(
        "min_period",
        None,
        min_period,
        "the smallest spacing of two controller updates in seconds, e.g. 1e-4",
    );
}

/// The controller (see the module docs). Allocation-free after [`Ppc::new`].
#[derive(Debug, Clone)]
pub struct Ppc {
    config: PpcConfig,
    /// The number of instants the command history must hold for the integral window (0
    /// without the integral).
    history_capacity: usize,
    diagnostics: Diagnostics,
    /// Candidate output, copied out only when every joint is inside its funnel.
    candidate: Vec<f64>,
    /// Whether joint `i`'s position (velocity) funnel equals joint `i - 1`'s bit for bit: its
    /// `lambda` is then the previous joint's value, not evaluated again.
    same_position_funnel: Vec<bool>,
    same_velocity_funnel: Vec<bool>,
}

/// For each funnel, whether it is the previous one's, bit for bit (`false` for the first).
fn same_as_previous(funnels: &[Funnel]) -> Vec<bool> {
    let bits = |f: &Funnel| [f.start.to_bits(), f.end.to_bits(), f.rate.to_bits()];
    (0..funnels.len())
        .map(|i| i > 0 && bits(&funnels[i]) == bits(&funnels[i - 1]))
        .collect()
}

impl Ppc {
    /// Builds the controller; checks lengths, signs and ranges of every parameter and returns
    /// every problem. `max_state_delay` (the largest `tau_s = t - stamp` that will be met
    /// \[s\]) and `min_period` (the smallest spacing of two steps \[s\]) size the history of
    /// its own outputs that the integral reads: `max_state_delay + input_delay_bound` seconds
    /// of steps `min_period` apart (at most [`MAX_HISTORY_SAMPLES`] instants).
    pub fn new(
        config: PpcConfig,
        max_state_delay: f64,
        min_period: f64,
    ) -> Result<Ppc, ConfigErrors> {
        let mut errors = ConfigErrors::default();
        let n = config.check(&mut errors);
        check_timing(max_state_delay, min_period, &mut errors);
        // The funnels are evaluated at stamps as old as -max_state_delay (near t = 0):
        // lambda must stay finite there.
        if errors.0.is_empty() {
            for (paths, funnels) in [
                (POSITION_FUNNEL_PATHS, &config.position_funnel),
                (VELOCITY_FUNNEL_PATHS, &config.velocity_funnel),
            ] {
                for (i, f) in funnels.iter().enumerate() {
                    if !f.value(-max_state_delay).is_finite() {
                        errors.push(
                            paths[3],
                            Some(i),
                            f.rate,
                            "overflows lambda at the earliest stamp, t = -max_state_delay: (start - end) exp(rate max_state_delay) is not finite",
                            "use a convergence rate of a few 1/s, e.g. rate = 3",
                        );
                    }
                }
            }
        }
        let window = max_state_delay + config.input_delay_bound;
        // Compare in floating point before any conversion: a tiny min_period must not ask for
        // an impossible buffer.
        if errors.0.is_empty() && (window / min_period) > (MAX_HISTORY_SAMPLES - 2) as f64 {
            errors.push(
                "min_period",
                None,
                min_period,
                "with max_state_delay + input_delay_bound, the output history would need more than 2^22 instants",
                "raise min_period to the real controller period, or lower the delay bounds",
            );
        }
        if !errors.0.is_empty() {
            return Err(errors);
        }
        let history_capacity = if config.integral {
            crate::DelayLine::capacity_for(window, min_period)
        } else {
            0
        };
        Ok(Ppc {
            history_capacity,
            diagnostics: Diagnostics::new(n),
            candidate: vec![0.0; n],
            same_position_funnel: same_as_previous(&config.position_funnel),
            same_velocity_funnel: same_as_previous(&config.velocity_funnel),
            config,
        })
    }

    /// The parameters.
    pub fn config(&self) -> &PpcConfig {
        &self.config
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.candidate.len()
    }

    /// Intermediate values of the last step (see [`Ppc::step`] for a failed step).
    pub fn diagnostics(&self) -> &Diagnostics {
        &self.diagnostics
    }

    /// The time at which the caller must sample the reference for a step at `t` with a
    /// measurement stamped `stamp`.
    pub fn reference_time(&self, t: f64, stamp: f64) -> f64 {
        match self.config.reference_time {
            TimeBase::Stamp => stamp,
            TimeBase::Current => t,
        }
    }

    /// Back to the just-built state: zero diagnostics (the past outputs are the
    /// [`CommandHistory`]'s, reset by its owner). Allocation-free.
    pub fn reset(&mut self) {
        self.diagnostics.clear();
        self.candidate.fill(0.0);
    }

    /// One step: computes `u(t)` into `u` (length `n`), reading `I_i` from `history` (the
    /// integral of the held past outputs, advanced to `t` by its owner, who holds `u` in it
    /// afterwards: [`crate::ControllerComponent`] does both). Never allocates or panics; see
    /// [`StepStatus`] for the outcomes. Steps must come with increasing `t`.
    ///
    /// Diagnostics of a step that does not write `u`: each joint's values form two groups,
    /// the position stage (`position_bound`, `z`) and the velocity stage (`velocity_bound`,
    /// `mu`, `velocity_error`, `sigma`). Joints are evaluated in order, the position stage
    /// first; every group the step evaluates is written whole, also the one that leaves the
    /// funnel (its `z` or `sigma` then holds the unclamped value, `|.| >= 1`, as in the
    /// status), so that `sigma_i = velocity_error_i / velocity_bound_i` holds in every group
    /// written. The groups after it (the velocity stage of a joint whose position stage left,
    /// and every later joint) keep the values of the last step that evaluated them. `integral`
    /// is written for every joint once the history has been read.
    pub fn step(
        &mut self,
        input: &ControlInput<'_>,
        history: &mut CommandHistory,
        u: &mut [f64],
    ) -> StepStatus {
        let n = self.dof();
        if input.q.len() != n || input.qd.len() != n || input.q_ref.len() != n || u.len() != n {
            return StepStatus::BadInput;
        }
        let (t, stamp) = (input.t, input.stamp);
        if !t.is_finite() || !stamp.is_finite() {
            return StepStatus::NonFiniteInput;
        }
        let cfg = &self.config;
        let d = &mut self.diagnostics;
        if cfg.integral {
            let start = stamp - cfg.input_delay_bound;
            if let Err(e) = history.integral_since(start, &mut d.integral) {
                return StepStatus::History(e);
            }
        } else {
            d.integral.fill(0.0);
        }
        let tf = match cfg.funnel_time {
            TimeBase::Stamp => stamp,
            TimeBase::Current => t,
        };
        let s = cfg.sign;
        let mut clamped: Option<Violation> = None;
        // Equal-length re-slices let the compiler drop the bounds checks in the loop.
        let (q, qd, q_ref) = (&input.q[..n], &input.qd[..n], &input.q_ref[..n]);
        let (pf, vf) = (&cfg.position_funnel[..n], &cfg.velocity_funnel[..n]);
        let (k1, k2) = (&cfg.k_position[..n], &cfg.k_velocity[..n]);
        let (same_pf, same_vf) = (
            &self.same_position_funnel[..n],
            &self.same_velocity_funnel[..n],
        );
        let candidate = &mut self.candidate[..n];
        // lambda(tf) of the previous joint, reused when its funnel is the same (bit for bit).
        let (mut l1, mut l2) = (f64::NAN, f64::NAN);
        for i in 0..n {
            // Position stage.
            if !same_pf[i] {
                l1 = pf[i].value(tf);
            }
            let z = (q[i] - q_ref[i]) / l1;
            if !z.is_finite() || !qd[i].is_finite() {
                return StepStatus::NonFiniteInput;
            }
            d.position_bound[i] = l1;
            d.z[i] = z;
            let z = match admit(z, i, Stage::Position, cfg, &mut clamped) {
                Ok(z) => z,
                Err(v) => return StepStatus::FunnelLeft(v),
            };
            d.z[i] = z;
            // Velocity stage.
            if !same_vf[i] {
                l2 = vf[i].value(tf);
            }
            let mu = -k1[i] * transform(z).unwrap_or(0.0);
            let ev = qd[i] + s * d.integral[i] - mu;
            let sigma = ev / l2;
            d.velocity_bound[i] = l2;
            d.mu[i] = mu;
            d.velocity_error[i] = ev;
            d.sigma[i] = sigma;
            let sigma = match admit(sigma, i, Stage::Velocity, cfg, &mut clamped) {
                Ok(x) => x,
                Err(v) => return StepStatus::FunnelLeft(v),
            };
            d.sigma[i] = sigma;
            let ts = transform(sigma).unwrap_or(0.0);
            candidate[i] = match cfg.velocity_law {
                VelocityLaw::Scaled => -s * 2.0 * k2[i] * ts / (l2 * (1.0 - sigma * sigma)),
                VelocityLaw::Plain => -s * k2[i] * ts,
            };
        }
        if candidate.iter().any(|x| !x.is_finite()) {
            return StepStatus::NonFiniteInput;
        }
        crate::copy_slice(u, candidate);
        match clamped {
            Some(v) => StepStatus::Clamped(v),
            None => StepStatus::Ok,
        }
    }

    /// Number of past instants the output history must hold (sized from the delay bounds;
    /// 0 without the integral).
    pub fn history_capacity(&self) -> usize {
        self.history_capacity
    }
}

impl ControlLaw for Ppc {
    fn name(&self) -> &str {
        if self.config.integral {
            "ppc"
        } else {
            "ppc (delay-unaware)"
        }
    }

    fn dof(&self) -> usize {
        Ppc::dof(self)
    }

    fn reference_time(&self, t: f64, stamp: f64) -> f64 {
        Ppc::reference_time(self, t, stamp)
    }

    fn uses_reference_derivatives(&self) -> bool {
        false
    }

    fn history_window(&self) -> Option<f64> {
        self.config
            .integral
            .then_some(self.config.input_delay_bound)
    }

    fn reset(&mut self) {
        Ppc::reset(self)
    }

    fn update(
        &mut self,
        input: &ControlInput<'_>,
        history: &mut CommandHistory,
        u: &mut [f64],
    ) -> StepStatus {
        self.step(input, history, u)
    }

    fn diagnostics(&self) -> Option<&Diagnostics> {
        Some(&self.diagnostics)
    }
}

/// Admits a normalised error: under [`OnViolation::Stop`] into `(-1, 1)`, else reports the
/// violation; under [`OnViolation::Clamp`] into `[-c, c]` (`c` = [`PpcConfig::clamp_at`]),
/// returning `+-c` beyond and recording the step's clamp: its first, unless a later one in
/// the same step left the funnel (`|eta| >= 1`) and the first did not.
#[inline]
fn admit(
    eta: f64,
    joint: usize,
    stage: Stage,
    cfg: &PpcConfig,
    clamped: &mut Option<Violation>,
) -> Result<f64, Violation> {
    let a = eta.abs();
    let v = Violation {
        joint,
        stage,
        value: eta,
    };
    match cfg.on_violation {
        OnViolation::Stop if a < 1.0 => Ok(eta),
        OnViolation::Stop => Err(v),
        OnViolation::Clamp if a <= cfg.clamp_at => Ok(eta),
        OnViolation::Clamp => {
            match clamped {
                Some(first) if first.left_funnel() || !v.left_funnel() => {}
                _ => *clamped = Some(v),
            }
            Ok(eta.clamp(-cfg.clamp_at, cfg.clamp_at))
        }
    }
}
