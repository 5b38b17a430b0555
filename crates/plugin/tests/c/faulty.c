/*
 * A test law with a `mode` in controller.params, for the plugin loader's failure paths and
 * host services:
 *
 *   mode = "zero"      u = 0 (a well-behaved law)
 *   mode = "nan"       u = 0, then u_2 = NaN from t >= at
 *   mode = "error"     u = 0, then returns -7 from t >= at (last_error says why)
 *   mode = "refuse"    create() returns NULL with a reason
 *   mode = "hold"      u = c = (1.5, -0.25); checks host->integral_since(t - w) against the
 *                      closed form c min(w, t) (u = c held from t = 0, 0 before), returns -3 on
 *                      a mismatch, and counts resets
 *   mode = "model"     u = 0; checks the nominal model's services: M(q) symmetric with a
 *                      positive diagonal, bias - gravity = C(q, qd) qd = 0 at qd = 0
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ppc_law.h"

#ifndef ABI
#define ABI PPC_LAW_ABI_VERSION
#endif

enum { ZERO, NAN_AT, ERROR_AT, HOLD, MODEL };

typedef struct {
    int mode;
    double at, window;
    size_t n;
    const PpcHost *host;
    char error[128];
    double buf[64];
} Faulty;

static int text(const char *toml, const char *key, char *out, size_t len) {
    const char *p = strstr(toml, key);
    if (!p) return 0;
    p = strchr(p, '"');
    if (!p) return 0;
    const char *e = strchr(p + 1, '"');
    if (!e || (size_t)(e - p - 1) >= len) return 0;
    memcpy(out, p + 1, (size_t)(e - p - 1));
    out[e - p - 1] = 0;
    return 1;
}

static double number(const char *toml, const char *key, double dflt) {
    const char *p = strstr(toml, key);
    if (!p) return dflt;
    p = strchr(p, '=');
    return p ? strtod(p + 1, NULL) : dflt;
}

static void *create(const PpcLawSetup *s, char *error, size_t error_len) {
    char mode[32] = "zero";
    text(s->params_toml, "mode", mode, sizeof mode);
    if (strcmp(mode, "refuse") == 0) {
        snprintf(error, error_len, "mode refuse: this law refuses its parameters");
        return NULL;
    }
    if (s->dof > 8) {
        snprintf(error, error_len, "at most 8 joints");
        return NULL;
    }
    Faulty *f = calloc(1, sizeof *f);
    f->n = s->dof;
    f->host = s->host;
    f->at = number(s->params_toml, "at", 0.5);
    f->window = number(s->params_toml, "window", 0.02);
    f->mode = strcmp(mode, "nan") == 0     ? NAN_AT
              : strcmp(mode, "error") == 0 ? ERROR_AT
              : strcmp(mode, "hold") == 0  ? HOLD
              : strcmp(mode, "model") == 0 ? MODEL
                                           : ZERO;
    return f;
}

static void destroy(void *p) { free(p); }

static int32_t reset(void *p) {
    Faulty *f = p;
    f->error[0] = 0;
    return 0;
}

static int32_t update(void *p, const PpcLawInput *in, double *u) {
    Faulty *f = p;
    for (size_t i = 0; i < f->n; i++) u[i] = 0.0;
    switch (f->mode) {
    case NAN_AT:
        if (in->t >= f->at) u[f->n - 1] = NAN;
        return 0;
    case ERROR_AT:
        if (in->t >= f->at) {
            snprintf(f->error, sizeof f->error, "gain schedule exhausted at t = %g", in->t);
            return -7;
        }
        return 0;
    case HOLD: {
        const double c[2] = {1.5, -0.25};
        if (f->host->integral_since(f->host->ctx, in->t - f->window, f->buf) != 0) {
            snprintf(f->error, sizeof f->error, "integral_since failed at t = %g", in->t);
            return -4;
        }
        for (size_t i = 0; i < f->n && i < 2; i++) {
            double want = c[i] * fmin(f->window, in->t);
            if (fabs(f->buf[i] - want) > 1e-12) {
                snprintf(f->error, sizeof f->error, "joint %zu: integral %.17g, closed form %.17g",
                         i + 1, f->buf[i], want);
                return -3;
            }
            u[i] = c[i];
        }
        return 0;
    }
    case MODEL: {
        size_t n = f->n;
        double m[64], g[8], b[8], zero[8] = {0};
        if (f->host->mass_matrix(f->host->ctx, in->q, m) != 0 ||
            f->host->gravity(f->host->ctx, in->q, g) != 0 ||
            f->host->bias(f->host->ctx, in->q, zero, b) != 0) {
            snprintf(f->error, sizeof f->error, "a model service is unavailable");
            return -5;
        }
        for (size_t i = 0; i < n; i++) {
            if (!(m[i * n + i] > 0.0) || fabs(b[i] - g[i]) > 1e-12) {
                snprintf(f->error, sizeof f->error, "model check failed at joint %zu", i + 1);
                return -6;
            }
            for (size_t j = 0; j < n; j++) {
                if (fabs(m[i * n + j] - m[j * n + i]) > 1e-12) {
                    snprintf(f->error, sizeof f->error, "M is not symmetric");
                    return -6;
                }
            }
        }
        return 0;
    }
    default:
        return 0;
    }
}

static size_t last_error(void *p, char *buf, size_t len) {
    Faulty *f = p;
    snprintf(buf, len, "%s", f->error);
    return strlen(f->error);
}

static const PpcLawVTable TABLE = {
    .abi_version = ABI,
    .struct_size = sizeof(PpcLawVTable),
    .name = "faulty",
    .reference_time = PPC_REFERENCE_AT_T,
    .history_window = 0.02,
    .create = create,
    .destroy = destroy,
    .reset = reset,
    .update = update,
    .last_error = last_error,
};

#ifndef NO_ENTRY
const PpcLawVTable *ppc_law_v1(void) { return &TABLE; }
#else
const PpcLawVTable *ppc_law_v0(void) { return &TABLE; }
#endif
