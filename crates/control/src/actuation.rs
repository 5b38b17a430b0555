//! The robot side's actuation in the order every robot loop must keep (the simulator's tick,
//! `ppc robot`, a user's own loop in C or Python): the observer learns from the torque that
//! was applied since its previous update, then the new torque is computed from its new
//! estimate.
//!
//! ```text
//! actuate(t, q, qd, drive, observer_instant):
//!     if observer_instant:  observer.update(t, q, qd, F_prev)     F_prev: the F applied since
//!                                                                 the observer's last update
//!     F = u_applied - d_hat(t)          drive = Command(u_applied)  (eq. 19)
//!     F = -damping qd                   drive = Safe (a robot's safe state)
//!     F = clamp(F, -limit, limit)       with torque limits (the drives saturate)
//!     if observer_instant:  F_prev = F
//! ```
//!
//! The wrong order, `F = u - d_hat` before the observer's update or the update given the new
//! `F`, is the mistake this type exists to prevent (a test shows the difference). Nothing
//! allocates after [`Actuation::new`].

use crate::observer::{ObserverComponent, ObserverUpdateStatus};

/// What the drives apply at a tick.
#[derive(Debug, Clone, Copy)]
pub enum Drive<'a> {
    /// The command in force, `u(t - tau_u(t))`: `F = u - d_hat`.
    Command(&'a [f64]),
    /// The safe state: `F = -damping qd` (no command; the observer still runs).
    Safe {
        /// Joint damping \[N m s/rad\].
        damping: f64,
    },
}

/// The observer, the applied torque and the drives of one robot (see the module docs).
#[derive(Debug, Clone)]
pub struct Actuation {
    observer: ObserverComponent,
    torque_limit: Option<Vec<f64>>,
    /// `F(t)`, the applied (saturated) torque of the last [`Actuation::actuate`].
    f: Vec<f64>,
    /// `F` at the observer's last instant: the torque its next update integrates.
    f_prev: Vec<f64>,
    /// Per joint, whether the drive saturated `F` at the last call.
    saturated: Vec<bool>,
}

/// Why an [`Actuation`] cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ActuationError {
    /// The torque limits have another length than the observer's joints.
    #[error("{got} torque limits for {expected} joints")]
    Length {
        /// The limits given.
        got: usize,
        /// The joint count.
        expected: usize,
    },
    /// A limit is not a finite number > 0.
    #[error("torque limit {value} of joint {joint}: must be finite and > 0 [N m]")]
    Limit {
        /// The joint, 1-based.
        joint: usize,
        /// The value.
        value: f64,
    },
}

impl Actuation {
    /// The actuation of a configured (and activated) observer, with the drives' torque limits
    /// \[N m\] if any (one per joint, finite > 0). `F` starts at zero.
    pub fn new(
        observer: ObserverComponent,
        torque_limit: Option<Vec<f64>>,
    ) -> Result<Actuation, ActuationError> {
        let n = observer.dof();
        if let Some(l) = &torque_limit {
            if l.len() != n {
                return Err(ActuationError::Length {
                    got: l.len(),
                    expected: n,
                });
            }
            if let Some((j, &value)) = l
                .iter()
                .enumerate()
                .find(|(_, x)| !(x.is_finite() && **x > 0.0))
            {
                return Err(ActuationError::Limit {
                    joint: j + 1,
                    value,
                });
            }
        }
        Ok(Actuation {
            observer,
            torque_limit,
            f: vec![0.0; n],
            f_prev: vec![0.0; n],
            saturated: vec![false; n],
        })
    }

    /// The joint count.
    pub fn dof(&self) -> usize {
        self.f.len()
    }

    /// One tick at `t` with the local measurement `q`, `qd` (see the module docs); the
    /// observer updates when `observer_instant` (every tick, or at its own sample rate). `F`
    /// is always computed (from the previous estimate if the observer failed); the observer's
    /// status is returned (its failure ends a run). Slices have one entry per joint (a wrong
    /// length is the observer's `WrongLength`, nothing changed).
    #[inline]
    pub fn actuate(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        drive: Drive<'_>,
        observer_instant: bool,
    ) -> ObserverUpdateStatus {
        let n = self.dof();
        if let Drive::Command(u) = drive
            && u.len() != n
        {
            return ObserverUpdateStatus::WrongLength {
                got: u.len(),
                expected: n,
            };
        }
        if qd.len() != n {
            return ObserverUpdateStatus::WrongLength {
                got: qd.len(),
                expected: n,
            };
        }
        let status = if observer_instant {
            self.observer.update(t, q, qd, &self.f_prev)
        } else {
            ObserverUpdateStatus::Ok
        };
        match drive {
            Drive::Command(u) => {
                for ((f, u), d_hat) in self.f.iter_mut().zip(u).zip(self.observer.estimate()) {
                    *f = u - d_hat;
                }
            }
            Drive::Safe { damping } => {
                for (f, v) in self.f.iter_mut().zip(qd) {
                    *f = -damping * v;
                }
            }
        }
        // The drives saturate what they apply (the observer then integrates the applied F).
        if let Some(limit) = &self.torque_limit {
            saturate(&mut self.f, &mut self.saturated, limit);
        }
        if observer_instant {
            crate::copy_slice(&mut self.f_prev, &self.f);
        }
        status
    }

    /// The applied torque `F(t)` of the last [`Actuation::actuate`] (zero before) \[N m\].
    pub fn applied(&self) -> &[f64] {
        &self.f
    }

    /// The estimate `d_hat(t)` \[N m\].
    pub fn estimate(&self) -> &[f64] {
        self.observer.estimate()
    }

    /// Per joint, whether the drive saturated `F` at the last call (`None` without torque
    /// limits).
    pub fn saturated(&self) -> Option<&[bool]> {
        self.torque_limit.as_ref().map(|_| &self.saturated[..])
    }

    /// The observer component.
    pub fn observer(&self) -> &ObserverComponent {
        &self.observer
    }

    /// The torque limits, if any.
    pub fn torque_limit(&self) -> Option<&[f64]> {
        self.torque_limit.as_deref()
    }

    /// The observer component, for its lifecycle (`activate`, `deactivate`, `reset`). An
    /// update made through it bypasses the order this type keeps: the next
    /// [`Actuation::actuate`] still integrates the `F` of its own previous call.
    pub fn observer_mut(&mut self) -> &mut ObserverComponent {
        &mut self.observer
    }

    /// `F = 0` (and no joint saturated), the observer as it is. Allocation-free.
    pub fn clear_torque(&mut self) {
        self.f.fill(0.0);
        self.f_prev.fill(0.0);
        self.saturated.fill(false);
    }

    /// Back to the start: the observer reset and activated, `F = 0`. Allocation-free.
    pub fn reset(&mut self) {
        self.observer.reset();
        self.observer.activate();
        self.clear_torque();
    }
}

/// The drives' saturation: `F_i = clamp(F_i, -limit_i, limit_i)`, `saturated_i` whether joint
/// `i` was clamped. Allocation-free.
pub fn saturate(f: &mut [f64], saturated: &mut [bool], limit: &[f64]) {
    for ((f, s), &l) in f.iter_mut().zip(saturated.iter_mut()).zip(limit) {
        *s = f.abs() > l;
        if *s {
            *f = f.clamp(-l, l);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observer::{ObserverComponentConfig, ObserverLaw, StaGains};

    fn observer() -> ObserverComponent {
        let mut o = ObserverComponent::configure(ObserverComponentConfig {
            law: ObserverLaw::SuperTwisting {
                model: ppc_dynamics::Model::builtin("two_link").unwrap(),
                gains: StaGains {
                    alpha1: 3.0,
                    alpha2: 1.0,
                    alpha3: 1.0,
                    alpha4: 1.0,
                    alpha5: 0.15,
                    beta: 1.1,
                },
            },
            period: 1e-3,
            period_tolerance: 1e-6,
        })
        .unwrap();
        o.activate();
        o
    }

    /// A few ticks of a made-up motion and command (the values only need to differ).
    fn tick(k: usize) -> ([f64; 2], [f64; 2], [f64; 2]) {
        let x = k as f64 * 1e-3;
        (
            [0.3 * x.sin(), 0.2 * x.cos()],
            [0.3 * x.cos(), -0.2 * x.sin()],
            [5.0 + x, -3.0 + 2.0 * x],
        )
    }

    #[test]
    fn actuate_keeps_the_order_update_with_the_previous_force_then_the_new_force() {
        let mut a = Actuation::new(observer(), None).unwrap();
        let mut o = observer();
        let mut f_prev = [0.0; 2];
        for k in 0..50 {
            let t = k as f64 * 1e-3;
            let (q, qd, u) = tick(k);
            assert_eq!(
                a.actuate(t, &q, &qd, Drive::Command(&u), true),
                ObserverUpdateStatus::Ok
            );
            // By hand, the right order: the update integrates the F applied since the last one.
            assert_eq!(o.update(t, &q, &qd, &f_prev), ObserverUpdateStatus::Ok);
            let d = o.estimate();
            let f = [u[0] - d[0], u[1] - d[1]];
            assert_eq!(a.applied(), &f[..], "tick {k}");
            assert_eq!(a.estimate(), o.estimate());
            f_prev = f;
        }
    }

    #[test]
    fn the_wrong_order_gives_another_estimate() {
        // The mistake the type prevents: the update given the force computed at this tick
        // (from the previous estimate) instead of the one applied since the last update.
        let mut a = Actuation::new(observer(), None).unwrap();
        let mut wrong = observer();
        let mut differs = false;
        for k in 0..50 {
            let t = k as f64 * 1e-3;
            let (q, qd, u) = tick(k);
            assert_eq!(
                a.actuate(t, &q, &qd, Drive::Command(&u), true),
                ObserverUpdateStatus::Ok
            );
            let d = wrong.estimate().to_vec();
            let f_now = [u[0] - d[0], u[1] - d[1]];
            assert_eq!(wrong.update(t, &q, &qd, &f_now), ObserverUpdateStatus::Ok);
            differs |= a.estimate() != wrong.estimate();
        }
        assert!(differs, "the wrong order went unnoticed");
    }

    #[test]
    fn the_drives_saturate_and_the_observer_integrates_the_saturated_force() {
        let limit = vec![4.0, 10.0];
        let mut a = Actuation::new(observer(), Some(limit.clone())).unwrap();
        let (q, qd, u) = tick(0);
        assert_eq!(
            a.actuate(0.0, &q, &qd, Drive::Command(&u), true),
            ObserverUpdateStatus::Ok
        );
        // d_hat = 0 at the first update: F = u = (5, -3), joint 1 saturates at 4.
        assert_eq!(a.applied(), &[4.0, -3.0][..]);
        assert_eq!(a.saturated(), Some(&[true, false][..]));
        let mut o = observer();
        assert_eq!(
            o.update(0.0, &q, &qd, &[0.0, 0.0]),
            ObserverUpdateStatus::Ok
        );
        let (q, qd, u) = tick(1);
        assert_eq!(
            a.actuate(1e-3, &q, &qd, Drive::Command(&u), true),
            ObserverUpdateStatus::Ok
        );
        assert_eq!(
            o.update(1e-3, &q, &qd, &[4.0, -3.0]),
            ObserverUpdateStatus::Ok
        );
        assert_eq!(a.estimate(), o.estimate());
    }

    #[test]
    fn the_safe_drive_damps_and_bad_limits_are_refused() {
        let mut a = Actuation::new(observer(), None).unwrap();
        let (q, qd, _) = tick(3);
        assert_eq!(
            a.actuate(0.0, &q, &qd, Drive::Safe { damping: 2.0 }, true),
            ObserverUpdateStatus::Ok
        );
        assert_eq!(a.applied(), &[-2.0 * qd[0], -2.0 * qd[1]][..]);
        assert_eq!(
            Actuation::new(observer(), Some(vec![1.0])).unwrap_err(),
            ActuationError::Length {
                got: 1,
                expected: 2
            }
        );
        assert!(matches!(
            Actuation::new(observer(), Some(vec![1.0, f64::NAN])),
            Err(ActuationError::Limit { joint: 2, .. })
        ));
        let u = [1.0];
        assert_eq!(
            a.actuate(1e-3, &q, &qd, Drive::Command(&u), true),
            ObserverUpdateStatus::WrongLength {
                got: 1,
                expected: 2
            }
        );
    }
}
