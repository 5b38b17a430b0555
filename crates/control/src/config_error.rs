//! Parameter errors of the components, all reported at once.
//!
//! Every range of every parameter is checked once, in the constructor of the component that
//! uses it ([`crate::ControllerComponent::configure`], [`crate::ObserverComponent::configure`],
//! and the law-level constructors they call). Each problem names a stable field path (one of
//! [`FIELD_PATHS`]), the joint (0-based) for per-joint parameters, the offending value (or a
//! length), what the value must satisfy and how to fix it. A front end (scenario files, Python,
//! a C API) maps the paths to its own key names in one place.

use std::borrow::Cow;
use std::fmt;

/// Every field path a [`ConfigError`] can name.
///
/// Controller component ([`crate::ControllerComponentConfig`]):
///
/// | path | parameter |
/// |---|---|
/// | `k_position`, `k_velocity` | PPC gains `k_i1`, `k_i2` (length, finite > 0) |
/// | `position_funnel`, `velocity_funnel` | the funnels' count (one per joint) |
/// | `position_funnel.start` / `.end` / `.rate` | `lambda_i1`: start >= end, end > 0, rate > 0, finite |
/// | `velocity_funnel.start` / `.end` / `.rate` | `lambda_i2`, same rules |
/// | `sign` | `s = +-1` |
/// | `input_delay_bound` | `taubar_u`, finite >= 0 |
/// | `clamp_at` | the clamp policy's largest `|z|`, `|sigma|`, in `(0, 1)` |
/// | `kp`, `kd` | model-based gains (length = the model's joints, finite > 0) |
/// | `reference.amplitude` / `.phase` / `.offset` | the reference's sinusoids (length, finite) |
/// | `reference.frequency_hz` | finite >= 0, with `2 pi f`, `a 2 pi f`, `a (2 pi f)^2` finite |
/// | `max_state_delay` | the largest `tau_s = t - stamp` accepted \[s\], finite >= 0 |
/// | `min_period` | the smallest spacing of updates \[s\], finite > 0 (sizes the history) |
/// | `stamp_tolerance` | how far a stamp may lie after `t` \[s\], finite >= 0 |
/// | `law` | a user's law (its factory's message when it cannot be built) |
///
/// Observer component ([`crate::ObserverComponentConfig`]):
///
/// | path | parameter |
/// |---|---|
/// | `observer.alpha1` ... `observer.alpha5`, `observer.beta` | super-twisting gains, finite > 0 |
/// | `observer.c` | Chen's gain `c`, finite > 0 |
/// | `observer.y` | Chen's `Y` shape (lower-triangular needs 2 joints) |
/// | `observer.dof` | joints of the no-observer placeholder (1 to 4096) |
/// | `observer.period` | the observer's sample period \[s\], finite > 0 |
/// | `observer.period_tolerance` | accepted relative deviation of `t - t_last` from the period, in `[0, 1)` |
pub const FIELD_PATHS: &[&str] = &[
    "k_position",
    "k_velocity",
    "position_funnel",
    "position_funnel.start",
    "position_funnel.end",
    "position_funnel.rate",
    "velocity_funnel",
    "velocity_funnel.start",
    "velocity_funnel.end",
    "velocity_funnel.rate",
    "sign",
    "input_delay_bound",
    "clamp_at",
    "kp",
    "kd",
    "reference.amplitude",
    "reference.frequency_hz",
    "reference.phase",
    "reference.offset",
    "max_state_delay",
    "min_period",
    "stamp_tolerance",
    "law",
    "observer.alpha1",
    "observer.alpha2",
    "observer.alpha3",
    "observer.alpha4",
    "observer.alpha5",
    "observer.beta",
    "observer.c",
    "observer.y",
    "observer.dof",
    "observer.period",
    "observer.period_tolerance",
];

/// One parameter that cannot be used.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    /// The parameter's stable field path (one of [`FIELD_PATHS`]).
    pub path: &'static str,
    /// The joint (0-based), if the parameter is per joint.
    pub joint: Option<usize>,
    /// The offending value (for a length problem: the length given).
    pub value: f64,
    /// What the value must satisfy (or, for a user's law, what it said).
    pub why: Cow<'static, str>,
    /// How to fix it.
    pub fix: &'static str,
}

impl ConfigError {
    /// A new error.
    pub const fn new(
        path: &'static str,
        joint: Option<usize>,
        value: f64,
        why: &'static str,
        fix: &'static str,
    ) -> ConfigError {
        ConfigError {
            path,
            joint,
            value,
            why: Cow::Borrowed(why),
            fix,
        }
    }

    /// A new error whose reason is built at run time (a user law's own message).
    pub fn with_reason(
        path: &'static str,
        joint: Option<usize>,
        value: f64,
        why: String,
        fix: &'static str,
    ) -> ConfigError {
        ConfigError {
            path,
            joint,
            value,
            why: Cow::Owned(why),
            fix,
        }
    }
}

impl fmt::Display for ConfigError {
    /// `path[joint 2] = value: why (fix)`, joints 1-based.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path)?;
        if let Some(j) = self.joint {
            write!(f, "[joint {}]", j + 1)?;
        }
        let v = self.value;
        if v != 0.0 && v.is_finite() && !(1e-4..1e6).contains(&v.abs()) {
            write!(f, " = {v:e}: {}", self.why)?;
        } else {
            write!(f, " = {v}: {}", self.why)?;
        }
        if !self.fix.is_empty() {
            write!(f, " ({})", self.fix)?;
        }
        Ok(())
    }
}

impl std::error::Error for ConfigError {}

/// Every problem of a configuration, in the order the fields are checked (never empty when
/// returned as an error).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ConfigErrors(pub Vec<ConfigError>);

impl ConfigErrors {
    /// The problems.
    pub fn errors(&self) -> &[ConfigError] {
        &self.0
    }

    /// Whether a problem names `path` (for `joint`, or for any joint when `None`).
    pub fn has(&self, path: &str, joint: Option<usize>) -> bool {
        self.0
            .iter()
            .any(|e| e.path == path && (joint.is_none() || e.joint == joint))
    }

    /// `Ok(value)` if there is no problem, else `Err(self)`.
    pub(crate) fn into_result<T>(self, value: impl FnOnce() -> T) -> Result<T, ConfigErrors> {
        if self.0.is_empty() {
            Ok(value())
        } else {
            Err(self)
        }
    }

    pub(crate) fn push(
        &mut self,
        path: &'static str,
        joint: Option<usize>,
        value: f64,
        why: &'static str,
        fix: &'static str,
    ) {
        self.0.push(ConfigError::new(path, joint, value, why, fix));
    }

    /// Checks `x` finite and `> 0`.
    pub(crate) fn positive(
        &mut self,
        path: &'static str,
        joint: Option<usize>,
        x: f64,
        fix: &'static str,
    ) {
        if !(x > 0.0 && x.is_finite()) {
            self.push(path, joint, x, "must be finite and > 0", fix);
        }
    }

    /// Checks `x` finite and `>= 0`.
    pub(crate) fn nonnegative(&mut self, path: &'static str, x: f64, fix: &'static str) {
        if !(x >= 0.0 && x.is_finite()) {
            self.push(path, None, x, "must be finite and >= 0", fix);
        }
    }

    /// Checks that a per-joint vector has `n` entries.
    pub(crate) fn length(&mut self, path: &'static str, len: usize, n: usize) -> bool {
        if len != n {
            self.push(
                path,
                None,
                len as f64,
                "needs one entry per joint (the length differs from the law's joint count)",
                "give one value per joint",
            );
            return false;
        }
        true
    }
}

impl fmt::Display for ConfigErrors {
    /// One problem per line.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, e) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{e}")?;
        }
        Ok(())
    }
}

impl std::error::Error for ConfigErrors {}

impl From<ConfigError> for ConfigErrors {
    fn from(e: ConfigError) -> ConfigErrors {
        ConfigErrors(vec![e])
    }
}
