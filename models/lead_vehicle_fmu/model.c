/* Lead vehicle core: parameters, state machine, the closed-form motion (see model.h). */
#include "model.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

static const char *const NAMES[VR_COUNT] = {
    "time", "lead_x", "lead_y", "lead_v", "x0", "y0", "v",
};

static const double DEFAULTS[VR_COUNT] = {
    0.0,                 /* time */
    50.0, 2.5, 20.0,     /* lead_x, lead_y, lead_v (computed from time, x0, y0, v) */
    50.0, 2.5, 20.0,     /* x0, y0, v */
};

/* The outputs at the current time; the same expression as LeadVehicle._at in Python. */
static void update_outputs(Model *m) {
    double *s = m->values;
    s[VR_LEAD_X] = s[VR_X0] + s[VR_V] * s[VR_TIME];
    s[VR_LEAD_Y] = s[VR_Y0];
    s[VR_LEAD_V] = s[VR_V];
}

static void apply_initial_state(Model *m) { update_outputs(m); }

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

/* Whether variable vr may be set in the current phase: the parameters are fixed, so only
 * before initialization ends; time and outputs never. */
static int settable(const Model *m, unsigned int vr) {
    switch (vr) {
    case VR_X0: case VR_Y0: case VR_V:
        return m->phase == PHASE_INSTANTIATED || m->phase == PHASE_INITIALIZATION;
    default:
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

/* Keep these checks and LeadVehicle.__init__ in models/lead_vehicle.py the same. */
ModelStatus model_exit_initialization(Model *m) {
    int i;
    static const int finite_vrs[] = {VR_X0, VR_Y0, VR_V};
    for (i = 0; i < (int)(sizeof finite_vrs / sizeof finite_vrs[0]); i++) {
        if (!isfinite(m->values[finite_vrs[i]])) {
            model_log_error(m, "parameter %s must be finite, got %g", NAMES[finite_vrs[i]],
                            m->values[finite_vrs[i]]);
            m->phase = PHASE_FAILED;
            return MODEL_ERROR;
        }
    }
    update_outputs(m);
    m->phase = PHASE_STEP;
    return MODEL_OK;
}

ModelStatus model_do_step(Model *m, double t, double dt) {
    if (!(dt > 0.0) || !isfinite(dt) || !isfinite(t)) {
        model_log_error(m, "doStep at t=%.17g: communication step %g must be finite and > 0",
                        t, dt);
        return MODEL_ERROR;
    }
    m->values[VR_TIME] = t + dt;
    update_outputs(m);
    return MODEL_OK;
}

ModelStatus model_terminate(Model *m) {
    m->phase = PHASE_TERMINATED;
    return MODEL_OK;
}
