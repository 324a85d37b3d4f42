/* Kinematic bicycle core: the variable table, parameter checks, the right-hand side shared by
 * Co-Simulation (the fixed-step RK4 of doStep) and Model Exchange (see model.h). */
#include "model.h"

#include <math.h>

const ModelVariable model_variables[VR_COUNT] = {
    {"time", 0.0, VAR_CALCULATED},
    {"x", 0.0, VAR_CALCULATED},                 /* x, y, theta: set from x0, y0, theta0 */
    {"y", 2.5, VAR_CALCULATED},
    {"theta", 0.0, VAR_CALCULATED},
    {"delta", 0.0, VAR_INPUT},
    {"v", 30.0, VAR_FIXED},
    {"l", 4.7, VAR_FIXED},
    {"x0", 0.0, VAR_FIXED},
    {"y0", 2.5, VAR_FIXED},
    {"theta0", 0.0, VAR_FIXED},
    {"integration_step", 0.001, VAR_FIXED},
    {"fail_at_time", -1.0, VAR_TUNABLE},        /* negative: never */
    {"der(x)", 0.0, VAR_CALCULATED},            /* der(...): computed when read */
    {"der(y)", 0.0, VAR_CALCULATED},
    {"der(theta)", 0.0, VAR_CALCULATED},
};

/* The right-hand side of eq. (2a-c) at heading theta; omega = v / l * tan(delta) is the yaw
 * rate, computed once per evaluation point (delta is held). doStep's RK4 and the Model
 * Exchange derivatives both call this, so the two interfaces integrate the same equations
 * (and an importer's RK4 with the same steps reproduces doStep to rounding). */
static void rhs(double v, double omega, double theta, double d[MODEL_N_STATES]) {
    d[0] = v * cos(theta);
    d[1] = v * sin(theta);
    d[2] = omega;
}

static double yaw_rate(const double *s) { return s[VR_V] / s[VR_L] * tan(s[VR_DELTA]); }

/* Derivatives at the current time, states and input, into d (x, y, theta order). */
static void current_derivatives(const Model *m, double d[MODEL_N_STATES]) {
    rhs(m->values[VR_V], yaw_rate(m->values), m->values[VR_THETA], d);
}

void model_apply_start(Model *m) {
    m->values[VR_X] = m->values[VR_X0];
    m->values[VR_Y] = m->values[VR_Y0];
    m->values[VR_THETA] = m->values[VR_THETA0];
}

double model_value(const Model *m, unsigned int vr) {
    if (vr >= VR_DER_X && vr <= VR_DER_THETA) {
        double d[MODEL_N_STATES];
        current_derivatives(m, d);
        return d[vr - VR_DER_X];
    }
    return m->values[vr];
}

ModelStatus model_check_parameters(Model *m) {
    const double *p = m->values;
    int i;
    static const int finite_vrs[] = {VR_DELTA, VR_V, VR_X0, VR_Y0, VR_THETA0};
    for (i = 0; i < (int)(sizeof finite_vrs / sizeof finite_vrs[0]); i++) {
        if (!isfinite(p[finite_vrs[i]])) {
            model_log_error(m, "parameter %s must be finite, got %g",
                            model_variables[finite_vrs[i]].name, p[finite_vrs[i]]);
            return MODEL_ERROR;
        }
    }
    if (!isfinite(p[VR_L]) || p[VR_L] <= 0.0) {
        model_log_error(m, "parameter l must be a finite length > 0, got %g", p[VR_L]);
        return MODEL_ERROR;
    }
    if (!isfinite(p[VR_INTEGRATION_STEP]) || p[VR_INTEGRATION_STEP] <= 0.0) {
        model_log_error(m, "parameter integration_step must be finite and > 0, got %g",
                        p[VR_INTEGRATION_STEP]);
        return MODEL_ERROR;
    }
    if (isnan(p[VR_FAIL_AT_TIME])) {
        model_log_error(m, "parameter fail_at_time must not be NaN");
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

/* Keep this function and KinematicBicycle._advance in twin.py identical, operation by
 * operation, so the FMU and the twin agree to rounding. */
ModelStatus model_do_step(Model *m, double t, double dt) {
    double *s = m->values;
    const double v = s[VR_V];
    const double h = s[VR_INTEGRATION_STEP];
    double x = s[VR_X], y = s[VR_Y], theta = s[VR_THETA];
    double omega, hs, half, sixth;
    double k1[MODEL_N_STATES], k2[MODEL_N_STATES], k3[MODEL_N_STATES], k4[MODEL_N_STATES];
    long n, i;

    n = model_rk4_substeps(m, t, dt, h, s[VR_FAIL_AT_TIME]);
    if (n == 0) return MODEL_ERROR;
    hs = dt / (double)n;
    half = 0.5 * hs;
    sixth = hs / 6.0;
    omega = yaw_rate(s);

    /* Classic RK4; the stage states of x and y are not formed because the right-hand side
     * depends on theta only. */
    for (i = 0; i < n; i++) {
        rhs(v, omega, theta, k1);
        rhs(v, omega, theta + half * k1[2], k2);
        rhs(v, omega, theta + half * k2[2], k3);
        rhs(v, omega, theta + hs * k3[2], k4);
        x = x + sixth * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]);
        y = y + sixth * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]);
        theta = theta + sixth * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]);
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

/* --- Model Exchange ------------------------------------------------------------------- */

static ModelStatus check_n_states(Model *m, const char *what, size_t n) {
    if (n != MODEL_N_STATES) {
        model_log_error(m, "%s: this model has %d continuous states (x, y, theta), not %lu",
                        what, MODEL_N_STATES, (unsigned long)n);
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

ModelStatus model_set_states(Model *m, const double x[], size_t n) {
    size_t i;
    if (check_n_states(m, "setContinuousStates", n) != MODEL_OK) return MODEL_ERROR;
    for (i = 0; i < n; i++) {
        if (!isfinite(x[i])) {
            model_log_error(m, "setContinuousStates at t=%.17g: state %s must be finite, got %g",
                            m->values[VR_TIME], model_variables[VR_X + i].name, x[i]);
            return MODEL_ERROR;
        }
    }
    m->values[VR_X] = x[0];
    m->values[VR_Y] = x[1];
    m->values[VR_THETA] = x[2];
    return MODEL_OK;
}

ModelStatus model_get_states(Model *m, double x[], size_t n) {
    if (check_n_states(m, "getContinuousStates", n) != MODEL_OK) return MODEL_ERROR;
    x[0] = m->values[VR_X];
    x[1] = m->values[VR_Y];
    x[2] = m->values[VR_THETA];
    return MODEL_OK;
}

ModelStatus model_get_nominals(Model *m, double nominals[], size_t n) {
    size_t i;
    if (check_n_states(m, "getNominalsOfContinuousStates", n) != MODEL_OK) return MODEL_ERROR;
    for (i = 0; i < n; i++) nominals[i] = 1.0;
    return MODEL_OK;
}

/* The ME counterpart of doStep's fault injection: derivatives are refused once time has
 * passed fail_at_time, so an importer's integration over [t, t + dt] fails for every
 * t >= fail_at_time, as doStep does. */
ModelStatus model_get_derivatives(Model *m, double dx[], size_t n) {
    const double fail_at = m->values[VR_FAIL_AT_TIME];
    if (check_n_states(m, "getDerivatives", n) != MODEL_OK) return MODEL_ERROR;
    if (fail_at >= 0.0 && m->values[VR_TIME] > fail_at) {
        model_log_error(m, "getDerivatives at t=%.17g: injected failure (fail_at_time=%g)",
                        m->values[VR_TIME], fail_at);
        m->phase = PHASE_FAILED;
        return MODEL_ERROR;
    }
    current_derivatives(m, dx);
    return MODEL_OK;
}

ModelStatus model_get_event_indicators(Model *m, double z[], size_t n) {
    (void)z;
    if (n != MODEL_N_EVENT_INDICATORS) {
        model_log_error(m, "getEventIndicators: this model has no event indicators, not %lu",
                        (unsigned long)n);
        return MODEL_ERROR;
    }
    return MODEL_OK;
}
