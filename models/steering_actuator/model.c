/* Steering actuator core: the variable table, parameter checks, saturation, rate limit and
 * exact lag (see model.h). */
#include "model.h"

#include <math.h>

const ModelVariable model_variables[VR_COUNT] = {
    {"time", 0.0, VAR_CALCULATED},
    {"y", 0.0, VAR_CALCULATED},           /* starts at y0 */
    {"u", 0.0, VAR_INPUT},
    {"tau", 0.0, VAR_FIXED},              /* no lag */
    {"rate_max", INFINITY, VAR_FIXED},    /* no rate limit */
    {"y_max", INFINITY, VAR_FIXED},       /* no saturation */
    {"y0", 0.0, VAR_FIXED},
    {"limited", 0.0, VAR_CALCULATED},     /* local, starts at y0 */
};

static double clamp(double v, double lo, double hi) { return fmin(fmax(v, lo), hi); }

/* A pure saturation: y follows u at the same instant. */
static int feedthrough(const double *s) { return s[VR_TAU] == 0.0 && isinf(s[VR_RATE_MAX]); }

void model_apply_start(Model *m) {
    m->values[VR_Y] = m->values[VR_Y0];
    m->values[VR_LIMITED] = m->values[VR_Y0];
}

/* With pure saturation y follows u between steps (direct feedthrough, see model.h). */
double model_value(const Model *m, unsigned int vr) {
    const double *s = m->values;
    if (vr == VR_Y && feedthrough(s) && m->phase == PHASE_STEP) {
        return clamp(s[VR_U], -s[VR_Y_MAX], s[VR_Y_MAX]);
    }
    return s[vr];
}

/* Keep these checks and SteeringActuatorParameters.check in twin.py the same. */
ModelStatus model_check_parameters(Model *m) {
    const double *p = m->values;
    if (!isfinite(p[VR_TAU]) || p[VR_TAU] < 0.0) {
        model_log_error(m, "parameter tau must be a finite time >= 0, got %g", p[VR_TAU]);
        return MODEL_ERROR;
    }
    if (isnan(p[VR_RATE_MAX]) || p[VR_RATE_MAX] <= 0.0) {
        model_log_error(m, "parameter rate_max must be > 0 (INF: no limit), got %g",
                        p[VR_RATE_MAX]);
        return MODEL_ERROR;
    }
    if (isnan(p[VR_Y_MAX]) || p[VR_Y_MAX] <= 0.0) {
        model_log_error(m, "parameter y_max must be > 0 (INF: no limit), got %g", p[VR_Y_MAX]);
        return MODEL_ERROR;
    }
    if (!isfinite(p[VR_Y0]) || fabs(p[VR_Y0]) > p[VR_Y_MAX]) {
        model_log_error(m, "parameter y0 must be finite and within +-y_max, got %g", p[VR_Y0]);
        return MODEL_ERROR;
    }
    if (isnan(p[VR_U])) {
        model_log_error(m, "input u must not be NaN");
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

/* Keep this function and SteeringActuatorTwin._advance in twin.py identical. */
ModelStatus model_do_step(Model *m, double t, double dt) {
    double *s = m->values;
    double c, r, w;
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
