/* Kinematic bicycle core: parameters, state machine and the fixed-step RK4 (see model.h). */
#include "model.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

static const char *const NAMES[VR_COUNT] = {
    "time", "x", "y", "theta", "delta", "v", "l", "x0", "y0", "theta0",
    "integration_step", "fail_at_time",
};

static const double DEFAULTS[VR_COUNT] = {
    0.0,                 /* time */
    0.0, 2.5, 0.0,       /* x, y, theta (set from x0, y0, theta0) */
    0.0,                 /* delta */
    30.0,                /* v */
    4.7,                 /* l */
    0.0, 2.5, 0.0,       /* x0, y0, theta0 */
    0.001,               /* integration_step */
    -1.0,                /* fail_at_time (negative: never) */
};

static void apply_initial_state(Model *m) {
    m->values[VR_X] = m->values[VR_X0];
    m->values[VR_Y] = m->values[VR_Y0];
    m->values[VR_THETA] = m->values[VR_THETA0];
}

static void forward(const Model *m, int is_error, const char *category, const char *format,
                    va_list args) {
    char message[512];
    if (m == NULL || m->log_hook == NULL) return;
    vsnprintf(message, sizeof message, format, args);
    m->log_hook(m, is_error, category, message);
}

void model_log_error(const Model *m, const char *format, ...) {
    va_list args;
    va_start(args, format);
    forward(m, 1, "logStatusError", format, args);
    va_end(args);
}

void model_log_call(const Model *m, const char *format, ...) {
    va_list args;
    if (m == NULL || !m->logging_on || !m->log_calls) return;
    va_start(args, format);
    forward(m, 0, "logCalls", format, args);
    va_end(args);
}

void model_init(Model *m, const char *instance_name, ModelLogHook hook, void *api) {
    memset(m, 0, sizeof *m);
    snprintf(m->instance_name, sizeof m->instance_name, "%s",
             instance_name != NULL ? instance_name : MODEL_IDENTIFIER);
    m->log_hook = hook;
    m->api = api;
    m->log_calls = 1;
    model_reset(m);
}

void model_reset(Model *m) {
    memcpy(m->values, DEFAULTS, sizeof m->values);
    apply_initial_state(m);
    m->phase = PHASE_INSTANTIATED;
}

static const char *phase_name(Phase p) {
    switch (p) {
    case PHASE_INSTANTIATED: return "instantiated";
    case PHASE_INITIALIZATION: return "initialization mode";
    case PHASE_STEP: return "step mode";
    case PHASE_TERMINATED: return "terminated";
    default: return "failed";
    }
}

ModelStatus model_require_phase(Model *m, const char *function, unsigned phase_mask) {
    if ((PHASE_BIT(m->phase) & phase_mask) == 0) {
        model_log_error(m, "%s must not be called in state %s", function, phase_name(m->phase));
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

ModelStatus model_get(Model *m, const unsigned int vr[], size_t n, double values[]) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= VR_COUNT) {
            model_log_error(m, "get: unknown value reference %u", vr[i]);
            return MODEL_ERROR;
        }
        values[i] = m->values[vr[i]];
    }
    return MODEL_OK;
}

/* Whether variable vr may be set in the current phase (FMI causality/variability rules). */
static int settable(const Model *m, unsigned int vr) {
    switch (vr) {
    case VR_DELTA: /* continuous input */
        return m->phase == PHASE_INSTANTIATED || m->phase == PHASE_INITIALIZATION ||
               m->phase == PHASE_STEP;
    case VR_FAIL_AT_TIME: /* tunable parameter */
        return m->phase == PHASE_INSTANTIATED || m->phase == PHASE_INITIALIZATION ||
               m->phase == PHASE_STEP;
    case VR_V: case VR_L: case VR_X0: case VR_Y0: case VR_THETA0: case VR_INTEGRATION_STEP:
        /* fixed parameters */
        return m->phase == PHASE_INSTANTIATED || m->phase == PHASE_INITIALIZATION;
    default: /* time and outputs */
        return 0;
    }
}

ModelStatus model_set(Model *m, const unsigned int vr[], size_t n, const double values[]) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= VR_COUNT) {
            model_log_error(m, "set: unknown value reference %u", vr[i]);
            return MODEL_ERROR;
        }
        if (!settable(m, vr[i])) {
            model_log_error(m, "set: variable %s cannot be set in state %s", NAMES[vr[i]],
                            phase_name(m->phase));
            return MODEL_ERROR;
        }
        m->values[vr[i]] = values[i];
    }
    if (m->phase == PHASE_INSTANTIATED || m->phase == PHASE_INITIALIZATION) {
        apply_initial_state(m);
    }
    return MODEL_OK;
}

ModelStatus model_enter_initialization(Model *m, double start_time) {
    if (!isfinite(start_time)) {
        model_log_error(m, "start time must be finite");
        return MODEL_ERROR;
    }
    m->values[VR_TIME] = start_time;
    m->phase = PHASE_INITIALIZATION;
    return MODEL_OK;
}

ModelStatus model_exit_initialization(Model *m) {
    const double *p = m->values;
    int i;
    static const int finite_vrs[] = {VR_DELTA, VR_V, VR_X0, VR_Y0, VR_THETA0};
    for (i = 0; i < (int)(sizeof finite_vrs / sizeof finite_vrs[0]); i++) {
        if (!isfinite(p[finite_vrs[i]])) {
            model_log_error(m, "parameter %s must be finite, got %g", NAMES[finite_vrs[i]],
                            p[finite_vrs[i]]);
            m->phase = PHASE_FAILED;
            return MODEL_ERROR;
        }
    }
    if (!isfinite(p[VR_L]) || p[VR_L] <= 0.0) {
        model_log_error(m, "parameter l must be a finite length > 0, got %g", p[VR_L]);
        m->phase = PHASE_FAILED;
        return MODEL_ERROR;
    }
    if (!isfinite(p[VR_INTEGRATION_STEP]) || p[VR_INTEGRATION_STEP] <= 0.0) {
        model_log_error(m, "parameter integration_step must be finite and > 0, got %g",
                        p[VR_INTEGRATION_STEP]);
        m->phase = PHASE_FAILED;
        return MODEL_ERROR;
    }
    if (isnan(p[VR_FAIL_AT_TIME])) {
        model_log_error(m, "parameter fail_at_time must not be NaN");
        m->phase = PHASE_FAILED;
        return MODEL_ERROR;
    }
    apply_initial_state(m);
    m->phase = PHASE_STEP;
    return MODEL_OK;
}

/* Keep this function and KinematicBicycle._advance in twin.py identical, operation by
 * operation, so the FMU and the twin agree to rounding. */
ModelStatus model_do_step(Model *m, double t, double dt) {
    double *s = m->values;
    const double v = s[VR_V];
    const double h = s[VR_INTEGRATION_STEP];
    double x = s[VR_X], y = s[VR_Y], theta = s[VR_THETA];
    double omega, hs, half, sixth, n_real;
    long n, i;

    if (!(dt > 0.0) || !isfinite(dt) || !isfinite(t)) {
        model_log_error(m, "doStep at t=%.17g: communication step %g must be finite and > 0",
                        t, dt);
        return MODEL_ERROR;
    }
    if (s[VR_FAIL_AT_TIME] >= 0.0 && t >= s[VR_FAIL_AT_TIME]) {
        model_log_error(m, "doStep at t=%.17g: injected failure (fail_at_time=%g)", t,
                        s[VR_FAIL_AT_TIME]);
        m->phase = PHASE_FAILED;
        return MODEL_ERROR;
    }
    n_real = ceil(dt / h - 1e-9);
    if (!(n_real <= (double)MODEL_MAX_SUBSTEPS)) {
        model_log_error(m, "doStep at t=%.17g: step %g needs more than %ld substeps of "
                        "integration_step=%g", t, dt, MODEL_MAX_SUBSTEPS, h);
        return MODEL_ERROR;
    }
    n = n_real < 1.0 ? 1 : (long)n_real;
    hs = dt / (double)n;
    half = 0.5 * hs;
    sixth = hs / 6.0;
    omega = v / s[VR_L] * tan(s[VR_DELTA]);

    for (i = 0; i < n; i++) {
        double k1x, k1y, k1t, k2x, k2y, k2t, k3x, k3y, k3t, k4x, k4y, k4t, th;
        k1x = v * cos(theta);
        k1y = v * sin(theta);
        k1t = omega;
        th = theta + half * k1t;
        k2x = v * cos(th);
        k2y = v * sin(th);
        k2t = omega;
        th = theta + half * k2t;
        k3x = v * cos(th);
        k3y = v * sin(th);
        k3t = omega;
        th = theta + hs * k3t;
        k4x = v * cos(th);
        k4y = v * sin(th);
        k4t = omega;
        x = x + sixth * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        y = y + sixth * (k1y + 2.0 * k2y + 2.0 * k3y + k4y);
        theta = theta + sixth * (k1t + 2.0 * k2t + 2.0 * k3t + k4t);
    }

    if (!isfinite(x) || !isfinite(y) || !isfinite(theta)) {
        model_log_error(m, "doStep at t=%.17g: state became non-finite (x=%g, y=%g, theta=%g, "
                        "delta=%g)", t, x, y, theta, s[VR_DELTA]);
        m->phase = PHASE_FAILED;
        return MODEL_ERROR;
    }
    s[VR_X] = x;
    s[VR_Y] = y;
    s[VR_THETA] = theta;
    s[VR_TIME] = t + dt;
    return MODEL_OK;
}

ModelStatus model_terminate(Model *m) {
    m->phase = PHASE_TERMINATED;
    return MODEL_OK;
}
