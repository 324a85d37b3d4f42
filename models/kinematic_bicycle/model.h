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
 *
 * Model Exchange: the importer integrates the states (x, y, theta) itself; the right-hand
 * side it gets from fmi2GetDerivatives / fmi3GetContinuousStateDerivatives is the same
 * function (model_rhs) that doStep's RK4 calls, so both interfaces share one set of
 * equations. The model has no event indicators and no time events.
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
    VR_DER_X = 12,      /* Model Exchange: derivatives of the states x, y, theta */
    VR_DER_Y = 13,
    VR_DER_THETA = 14,
    VR_COUNT = 15
} ValueReference;

/* Continuous states, in the order of <ModelStructure> Derivatives: x, y, theta. */
#define MODEL_N_STATES 3

typedef enum {
    PHASE_INSTANTIATED = 0,
    PHASE_INITIALIZATION,
    PHASE_STEP,         /* Co-Simulation: between doStep calls */
    PHASE_TERMINATED,
    PHASE_FAILED,
    PHASE_EVENT,        /* Model Exchange: event mode (also right after initialization) */
    PHASE_CONTINUOUS    /* Model Exchange: continuous-time mode */
} Phase;

typedef enum { MODEL_OK = 0, MODEL_ERROR = 1 } ModelStatus;

struct Model;

/* Hook of the API layer that forwards one finished message to the importer's logger. */
typedef void (*ModelLogHook)(const struct Model *model, int is_error, const char *category,
                             const char *message);

typedef struct Model {
    double values[VR_COUNT];
    Phase phase;
    int model_exchange;   /* instantiated for Model Exchange (else Co-Simulation) */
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

/* Model Exchange: time, states (x, y, theta) and their derivatives. */
ModelStatus model_set_time(Model *model, double time);
ModelStatus model_set_states(Model *model, const double x[], size_t n);
ModelStatus model_get_states(Model *model, double x[], size_t n);
ModelStatus model_get_nominals(Model *model, double nominals[], size_t n);
ModelStatus model_get_derivatives(Model *model, double dx[], size_t n);
ModelStatus model_check_event_indicators(Model *model, size_t n);

#define PHASE_BIT(p) (1u << (p))
#define ANY_PHASE 0xffffu
/* Model Exchange modes after initialization, and the phases a model can be terminated in. */
#define ME_MODES (PHASE_BIT(PHASE_EVENT) | PHASE_BIT(PHASE_CONTINUOUS))
#define TERMINABLE (PHASE_BIT(PHASE_STEP) | ME_MODES | PHASE_BIT(PHASE_FAILED))

#endif
