//! The real-time core: the delay-compensating prescribed performance controller (PPC) of
//! Wang, Shen, Li and Zhang (Electronics 2025, 14, 4218), its super-twisting disturbance
//! observer, the baselines it is compared with, and the time-stamped delay line.
//!
//! Two embeddable components, shaped like ros2_control controllers (configure once, then
//! activate / update / deactivate / reset), are what every front end drives (the simulator,
//! a networked controller, bindings):
//!
//! - [`ControllerComponent`]: a stamped measurement in, the command out, for every controller
//!   kind (the proposed PPC, Bechlioulis's baseline, PD + gravity, computed torque), with its
//!   reference trajectory;
//! - [`ObserverComponent`]: the robot-side disturbance observer at its sample rate.
//!
//! Configuration allocates and checks every parameter once, returning every problem
//! ([`ConfigErrors`], field paths in [`FIELD_PATHS`]); `update` never allocates, locks, does
//! I/O or panics, and returns a small `Copy` status that reduces to a C-representable
//! [`StatusRecord`] (codes in [`status::code`]). Time is plain `f64` seconds from one clock,
//! given by the caller. Simulation, networking and plotting live outside.
//!
//! ```
//! use ppc_control::{
//!     ControllerComponent, ControllerComponentConfig, Funnel, LawConfig, Measurement, PpcConfig,
//!     Sinusoids, UpdateStatus, status::code,
//! };
//! use std::f64::consts::{FRAC_PI_2, PI};
//!
//! // The paper's gains and funnels, Delay 1 (tau_s = 0.008 s, taubar_u = 0.015 s), and its
//! // reference q_d = (pi/12) (sin(0.2 pi t), sin(0.2 pi t + pi/2)).
//! let pos = Funnel { start: 2.0, end: 0.05, rate: 3.0 };
//! let vel = Funnel { start: 4.0, end: 2.0, rate: 2.0 };
//! let law = PpcConfig::proposed(vec![2.0, 0.25], vec![25.0, 10.0], vec![pos; 2], vec![vel; 2], 0.015);
//! let reference = Sinusoids::new(vec![PI / 12.0; 2], vec![0.1; 2], vec![0.0, FRAC_PI_2], vec![0.0; 2]);
//! let config = ControllerComponentConfig {
//!     law: LawConfig::Ppc(law),
//!     reference,
//!     max_state_delay: 0.008, // the largest tau_s = t - stamp that will be met [s]
//!     min_period: 1e-4,       // the fastest update rate: 10 kHz
//!     stamp_tolerance: 0.0,   // robot and controller read one clock
//! };
//! let mut controller = ControllerComponent::configure(config).unwrap();
//! controller.activate();
//!
//! // At t = 0 the newest measurement was taken at the robot 8 ms earlier.
//! let m = Measurement { stamp: -0.008, q: &[0.0, 0.0], qd: &[0.0, 0.0] };
//! let status = controller.update(0.0, &m);
//! assert_eq!(status, UpdateStatus::Ok);
//! assert_eq!(status.record().code, code::OK);
//! let u = controller.command();
//! assert!((u[0] - (-0.015812660)).abs() < 1e-8); // SPEC golden value u(0)
//! assert!((u[1] - 0.158209399).abs() < 1e-8);
//!
//! // A stamp older than max_state_delay is a status; the command is held.
//! let stale = Measurement { stamp: 0.03 - 0.02, ..m };
//! let status = controller.update(0.03, &stale);
//! assert!(matches!(status, UpdateStatus::StampTooOld { .. }));
//! assert_eq!(status.record().code, code::STAMP_TOO_OLD);
//! assert!((controller.command()[0] - (-0.015812660)).abs() < 1e-8);
//! ```

pub mod actuation;
pub mod baselines;
pub mod component;
pub mod config_error;
pub mod controller;
pub mod delay_line;
pub mod funnel;
pub mod integral;
pub mod law;
pub mod observer;
pub mod ppc;
pub mod reference;
pub mod status;

pub use actuation::{Actuation, ActuationError, Drive, saturate};
pub use baselines::{ModelBased, ModelBasedLaw};
pub use component::{
    ControllerComponent, ControllerComponentConfig, LawConfig, Measurement, ReferenceSample,
    UpdateStatus, UserLaw,
};
pub use config_error::{ConfigError, ConfigErrors, FIELD_PATHS};
pub use controller::Controller;
pub use delay_line::{DelayLine, DelayLineError, Interpolation};
pub use funnel::{Funnel, inverse_transform, transform, transform_derivative};
pub use integral::OutputIntegral;
pub use law::{BuildLaw, CommandHistory, ControlLaw, LawFactory, LawSetup};
pub use observer::{
    ChenGain, ChenObserver, Observer, ObserverComponent, ObserverComponentConfig, ObserverLaw,
    ObserverStatus, ObserverUpdateStatus, StaGains, SuperTwistingObserver,
};
pub use ppc::{
    DEFAULT_CLAMP_AT, MAX_HISTORY_SAMPLES, OnViolation, Ppc, PpcConfig, TimeBase, VelocityLaw,
};
pub use reference::Sinusoids;
pub use status::{EndCause, Stage, StatusRecord, StepStatus, Verdict, Violation};

/// `dst.copy_from_slice(src)` (same lengths required) without a `memcpy` call for the short
/// slices of a robot's joints: a copy of a run-time length becomes a library call that costs
/// more than the copy of a few numbers; the lengths up to 8 (and 12, 14: the state of a 6- or
/// 7-joint arm) are copied inline.
#[inline(always)]
pub fn copy_slice(dst: &mut [f64], src: &[f64]) {
    macro_rules! fixed {
        ($($n:literal)*) => {
            match (dst.len(), src.len()) {
                $( ($n, $n) => { dst[..$n].copy_from_slice(&src[..$n]); return; } )*
                _ => {}
            }
        };
    }
    fixed!(1 2 3 4 5 6 7 8 12 14);
    dst.copy_from_slice(src);
}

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

    /// Sets every value to zero (allocation-free).
    pub fn clear(&mut self) {
        for v in [
            &mut self.z,
            &mut self.sigma,
            &mut self.mu,
            &mut self.integral,
            &mut self.position_bound,
            &mut self.velocity_bound,
            &mut self.velocity_error,
        ] {
            v.fill(0.0);
        }
    }
}

#[cfg(test)]
mod tests;
