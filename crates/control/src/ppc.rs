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

use crate::funnel::{Funnel, transform};
use crate::integral::OutputIntegral;
use crate::status::{Stage, StepStatus, Violation};
use crate::{ConfigError, ControlInput, Diagnostics};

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
    /// Clamp the error to `+-(1 - 1e-9)`, compute the output, return [`StepStatus::Clamped`].
    Clamp,
}

/// Clamp margin for [`OnViolation::Clamp`].
pub const CLAMP_MARGIN: f64 = 1e-9;

/// Parameters of [`Ppc`]. Vectors have one entry per joint.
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
    /// The largest state delay `tau_s` that will be met \[s\] (sizes the output history).
    pub max_state_delay: f64,
    /// The smallest spacing between two controller steps \[s\] (sizes the output history).
    pub min_period: f64,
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
}

impl PpcConfig {
    /// The proposed controller with the paper's switches (reference and funnels at the stamp,
    /// scaled velocity law, integral on, stop at the boundary).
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
            max_state_delay: 0.0,
            min_period: 1e-4,
            reference_time: TimeBase::Stamp,
            funnel_time: TimeBase::Stamp,
            velocity_law: VelocityLaw::Scaled,
            integral: true,
            on_violation: OnViolation::Stop,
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

    fn validate(&self) -> Result<usize, ConfigError> {
        let n = self.k_position.len();
        if n == 0 {
            return Err(ConfigError::new(
                "k_position",
                None,
                0.0,
                "needs one entry per joint",
            ));
        }
        for (field, len) in [
            ("k_velocity", self.k_velocity.len()),
            ("position_funnel", self.position_funnel.len()),
            ("velocity_funnel", self.velocity_funnel.len()),
        ] {
            if len != n {
                return Err(ConfigError::new(
                    field,
                    None,
                    len as f64,
                    "length differs from k_position",
                ));
            }
        }
        for (field, gains) in [
            ("k_position", &self.k_position),
            ("k_velocity", &self.k_velocity),
        ] {
            for (i, &k) in gains.iter().enumerate() {
                if !(k > 0.0 && k.is_finite()) {
                    return Err(ConfigError::new(
                        field,
                        Some(i),
                        k,
                        "must be finite and > 0",
                    ));
                }
            }
        }
        for (field, funnels) in [
            ("position_funnel", &self.position_funnel),
            ("velocity_funnel", &self.velocity_funnel),
        ] {
            for (i, f) in funnels.iter().enumerate() {
                if !f.is_valid() {
                    return Err(ConfigError::new(
                        field,
                        Some(i),
                        f.end,
                        "needs finite values with end > 0, rate > 0 and start >= end",
                    ));
                }
            }
        }
        if self.sign != 1.0 && self.sign != -1.0 {
            return Err(ConfigError::new(
                "sign",
                None,
                self.sign,
                "must be +1 or -1",
            ));
        }
        for (field, v) in [
            ("input_delay_bound", self.input_delay_bound),
            ("max_state_delay", self.max_state_delay),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(ConfigError::new(field, None, v, "must be finite and >= 0"));
            }
        }
        if !(self.min_period > 0.0 && self.min_period.is_finite()) {
            return Err(ConfigError::new(
                "min_period",
                None,
                self.min_period,
                "must be > 0",
            ));
        }
        Ok(n)
    }
}

/// The controller (see the module docs). Allocation-free after [`Ppc::new`].
#[derive(Debug, Clone)]
pub struct Ppc {
    config: PpcConfig,
    integral: OutputIntegral,
    diagnostics: Diagnostics,
    /// Candidate output, copied out only when every joint is inside its funnel.
    candidate: Vec<f64>,
}

impl Ppc {
    /// Builds the controller; checks lengths, signs and ranges of every parameter.
    pub fn new(config: PpcConfig) -> Result<Ppc, ConfigError> {
        let n = config.validate()?;
        let window = config.max_state_delay + config.input_delay_bound;
        let integral = OutputIntegral::new(n, window, config.min_period);
        Ok(Ppc {
            integral,
            diagnostics: Diagnostics::new(n),
            candidate: vec![0.0; n],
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

    /// Intermediate values of the last step.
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

    /// One step: computes `u(t)` into `u` (length `n`). Never allocates or panics; see
    /// [`StepStatus`] for the outcomes. Steps must come with increasing `t`.
    pub fn step(&mut self, input: &ControlInput<'_>, u: &mut [f64]) -> StepStatus {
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
            if let Err(e) = self.integral.window(start, t, &mut d.integral) {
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
        for i in 0..n {
            let l1 = cfg.position_funnel[i].value(tf);
            let l2 = cfg.velocity_funnel[i].value(tf);
            d.position_bound[i] = l1;
            d.velocity_bound[i] = l2;
            let z = (input.q[i] - input.q_ref[i]) / l1;
            if !z.is_finite() || !input.qd[i].is_finite() {
                return StepStatus::NonFiniteInput;
            }
            let z = match admit(z, i, Stage::Position, cfg.on_violation, &mut clamped) {
                Ok(z) => z,
                Err(v) => return StepStatus::FunnelLeft(v),
            };
            d.z[i] = z;
            let mu = -cfg.k_position[i] * transform(z).unwrap_or(0.0);
            d.mu[i] = mu;
            let ev = input.qd[i] + s * d.integral[i] - mu;
            d.velocity_error[i] = ev;
            let sigma = match admit(ev / l2, i, Stage::Velocity, cfg.on_violation, &mut clamped) {
                Ok(x) => x,
                Err(v) => return StepStatus::FunnelLeft(v),
            };
            d.sigma[i] = sigma;
            let ts = transform(sigma).unwrap_or(0.0);
            self.candidate[i] = match cfg.velocity_law {
                VelocityLaw::Scaled => {
                    -s * 2.0 * cfg.k_velocity[i] * ts / (l2 * (1.0 - sigma * sigma))
                }
                VelocityLaw::Plain => -s * cfg.k_velocity[i] * ts,
            };
        }
        u.copy_from_slice(&self.candidate);
        if cfg.integral {
            self.integral.hold(t, u);
        }
        match clamped {
            Some(v) => StepStatus::Clamped(v),
            None => StepStatus::Ok,
        }
    }

    /// Number of past instants the output history holds (sized from the delay bounds).
    pub fn history_capacity(&self) -> usize {
        self.integral.capacity()
    }
}

/// Admits a normalised error into `(-1, 1)` or reports the violation; under the clamp policy
/// records the first violation and returns the clamped value.
#[inline]
fn admit(
    eta: f64,
    joint: usize,
    stage: Stage,
    policy: OnViolation,
    clamped: &mut Option<Violation>,
) -> Result<f64, Violation> {
    if eta.abs() < 1.0 {
        return Ok(eta);
    }
    let v = Violation {
        joint,
        stage,
        value: eta,
    };
    match policy {
        OnViolation::Stop => Err(v),
        OnViolation::Clamp => {
            clamped.get_or_insert(v);
            Ok(eta.clamp(-(1.0 - CLAMP_MARGIN), 1.0 - CLAMP_MARGIN))
        }
    }
}
