/*
 * Van der Pol oscillator (after the Modelica Reference FMU VanDerPol): no inputs, outputs
 * x0, x1 with der(x0) = x1, der(x1) = mu (1 - x0^2) x1 - x0, x0(0) = 2, x1(0) = 0, mu = 1.
 * Co-Simulation, classic RK4 with substeps of integration_step inside each doStep. Built by
 * tests/reference_fmus.py.
 */
#ifndef REFERENCE_VANDERPOL_MODEL_H
#define REFERENCE_VANDERPOL_MODEL_H

#define MODEL_IDENTIFIER "vanderpol"
#define MODEL_TOKEN "{2e9d7c5b-3a1f-4b6e-8d0c-vanderpol0001}"

typedef enum { VR_TIME, VR_X0, VR_X1, VR_MU, VR_STEP, VR_COUNT } ValueReference;

#include "model_api.h"

#endif
