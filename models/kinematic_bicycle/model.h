/*
 * Kinematic bicycle (single-track) model, eq. (2a-c) of the reference study:
 *
 *     dx/dt     = v cos(theta)
 *     dy/dt     = v sin(theta)
 *     dtheta/dt = v / l tan(delta)
 *
 * This core knows nothing about FMI: the shared layer of models/fmi_common wraps it (see
 * model_api.h for what a model provides). All variables live in one array indexed by value
 * reference, so get/set is a bounds check and a copy.
 *
 * Integration (shared with the Python twin, models/kinematic_bicycle/twin.py, which must
 * stay identical operation by operation): a communication step dt is split into
 * n = ceil(dt / integration_step - 1e-9) equal substeps of dt / n, each one classic RK4
 * step with delta held constant (zero-order hold).
 *
 * Model Exchange: the importer integrates the states (x, y, theta) itself; the right-hand
 * side it gets from fmi2GetDerivatives / fmi3GetContinuousStateDerivatives is the same
 * function (model_rhs) that doStep's RK4 calls, so both interfaces share one set of
 * equations. The model has no event indicators and no time events.
 */
#ifndef TESTBENCH_KINEMATIC_BICYCLE_MODEL_H
#define TESTBENCH_KINEMATIC_BICYCLE_MODEL_H

#define MODEL_IDENTIFIER "kinematic_bicycle"
/* Must equal the guid / instantiationToken of both modelDescription files. */
#define MODEL_TOKEN "{6f1f3a52-8d0e-4b8a-9d1c-3b5a1c2e7f10}"


typedef enum {
    VR_TIME = 0,
    VR_X = 1,
    VR_Y = 2,
    VR_THETA = 3,
    VR_DELTA = 4,
    VR_V = 5,
    VR_L = 6,
    VR_X0 = 7,
    VR_Y0 = 8,
    VR_THETA0 = 9,
    VR_INTEGRATION_STEP = 10,
    VR_FAIL_AT_TIME = 11,
    VR_DER_X = 12,      /* Model Exchange: derivatives of the states x, y, theta */
    VR_DER_Y = 13,
    VR_DER_THETA = 14,
    VR_COUNT = 15
} ValueReference;

/* Model Exchange: continuous states, in the order of <ModelStructure> Derivatives: x, y,
 * theta; no event indicators. */
#define MODEL_HAS_ME
#define MODEL_N_STATES 3
#define MODEL_N_EVENT_INDICATORS 0

#include "model_api.h"

#endif
