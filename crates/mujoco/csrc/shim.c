/* ppc-mujoco's field shim: reads and writes the few mjModel / mjData fields that ppc-mujoco
 * needs, compiled against the headers of the MuJoCo version it runs with (so no struct
 * layout is written down in Rust), and calls MuJoCo's entry points under an error guard.
 *
 * It links nothing from MuJoCo: the Rust side opens libmujoco.so at run time and passes its
 * function pointers in. MuJoCo's error handler must not return (the default one exits the
 * process); ours jumps back to the guarded call that was running on this thread, which
 * returns the message, and the caller treats the mjData as lost. Only C and MuJoCo frames
 * lie between the setjmp and the longjmp. The warning handler is silent (the default one
 * writes MUJOCO_LOG.TXT into the working directory): warnings are read from
 * mjData.warning[] instead. */
#include <mujoco/mujoco.h>
#include <setjmp.h>
#include <stdlib.h>
#include <string.h>

static _Thread_local jmp_buf *ppc_guard;
static _Thread_local char ppc_message[1000];

static void ppc_error_handler(const char *msg) {
  strncpy(ppc_message, msg ? msg : "(no message)", sizeof ppc_message - 1);
  ppc_message[sizeof ppc_message - 1] = 0;
  if (ppc_guard) {
    longjmp(*ppc_guard, 1);
  }
  /* An error outside a guarded call: nowhere to return to. */
  abort();
}

static void ppc_warning_handler(const char *msg) { (void)msg; }

int ppc_mj_header_version(void) { return mjVERSION_HEADER; }

void ppc_mj_install_handlers(void (**error_slot)(const char *),
                             void (**warning_slot)(const char *)) {
  *error_slot = ppc_error_handler;
  *warning_slot = ppc_warning_handler;
}

static void ppc_copy_message(char *err, int err_sz) {
  if (err && err_sz > 0) {
    strncpy(err, ppc_message, (size_t)err_sz - 1);
    err[err_sz - 1] = 0;
  }
}

typedef mjModel *(*ppc_load_fn)(const char *, const mjVFS *, char *, int);
typedef void (*ppc_step_fn)(const mjModel *, mjData *);

/* mj_loadXML(file) under the guard; NULL with the message in err on failure. */
mjModel *ppc_mj_load(ppc_load_fn load, const char *file, char *err, int err_sz) {
  jmp_buf here;
  jmp_buf *outer = ppc_guard;
  if (setjmp(here)) {
    ppc_guard = outer;
    ppc_copy_message(err, err_sz);
    return NULL;
  }
  ppc_guard = &here;
  mjModel *m = load(file, NULL, err, err_sz);
  ppc_guard = outer;
  return m;
}

/* f(m, d) (mj_step, mj_forward) under the guard: 0, or 1 with MuJoCo's message in err. */
int ppc_mj_call(ppc_step_fn f, const mjModel *m, mjData *d, char *err, int err_sz) {
  jmp_buf here;
  jmp_buf *outer = ppc_guard;
  if (setjmp(here)) {
    ppc_guard = outer;
    ppc_copy_message(err, err_sz);
    return 1;
  }
  ppc_guard = &here;
  f(m, d);
  ppc_guard = outer;
  return 0;
}

/* The sizes ppc-mujoco checks. */
typedef struct {
  int nq, nv, nu, njnt, nbody, ntendon, neq;
  int integrator;
  double timestep;
} ppc_mj_sizes;

void ppc_mj_model_sizes(const mjModel *m, ppc_mj_sizes *out) {
  out->nq = m->nq;
  out->nv = m->nv;
  out->nu = m->nu;
  out->njnt = m->njnt;
  out->nbody = m->nbody;
  out->ntendon = m->ntendon;
  out->neq = m->neq;
  out->integrator = m->opt.integrator;
  out->timestep = m->opt.timestep;
}

int ppc_mj_joint_type(const mjModel *m, int j) { return m->jnt_type[j]; }
int ppc_mj_joint_hinge(void) { return mjJNT_HINGE; }
int ppc_mj_joint_slide(void) { return mjJNT_SLIDE; }
int ppc_mj_integrator_rk4(void) { return mjINT_RK4; }
int ppc_mj_integrator_euler(void) { return mjINT_EULER; }
int ppc_mj_integrator_implicit(void) { return mjINT_IMPLICIT; }
int ppc_mj_integrator_implicitfast(void) { return mjINT_IMPLICITFAST; }
void ppc_mj_set_timestep(mjModel *m, double dt) { m->opt.timestep = dt; }

mjtNum *ppc_mj_qpos(mjData *d) { return d->qpos; }
mjtNum *ppc_mj_qvel(mjData *d) { return d->qvel; }
mjtNum *ppc_mj_qfrc_applied(mjData *d) { return d->qfrc_applied; }
const mjtNum *ppc_mj_qfrc_bias(const mjData *d) { return d->qfrc_bias; }
const mjtNum *ppc_mj_qm(const mjData *d) { return d->qM; }
const mjtNum *ppc_mj_qfrc_constraint(const mjData *d) { return d->qfrc_constraint; }
const mjtNum *ppc_mj_qfrc_passive(const mjData *d) { return d->qfrc_passive; }

/* The warning counters (mjData.warning[i].number), mjNWARNING of them. */
int ppc_mj_nwarning(void) { return mjNWARNING; }
int ppc_mj_warning_count(const mjData *d, int i) { return d->warning[i].number; }
int ppc_mj_warning_index(int which) {
  switch (which) {
  case 0: return mjWARN_INERTIA;
  case 1: return mjWARN_CONTACTFULL;
  case 2: return mjWARN_CNSTRFULL;
  case 3: return mjWARN_BADQPOS;
  case 4: return mjWARN_BADQVEL;
  case 5: return mjWARN_BADQACC;
  default: return -1;
  }
}

/* The name of joint j ("" for an unnamed one). */
const char *ppc_mj_joint_name(const mjModel *m, int j) {
  int adr = m->name_jntadr[j];
  return adr >= 0 ? m->names + adr : "";
}
int ppc_mj_joint_free(void) { return mjJNT_FREE; }
int ppc_mj_joint_ball(void) { return mjJNT_BALL; }

/* Zeroes the warning counters (so that the next step's warnings are its own: MuJoCo's reset
 * after a bad qacc zeroes them and counts again from one). */
void ppc_mj_clear_warnings(mjData *d) {
  for (int i = 0; i < mjNWARNING; i++) {
    d->warning[i].number = 0;
  }
}
