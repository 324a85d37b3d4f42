/*
 * Stair-like test FMU (after the Modelica Reference FMU Stair): no inputs; the output counter
 * starts at 1 and steps up by one every `interval` seconds (time events); when it reaches
 * `counter_max` the FMU asks to end the simulation there. Co-Simulation (FMI 2: doStep returns
 * fmi2Discard, fmi2Terminated is true, fmi2LastSuccessfulTime the event time; FMI 3:
 * terminateSimulation and lastSuccessfulTime of fmi3DoStep) and Model Exchange (time events,
 * terminateSimulation of the event update). Built by tests/reference_fmus.py.
 */
#ifndef REFERENCE_STAIR_MODEL_H
#define REFERENCE_STAIR_MODEL_H

#define MODEL_IDENTIFIER "stair"
#define MODEL_TOKEN "{8c2f4e1a-7b3d-4a5e-9f6c-stair00000001}"
#define MODEL_HAS_ME
#define MODEL_HAS_EVENTS
#define MODEL_N_STATES 0
#define MODEL_N_EVENT_INDICATORS 0

typedef enum { VR_TIME, VR_COUNTER, VR_INTERVAL, VR_COUNTER_MAX, VR_COUNT } ValueReference;

#include "model_api.h"

#endif
