/*
 * The paper's closed loop (Wang, Shen, Li, Zhang, Electronics 2025, 14, 4218; scenario
 * scenarios/paper/delay1.toml) written in C around the ppc C API:
 *
 *   - the plant: the planar two-link arm in closed form, integrated by RK4 with the torque
 *     held over each step of dt = 1e-4 s;
 *   - the delays: tau_s = tau_u = 8 ms, as ring buffers of 80 steps (the measurement reaching
 *     the controller, the command reaching the robot);
 *   - the controller and the super-twisting observer: the ppc C API, built here from plain
 *     parameters (the paper's gains, funnels, reference and observer gains).
 *
 * The tick is the simulator's (crates/sim/src/lib.rs): push the state; the controller
 * updates at t with the measurement stamped t - tau_s; the robot applies the command of
 * t - tau_u minus the observer's estimate; the plant steps with that torque plus the
 * disturbance. The arithmetic of the plant is written in the same order as the Rust closed
 * form (crates/dynamics/src/two_link.rs, crates/sim/src/plant.rs), so that the trajectory can
 * be compared with `ppc run`'s (crates/capi/tests/c_programs.rs does).
 *
 * Usage: paper_loop OUT.csv [T_END]    (T_END in seconds, default 10)
 * Writes t, q_1, q_2, qdot_1, qdot_2, u_1, u_2, f_1, f_2, d_hat_1, d_hat_2 every 10 steps.
 *
 * Build: cc -std=c11 -O2 -ffp-contract=off -I crates/capi/include paper_loop.c \
 *          target/release/libppc_capi.a -lgcc_s -lutil -lrt -lpthread -lm -ldl -lc
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "ppc.h"

#define N 2
/* The paper's arm (SPEC section 6). */
static const double M1 = 0.8, M2 = 0.5, L1 = 0.4, L2 = 0.2, I1 = 0.6, I2 = 0.4, G = 9.81;
/* The disturbance d1 = (pi/6) sin(0.2 pi t), d2 = 0.2 N m. */
static const double D_AMPLITUDE = 0.5235987755982988, D_FREQUENCY = 0.1, D_OFFSET2 = 0.2;
static const double TAU = 6.283185307179586;

static const double DT = 1e-4;
static const double TAU_S = 0.008, TAU_U = 0.008;
#define RING 128 /* > the delays in steps (80) */
#define RECORD_EVERY 10

/* qdd = M(q)^-1 (tau - C(q, qd) qd - G(q)), in the order of TwoLinkParams::forward_dynamics. */
static int forward_dynamics(const double q[N], const double v[N], const double tau[N],
                            double a[N]) {
    double s2 = sin(q[1]), c2 = cos(q[1]);
    double cross = M2 * L1 * L2;
    double m22 = I2 + M2 * L2 * L2 / 4.0;
    double m12 = m22 + 0.5 * cross * c2;
    double m11 = I1 + m22 + L1 * L1 * (M1 / 4.0 + M2) + cross * c2;
    double h = 0.5 * M2 * L1 * L2 * s2;
    double c1 = cos(q[0]);
    double c12 = cos(q[0] + q[1]);
    double g2 = 0.5 * M2 * G * L2 * c12;
    double g1 = (0.5 * M1 + M2) * G * L1 * c1 + g2;
    double b1 = tau[0] - (-h * v[1] * v[0] - h * (v[0] + v[1]) * v[1] + g1);
    double b2 = tau[1] - (h * v[0] * v[0] + g2);
    double det = m11 * m22 - m12 * m12;
    if (det == 0.0 || isnan(det)) return 0;
    a[0] = (m22 * b1 - m12 * b2) / det;
    a[1] = (m11 * b2 - m12 * b1) / det;
    return 1;
}

/* One classical RK4 step with tau held (rk4_fixed of crates/sim/src/plant.rs). */
static int rk4(double q[N], double v[N], double dt, const double tau[N]) {
    double a1[N], a2[N], a3[N], a4[N], q2[N], v2[N], q3[N], v3[N], q4[N], v4[N];
    int ok = forward_dynamics(q, v, tau, a1);
    for (int i = 0; i < N; i++) { q2[i] = q[i] + 0.5 * dt * v[i]; v2[i] = v[i] + 0.5 * dt * a1[i]; }
    ok &= forward_dynamics(q2, v2, tau, a2);
    for (int i = 0; i < N; i++) { q3[i] = q[i] + 0.5 * dt * v2[i]; v3[i] = v[i] + 0.5 * dt * a2[i]; }
    ok &= forward_dynamics(q3, v3, tau, a3);
    for (int i = 0; i < N; i++) { q4[i] = q[i] + dt * v3[i]; v4[i] = v[i] + dt * a3[i]; }
    ok &= forward_dynamics(q4, v4, tau, a4);
    if (!ok) return 0;
    double c = dt / 6.0, qn[N], vn[N];
    for (int i = 0; i < N; i++) {
        qn[i] = q[i] + c * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
        vn[i] = v[i] + c * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        if (!isfinite(qn[i]) || !isfinite(vn[i])) return 0;
    }
    for (int i = 0; i < N; i++) { q[i] = qn[i]; v[i] = vn[i]; }
    return 1;
}

static int check(PpcStatusRecord s, const char *what, double t) {
    if (s.code == PPC_STATUS_OK) return 1;
    fprintf(stderr, "%s at t = %.17g: %s (joint %d, stage %u, value %.17g)\n", what, t,
            ppc_status_name(s.code), s.joint, s.stage, s.value);
    return 0;
}

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: %s OUT.csv [T_END]\n", argv[0]);
        return 2;
    }
    double t_end = argc > 2 ? strtod(argv[2], NULL) : 10.0;
    if (ppc_abi_version() != PPC_ABI_VERSION) {
        fprintf(stderr, "the library's ABI %u is not the header's %u\n", ppc_abi_version(),
                PPC_ABI_VERSION);
        return 1;
    }

    /* The controller: the paper's section 3 as plain parameters. */
    const double k_position[N] = {2.0, 0.25}, k_velocity[N] = {25.0, 10.0};
    const PpcFunnel position_funnel[N] = {{2.0, 0.05, 3.0}, {2.0, 0.05, 3.0}};
    const PpcFunnel velocity_funnel[N] = {{4.0, 2.0, 2.0}, {4.0, 2.0, 2.0}};
    const double amplitude[N] = {0.2617993877991494, 0.2617993877991494};
    const double frequency[N] = {0.1, 0.1}, phase[N] = {0.0, 1.5707963267948966};
    const double offset[N] = {0.0, 0.0};
    PpcControllerParams cp = {
        .dof = N,
        .law = PPC_LAW_PROPOSED,
        .k_position = k_position,
        .k_velocity = k_velocity,
        .position_funnel = position_funnel,
        .velocity_funnel = velocity_funnel,
        .input_delay_bound = 0.015,
        .reference = {amplitude, frequency, phase, offset},
        .max_state_delay = TAU_S,
        .min_period = DT,
        .stamp_tolerance = 0.0,
        .on_violation = PPC_ON_VIOLATION_STOP,
    };
    char err[1024];
    PpcController *controller = NULL;
    PpcStatusRecord s = ppc_controller_new(&cp, &controller, err, sizeof err);
    if (s.code != PPC_STATUS_OK) {
        fprintf(stderr, "controller: %s: %s\n", ppc_status_name(s.code), err);
        return 1;
    }
    /* The observer: super-twisting over the paper's arm, every plant step. */
    PpcObserverParams op = {
        .kind = PPC_OBSERVER_KIND_SUPER_TWISTING,
        .robot = "two_link",
        .dof = N,
        .gains = {3.0, 1.0, 1.0, 1.0, 0.15, 1.1},
        .period = DT,
        .period_tolerance = 1e-6,
    };
    PpcObserver *observer = NULL;
    s = ppc_observer_new(&op, &observer, err, sizeof err);
    if (s.code != PPC_STATUS_OK) {
        fprintf(stderr, "observer: %s: %s\n", ppc_status_name(s.code), err);
        ppc_controller_destroy(controller);
        return 1;
    }
    FILE *out = fopen(argv[1], "w");
    if (!out) {
        perror(argv[1]);
        return 1;
    }
    fprintf(out, "t,q_1,q_2,qdot_1,qdot_2,u_1,u_2,f_1,f_2,d_hat_1,d_hat_2\n");

    const long delay_s = lround(TAU_S / DT), delay_u = lround(TAU_U / DT);
    const double rate = 1.0 / DT; /* t = k / rate, as the simulator (1/dt is whole) */
    const long steps = lround(t_end * rate);
    const double x0[2 * N] = {0.0, 0.0, 0.0, 0.0}, zero[N] = {0.0, 0.0}; /* the pre-history */
    double q[N] = {x0[0], x0[1]}, qd[N] = {x0[2], x0[3]};
    double x_ring[RING][2 * N], u_ring[RING][N];
    double u[N], f[N] = {0.0, 0.0}, d_hat[N], torque[N];
    int status = 0;

    check(ppc_controller_activate(controller), "activate", 0.0);
    check(ppc_observer_activate(observer), "activate", 0.0);
    for (long k = 0; k <= steps; k++) {
        double t = (double)k / rate;
        /* 1. The robot's state, stamped, into the measurement ring. */
        for (int i = 0; i < N; i++) { x_ring[k % RING][i] = q[i]; x_ring[k % RING][N + i] = qd[i]; }
        /* 2. The controller: the measurement of t - tau_s (the initial state before 0). */
        double stamp = t - TAU_S;
        const double *y = k >= delay_s ? x_ring[(k - delay_s) % RING] : x0;
        s = ppc_controller_update(controller, t, stamp, y, N, y + N, N);
        if (!check(s, "controller", t)) { status = 3; break; }
        check(ppc_controller_command(controller, u, N), "command", t);
        for (int i = 0; i < N; i++) u_ring[k % RING][i] = u[i];
        /* 3. The robot: the command of t - tau_u (zero before 0), minus the estimate. One call
         * keeps the order: the observer learns from the torque applied since its previous
         * update, then F = u_applied - d_hat (ppc_observer_update + ppc_observer_estimate by
         * hand must pass the previous F, not the new one). */
        const double *u_applied = k >= delay_u ? u_ring[(k - delay_u) % RING] : zero;
        s = ppc_observer_actuate(observer, t, q, N, qd, N, u_applied, N, f, N);
        if (!check(s, "observer", t)) { status = 3; break; }
        check(ppc_observer_estimate(observer, d_hat, N), "estimate", t);
        double d[N] = {0.0 + D_AMPLITUDE * sin(TAU * D_FREQUENCY * t + 0.0), D_OFFSET2};
        if (k % RECORD_EVERY == 0 || k == steps) {
            fprintf(out, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", t,
                    q[0], q[1], qd[0], qd[1], u[0], u[1], f[0], f[1], d_hat[0], d_hat[1]);
        }
        if (k == steps) break;
        /* 4. The plant over [t, t + dt] with F + d held. */
        for (int i = 0; i < N; i++) torque[i] = f[i] + d[i];
        if (!rk4(q, qd, DT, torque)) {
            fprintf(stderr, "the state became non-finite after t = %g\n", t);
            status = 3;
            break;
        }
    }
    fclose(out);
    printf("paper_loop: %ld steps, q(t_end) = (%.6f, %.6f), u = (%.6f, %.6f)\n", steps, q[0], q[1],
           u[0], u[1]);
    ppc_observer_destroy(observer);
    ppc_controller_destroy(controller);
    return status;
}
