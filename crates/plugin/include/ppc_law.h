/*
 * ppc_law.h: the C ABI of a control law loaded by ppc (`controller.kind = "plugin"`).
 *
 * A law is a shared library that exports one function,
 *
 *     const PpcLawVTable *ppc_law_v1(void);
 *
 * returning a static table of function pointers and attributes (ABI version 1). ppc loads the
 * library, checks the table, and for every run (every run of a sweep, margin search or tuning,
 * every `ppc controller` session) creates one instance with `create`, calls `update` at every
 * control instant with the delayed measurement, and `destroy`s it. Instances never share
 * state through ppc: the functions must be reentrant across instances (runs of a sweep call
 * them from several threads at once, each instance from one thread at a time).
 *
 * Units: seconds, radians, rad/s, N m. Arrays have `dof` entries (the mass matrix dof*dof,
 * row-major). Every pointer argument is valid for the duration of the call only, except
 * `setup->host`, valid until `destroy`.
 *
 * The full contract (the order of calls, the statuses ppc reports, what is refused) is in
 * docs/plugin-abi.md of the ppc repository.
 */
#ifndef PPC_LAW_H
#define PPC_LAW_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The ABI version this header describes. */
#define PPC_LAW_ABI_VERSION 1u

/* PpcLawVTable.reference_time: where ppc samples the reference x_d passed to update(). */
#define PPC_REFERENCE_AT_T 0u     /* x_d(t): the controller's current time */
#define PPC_REFERENCE_AT_STAMP 1u /* x_d(stamp): the measurement's time, theta_s = t - tau_s */

/* PpcLawVTable.history_window < 0: the law reads no integral of its past commands. */
#define PPC_NO_HISTORY (-1.0)

/* Return codes of update() and reset(): 0 success; any negative value is the law's own error
 * code (ppc ends the run with status `controller_failed`, quoting last_error()). */
#define PPC_LAW_OK 0

/* Services of ppc, given to create() and valid until destroy(). A function returns 0 on
 * success, -1 if the service is unavailable (no nominal model; no command history). */
typedef struct PpcHost {
    /* Passed back as the first argument of every service. */
    void *ctx;
    /* G(q) of the scenario's nominal model into out[dof]. */
    int32_t (*gravity)(void *ctx, const double *q, double *out);
    /* M(q) of the nominal model into out[dof*dof], row-major. */
    int32_t (*mass_matrix)(void *ctx, const double *q, double *out);
    /* C(q, qd) qd + G(q) of the nominal model into out[dof]. */
    int32_t (*bias)(void *ctx, const double *q, const double *qd, double *out);
    /* Only during update(), if history_window >= 0: integral over [a, t] of the law's own
     * held commands u(s) ds (zero-order hold, u = 0 before the first update) into out[dof],
     * t the update's time, a >= stamp - history_window. -1 if a is older than that. */
    int32_t (*integral_since)(void *ctx, double a, double *out);
} PpcHost;

/* What create() is told. */
typedef struct PpcLawSetup {
    /* PPC_LAW_ABI_VERSION of the ppc that loads the law. */
    uint32_t abi_version;
    /* The joint count. */
    size_t dof;
    /* The smallest spacing of two updates [s] (the control period). */
    double min_period;
    /* The largest state delay tau_s = t - stamp that will be met [s]. */
    double max_state_delay;
    /* taubar_u: the known bound of the input delay [s] (0 without input delay). */
    double input_delay_bound;
    /* The scenario's funnels, dof rows of (start, end, rate): lambda(t) =
     * (start - end) exp(-rate t) + end. position: lambda_i1 (the funnel ppc certifies the true
     * error against); velocity: lambda_i2. */
    const double *position_funnel;
    const double *velocity_funnel;
    /* The scenario's `controller.params` table as TOML text, NUL-terminated ("" if none). */
    const char *params_toml;
    /* ppc's services, valid until destroy(). */
    const PpcHost *host;
} PpcLawSetup;

/* The input of one update: the measurement x(stamp) as it reaches the controller, and the
 * reference at the table's reference_time. */
typedef struct PpcLawInput {
    /* The controller's time t [s] (increasing from call to call). */
    double t;
    /* The measurement's time stamp theta_s = t - tau_s(t) [s]. */
    double stamp;
    /* x1(stamp) [rad], x2(stamp) [rad/s]. */
    const double *q;
    const double *qd;
    /* x_d, x_d', x_d'' at reference_time [rad, rad/s, rad/s^2]. */
    const double *q_ref;
    const double *qd_ref;
    const double *qdd_ref;
    /* The joint count. */
    size_t dof;
} PpcLawInput;

/* The table a law exports. */
typedef struct PpcLawVTable {
    /* PPC_LAW_ABI_VERSION the law was built against (must equal ppc's). */
    uint32_t abi_version;
    /* sizeof(PpcLawVTable) as the law was built (must equal ppc's). */
    uint32_t struct_size;
    /* A short name for messages, NUL-terminated, static. */
    const char *name;
    /* PPC_REFERENCE_AT_T or PPC_REFERENCE_AT_STAMP. */
    uint32_t reference_time;
    /* How far before the stamp the law reads host->integral_since [s], or PPC_NO_HISTORY. */
    double history_window;
    /* A new instance for setup, or NULL with a NUL-terminated reason in error[error_len]
     * (a bad parameter in params_toml, a joint count the law cannot handle). Required. */
    void *(*create)(const PpcLawSetup *setup, char *error, size_t error_len);
    /* Frees an instance. Required. */
    void (*destroy)(void *law);
    /* Back to the just-created state. Optional (NULL: nothing to reset). */
    int32_t (*reset)(void *law);
    /* u(t) into u_out[dof]; PPC_LAW_OK, or a negative code of the law's own. ppc checks
     * every u_out[i] for NaN and infinity (status NON_FINITE_COMMAND, the command held).
     * Required. */
    int32_t (*update)(void *law, const PpcLawInput *input, double *u_out);
    /* The reason of the last failure into buf[len] (NUL-terminated); returns its length.
     * Optional (NULL). */
    size_t (*last_error)(void *law, char *buf, size_t len);
} PpcLawVTable;

/* The one symbol a law library exports. */
typedef const PpcLawVTable *(*PpcLawEntry)(void);
#define PPC_LAW_ENTRY_SYMBOL "ppc_law_v1"

#ifdef __cplusplus
}
#endif

#endif /* PPC_LAW_H */
