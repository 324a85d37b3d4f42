/* Kinematic bicycle core: parameters, state machine, the right-hand side shared by
 * Co-Simulation (the fixed-step RK4 of doStep) and Model Exchange (see model.h). */
#include "model.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

static const char *const NAMES[VR_COUNT] = {
    "time", "x", "y", "theta", "delta", "v", "l", "x0", "y0", "theta0",
    "integration_step", "fail_at_time", "der(x)", "der(y)", "der(theta)",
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
    0.0, 0.0, 0.0,       /* der(x), der(y), der(theta) (computed when read) */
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
        if (vr[i] >= VR_DER_X && vr[i] <= VR_DER_THETA) {
            double d[MODEL_N_STATES];
            current_derivatives(m, d);
            values[i] = d[vr[i] - VR_DER_X];
        } else {
            values[i] = m->values[vr[i]];
        }
    }
    return MODEL_OK;
}

/* Whether variable vr may be set in the current phase (FMI causality/variability rules:
 * a continuous input in every mode after instantiation, a tunable parameter also between
 * steps (CS) or in event mode (ME), fixed parameters only before initialization ends). */
static int settable(const Model *m, unsigned int vr) {
    switch (vr) {
    case VR_DELTA: /* continuous input */
        return m->phase == PHASE_INSTANTIATED || m->phase == PHASE_INITIALIZATION ||
               m->phase == PHASE_STEP || m->phase == PHASE_EVENT ||
               m->phase == PHASE_CONTINUOUS;
    case VR_FAIL_AT_TIME: /* tunable parameter */
        return m->phase == PHASE_INSTANTIATED || m->phase == PHASE_INITIALIZATION ||
               m->phase == PHASE_STEP || m->phase == PHASE_EVENT;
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
    /* Co-Simulation without event mode steps at once; Model Exchange starts in event mode. */
    m->phase = m->model_exchange ? PHASE_EVENT : PHASE_STEP;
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
    double k1[MODEL_N_STATES], k2[MODEL_N_STATES], k3[MODEL_N_STATES], k4[MODEL_N_STATES];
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

ModelStatus model_terminate(Model *m) {
    m->phase = PHASE_TERMINATED;
    return MODEL_OK;
}

/* --- Model Exchange ------------------------------------------------------------------- */

ModelStatus model_set_time(Model *m, double time) {
    if (!isfinite(time)) {
        model_log_error(m, "setTime: time must be finite, got %g", time);
        return MODEL_ERROR;
    }
    m->values[VR_TIME] = time;
    return MODEL_OK;
}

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
                            m->values[VR_TIME], NAMES[VR_X + i], x[i]);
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

ModelStatus model_check_event_indicators(Model *m, size_t n) {
    if (n != 0) {
        model_log_error(m, "getEventIndicators: this model has no event indicators, not %lu",
                        (unsigned long)n);
        return MODEL_ERROR;
    }
    return MODEL_OK;
}
