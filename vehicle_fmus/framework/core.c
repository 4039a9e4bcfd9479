/* Model-independent behaviour of the bundled FMUs: variable access with checks,
 * initialization, co-simulation stepping (exact ZOH for LTI models, fixed-step
 * RK4 otherwise), model-exchange state access and error reporting. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

/* A state whose magnitude exceeds this has "left the finite range". */
#define VF_STATE_LIMIT 1e12

static const char *vf_mode_names[] = {"instantiated", "initialization", "step", "terminated", "failed"};

void vf_log(VfInstance *c, VfStatus status, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    for (char *p = msg; *p; p++)
        if (*p == '%') *p = '?'; /* the FMI 2 logger treats the message as a format */
    if (c->log && (status >= VF_WARNING || c->logging_on))
        c->log(c, status, status >= VF_ERROR ? "logStatusError" : "logAll", msg);
}

VfStatus vf_fail(VfInstance *c, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    vf_log(c, VF_ERROR, "%s: %s", MODEL_NAME, msg);
    c->s.mode = VF_FAILED;
    return VF_ERROR;
}

VfInstance *vf_new(const char *name, int is_cs, VfLogger log, void *env, void (*logger_fn)(void), int logging_on)
{
    VfInstance *c = (VfInstance *)calloc(1, sizeof(VfInstance));
    if (!c) return NULL;
    c->name = (char *)malloc(strlen(name ? name : "") + 1);
    if (!c->name) { free(c); return NULL; }
    strcpy(c->name, name ? name : "");
    c->is_cs = is_cs;
    c->log = log;
    c->env = env;
    c->logger_fn = logger_fn;
    c->logging_on = logging_on;
    vf_reset(c);
    return c;
}

void vf_free(VfInstance *c)
{
    if (!c) return;
    free(c->name);
    free(c);
}

void vf_reset(VfInstance *c)
{
    memcpy(c->s.v, MODEL_START, sizeof c->s.v);
#if MODEL_STEPS
    model_reset(c);
#endif
    c->s.mode = VF_INSTANTIATED;
    c->outputs_stale = 1;
    c->params_changed = 1;
}

VfStatus vf_check_mode(VfInstance *c, const char *fn)
{
    if (c->s.mode == VF_FAILED)
        return vf_fail(c, "%s called after a previous error: free this instance and instantiate a new one", fn);
    return VF_OK;
}

VfStatus vf_require_positive(VfInstance *c, const int vr[], int n)
{
    for (int i = 0; i < n; i++)
        if (!(c->s.v[vr[i]] > 0.0))
            return vf_fail(c, "parameter '%s' = %g: expected a value > 0", MODEL_NAMES[vr[i]], c->s.v[vr[i]]);
    return VF_OK;
}

static void refresh_parameters(VfInstance *c)
{
    if (!c->params_changed) return;
#if IS_LTI
    model_lti(c, c->A, c->B);
    c->zoh_h = -1.0;
#endif
    c->params_changed = 0;
}

static void rhs(VfInstance *c, const double *x, double *dx)
{
#if MODEL_STEPS
    (void)c; (void)x; (void)dx; /* no continuous states */
#elif IS_LTI
    double u[NU];
    model_lti_input(c, u);
    for (int i = 0; i < NX; i++) {
        double s = 0.0;
        for (int j = 0; j < NX; j++) s += c->A[i * NX + j] * x[j];
        for (int j = 0; j < NU; j++) s += c->B[i * NU + j] * u[j];
        dx[i] = s;
    }
#else
    model_derivatives(c, x, dx);
#endif
}

static void update(VfInstance *c)
{
    double x[NX > 0 ? NX : 1], dx[NX > 0 ? NX : 1];
    if (!c->outputs_stale) return;
    refresh_parameters(c);
    model_prepare(c);
    for (int i = 0; i < NX; i++) x[i] = c->s.v[MODEL_STATE_VR[i]];
    if (NX > 0) rhs(c, x, dx);
    for (int i = 0; i < NX; i++) c->s.v[MODEL_DER_VR[i]] = dx[i];
    model_outputs(c);
    c->outputs_stale = 0;
}

VfStatus vf_set(VfInstance *c, const unsigned int vr[], size_t n, const double value[])
{
    if (vf_check_mode(c, "set") != VF_OK) return VF_ERROR;
    for (size_t k = 0; k < n; k++) {
        unsigned int r = vr[k];
        if (r >= NV) return vf_fail(c, "set: unknown value reference %u", r);
        const char *nm = MODEL_NAMES[r];
        int before_step = c->s.mode == VF_INSTANTIATED || c->s.mode == VF_INIT;
        switch (MODEL_CAUSALITY[r]) {
        case CAUS_PARAMETER:
            if (!before_step)
                return vf_fail(c, "parameter '%s' is fixed: set it before initialization", nm);
            if (!isfinite(value[k]))
                return vf_fail(c, "parameter '%s' = %g: expected a finite number", nm, value[k]);
            c->params_changed = 1;
            break;
        case CAUS_INPUT:
            if (!isfinite(value[k]))
                return vf_fail(c, "input '%s' = %g at t = %g s: expected a finite number", nm, value[k], V(c, time));
            break;
        default:
            if (!MODEL_SETTABLE[r] || !before_step)
                return vf_fail(c, "variable '%s' cannot be set%s", nm,
                               MODEL_SETTABLE[r] ? " after initialization" : " (it is calculated)");
            if (!isfinite(value[k]))
                return vf_fail(c, "start value of '%s' = %g: expected a finite number", nm, value[k]);
        }
        c->s.v[r] = value[k];
    }
    c->outputs_stale = 1;
    return VF_OK;
}

VfStatus vf_get(VfInstance *c, const unsigned int vr[], size_t n, double value[])
{
    if (c->s.mode != VF_FAILED) update(c);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= NV) return vf_fail(c, "get: unknown value reference %u", vr[k]);
        value[k] = c->s.v[vr[k]];
    }
    return VF_OK;
}

VfStatus vf_enter_init(VfInstance *c, double t0)
{
    if (vf_check_mode(c, "enterInitializationMode") != VF_OK) return VF_ERROR;
    if (!isfinite(t0)) return vf_fail(c, "start time %g is not finite", t0);
    V(c, time) = t0;
    c->s.mode = VF_INIT;
    c->outputs_stale = 1;
    return VF_OK;
}

/* States finite and within VF_STATE_LIMIT; ``t`` is the step's end time, NAN for states set by a
   solver.  The message is formatted only on failure (a snprintf per step cost a fifth of a step). */
static VfStatus check_finite(VfInstance *c, const double *x, double t)
{
    for (int i = 0; i < NX; i++)
        if (!isfinite(x[i]) || fabs(x[i]) > VF_STATE_LIMIT) {
            char when[64];
            if (isnan(t)) snprintf(when, sizeof when, "set by the solver");
            else snprintf(when, sizeof when, "at t = %g s", t);
            return vf_fail(c, "state '%s' = %g %s: the integration left the finite range (|x| <= %g)",
                           MODEL_NAMES[MODEL_STATE_VR[i]], x[i], when, VF_STATE_LIMIT);
        }
    return VF_OK;
}

VfStatus vf_exit_init(VfInstance *c)
{
    if (vf_check_mode(c, "exitInitializationMode") != VF_OK) return VF_ERROR;
    if (c->s.mode != VF_INIT)
        return vf_fail(c, "exitInitializationMode called in %s mode", vf_mode_names[c->s.mode]);
    if (model_check(c) != VF_OK) return VF_ERROR;
    c->outputs_stale = 1;
    update(c);
    c->s.mode = VF_STEP;
    return VF_OK;
}

#if IS_LTI
/* Exact zero-order-hold discretisation over h (inputs constant over the step):
 * exp([[A, B], [0, 0]] h) = [[Ad, Bd], [0, I]]  (e.g. Franklin, Powell & Workman,
 * Digital Control of Dynamic Systems, 3rd ed., Sec. 4.3.3; what scipy's cont2discrete
 * 'zoh' computes). Cached per step size and parameter set. */
static void zoh(VfInstance *c, double h)
{
    enum { N = NX + NU };
    double M[N * N], E[N * N];
    if (c->zoh_h == h) return;
    memset(M, 0, sizeof M);
    for (int i = 0; i < NX; i++) {
        for (int j = 0; j < NX; j++) M[i * N + j] = c->A[i * NX + j] * h;
        for (int j = 0; j < NU; j++) M[i * N + NX + j] = c->B[i * NU + j] * h;
    }
    vf_expm(N, M, E);
    for (int i = 0; i < NX; i++) {
        for (int j = 0; j < NX; j++) c->Ad[i * NX + j] = E[i * N + j];
        for (int j = 0; j < NU; j++) c->Bd[i * NU + j] = E[i * N + NX + j];
    }
    c->zoh_h = h;
}
#endif

static void integrate(VfInstance *c, double *x, double h)
{
#if MODEL_STEPS
    (void)c; (void)x; (void)h; /* no continuous states: model_step does the step */
#elif IS_LTI
    double u[NU], xn[NX];
    zoh(c, h);
    model_lti_input(c, u);
    for (int i = 0; i < NX; i++) {
        double s = 0.0;
        for (int j = 0; j < NX; j++) s += c->Ad[i * NX + j] * x[j];
        for (int j = 0; j < NU; j++) s += c->Bd[i * NU + j] * u[j];
        xn[i] = s;
    }
    memcpy(x, xn, sizeof xn);
#else
    /* Classical fixed-step RK4 (Butcher 2008, Numerical Methods for ODEs, Sec. 235),
     * n = ceil(h / MAX_SUBSTEP) equal sub-steps, inputs held over the step. */
    double k1[NX > 0 ? NX : 1], k2[NX > 0 ? NX : 1], k3[NX > 0 ? NX : 1], k4[NX > 0 ? NX : 1], xt[NX > 0 ? NX : 1];
    int n = (int)ceil(h / MAX_SUBSTEP - 1e-9);
    if (n < 1) n = 1;
    double dt = h / n;
    for (int s = 0; s < n; s++) {
        rhs(c, x, k1);
        for (int i = 0; i < NX; i++) xt[i] = x[i] + 0.5 * dt * k1[i];
        rhs(c, xt, k2);
        for (int i = 0; i < NX; i++) xt[i] = x[i] + 0.5 * dt * k2[i];
        rhs(c, xt, k3);
        for (int i = 0; i < NX; i++) xt[i] = x[i] + dt * k3[i];
        rhs(c, xt, k4);
        for (int i = 0; i < NX; i++) x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
#endif
}

VfStatus vf_do_step(VfInstance *c, double t, double h)
{
    double x[NX > 0 ? NX : 1];
    if (vf_check_mode(c, "doStep") != VF_OK) return VF_ERROR;
    if (c->s.mode != VF_STEP) return vf_fail(c, "doStep called in %s mode", vf_mode_names[c->s.mode]);
    if (!(h > 0.0) || !isfinite(h) || !isfinite(t))
        return vf_fail(c, "doStep(t = %g, h = %g): expected finite t and h > 0", t, h);
    refresh_parameters(c);
    model_prepare(c);
#if MODEL_STEPS
    if (model_step(c, t, h) != VF_OK) return VF_ERROR;
#endif
    for (int i = 0; i < NX; i++) x[i] = c->s.v[MODEL_STATE_VR[i]];
    if (NX > 0) {
        integrate(c, x, h);
        if (check_finite(c, x, t + h) != VF_OK) return VF_ERROR;
    }
    for (int i = 0; i < NX; i++) c->s.v[MODEL_STATE_VR[i]] = x[i];
    V(c, time) = t + h;
    c->outputs_stale = 1;
    return VF_OK;
}

VfStatus vf_set_time(VfInstance *c, double t)
{
    if (vf_check_mode(c, "setTime") != VF_OK) return VF_ERROR;
    if (!isfinite(t)) return vf_fail(c, "setTime(%g): expected a finite time", t);
    V(c, time) = t;
    c->outputs_stale = 1;
    return VF_OK;
}

VfStatus vf_set_states(VfInstance *c, const double x[], size_t nx)
{
    if (vf_check_mode(c, "setContinuousStates") != VF_OK) return VF_ERROR;
    if (nx != NX) return vf_fail(c, "setContinuousStates: got %u states, the model has %d", (unsigned)nx, NX);
    if (check_finite(c, x, NAN) != VF_OK) return VF_ERROR;
    for (int i = 0; i < NX; i++) c->s.v[MODEL_STATE_VR[i]] = x[i];
    c->outputs_stale = 1;
    return VF_OK;
}

VfStatus vf_get_states(VfInstance *c, double x[], size_t nx)
{
    if (nx != NX) return vf_fail(c, "getContinuousStates: asked for %u states, the model has %d", (unsigned)nx, NX);
    for (int i = 0; i < NX; i++) x[i] = c->s.v[MODEL_STATE_VR[i]];
    return VF_OK;
}

VfStatus vf_get_derivatives(VfInstance *c, double dx[], size_t nx)
{
    if (vf_check_mode(c, "getDerivatives") != VF_OK) return VF_ERROR;
    if (nx != NX) return vf_fail(c, "getDerivatives: asked for %u derivatives, the model has %d", (unsigned)nx, NX);
    update(c);
    for (int i = 0; i < NX; i++) {
        dx[i] = c->s.v[MODEL_DER_VR[i]];
        if (!isfinite(dx[i]))
            return vf_fail(c, "derivative '%s' = %g at t = %g s: left the finite range",
                           MODEL_NAMES[MODEL_DER_VR[i]], dx[i], V(c, time));
    }
    return VF_OK;
}

VfStatus vf_get_nominals(VfInstance *c, double x[], size_t nx)
{
    (void)c;
    for (size_t i = 0; i < nx; i++) x[i] = 1.0;
    return VF_OK;
}

/* ---- FMU state snapshots ---- */
VfStatus vf_state_get(VfInstance *c, void **state, const char *call)
{
    VfSnapshot *s = *state ? (VfSnapshot *)*state : (VfSnapshot *)malloc(sizeof(VfSnapshot));
    if (!s) return vf_fail(c, "%s: out of memory", call);
    *s = c->s;
    *state = s;
    return VF_OK;
}

void vf_state_set(VfInstance *c, const void *state)
{
    c->s = *(const VfSnapshot *)state;
    c->outputs_stale = 1;
    c->params_changed = 1;
}

void vf_state_free(void **state)
{
    if (state) { free(*state); *state = NULL; }
}

size_t vf_state_size(void) { return sizeof(VfSnapshot); }

VfStatus vf_state_serialize(const void *state, unsigned char *bytes, size_t size)
{
    if (!state || size < sizeof(VfSnapshot)) return VF_ERROR;
    memcpy(bytes, state, sizeof(VfSnapshot));
    return VF_OK;
}

VfStatus vf_state_deserialize(VfInstance *c, const unsigned char *bytes, size_t size, void **state, const char *call)
{
    if (size != sizeof(VfSnapshot))
        return vf_fail(c, "%s: %u bytes, expected %u", call, (unsigned)size, (unsigned)sizeof(VfSnapshot));
    if (!*state) *state = malloc(sizeof(VfSnapshot));
    if (!*state) return vf_fail(c, "%s: out of memory", call);
    memcpy(*state, bytes, sizeof(VfSnapshot));
    return VF_OK;
}
