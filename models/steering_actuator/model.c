/* Steering actuator core: parameters, state machine, saturation, rate limit and exact lag
 * (see model.h). */
#include "model.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

static const char *const NAMES[VR_COUNT] = {
    "time", "y", "u", "tau", "rate_max", "y_max", "y0", "limited",
};

static const double DEFAULTS[VR_COUNT] = {
    0.0,                 /* time */
    0.0,                 /* y (starts at y0) */
    0.0,                 /* u */
    0.0,                 /* tau: no lag */
    INFINITY,            /* rate_max: no rate limit */
    INFINITY,            /* y_max: no saturation */
    0.0,                 /* y0 */
    0.0,                 /* limited (starts at y0) */
};

static double clamp(double v, double lo, double hi) { return fmin(fmax(v, lo), hi); }

/* A pure saturation: y follows u at the same instant. */
static int feedthrough(const double *s) { return s[VR_TAU] == 0.0 && isinf(s[VR_RATE_MAX]); }

static void apply_initial_state(Model *m) {
    m->values[VR_Y] = m->values[VR_Y0];
    m->values[VR_LIMITED] = m->values[VR_Y0];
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
    const double *s = m->values;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= VR_COUNT) {
            model_log_error(m, "get: unknown value reference %u", vr[i]);
            return MODEL_ERROR;
        }
        if (vr[i] == VR_Y && feedthrough(s) && m->phase == PHASE_STEP) {
            values[i] = clamp(s[VR_U], -s[VR_Y_MAX], s[VR_Y_MAX]);
        } else {
            values[i] = s[vr[i]];
        }
    }
    return MODEL_OK;
}

/* Whether variable vr may be set in the current phase: the input in every phase before
 * termination, the (fixed) parameters only before initialization ends. */
static int settable(const Model *m, unsigned int vr) {
    switch (vr) {
    case VR_U:
        return m->phase == PHASE_INSTANTIATED || m->phase == PHASE_INITIALIZATION ||
               m->phase == PHASE_STEP;
    case VR_TAU: case VR_RATE_MAX: case VR_Y_MAX: case VR_Y0:
        return m->phase == PHASE_INSTANTIATED || m->phase == PHASE_INITIALIZATION;
    default: /* time, output and local */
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

static ModelStatus fail_init(Model *m) {
    m->phase = PHASE_FAILED;
    return MODEL_ERROR;
}

/* Keep these checks and SteeringActuatorParameters.check in twin.py the same. */
ModelStatus model_exit_initialization(Model *m) {
    const double *p = m->values;
    if (!isfinite(p[VR_TAU]) || p[VR_TAU] < 0.0) {
        model_log_error(m, "parameter tau must be a finite time >= 0, got %g", p[VR_TAU]);
        return fail_init(m);
    }
    if (isnan(p[VR_RATE_MAX]) || p[VR_RATE_MAX] <= 0.0) {
        model_log_error(m, "parameter rate_max must be > 0 (INF: no limit), got %g",
                        p[VR_RATE_MAX]);
        return fail_init(m);
    }
    if (isnan(p[VR_Y_MAX]) || p[VR_Y_MAX] <= 0.0) {
        model_log_error(m, "parameter y_max must be > 0 (INF: no limit), got %g", p[VR_Y_MAX]);
        return fail_init(m);
    }
    if (!isfinite(p[VR_Y0]) || fabs(p[VR_Y0]) > p[VR_Y_MAX]) {
        model_log_error(m, "parameter y0 must be finite and within +-y_max, got %g", p[VR_Y0]);
        return fail_init(m);
    }
    if (isnan(p[VR_U])) {
        model_log_error(m, "input u must not be NaN");
        return fail_init(m);
    }
    apply_initial_state(m);
    m->phase = PHASE_STEP;
    return MODEL_OK;
}

/* Keep this function and SteeringActuatorTwin._advance in twin.py identical. */
ModelStatus model_do_step(Model *m, double t, double dt) {
    double *s = m->values;
    double c, r, w;
    if (!(dt > 0.0) || !isfinite(dt) || !isfinite(t)) {
        model_log_error(m, "doStep at t=%.17g: communication step %g must be finite and > 0",
                        t, dt);
        return MODEL_ERROR;
    }
    if (!isfinite(s[VR_U])) {
        model_log_error(m, "doStep at t=%.17g: input u must be finite, got %g", t, s[VR_U]);
        return MODEL_ERROR;
    }
    c = clamp(s[VR_U], -s[VR_Y_MAX], s[VR_Y_MAX]);
    r = s[VR_LIMITED];
    if (isinf(s[VR_RATE_MAX])) {
        r = c;
    } else {
        const double step = s[VR_RATE_MAX] * dt;
        r = r + clamp(c - r, -step, step);
    }
    if (s[VR_TAU] == 0.0) {
        w = r;
    } else {
        w = r + (s[VR_Y] - r) * exp(-dt / s[VR_TAU]);
    }
    s[VR_LIMITED] = r;
    s[VR_Y] = w;
    s[VR_TIME] = t + dt;
    return MODEL_OK;
}

ModelStatus model_terminate(Model *m) {
    m->phase = PHASE_TERMINATED;
    return MODEL_OK;
}
