/*
 * Kinematic bicycle (single-track) model, eq. (2a-c) of the reference study:
 *
 *     dx/dt     = v cos(theta)
 *     dy/dt     = v sin(theta)
 *     dtheta/dt = v / l tan(delta)
 *
 * This core knows nothing about FMI: fmi2_api.c and fmi3_api.c wrap it. All variables live
 * in one array indexed by value reference, so get/set is a bounds check and a copy.
 *
 * Integration (shared with the Python twin, models/kinematic_bicycle/twin.py, which must
 * stay identical operation by operation): a communication step dt is split into
 * n = ceil(dt / integration_step - 1e-9) equal substeps of dt / n, each one classic RK4
 * step with delta held constant (zero-order hold).
 */
#ifndef TESTBENCH_KINEMATIC_BICYCLE_MODEL_H
#define TESTBENCH_KINEMATIC_BICYCLE_MODEL_H

#include <stddef.h>

#define MODEL_IDENTIFIER "kinematic_bicycle"
/* Must equal the guid / instantiationToken of both modelDescription files. */
#define MODEL_TOKEN "{6f1f3a52-8d0e-4b8a-9d1c-3b5a1c2e7f10}"

/* Largest number of RK4 substeps one doStep may take (guards a tiny integration_step). */
#define MODEL_MAX_SUBSTEPS 10000000L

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
    VR_COUNT = 12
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
