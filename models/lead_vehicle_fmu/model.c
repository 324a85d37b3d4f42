/* Lead vehicle core: the variable table, parameter checks, the closed-form motion (see
 * model.h). */
#include "model.h"

#include <math.h>

const ModelVariable model_variables[VR_COUNT] = {
    {"time", 0.0, VAR_CALCULATED},
    {"lead_x", 50.0, VAR_CALCULATED},   /* lead_x, lead_y, lead_v: from time, x0, y0, v */
    {"lead_y", 2.5, VAR_CALCULATED},
    {"lead_v", 20.0, VAR_CALCULATED},
    {"x0", 50.0, VAR_FIXED},
    {"y0", 2.5, VAR_FIXED},
    {"v", 20.0, VAR_FIXED},
};

/* The outputs at the current time; the same expression as LeadVehicle._at in Python. */
static void update_outputs(Model *m) {
    double *s = m->values;
    s[VR_LEAD_X] = s[VR_X0] + s[VR_V] * s[VR_TIME];
    s[VR_LEAD_Y] = s[VR_Y0];
    s[VR_LEAD_V] = s[VR_V];
}

void model_apply_start(Model *m) { update_outputs(m); }

double model_value(const Model *m, unsigned int vr) { return m->values[vr]; }

/* Keep these checks and LeadVehicle.__init__ in models/lead_vehicle.py the same. */
ModelStatus model_check_parameters(Model *m) {
    int i;
    static const int finite_vrs[] = {VR_X0, VR_Y0, VR_V};
    for (i = 0; i < (int)(sizeof finite_vrs / sizeof finite_vrs[0]); i++) {
        if (!isfinite(m->values[finite_vrs[i]])) {
            model_log_error(m, "parameter %s must be finite, got %g",
                            model_variables[finite_vrs[i]].name, m->values[finite_vrs[i]]);
            return MODEL_ERROR;
        }
    }
    return MODEL_OK;
}

ModelStatus model_do_step(Model *m, double t, double dt) {
    m->values[VR_TIME] = t + dt;
    update_outputs(m);
    return MODEL_OK;
}
