/* Van der Pol oscillator, RK4 inside doStep (see model.h). */
#include "model.h"

#include <math.h>

const ModelVariable model_variables[VR_COUNT] = {
    {"time", 0.0, VAR_CALCULATED}, {"x0", 2.0, VAR_CALCULATED}, {"x1", 0.0, VAR_CALCULATED},
    {"mu", 1.0, VAR_FIXED}, {"integration_step", 1e-3, VAR_FIXED},
};

void model_apply_start(Model *m) { (void)m; }

double model_value(const Model *m, unsigned int vr) { return m->values[vr]; }

ModelStatus model_check_parameters(Model *m) {
    if (!(m->values[VR_STEP] > 0.0)) {
        model_log_error(m, "integration_step must be > 0");
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

static void rhs(double mu, const double x[2], double dx[2]) {
    dx[0] = x[1];
    dx[1] = mu * (1.0 - x[0] * x[0]) * x[1] - x[0];
}

ModelStatus model_do_step(Model *m, double t, double dt) {
    const long n = model_rk4_substeps(m, t, dt, m->values[VR_STEP], -1.0);
    const double h = dt / (double)n, mu = m->values[VR_MU];
    double x[2] = {m->values[VR_X0], m->values[VR_X1]}, k1[2], k2[2], k3[2], k4[2], s[2];
    long i;
    int j;
    if (n == 0) return MODEL_ERROR;
    for (i = 0; i < n; i++) {
        rhs(mu, x, k1);
        for (j = 0; j < 2; j++) s[j] = x[j] + 0.5 * h * k1[j];
        rhs(mu, s, k2);
        for (j = 0; j < 2; j++) s[j] = x[j] + 0.5 * h * k2[j];
        rhs(mu, s, k3);
        for (j = 0; j < 2; j++) s[j] = x[j] + h * k3[j];
        rhs(mu, s, k4);
        for (j = 0; j < 2; j++) x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    }
    m->values[VR_X0] = x[0];
    m->values[VR_X1] = x[1];
    m->values[VR_TIME] = t + dt;
    return MODEL_OK;
}
