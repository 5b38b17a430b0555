//! The real-time core: the delay-compensating prescribed performance controller (PPC) of
//! Wang, Shen, Li and Zhang (Electronics 2025, 14, 4218), its super-twisting disturbance
//! observer, the baselines it is compared with, and the time-stamped delay line.
//!
//! Everything here is a plain struct with explicit inputs and outputs. Construction
//! allocates; `step`/`advance`/`push`/`read` never allocate, lock, do I/O or panic, and report
//! problems through small `Copy` statuses. Simulation, networking and plotting live outside.
//!
//! ```
//! use ppc_control::{ControlInput, Funnel, Ppc, PpcConfig, StepStatus};
//!
//! // The paper's gains and funnels, Delay 1 (tau_s = 0.008 s, taubar_u = 0.015 s).
//! let pos = Funnel { start: 2.0, end: 0.05, rate: 3.0 };
//! let vel = Funnel { start: 4.0, end: 2.0, rate: 2.0 };
//! let mut config = PpcConfig::proposed(vec![2.0, 0.25], vec![25.0, 10.0], vec![pos; 2], vec![vel; 2], 0.015);
//! config.max_state_delay = 0.008;
//! let mut ppc = Ppc::new(config).unwrap();
//!
//! let stamp = -0.008; // theta_s = t - tau_s at t = 0
//! let w = 0.2 * std::f64::consts::PI;
//! let a = std::f64::consts::PI / 12.0;
//! let q_ref = [a * (w * stamp).sin(), a * (w * stamp + std::f64::consts::FRAC_PI_2).sin()];
//! let input = ControlInput { t: 0.0, stamp, q: &[0.0, 0.0], qd: &[0.0, 0.0], q_ref: &q_ref,
//!                            qd_ref: &[0.0; 2], qdd_ref: &[0.0; 2] };
//! let mut u = [0.0; 2];
//! assert_eq!(ppc.step(&input, &mut u), StepStatus::Ok);
//! assert!((u[0] - (-0.015812660)).abs() < 1e-8);   // SPEC golden value u(0)
//! assert!((u[1] - 0.158209399).abs() < 1e-8);
//! ```

pub mod baselines;
pub mod controller;
pub mod delay_line;
pub mod funnel;
pub mod integral;
pub mod observer;
pub mod ppc;
pub mod status;

pub use baselines::{ModelBased, ModelBasedLaw};
pub use controller::Controller;
pub use delay_line::{DelayLine, DelayLineError, Interpolation};
pub use funnel::{Funnel, inverse_transform, transform, transform_derivative};
pub use integral::OutputIntegral;
pub use observer::{
    ChenGain, ChenObserver, Observer, ObserverStatus, StaGains, SuperTwistingObserver,
};
pub use ppc::{OnViolation, Ppc, PpcConfig, TimeBase, VelocityLaw};
pub use status::{Stage, StepStatus, Violation};

/// The inputs of one controller step. Slices have one entry per joint.
#[derive(Debug, Clone, Copy)]
pub struct ControlInput<'a> {
    /// The controller's clock `t` \[s\].
    pub t: f64,
    /// The stamp of the measurement, `theta_s = t - tau_s(t)` \[s\] (known from timestamps).
    pub stamp: f64,
    /// Joint positions `x1(theta_s)` \[rad\].
    pub q: &'a [f64],
    /// Joint velocities `x2(theta_s)` \[rad/s\].
    pub qd: &'a [f64],
    /// Reference positions, sampled at the controller's `reference_time(t, stamp)` \[rad\].
    pub q_ref: &'a [f64],
    /// Reference velocities at the same time \[rad/s\] (used by the model-based baselines).
    pub qd_ref: &'a [f64],
    /// Reference accelerations at the same time \[rad/s^2\] (computed torque only).
    pub qdd_ref: &'a [f64],
}

/// Intermediate values of the last controller step, one entry per joint (zero where a
/// controller has no such quantity).
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostics {
    /// Normalised position error `z_i1`.
    pub z: Vec<f64>,
    /// Normalised velocity-stage error `sigma_i`.
    pub sigma: Vec<f64>,
    /// Virtual velocity `mu_i = -k_i1 T(z_i1)` \[rad/s\].
    pub mu: Vec<f64>,
    /// `I_i`, integral of the controller's own outputs over `[theta_s - taubar_u, t]` \[N m s\].
    pub integral: Vec<f64>,
    /// `lambda_i1` where the controller evaluated it \[rad\].
    pub position_bound: Vec<f64>,
    /// `lambda_i2` where the controller evaluated it \[rad/s\].
    pub velocity_bound: Vec<f64>,
    /// Velocity-stage error `x_i2(theta_s) + s I_i - mu_i = sigma_i lambda_i2` \[rad/s\].
    pub velocity_error: Vec<f64>,
}

impl Diagnostics {
    /// Zeroed diagnostics for `n` joints.
    pub fn new(n: usize) -> Diagnostics {
        let z = vec![0.0; n];
        Diagnostics {
            sigma: z.clone(),
            mu: z.clone(),
            integral: z.clone(),
            position_bound: z.clone(),
            velocity_bound: z.clone(),
            velocity_error: z.clone(),
            z,
        }
    }
}

/// A parameter of a controller or observer that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}{}: {value} {why}", joint.map(|j| format!("[joint {}]", j + 1)).unwrap_or_default())]
pub struct ConfigError {
    /// The parameter's name (the field of the config struct).
    pub field: &'static str,
    /// The joint (0-based), if the parameter is per joint.
    pub joint: Option<usize>,
    /// The offending value (or length).
    pub value: f64,
    /// What it must satisfy.
    pub why: &'static str,
}

impl ConfigError {
    /// A new error.
    pub fn new(field: &'static str, joint: Option<usize>, value: f64, why: &'static str) -> Self {
        ConfigError {
            field,
            joint,
            value,
            why,
        }
    }
}

#[cfg(test)]
mod tests;
