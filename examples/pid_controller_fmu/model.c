/* The PID controller core: variable table, parameter checks and one sample per doStep
 * (see model.h). */
#include "model.h"

#include <math.h>

const ModelVariable model_variables[VR_COUNT] = {
    {"time", 0.0, VAR_CALCULATED},
    {"delta", 0.0, VAR_CALCULATED},
    {"y", 0.0, VAR_INPUT},
    {"y_ref", 0.0, VAR_INPUT},
    {"kc", 0.13, VAR_FIXED},          /* the paper's Table I */
    {"ki", 0.001, VAR_FIXED},
    {"kd", 0.035, VAR_FIXED},
    {"delta_max", 0.39269908169872414, VAR_FIXED},   /* pi / 8 */
    {"error", 0.0, VAR_CALCULATED},
    {"integral", 0.0, VAR_CALCULATED},
    {"unsaturated", 0.0, VAR_CALCULATED},
    {"y_prev", 0.0, VAR_CALCULATED},
    {"samples", 0.0, VAR_CALCULATED},
};

void model_apply_start(Model *m) {
    m->values[VR_DELTA] = 0.0;
    m->values[VR_ERROR] = 0.0;
    m->values[VR_INTEGRAL] = 0.0;
    m->values[VR_UNSATURATED] = 0.0;
    m->values[VR_Y_PREV] = 0.0;
    m->values[VR_SAMPLES] = 0.0;
}

double model_value(const Model *m, unsigned int vr) { return m->values[vr]; }

ModelStatus model_check_parameters(Model *m) {
    const double *p = m->values;
    if (!isfinite(p[VR_KC]) || !isfinite(p[VR_KI]) || !isfinite(p[VR_KD])) {
        model_log_error(m, "parameters kc, ki, kd must be finite, got %g, %g, %g", p[VR_KC],
                        p[VR_KI], p[VR_KD]);
        return MODEL_ERROR;
    }
    if (!(p[VR_DELTA_MAX] > 0.0)) {
        model_log_error(m, "parameter delta_max must be > 0 rad, got %g", p[VR_DELTA_MAX]);
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

/* Keep this function and Pid.step in controllers/pid.py the same, operation by operation. */
ModelStatus model_do_step(Model *m, double t, double dt) {
    double *s = m->values;
    const double y = s[VR_Y], y_ref = s[VR_Y_REF];
    double error, rate, unsat, delta;
    if (!isfinite(y) || !isfinite(y_ref)) {
        model_log_error(m, "doStep at t=%.17g: inputs y = %g, y_ref = %g must be finite", t,
                        y, y_ref);
        return MODEL_ERROR;
    }
    error = y_ref - y;
    rate = s[VR_SAMPLES] == 0.0 ? 0.0 : (y - s[VR_Y_PREV]) / dt;
    s[VR_Y_PREV] = y;
    unsat = s[VR_KC] * error + s[VR_KI] * (s[VR_INTEGRAL] + error * dt) - s[VR_KD] * rate;
    delta = fmin(fmax(unsat, -s[VR_DELTA_MAX]), s[VR_DELTA_MAX]);
    if (delta == unsat || (unsat > 0.0) != (error > 0.0)) {
        s[VR_INTEGRAL] += error * dt;
    }
    s[VR_ERROR] = error;
    s[VR_UNSATURATED] = unsat;
    s[VR_DELTA] = delta;
    s[VR_SAMPLES] += 1.0;
    s[VR_TIME] = t + dt;
    return MODEL_OK;
}
