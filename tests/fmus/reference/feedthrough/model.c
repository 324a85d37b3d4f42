/* Feedthrough-like vehicle: theta follows delta at once (see model.h). */
#include "model.h"

const ModelVariable model_variables[VR_COUNT] = {
    {"time", 0.0, VAR_CALCULATED}, {"x", 0.0, VAR_CALCULATED}, {"y", 2.5, VAR_CALCULATED},
    {"theta", 0.0, VAR_CALCULATED}, {"delta", 0.0, VAR_INPUT}, {"v", 30.0, VAR_FIXED},
};

void model_apply_start(Model *m) { m->values[VR_THETA] = m->values[VR_DELTA]; }

double model_value(const Model *m, unsigned int vr) {
    return vr == VR_THETA ? m->values[VR_DELTA] : m->values[vr];
}

ModelStatus model_check_parameters(Model *m) {
    (void)m;
    return MODEL_OK;
}

ModelStatus model_do_step(Model *m, double t, double dt) {
    m->values[VR_X] += m->values[VR_V] * dt;
    m->values[VR_TIME] = t + dt;
    return MODEL_OK;
}
