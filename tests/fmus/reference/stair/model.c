/* Stair-like FMU: a counter of time events that ends the simulation (see model.h). */
#include "model.h"

#include <math.h>

const ModelVariable model_variables[VR_COUNT] = {
    {"time", 0.0, VAR_CALCULATED}, {"counter", 1.0, VAR_CALCULATED},
    {"interval", 1.0, VAR_FIXED}, {"counter_max", 10.0, VAR_FIXED},
};

void model_apply_start(Model *m) {
    m->values[VR_COUNTER] = 1.0;
    m->next_event_time = m->values[VR_TIME] + m->values[VR_INTERVAL];
}

double model_value(const Model *m, unsigned int vr) { return m->values[vr]; }

ModelStatus model_check_parameters(Model *m) {
    if (!(m->values[VR_INTERVAL] > 0.0)) {
        model_log_error(m, "interval must be > 0");
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

static double eps(double t) { return 1e-9 * (1.0 + fabs(t)); }

void model_event_update(Model *m) {
    if (m->values[VR_TIME] + eps(m->values[VR_TIME]) >= m->next_event_time) {
        m->values[VR_COUNTER] += 1.0;
        m->next_event_time += m->values[VR_INTERVAL];
    }
    m->terminate_requested = m->values[VR_COUNTER] >= m->values[VR_COUNTER_MAX];
}

/* Co-Simulation: every time event within the step, stopping at the one that ends it. */
ModelStatus model_do_step(Model *m, double t, double dt) {
    const double end = t + dt;
    while (m->next_event_time <= end + eps(end)) {
        m->values[VR_TIME] = m->next_event_time;
        model_event_update(m);
        if (m->terminate_requested) return MODEL_OK;
    }
    m->values[VR_TIME] = end;
    return MODEL_OK;
}

ModelStatus model_set_states(Model *m, const double x[], size_t n) {
    (void)m, (void)x, (void)n;
    return MODEL_OK;
}
ModelStatus model_get_states(Model *m, double x[], size_t n) {
    (void)m, (void)x, (void)n;
    return MODEL_OK;
}
ModelStatus model_get_nominals(Model *m, double nominals[], size_t n) {
    (void)m, (void)nominals, (void)n;
    return MODEL_OK;
}
ModelStatus model_get_derivatives(Model *m, double dx[], size_t n) {
    (void)m, (void)dx, (void)n;
    return MODEL_OK;
}
ModelStatus model_get_event_indicators(Model *m, double z[], size_t n) {
    (void)m, (void)z, (void)n;
    return MODEL_OK;
}
