/*
 * Feedthrough-like test vehicle (after the Modelica Reference FMU Feedthrough): input delta,
 * outputs x (= v t, a state), y (constant 2.5) and theta = delta at the same instant (direct
 * feedthrough, declared in ModelStructure). Built by tests/reference_fmus.py.
 */
#ifndef REFERENCE_FEEDTHROUGH_MODEL_H
#define REFERENCE_FEEDTHROUGH_MODEL_H

#define MODEL_IDENTIFIER "feedthrough"
#define MODEL_TOKEN "{5d0b8a4e-1c3f-4e2a-9b7d-feedthrough01}"

typedef enum { VR_TIME, VR_X, VR_Y, VR_THETA, VR_DELTA, VR_V, VR_COUNT } ValueReference;

#include "model_api.h"

#endif
