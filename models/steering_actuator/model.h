/*
 * Steering actuator between a controller and a vehicle: command u -> wheel angle y.
 *
 * Each doStep of dt, with u held over the step, in this order:
 *
 *   1. saturation:  c = min(max(u, -y_max), y_max)                    (the end stops);
 *   2. rate limit:  r = r + min(max(c - r, -rate_max dt), rate_max dt) (the motor's speed;
 *                   rate_max = INF: r = c);
 *   3. first-order lag, discretised exactly for an input held over the step:
 *                   w = r + (w - r) exp(-dt / tau)                     (tau = 0: w = r);
 *
 * and the output y = w, the wheel angle at the end of the step (starts at y0).
 *
 * Direct feedthrough: with tau = 0 and rate_max = INF the actuator is a pure saturation and
 * y = min(max(u, -y_max), y_max) at the same instant: a value of u set between steps is seen
 * in y at once (fmi2GetReal / fmi3GetFloat64 after the set). With a lag or a rate limit y
 * is a state (continuous in time) and does not depend on the current u. ModelStructure is
 * fixed while these are parameters, so it declares the dependency of y on u (a superset, as
 * the standard allows); an importer that knows the parameters may drop it.
 *
 * Shared with the Python twin (twin.py), which must stay identical operation by operation.
 * This core knows nothing about FMI: the shared layer of models/fmi_common wraps it (see
 * model_api.h).
 */
#ifndef TESTBENCH_STEERING_ACTUATOR_MODEL_H
#define TESTBENCH_STEERING_ACTUATOR_MODEL_H

#define MODEL_IDENTIFIER "steering_actuator"
/* Must equal the guid / instantiationToken of both modelDescription files. */
#define MODEL_TOKEN "{9e27c5d0-6b3f-4d18-b1a4-0c8f52e7a913}"

typedef enum {
    VR_TIME = 0,
    VR_Y = 1,
    VR_U = 2,
    VR_TAU = 3,
    VR_RATE_MAX = 4,
    VR_Y_MAX = 5,
    VR_Y0 = 6,
    VR_LIMITED = 7,    /* local: the rate-limited command r */
    VR_COUNT = 8
} ValueReference;

#include "model_api.h"

#endif
