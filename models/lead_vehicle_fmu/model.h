/*
 * Lead vehicle: the leading car of the reference study, constant speed in a constant lane.
 *
 *     lead_x(t) = x0 + v t      lead_y(t) = y0      lead_v(t) = v
 *
 * No inputs. The outputs are computed in closed form from the time reached by the last
 * doStep (t + dt), never accumulated, exactly as models/lead_vehicle.py (LeadVehicle._at
 * without manoeuvres) computes them: the FMU and the Python lead agree bit for bit.
 * This core knows nothing about FMI: fmi2_api.c and fmi3_api.c wrap it. All variables live
 * in one array indexed by value reference.
 */
#ifndef TESTBENCH_LEAD_VEHICLE_MODEL_H
#define TESTBENCH_LEAD_VEHICLE_MODEL_H

#include <stddef.h>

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

typedef enum {
    PHASE_INSTANTIATED = 0,
    PHASE_INITIALIZATION,
    PHASE_STEP,
    PHASE_TERMINATED,
    PHASE_FAILED
} Phase;

typedef enum { MODEL_OK = 0, MODEL_ERROR = 1 } ModelStatus;

struct Model;

/* Hook of the API layer that forwards one finished message to the importer's logger. */
typedef void (*ModelLogHook)(const struct Model *model, int is_error, const char *category,
                             const char *message);

typedef struct Model {
    double values[VR_COUNT];
    Phase phase;
    int logging_on;       /* debug logging switched on by the importer */
    int log_calls;        /* category "logCalls" enabled */
    ModelLogHook log_hook;
    void *api;            /* owned by the API layer (callbacks, environment) */
    char instance_name[128];
} Model;

void model_init(Model *model, const char *instance_name, ModelLogHook hook, void *api);
void model_reset(Model *model);

/* printf-style logging; errors are always forwarded, "logCalls" only when enabled. */
void model_log_error(const Model *model, const char *format, ...);
void model_log_call(const Model *model, const char *format, ...);

/* Fails (and logs) unless the model is in one of the phases of the bit mask (1 << phase). */
ModelStatus model_require_phase(Model *model, const char *function, unsigned phase_mask);

ModelStatus model_get(Model *model, const unsigned int vr[], size_t n, double values[]);
ModelStatus model_set(Model *model, const unsigned int vr[], size_t n, const double values[]);

ModelStatus model_enter_initialization(Model *model, double start_time);
ModelStatus model_exit_initialization(Model *model);
ModelStatus model_do_step(Model *model, double t, double dt);
ModelStatus model_terminate(Model *model);

#define PHASE_BIT(p) (1u << (p))
#define ANY_PHASE 0xffffu

#endif
