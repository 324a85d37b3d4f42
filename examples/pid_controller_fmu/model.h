/*
 * A discrete PID controller as a Co-Simulation FMU (FMI 2.0 and 3.0): the PID of
 * controllers/pid.py, written as another tool would export it, for `testbench run --ctrl`.
 *
 * Each doStep(t, dt) is one sample of period dt, with the inputs y and y_ref set at t:
 *
 *   e     = y_ref - y
 *   rate  = (y - y_prev) / dt              (0 at the first sample: derivative on y)
 *   u     = kc e + ki (I + e dt) - kd rate
 *   delta = min(max(u, -delta_max), delta_max)
 *   I    += e dt  unless delta is saturated and e drives it further (conditional integration)
 *
 * and the output delta (the value to hold over [t, t + dt)) is available after the step.
 * delta does not depend on the inputs between steps (ModelStructure: no dependencies).
 * Compiled with -ffp-contract=off it rounds operation by operation as the Python PID does.
 */
#ifndef TESTBENCH_PID_CONTROLLER_MODEL_H
#define TESTBENCH_PID_CONTROLLER_MODEL_H

#define MODEL_IDENTIFIER "pid_controller"
/* Must equal the guid / instantiationToken of both modelDescription files. */
#define MODEL_TOKEN "{4f1c2b7e-8a35-4d6c-9e02-6b7d1a3c5e90}"

typedef enum {
    VR_TIME = 0,
    VR_DELTA = 1,       /* output */
    VR_Y = 2,           /* input: measured lateral position */
    VR_Y_REF = 3,       /* input: reference */
    VR_KC = 4,
    VR_KI = 5,
    VR_KD = 6,
    VR_DELTA_MAX = 7,
    VR_ERROR = 8,       /* local: e of the last sample */
    VR_INTEGRAL = 9,    /* local: I after the last sample */
    VR_UNSATURATED = 10, /* local: u of the last sample */
    VR_Y_PREV = 11,     /* internal (not in the model description): y of the last sample */
    VR_SAMPLES = 12,    /* internal: samples taken since initialization */
    VR_COUNT = 13
} ValueReference;

#include "model_api.h"

#endif
