//! The open door of the controller side: any control law behind one trait, run by the same
//! [`crate::ControllerComponent`] as the built-in laws (the same stamp and timing checks, the
//! same command history, the same finiteness check of the command, the same statuses).
//!
//! A law computes `u(t)` from one stamped measurement `x(theta_s)`, the reference sampled at
//! the time the law chooses ([`ControlLaw::reference_time`]) and, if it asks for it, the
//! integral of its own held past commands ([`CommandHistory`]):
//!
//! ```text
//! component.update(t, {stamp, q, qd}):
//!     checks (active, lengths, times, stamps, finite measurement)  -> a status, command held
//!     t_r = law.reference_time(t, stamp);  r = x_d(t_r) (and x_d', x_d'' if asked)
//!     history.advance(t)                    if law.history_window() is Some
//!     status = law.update(input, history, candidate)
//!     candidate finite?  -> command = candidate;  history.hold(t, command)
//!     else               -> NonFiniteCommand { joint, value }, command held
//! ```
//!
//! The built-in laws ([`crate::Ppc`], [`crate::ModelBased`]) implement the trait too; the
//! component dispatches them statically ([`crate::Controller`]) and a user's law through a
//! `Box<dyn ControlLaw>` ([`LawConfig::User`](crate::LawConfig::User)), built once per run by a
//! [`LawFactory`] from a [`LawSetup`].
//!
//! ```
//! use ppc_control::{CommandHistory, ControlInput, ControlLaw, StepStatus};
//!
//! /// u = -kp (q - q_d) - kd (qd - qd_d), from the delayed measurement.
//! struct Pd { kp: f64, kd: f64, n: usize }
//!
//! impl ControlLaw for Pd {
//!     fn name(&self) -> &str { "pd" }
//!     fn dof(&self) -> usize { self.n }
//!     fn update(&mut self, x: &ControlInput<'_>, _: &mut CommandHistory, u: &mut [f64]) -> StepStatus {
//!         for i in 0..self.n {
//!             u[i] = -self.kp * (x.q[i] - x.q_ref[i]) - self.kd * (x.qd[i] - x.qd_ref[i]);
//!         }
//!         StepStatus::Ok
//!     }
//! }
//! # let _ = Pd { kp: 1.0, kd: 1.0, n: 2 };
//! ```

use std::fmt;
use std::sync::Arc;

use ppc_dynamics::Model;

use crate::delay_line::DelayLineError;
use crate::funnel::Funnel;
use crate::integral::OutputIntegral;
use crate::status::StepStatus;
use crate::{ControlInput, Diagnostics};

/// A control law: `u(t)` from one stamped measurement. `update` is called at every control
/// instant that passed the component's checks, with increasing `t` (`Send + Sync`: a law is
/// moved to a sweep's worker thread, and read through `&self` from bindings); it must not allocate,
/// lock, do I/O or panic if the law is to be real-time safe (the built-in laws are; a user's
/// law is judged by the same certificate of the true error in the simulator whatever it does).
pub trait ControlLaw: Send + Sync {
    /// A short name for messages (`"ppc"`, `"pd_gravity"`, a plugin's name).
    fn name(&self) -> &str;

    /// The joint count `n`: every slice of [`ControlLaw::update`] has `n` entries.
    fn dof(&self) -> usize;

    /// The time at which the component samples the reference `x_d` for an update at `t`
    /// whose measurement is stamped `stamp`: `t` by default (the reference now); the
    /// proposed PPC takes `stamp` (`theta_s`).
    fn reference_time(&self, t: f64, stamp: f64) -> f64 {
        let _ = stamp;
        t
    }

    /// Whether the law reads `x_d'` and `x_d''` ([`ControlInput::qd_ref`], `qdd_ref`); when
    /// `false` the component leaves them zero and saves their evaluation. Default `true`.
    fn uses_reference_derivatives(&self) -> bool {
        true
    }

    /// How far before the measurement's stamp the law reads the integral of its own past
    /// commands \[s\] (the proposed PPC: `taubar_u`, its window is `[stamp - taubar_u, t]`),
    /// or `None` if it reads none. The component sizes its [`CommandHistory`] for
    /// `max_state_delay + window`; `None` (the default) keeps no history.
    fn history_window(&self) -> Option<f64> {
        None
    }

    /// Back to the just-built state (no memory of past updates). Default: nothing.
    fn reset(&mut self) {}

    /// One update: writes `u(t)` into `u` (`n` entries) and returns [`StepStatus::Ok`], or
    /// another status (then `u` is ignored and the previous command is held). `history`
    /// serves [`CommandHistory::integral_since`] when [`ControlLaw::history_window`] asked for
    /// it. Use [`StepStatus::Failed`] for a law's own error ([`ControlLaw::failure`] may then
    /// describe it).
    fn update(
        &mut self,
        input: &ControlInput<'_>,
        history: &mut CommandHistory,
        u: &mut [f64],
    ) -> StepStatus;

    /// The PPC's intermediate values of the last update (`z`, `sigma`, ... in
    /// `trajectory.csv`), if the law has such quantities; `None` (the default) records zeros.
    fn diagnostics(&self) -> Option<&Diagnostics> {
        None
    }

    /// A description of the last [`StepStatus::Failed`] (a plugin's message, a Python
    /// exception and its traceback), if the law keeps one.
    fn failure(&self) -> Option<&str> {
        None
    }
}

impl<L: ControlLaw + ?Sized> ControlLaw for Box<L> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn dof(&self) -> usize {
        (**self).dof()
    }
    fn reference_time(&self, t: f64, stamp: f64) -> f64 {
        (**self).reference_time(t, stamp)
    }
    fn uses_reference_derivatives(&self) -> bool {
        (**self).uses_reference_derivatives()
    }
    fn history_window(&self) -> Option<f64> {
        (**self).history_window()
    }
    fn reset(&mut self) {
        (**self).reset()
    }
    fn update(
        &mut self,
        input: &ControlInput<'_>,
        history: &mut CommandHistory,
        u: &mut [f64],
    ) -> StepStatus {
        (**self).update(input, history, u)
    }
    fn diagnostics(&self) -> Option<&Diagnostics> {
        (**self).diagnostics()
    }
    fn failure(&self) -> Option<&str> {
        (**self).failure()
    }
}

/// The integral of the controller's own held commands, kept by the component for a law that
/// asks for it ([`ControlLaw::history_window`]): each command `u(t_j)` is held until the next
/// instant (zero-order hold; `u = 0` before the first), and
///
/// ```text
/// integral_since(a) = integral over [a, t] of u(s) ds,   t = this update's time
/// ```
///
/// for `a >= t - (max_state_delay + window)`. Allocation-free after construction.
#[derive(Debug, Clone)]
pub struct CommandHistory {
    integral: Option<OutputIntegral>,
}

impl CommandHistory {
    /// No history: [`CommandHistory::integral_since`] is an error.
    pub fn none() -> CommandHistory {
        CommandHistory { integral: None }
    }

    /// A history of `n` commands reaching `max_window` seconds back, instants at least
    /// `min_spacing` apart.
    pub fn new(
        n: usize,
        max_window: f64,
        min_spacing: f64,
    ) -> Result<CommandHistory, DelayLineError> {
        Ok(CommandHistory {
            integral: Some(OutputIntegral::new(n, max_window, min_spacing)?),
        })
    }

    /// Whether a history is kept.
    pub fn is_kept(&self) -> bool {
        self.integral.is_some()
    }

    /// The number of past instants held (0 without a history).
    pub fn capacity(&self) -> usize {
        self.integral.as_ref().map_or(0, OutputIntegral::capacity)
    }

    /// `integral over [a, t] of u(s) ds` into `out` (`n` entries), `t` the current update's
    /// time. Errors: no history kept ([`DelayLineError::Capacity`] with capacity 0), or `a`
    /// older than the history holds ([`DelayLineError::Evicted`]).
    pub fn integral_since(&mut self, a: f64, out: &mut [f64]) -> Result<(), DelayLineError> {
        match &mut self.integral {
            Some(i) => i.since(a, out),
            None => Err(DelayLineError::Capacity { capacity: 0 }),
        }
    }

    /// Moves the current instant to `t` (the component, before the law's update).
    pub fn advance(&mut self, t: f64) -> Result<(), DelayLineError> {
        match &mut self.integral {
            Some(i) => i.advance(t),
            None => Ok(()),
        }
    }

    /// Records that `u` is commanded from `t` on (the component, after an update that wrote
    /// a finite command).
    pub fn hold(&mut self, t: f64, u: &[f64]) {
        if let Some(i) = &mut self.integral {
            i.hold(t, u);
        }
    }

    /// Forgets every instant (`u = 0` before the next). Allocation-free.
    pub fn reset(&mut self) {
        if let Some(i) = &mut self.integral {
            i.reset();
        }
    }
}

/// What a [`LawFactory`] is told when it builds a law for one run or one component.
#[derive(Debug, Clone, Copy)]
pub struct LawSetup<'a> {
    /// The joint count.
    pub dof: usize,
    /// The smallest spacing of two updates \[s\] (the control period).
    pub min_period: f64,
    /// The largest state delay `tau_s = t - stamp` that will be met \[s\].
    pub max_state_delay: f64,
    /// `taubar_u`, the known bound of the input delay \[s\] (0 without input delay).
    pub input_delay_bound: f64,
    /// The nominal model (the controller's own, not the plant's), if the scenario has one.
    pub nominal: Option<&'a Model>,
    /// The position funnels `lambda_i1` of the scenario (the prescribed performance the
    /// simulator certifies), one per joint.
    pub position_funnel: &'a [Funnel],
    /// The velocity funnels `lambda_i2` of the scenario, one per joint.
    pub velocity_funnel: &'a [Funnel],
    /// The scenario's free `controller.params` table as TOML text (empty if none).
    pub params: &'a str,
}

/// Builds a user's law (once per run: a sweep builds one per run, on any thread).
pub trait BuildLaw: Send + Sync {
    /// A short name for messages and outputs (`"plugin:libfunnel.so"`, a Python class).
    fn name(&self) -> String;

    /// A new law for `setup`, or a message saying what is wrong (it becomes a configuration
    /// error of the scenario: exit 2).
    fn build(&self, setup: &LawSetup<'_>) -> Result<Box<dyn ControlLaw>, String>;
}

/// A shared [`BuildLaw`]: cheap to clone into every run's configuration.
#[derive(Clone)]
pub struct LawFactory(pub Arc<dyn BuildLaw>);

impl LawFactory {
    /// A factory from any builder.
    pub fn new(builder: impl BuildLaw + 'static) -> LawFactory {
        LawFactory(Arc::new(builder))
    }

    /// A factory from a closure `setup -> law`.
    pub fn from_fn<F>(name: impl Into<String>, f: F) -> LawFactory
    where
        F: Fn(&LawSetup<'_>) -> Result<Box<dyn ControlLaw>, String> + Send + Sync + 'static,
    {
        struct FnFactory<F> {
            name: String,
            f: F,
        }
        impl<F> BuildLaw for FnFactory<F>
        where
            F: Fn(&LawSetup<'_>) -> Result<Box<dyn ControlLaw>, String> + Send + Sync,
        {
            fn name(&self) -> String {
                self.name.clone()
            }
            fn build(&self, setup: &LawSetup<'_>) -> Result<Box<dyn ControlLaw>, String> {
                (self.f)(setup)
            }
        }
        LawFactory::new(FnFactory {
            name: name.into(),
            f,
        })
    }

    /// The builder's name.
    pub fn name(&self) -> String {
        self.0.name()
    }

    /// Builds a law.
    pub fn build(&self, setup: &LawSetup<'_>) -> Result<Box<dyn ControlLaw>, String> {
        self.0.build(setup)
    }
}

impl fmt::Debug for LawFactory {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "LawFactory({})", self.0.name())
    }
}
