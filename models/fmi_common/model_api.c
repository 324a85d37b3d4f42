/* The model-independent part of every model: logging, the state machine, get/set through the
 * variable table, initialization and the checks around a step (see model_api.h). */
#include "model.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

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

long model_rk4_substeps(Model *m, double t, double dt, double h, double fail_at_time) {
    double n_real;
    if (fail_at_time >= 0.0 && t >= fail_at_time) {
        model_log_error(m, "doStep at t=%.17g: injected failure (fail_at_time=%g)", t,
                        fail_at_time);
        m->phase = PHASE_FAILED;
        return 0;
    }
    n_real = ceil(dt / h - 1e-9);
    if (!(n_real <= (double)MODEL_MAX_SUBSTEPS)) {
        model_log_error(m, "doStep at t=%.17g: step %g needs more than %ld substeps of "
                        "integration_step=%g", t, dt, MODEL_MAX_SUBSTEPS, h);
        return 0;
    }
    return n_real < 1.0 ? 1 : (long)n_real;
}

void model_log_call(const Model *m, const char *format, ...) {
    va_list args;
    if (m == NULL || !m->logging_on || !m->log_calls) return;
    va_start(args, format);
    forward(m, 0, "logCalls", format, args);
    va_end(args);
}

void model_init(Model *m, const char *instance_name, ModelLogHook hook) {
    memset(m, 0, sizeof *m);
    snprintf(m->instance_name, sizeof m->instance_name, "%s",
             instance_name != NULL ? instance_name : MODEL_IDENTIFIER);
    m->log_hook = hook;
    m->log_calls = 1;
    model_reset(m);
}

void model_reset(Model *m) {
    int i;
    for (i = 0; i < VR_COUNT; i++) m->values[i] = model_variables[i].start;
    m->terminate_requested = 0;
    m->next_event_time = -1.0;
    model_apply_start(m);
    m->phase = PHASE_INSTANTIATED;
}

static const char *phase_name(Phase p) {
    switch (p) {
    case PHASE_INSTANTIATED: return "instantiated";
    case PHASE_INITIALIZATION: return "initialization mode";
    case PHASE_STEP: return "step mode";
    case PHASE_TERMINATED: return "terminated";
    case PHASE_EVENT: return "event mode";
    case PHASE_CONTINUOUS: return "continuous-time mode";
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
        values[i] = model_value(m, vr[i]);
    }
    return MODEL_OK;
}

/* Whether variable vr may be set in the current phase (see VariableKind). */
static int settable(const Model *m, unsigned int vr) {
    const Phase p = m->phase;
    const int initializing = p == PHASE_INSTANTIATED || p == PHASE_INITIALIZATION;
    switch (model_variables[vr].kind) {
    case VAR_INPUT: return initializing || p == PHASE_STEP || p == PHASE_EVENT ||
                           p == PHASE_CONTINUOUS;
    case VAR_TUNABLE: return initializing || p == PHASE_STEP || p == PHASE_EVENT;
    case VAR_FIXED: return initializing;
    default: return 0;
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
            model_log_error(m, "set: variable %s cannot be set in state %s",
                            model_variables[vr[i]].name, phase_name(m->phase));
            return MODEL_ERROR;
        }
        m->values[vr[i]] = values[i];
    }
    if (m->phase == PHASE_INSTANTIATED || m->phase == PHASE_INITIALIZATION) {
        model_apply_start(m);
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
    if (model_check_parameters(m) != MODEL_OK) {
        m->phase = PHASE_FAILED;
        return MODEL_ERROR;
    }
    model_apply_start(m);
    /* Co-Simulation without event mode steps at once; Model Exchange starts in event mode. */
    m->phase = m->model_exchange ? PHASE_EVENT : PHASE_STEP;
    return MODEL_OK;
}

ModelStatus model_step(Model *m, double t, double dt) {
    if (!(dt > 0.0) || !isfinite(dt) || !isfinite(t)) {
        model_log_error(m, "doStep at t=%.17g: communication step %g must be finite and > 0",
                        t, dt);
        return MODEL_ERROR;
    }
    return model_do_step(m, t, dt);
}

ModelStatus model_terminate(Model *m) {
    m->phase = PHASE_TERMINATED;
    return MODEL_OK;
}

#ifdef MODEL_HAS_ME
ModelStatus model_set_time(Model *m, double time) {
    if (!isfinite(time)) {
        model_log_error(m, "setTime: time must be finite, got %g", time);
        return MODEL_ERROR;
    }
    m->values[VR_TIME] = time;
    return MODEL_OK;
}
#endif
