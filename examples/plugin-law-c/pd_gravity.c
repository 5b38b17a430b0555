/*
 * PD + gravity compensation as a ppc plugin law (the ABI of ppc_law.h):
 *
 *     u = G(q) - kp (q - q_d) - kd (qd - qd_d)
 *
 * from the delayed measurement (delay-unaware, as ppc's built-in `pd_gravity`), with G(q) of
 * the scenario's nominal model through ppc's host services and the reference at the
 * controller's time t. Its parameters come from the scenario's [controller.params] table:
 *
 *     [controller]
 *     kind = "plugin"
 *     library = "libpd_gravity.so"
 *     params = { kp = 100.0, kd = 20.0 }     # one gain for every joint (defaults 100, 20)
 *
 * Build:  cc -shared -fPIC -O2 -I <ppc>/crates/plugin/include pd_gravity.c -o libpd_gravity.so
 *
 * With the built-in law's gains it gives `ppc run`'s pd_gravity trajectory bit for bit: the
 * same expression in the same order (C without fused multiply-add, -ffp-contract=off).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ppc_law.h"

typedef struct {
    size_t n;
    double kp, kd;
    const PpcHost *host;
    double *gravity;
    char error[128];
} PdGravity;

/* Reads `key = number` from the TOML text of controller.params into *out. Returns 1 if
 * found, 0 if absent, -1 if present but not a number. */
static int number(const char *toml, const char *key, double *out) {
    size_t len = strlen(key);
    for (const char *line = toml; line && *line; line = strchr(line, '\n'), line = line ? line + 1 : NULL) {
        while (*line == ' ') line++;
        if (strncmp(line, key, len) != 0) continue;
        const char *p = line + len;
        while (*p == ' ') p++;
        if (*p != '=') continue;
        char *end;
        double v = strtod(p + 1, &end);
        if (end == p + 1) return -1;
        *out = v;
        return 1;
    }
    return 0;
}

static void *create(const PpcLawSetup *s, char *error, size_t error_len) {
    PdGravity *law = calloc(1, sizeof *law);
    if (!law) {
        snprintf(error, error_len, "out of memory");
        return NULL;
    }
    law->n = s->dof;
    law->kp = 100.0;
    law->kd = 20.0;
    law->host = s->host;
    const char *keys[2] = {"kp", "kd"};
    double *gains[2] = {&law->kp, &law->kd};
    for (int i = 0; i < 2; i++) {
        if (number(s->params_toml, keys[i], gains[i]) < 0 || !(*gains[i] > 0.0)) {
            snprintf(error, error_len, "controller.params.%s must be a number > 0 (e.g. %s = %s)",
                     keys[i], keys[i], i == 0 ? "100.0" : "20.0");
            free(law);
            return NULL;
        }
    }
    law->gravity = calloc(s->dof, sizeof(double));
    if (!law->gravity) {
        snprintf(error, error_len, "out of memory");
        free(law);
        return NULL;
    }
    return law;
}

static void destroy(void *p) {
    PdGravity *law = p;
    free(law->gravity);
    free(law);
}

static int32_t update(void *p, const PpcLawInput *in, double *u) {
    PdGravity *law = p;
    if (law->host->gravity(law->host->ctx, in->q, law->gravity) != 0) {
        snprintf(law->error, sizeof law->error, "the scenario has no nominal model for G(q)");
        return -2;
    }
    for (size_t i = 0; i < law->n; i++) {
        u[i] = law->gravity[i] - law->kp * (in->q[i] - in->q_ref[i]) - law->kd * (in->qd[i] - in->qd_ref[i]);
    }
    return PPC_LAW_OK;
}

static size_t last_error(void *p, char *buf, size_t len) {
    PdGravity *law = p;
    snprintf(buf, len, "%s", law->error);
    return strlen(law->error);
}

static const PpcLawVTable TABLE = {
    .abi_version = PPC_LAW_ABI_VERSION,
    .struct_size = sizeof(PpcLawVTable),
    .name = "pd_gravity (C plugin)",
    .reference_time = PPC_REFERENCE_AT_T,
    .history_window = PPC_NO_HISTORY,
    .create = create,
    .destroy = destroy,
    .reset = NULL,
    .update = update,
    .last_error = last_error,
};

const PpcLawVTable *ppc_law_v1(void) { return &TABLE; }
