/*
 * Lead vehicle: the leading car of the reference study, constant speed in a constant lane.
 *
 *     lead_x(t) = x0 + v t      lead_y(t) = y0      lead_v(t) = v
 *
 * No inputs. The outputs are computed in closed form from the time reached by the last
 * doStep (t + dt), never accumulated, exactly as models/lead_vehicle.py (LeadVehicle._at
 * without manoeuvres) computes them: the FMU and the Python lead agree bit for bit.
 * This core knows nothing about FMI: the shared layer of models/fmi_common wraps it (see
 * model_api.h). All variables live in one array indexed by value reference.
 */
#ifndef TESTBENCH_LEAD_VEHICLE_MODEL_H
#define TESTBENCH_LEAD_VEHICLE_MODEL_H

#define MODEL_IDENTIFIER "lead_vehicle"
/* Must equal the guid / instantiationToken of both modelDescription files. */
#define MODEL_TOKEN "{3c9b1e64-52d7-4f0a-a8e2-7d41c6b90f35}"

typedef enum {
    VR_TIME = 0,
    VR_LEAD_X = 1,
    VR_LEAD_Y = 2,
    VR_LEAD_V = 3,
    VR_X0 = 4,
    VR_Y0 = 5,
    VR_V = 6,
    VR_COUNT = 7
} ValueReference;

#include "model_api.h"

#endif
