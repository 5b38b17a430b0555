//! A user's own control law on the paper's delayed robot: the funnel controller for systems
//! of relative degree two of Hackl, Hopfe, Ilchmann, Mueller and Trenn ("Funnel control for
//! systems with relative degree two", SIAM J. Control Optim. 51(2), 2013), per joint, with
//! its gains scaled to a robot's units:
//!
//! ```text
//! e   = q_i(theta_s) - x_di(t_r),    e' = qd_i(theta_s) - x_di'(t_r)
//! k0  = 1 / (1 - |e|  / psi0(t_r))   psi0 = the position funnel lambda_i1
//! k1  = 1 / (1 - |e'| / psi1(t_r))   psi1 = w lambda_i2 (the velocity funnel, widened by
//!                                    w = `Gains::velocity_width`)
//! u_i = -kp k0^2 e - kd k1 e'
//! ```
//!
//! The gains grow without bound as an error approaches its funnel, which is what keeps it
//! inside (for the delay-free plant). The law is model free, like the paper's PPC, and knows
//! the state delay from the stamps (`t_r = theta_s`: the measurement is compared with the
//! reference at the time it was taken); it does nothing about the input delay. An error on
//! or beyond its funnel is reported as the PPC reports it ([`StepStatus::FunnelLeft`]).
//!
//! It is written against ppc's [`ControlLaw`] trait only: [`factory`] gives it to
//! `Config::with_law`, and from there `ppc_run::run`, the networked runtime
//! (`ppc_net::loopback`) and everything else that takes a `Config` run it, judged by the same
//! certificate of the true error as the built-in laws.

use ppc_control::{
    CommandHistory, ControlInput, ControlLaw, Funnel, LawFactory, LawSetup, Stage, StepStatus,
    Violation,
};

/// The gains: `u = -kp k0^2 e - kd k1 e'`, and the width of the derivative funnel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// Position gain \[N m/rad\].
    pub kp: f64,
    /// Velocity gain \[N m s/rad\].
    pub kd: f64,
    /// The derivative funnel `psi1 = velocity_width * lambda_i2`: the paper's `lambda_i2`
    /// bounds its PPC's velocity-stage error `sigma`, not `e'`, which the funnel controller
    /// lets grow while it pulls `e` in.
    pub velocity_width: f64,
}

impl Default for Gains {
    /// `kp = 100`, `kd = 20`: the PD yardstick's gains of the scenarios (a critically damped
    /// error of 10 rad/s on a unit inertia), raised by the funnel near its boundary; the
    /// derivative funnel 5 times the paper's `lambda_i2` (20 rad/s at the start, 10 at the end).
    fn default() -> Gains {
        Gains {
            kp: 100.0,
            kd: 20.0,
            velocity_width: 5.0,
        }
    }
}

/// The law (see the crate docs). Allocation-free after construction.
#[derive(Debug, Clone)]
pub struct FunnelLaw {
    gains: Gains,
    position: Vec<Funnel>,
    velocity: Vec<Funnel>,
}

impl FunnelLaw {
    /// The law for `setup`'s joints and funnels.
    pub fn new(setup: &LawSetup<'_>, gains: Gains) -> Result<FunnelLaw, String> {
        let ok = |x: f64| x > 0.0 && x.is_finite();
        if !(ok(gains.kp) && ok(gains.kd) && ok(gains.velocity_width)) {
            return Err(format!(
                "kp = {}, kd = {} and velocity_width = {} must be finite and > 0",
                gains.kp, gains.kd, gains.velocity_width
            ));
        }
        if setup.position_funnel.len() != setup.dof || setup.velocity_funnel.len() != setup.dof {
            return Err("one position and one velocity funnel per joint".into());
        }
        Ok(FunnelLaw {
            gains,
            position: setup.position_funnel.to_vec(),
            velocity: setup.velocity_funnel.to_vec(),
        })
    }
}

/// `1 / (1 - |x| / psi)`, or the violation when `|x| >= psi`.
#[inline]
fn gain(x: f64, psi: f64, joint: usize, stage: Stage) -> Result<f64, Violation> {
    let r = x.abs() / psi;
    if r < 1.0 {
        Ok(1.0 / (1.0 - r))
    } else {
        Err(Violation {
            joint,
            stage,
            value: x / psi,
        })
    }
}

impl ControlLaw for FunnelLaw {
    fn name(&self) -> &str {
        "funnel (Hackl et al. 2013)"
    }

    fn dof(&self) -> usize {
        self.position.len()
    }

    /// The reference at the measurement's stamp: like is compared with like.
    fn reference_time(&self, _t: f64, stamp: f64) -> f64 {
        stamp
    }

    fn update(
        &mut self,
        x: &ControlInput<'_>,
        _history: &mut CommandHistory,
        u: &mut [f64],
    ) -> StepStatus {
        let Gains { kp, kd, .. } = self.gains;
        #[allow(clippy::needless_range_loop)] // i indexes six slices and names the joint
        for i in 0..self.position.len() {
            let e = x.q[i] - x.q_ref[i];
            let ed = x.qd[i] - x.qd_ref[i];
            let k0 = match gain(e, self.position[i].value(x.stamp), i, Stage::Position) {
                Ok(k) => k,
                Err(v) => return StepStatus::FunnelLeft(v),
            };
            let psi1 = self.gains.velocity_width * self.velocity[i].value(x.stamp);
            let k1 = match gain(ed, psi1, i, Stage::Velocity) {
                Ok(k) => k,
                Err(v) => return StepStatus::FunnelLeft(v),
            };
            u[i] = -kp * k0 * k0 * e - kd * k1 * ed;
        }
        StepStatus::Ok
    }
}

/// The factory `Config::with_law` takes: one law per run.
pub fn factory(gains: Gains) -> LawFactory {
    LawFactory::from_fn("funnel (Hackl et al. 2013)", move |setup| {
        Ok(Box::new(FunnelLaw::new(setup, gains)?) as Box<dyn ControlLaw>)
    })
}
