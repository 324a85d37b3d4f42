/* Dynamic single-track core: the variable table, parameter checks and the fixed-step RK4
 * (see model.h). */
#include "model.h"

#include <math.h>

/* Vehicle: commonroad-vehicle-models parameter set 2 (BMW 320i): m, Iz, lf = a, lr = b, g.
 * Tyre: the lateral magic formula of the same package's tyre set with camber and shifts
 * dropped, C = p_cy1, E = p_ey1, B = -p_ky1 / (p_dy1 p_cy1), so B C = 20.898 /rad is the
 * normalised cornering stiffness C_S that its single-track model uses. */
const ModelVariable model_variables[VR_COUNT] = {
    {"time", 0.0, VAR_CALCULATED},
    {"x", 0.0, VAR_CALCULATED},                 /* x, y, theta: set from x0, y0, psi0 */
    {"y", 2.5, VAR_CALCULATED},
    {"theta", 0.0, VAR_CALCULATED},
    {"beta", 0.0, VAR_CALCULATED},
    {"r", 0.0, VAR_CALCULATED},
    {"ay", 0.0, VAR_CALCULATED},
    {"delta", 0.0, VAR_INPUT},
    {"v", 30.0, VAR_FIXED},
    {"m", 1093.2952334674046, VAR_FIXED},
    {"Iz", 1791.5995300122856, VAR_FIXED},
    {"lf", 1.1561957064, VAR_FIXED},
    {"lr", 1.4227170936, VAR_FIXED},
    {"B", 15.47203946601051, VAR_FIXED},
    {"C", 1.3507, VAR_FIXED},
    {"E", -0.0074722, VAR_FIXED},
    {"mu", 1.0, VAR_FIXED},
    {"g", 9.81, VAR_FIXED},
    {"x0", 0.0, VAR_FIXED},
    {"y0", 2.5, VAR_FIXED},
    {"psi0", 0.0, VAR_FIXED},
    {"v_kinematic", 1.0, VAR_FIXED},
    {"integration_step", 0.001, VAR_FIXED},
    {"fail_at_time", -1.0, VAR_TUNABLE},        /* negative: never */
};

void model_apply_start(Model *m) {
    m->values[VR_X] = m->values[VR_X0];
    m->values[VR_Y] = m->values[VR_Y0];
    m->values[VR_THETA] = m->values[VR_PSI0];
    m->values[VR_BETA] = 0.0;
    m->values[VR_R] = 0.0;
    m->values[VR_AY] = 0.0;
}

double model_value(const Model *m, unsigned int vr) { return m->values[vr]; }

/* Keep these checks and DynamicSingleTrackParameters.check in twin.py the same. */
ModelStatus model_check_parameters(Model *m) {
    const double *p = m->values;
    int i;
    static const int finite_vrs[] = {VR_DELTA, VR_V, VR_E, VR_X0, VR_Y0, VR_PSI0};
    static const int positive_vrs[] = {VR_M, VR_IZ, VR_LF, VR_LR, VR_B, VR_C, VR_G,
                                       VR_INTEGRATION_STEP};
    for (i = 0; i < (int)(sizeof finite_vrs / sizeof finite_vrs[0]); i++) {
        if (!isfinite(p[finite_vrs[i]])) {
            model_log_error(m, "parameter %s must be finite, got %g",
                            model_variables[finite_vrs[i]].name, p[finite_vrs[i]]);
            return MODEL_ERROR;
        }
    }
    for (i = 0; i < (int)(sizeof positive_vrs / sizeof positive_vrs[0]); i++) {
        if (!isfinite(p[positive_vrs[i]]) || p[positive_vrs[i]] <= 0.0) {
            model_log_error(m, "parameter %s must be finite and > 0, got %g",
                            model_variables[positive_vrs[i]].name, p[positive_vrs[i]]);
            return MODEL_ERROR;
        }
    }
    if (!isfinite(p[VR_MU]) || p[VR_MU] < 0.0) {
        model_log_error(m, "parameter mu must be finite and >= 0, got %g", p[VR_MU]);
        return MODEL_ERROR;
    }
    if (!isfinite(p[VR_V_KINEMATIC]) || p[VR_V_KINEMATIC] < 0.0) {
        model_log_error(m, "parameter v_kinematic must be finite and >= 0, got %g",
                        p[VR_V_KINEMATIC]);
        return MODEL_ERROR;
    }
    if (p[VR_V] == 0.0 && p[VR_V_KINEMATIC] == 0.0) {
        /* v >= v_kinematic selects the dynamic branch, which divides by v */
        model_log_error(m, "parameter v = 0 with v_kinematic = 0: the tyre equations divide "
                        "by v; use v_kinematic > 0 (the kinematic model below it)");
        return MODEL_ERROR;
    }
    if (isnan(p[VR_FAIL_AT_TIME])) {
        model_log_error(m, "parameter fail_at_time must not be NaN");
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

/* Constants of one step: parameters, axle peak forces and the held wheel angle. */
typedef struct {
    double v, m, iz, lf, lr, b, c, e, d_f, d_r, delta;
} Step;

/* Simplified Pacejka magic formula: lateral force for peak d and slip angle a. */
static double tyre(const Step *s, double d, double a) {
    double ba = s->b * a;
    return d * sin(s->c * atan(ba - s->e * (ba - atan(ba))));
}

/* Front and rear axle lateral forces at slip angle beta and yaw rate r. */
static void forces(const Step *s, double beta, double r, double *f_f, double *f_r) {
    double alpha_f = s->delta - beta - s->lf * r / s->v;
    double alpha_r = s->lr * r / s->v - beta;
    *f_f = tyre(s, s->d_f, alpha_f);
    *f_r = tyre(s, s->d_r, alpha_r);
}

/* Right-hand side of the dynamic branch: out = d(x, y, psi, beta, r)/dt. Mirrors _rhs in
 * twin.py operation by operation. */
static void rhs(const Step *s, double psi, double beta, double r, double out[5]) {
    double f_f, f_r;
    forces(s, beta, r, &f_f, &f_r);
    out[0] = s->v * cos(psi + beta);
    out[1] = s->v * sin(psi + beta);
    out[2] = r;
    out[3] = (f_f + f_r) / (s->m * s->v) - r;
    out[4] = (s->lf * f_f - s->lr * f_r) / s->iz;
}

/* Keep this function and DynamicSingleTrack._advance in twin.py identical, operation by
 * operation, so the FMU and the twin agree to rounding. */
ModelStatus model_do_step(Model *m, double t, double dt) {
    double *p = m->values;
    const double h = p[VR_INTEGRATION_STEP];
    const int kinematic = !(p[VR_V] >= p[VR_V_KINEMATIC]);
    double x = p[VR_X], y = p[VR_Y], psi = p[VR_THETA], beta = p[VR_BETA], r = p[VR_R];
    double hs, half, sixth, wheelbase, ay, f_f, f_r;
    double k1[5], k2[5], k3[5], k4[5];
    Step s;
    long n, i;

    n = model_rk4_substeps(m, t, dt, h, p[VR_FAIL_AT_TIME]);
    if (n == 0) return MODEL_ERROR;
    hs = dt / (double)n;
    half = 0.5 * hs;
    sixth = hs / 6.0;

    s.v = p[VR_V];
    s.m = p[VR_M];
    s.iz = p[VR_IZ];
    s.lf = p[VR_LF];
    s.lr = p[VR_LR];
    s.b = p[VR_B];
    s.c = p[VR_C];
    s.e = p[VR_E];
    s.delta = p[VR_DELTA];
    wheelbase = s.lf + s.lr;
    s.d_f = p[VR_MU] * (s.m * p[VR_G] * s.lr / wheelbase);
    s.d_r = p[VR_MU] * (s.m * p[VR_G] * s.lf / wheelbase);

    if (kinematic) {
        /* Kinematic single-track about the centre of gravity: beta and r follow delta. */
        double tan_delta = tan(s.delta);
        beta = atan(s.lr / wheelbase * tan_delta);
        r = s.v * cos(beta) * tan_delta / wheelbase;
        for (i = 0; i < n; i++) {
            double k1x, k1y, k2x, k2y, k3x, k3y, k4x, k4y, th;
            k1x = s.v * cos(psi + beta);
            k1y = s.v * sin(psi + beta);
            th = psi + half * r;
            k2x = s.v * cos(th + beta);
            k2y = s.v * sin(th + beta);
            k3x = k2x;
            k3y = k2y;
            th = psi + hs * r;
            k4x = s.v * cos(th + beta);
            k4y = s.v * sin(th + beta);
            x = x + sixth * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            y = y + sixth * (k1y + 2.0 * k2y + 2.0 * k3y + k4y);
            psi = psi + hs * r;
        }
        ay = s.v * r;
    } else {
        for (i = 0; i < n; i++) {
            rhs(&s, psi, beta, r, k1);
            rhs(&s, psi + half * k1[2], beta + half * k1[3], r + half * k1[4], k2);
            rhs(&s, psi + half * k2[2], beta + half * k2[3], r + half * k2[4], k3);
            rhs(&s, psi + hs * k3[2], beta + hs * k3[3], r + hs * k3[4], k4);
            x = x + sixth * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]);
            y = y + sixth * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]);
            psi = psi + sixth * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]);
            beta = beta + sixth * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]);
            r = r + sixth * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]);
        }
        forces(&s, beta, r, &f_f, &f_r);
        ay = (f_f + f_r) / s.m;
    }

    if (!isfinite(x) || !isfinite(y) || !isfinite(psi) || !isfinite(beta) || !isfinite(r) ||
        !isfinite(ay)) {
        model_log_error(m, "doStep at t=%.17g: state became non-finite (x=%g, y=%g, theta=%g, "
                        "beta=%g, r=%g, delta=%g)", t, x, y, psi, beta, r, s.delta);
        m->phase = PHASE_FAILED;
        return MODEL_ERROR;
    }
    p[VR_X] = x;
    p[VR_Y] = y;
    p[VR_THETA] = psi;
    p[VR_BETA] = beta;
    p[VR_R] = r;
    p[VR_AY] = ay;
    p[VR_TIME] = t + dt;
    return MODEL_OK;
}
