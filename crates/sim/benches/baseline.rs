//! The yardstick of the whole-run benchmark: the paper's Delay-1 closed loop written the way a
//! competent C programmer would write it for this one case, recording nothing. Plain arrays,
//! the closed-form 2-link dynamics inline, the same RK4, the same PPC arithmetic (with its
//! integral of its own held outputs) and super-twisting observer, and the constant delays
//! (whole numbers of steps) read from power-of-two rings by index arithmetic.
//!
//! Every operation is the simulator's, in the same order, so the final state is bit for bit
//! the simulator's (`tests/it/baseline.rs` checks it): the benchmark compares the cost of the same
//! arithmetic, not of a cheaper approximation.
#![allow(dead_code)]

/// The parameters of the loop (read at run time, so that nothing is constant-folded).
#[derive(Debug, Clone, Copy)]
pub struct Setup {
    /// Mass of link 1 \[kg\].
    pub m1: f64,
    /// Mass of link 2 \[kg\].
    pub m2: f64,
    /// Length of link 1 \[m\].
    pub l1: f64,
    /// Length of link 2 \[m\].
    pub l2: f64,
    /// Inertia of link 1 about its centre of mass \[kg m^2\].
    pub i1: f64,
    /// Inertia of link 2 about its centre of mass \[kg m^2\].
    pub i2: f64,
    /// Gravity \[m/s^2\].
    pub g: f64,
    /// Position-stage gains `k_i1`.
    pub k1: [f64; 2],
    /// Velocity-stage gains `k_i2`.
    pub k2: [f64; 2],
    /// Position funnel `(start, end, rate)`, all joints.
    pub pos: [f64; 3],
    /// Velocity funnel `(start, end, rate)`, all joints.
    pub vel: [f64; 3],
    /// `taubar_u` \[s\].
    pub taubar: f64,
    /// STA gains `alpha_1..alpha_5`.
    pub alpha: [f64; 5],
    /// STA `beta`.
    pub beta: f64,
    /// Reference sinusoids: amplitudes, angular frequencies, phases, offsets.
    pub reference: [[f64; 2]; 4],
    /// Disturbance sinusoids, same layout.
    pub disturbance: [[f64; 2]; 4],
    /// `1 / dt` (times are `k / rate`, as the simulator's).
    pub rate: f64,
    /// `dt` \[s\].
    pub dt: f64,
    /// Number of steps.
    pub steps: usize,
    /// `tau_s = tau_u` \[s\].
    pub tau: f64,
    /// `tau / dt` (a whole number of steps).
    pub tau_steps: usize,
    /// `(tau_s + taubar_u) / dt`, the integral window in steps.
    pub window_steps: usize,
}

impl Setup {
    /// The paper's Delay-1 scenario (`scenarios/paper/delay1.toml`), 10 s.
    pub fn delay1() -> Setup {
        let a = std::f64::consts::PI / 12.0;
        let w = std::f64::consts::TAU * 0.1;
        Setup {
            m1: 0.8,
            m2: 0.5,
            l1: 0.4,
            l2: 0.2,
            i1: 0.6,
            i2: 0.4,
            g: 9.81,
            k1: [2.0, 0.25],
            k2: [25.0, 10.0],
            pos: [2.0, 0.05, 3.0],
            vel: [4.0, 2.0, 2.0],
            taubar: 0.015,
            alpha: [3.0, 1.0, 1.0, 1.0, 0.15],
            beta: 1.1,
            reference: [
                [a, a],
                [w, w],
                [0.0, std::f64::consts::FRAC_PI_2],
                [0.0, 0.0],
            ],
            disturbance: [
                [std::f64::consts::PI / 6.0, 0.0],
                [w, std::f64::consts::TAU * 0.0],
                [0.0, 0.0],
                [0.0, 0.2],
            ],
            rate: 10_000.0,
            dt: 1e-4,
            steps: 100_000,
            tau: 0.008,
            tau_steps: 80,
            window_steps: 230,
        }
    }
}

/// `T(eta) = sgn(eta) ln(1 + 2|eta| / (1 - |eta|))`; the caller has checked `|eta| < 1`.
#[inline(always)]
fn transform(eta: f64) -> f64 {
    let a = eta.abs();
    (2.0 * a / (1.0 - a)).ln_1p().copysign(eta)
}

#[inline(always)]
fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Closed-form forward dynamics of the arm.
#[inline(always)]
fn forward_dynamics(s: &Setup, q: [f64; 2], v: [f64; 2], tau: [f64; 2]) -> [f64; 2] {
    let (s2, c2) = q[1].sin_cos();
    let cross = s.m2 * s.l1 * s.l2;
    let m22 = s.i2 + s.m2 * s.l2 * s.l2 / 4.0;
    let m12 = m22 + 0.5 * cross * c2;
    let m11 = s.i1 + m22 + s.l1 * s.l1 * (s.m1 / 4.0 + s.m2) + cross * c2;
    let h = 0.5 * s.m2 * s.l1 * s.l2 * s2;
    let c1 = q[0].cos();
    let c12 = (q[0] + q[1]).cos();
    let g2 = 0.5 * s.m2 * s.g * s.l2 * c12;
    let g1 = (0.5 * s.m1 + s.m2) * s.g * s.l1 * c1 + g2;
    let b1 = tau[0] - (-h * v[1] * v[0] - h * (v[0] + v[1]) * v[1] + g1);
    let b2 = tau[1] - (h * v[0] * v[0] + g2);
    let det = m11 * m22 - m12 * m12;
    [(m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det]
}

/// Runs the loop; returns the final state `(q, qd)` and the last command, or `None` if a
/// normalised error reached `+-1` (the funnel was left; the simulator stops there too).
pub fn run(s: &Setup) -> Option<([f64; 2], [f64; 2], [f64; 2])> {
    const RING: usize = 256;
    const MASK: usize = RING - 1;
    assert!(s.window_steps < RING && s.tau_steps < RING);
    let dt = s.dt;
    // Histories: measured state, commands, the running integral S(t_j) of the held output.
    let mut ring_q = [[0.0f64; 2]; RING];
    let mut ring_v = [[0.0f64; 2]; RING];
    let mut ring_u = [[0.0f64; 2]; RING];
    let mut ring_s = [[0.0f64; 2]; RING];
    let (q0, v0) = ([0.0f64; 2], [0.0f64; 2]);
    let (mut q, mut v) = (q0, v0);
    // Observer state: x2_hat(0) = qd(0), phi_hat(0) = 0.
    let (mut x2h, mut phi) = (v0, [0.0f64; 2]);
    // The controller's held output and S at the last step.
    let (mut s_last, mut u_last, mut t_last) = ([0.0f64; 2], [0.0f64; 2], 0.0f64);
    let mut u = [0.0f64; 2];
    let [ra, rw, rp, ro] = s.reference;
    let [da, dw, dp, dof] = s.disturbance;
    let [p0, pe, pr] = s.pos;
    let [w0, we, wr] = s.vel;
    let [a1, a2, a3, a4, a5] = s.alpha;
    for k in 0..s.steps {
        let t = k as f64 / s.rate;
        let slot = k & MASK;
        // 1. The state, stamped.
        ring_q[slot] = q;
        ring_v[slot] = v;
        // 2. The controller: x(theta_s), theta_s = t - tau_s.
        let stamp = t - s.tau;
        let (yq, yv) = if k >= s.tau_steps {
            let j = (k - s.tau_steps) & MASK;
            (ring_q[j], ring_v[j])
        } else {
            (q0, v0)
        };
        let mut s_now = [0.0f64; 2];
        if k > 0 {
            for i in 0..2 {
                s_now[i] = s_last[i] + u_last[i] * (t - t_last);
            }
        }
        ring_s[slot] = s_now;
        let s_a = if k >= s.window_steps {
            ring_s[(k - s.window_steps) & MASK]
        } else {
            [0.0; 2]
        };
        let l1 = (p0 - pe) * (-pr * stamp).exp() + pe;
        let l2 = (w0 - we) * (-wr * stamp).exp() + we;
        for i in 0..2 {
            let integral = s_now[i] - s_a[i];
            let r = ro[i] + ra[i] * (rw[i] * stamp + rp[i]).sin();
            let z = (yq[i] - r) / l1;
            if z.is_nan() || z.abs() >= 1.0 {
                return None;
            }
            let mu = -s.k1[i] * transform(z);
            let ev = yv[i] + integral - mu;
            let sigma = ev / l2;
            if sigma.is_nan() || sigma.abs() >= 1.0 {
                return None;
            }
            u[i] = -2.0 * s.k2[i] * transform(sigma) / (l2 * (1.0 - sigma * sigma));
        }
        s_last = s_now;
        u_last = u;
        t_last = t;
        ring_u[slot] = u;
        // 3. The robot: u(t - tau_u), d_hat = beta M(q) phi_hat, F = u_applied - d_hat.
        let ua = if k >= s.tau_steps {
            ring_u[(k - s.tau_steps) & MASK]
        } else {
            [0.0; 2]
        };
        let c2 = q[1].cos();
        let cross = s.m2 * s.l1 * s.l2;
        let m22 = s.i2 + s.m2 * s.l2 * s.l2 / 4.0;
        let m12 = m22 + 0.5 * cross * c2;
        let m11 = s.i1 + m22 + s.l1 * s.l1 * (s.m1 / 4.0 + s.m2) + cross * c2;
        let bp = [s.beta * phi[0], s.beta * phi[1]];
        let d_hat = [m11 * bp[0] + m12 * bp[1], m12 * bp[0] + m22 * bp[1]];
        let f = [ua[0] - d_hat[0], ua[1] - d_hat[1]];
        let d = [
            dof[0] + da[0] * (dw[0] * t + dp[0]).sin(),
            dof[1] + da[1] * (dw[1] * t + dp[1]).sin(),
        ];
        // 4. The observer (explicit Euler) and the plant (RK4, torque held).
        let acc = forward_dynamics(s, q, v, f);
        for i in 0..2 {
            let e = v[i] - x2h[i];
            let inject = a1 * e.abs().sqrt() * sgn(e) + a2 * e;
            let x2 = x2h[i] + dt * (acc[i] + inject + s.beta * phi[i]);
            phi[i] += dt * (a3 * sgn(e) + a4 * e - a5 * phi[i]);
            x2h[i] = x2;
        }
        let tau = [f[0] + d[0], f[1] + d[1]];
        let h = 0.5 * dt;
        let k1 = forward_dynamics(s, q, v, tau);
        let (q2, v2) = (
            [q[0] + h * v[0], q[1] + h * v[1]],
            [v[0] + h * k1[0], v[1] + h * k1[1]],
        );
        let k2 = forward_dynamics(s, q2, v2, tau);
        let (q3, v3) = (
            [q[0] + h * v2[0], q[1] + h * v2[1]],
            [v[0] + h * k2[0], v[1] + h * k2[1]],
        );
        let k3 = forward_dynamics(s, q3, v3, tau);
        let (q4, v4) = (
            [q[0] + dt * v3[0], q[1] + dt * v3[1]],
            [v[0] + dt * k3[0], v[1] + dt * k3[1]],
        );
        let k4 = forward_dynamics(s, q4, v4, tau);
        let c = dt / 6.0;
        for i in 0..2 {
            q[i] += c * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            v[i] += c * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    Some((q, v, u))
}
