/*
 * The contract between a model and the shared FMI layer (fmi2_api.c, fmi3_api.c and
 * model_api.c of models/fmi_common, copied flat into each FMU's sources/ next to the model).
 *
 * A model's model.h defines, and then includes this header:
 *   MODEL_IDENTIFIER, MODEL_TOKEN (the guid / instantiationToken of its model descriptions),
 *   value references VR_... from 0 with VR_TIME among them and VR_COUNT after the last;
 *   for Model Exchange also MODEL_HAS_ME, MODEL_N_STATES and MODEL_N_EVENT_INDICATORS.
 * Its model.c defines model_variables and the functions under "Provided by the model".
 * Without MODEL_HAS_ME the FMU is Co-Simulation only: FMI 2 exports no Model Exchange
 * functions, FMI 3 exports them failing with "not supported".
 */
#ifndef TESTBENCH_MODEL_API_H
#define TESTBENCH_MODEL_API_H

#include <stddef.h>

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

/* When the importer may set a variable (FMI causality and variability). */
typedef enum {
    VAR_CALCULATED, /* time, outputs, locals, derivatives: never */
    VAR_FIXED,      /* fixed parameter: until initialization ends */
    VAR_TUNABLE,    /* tunable parameter: also between steps (CS) and in event mode (ME) */
    VAR_INPUT       /* continuous input: in every mode before termination */
} VariableKind;

/* One Float64 variable; model_variables[vr] describes value reference vr. */
typedef struct {
    const char *name;
    double start;
    VariableKind kind;
} ModelVariable;

struct Model;

/* Hook of the FMI layer that forwards one finished message to the importer's logger. */
typedef void (*ModelLogHook)(const struct Model *model, int is_error, const char *category,
                             const char *message);

typedef struct Model {
    double values[VR_COUNT]; /* every variable, indexed by value reference */
    Phase phase;
    int model_exchange;   /* instantiated for Model Exchange (else Co-Simulation) */
    int logging_on;       /* debug logging switched on by the importer */
    int log_calls;        /* category "logCalls" enabled */
    ModelLogHook log_hook;
    char instance_name[128];
    /* The model asks to end the simulation (a stop condition of its own, as the Reference
     * FMU Stair): set by model_do_step (with values[VR_TIME] where it stopped) or by
     * model_event_update. FMI 2 Co-Simulation: doStep returns fmi2Discard and
     * fmi2GetBooleanStatus(fmi2Terminated) is true; FMI 3: fmi3DoStep's terminateSimulation;
     * Model Exchange: terminateSimulation of the event update. The built-in models never
     * set it. */
    int terminate_requested;
    /* Model Exchange with MODEL_HAS_EVENTS: the next time event (< 0: none). */
    double next_event_time;
} Model;

/* --- Provided by the model (model.c) ------------------------------------------------------ */

extern const ModelVariable model_variables[VR_COUNT];

/* Derive the states from their start parameters (x from x0, ...); called at reset, after
 * every set before initialization ends, and when initialization ends. */
void model_apply_start(Model *model);

/* The value get returns for vr (< VR_COUNT): values[vr], or one computed when read. */
double model_value(const Model *model, unsigned int vr);

/* The parameter checks of exitInitializationMode: log and return MODEL_ERROR on the first
 * bad one (the layer then marks the instance failed). */
ModelStatus model_check_parameters(Model *model);

/* One communication step from t (finite) by dt (finite, > 0, both checked by the layer):
 * advance values[] and set values[VR_TIME] = t + dt. */
ModelStatus model_do_step(Model *model, double t, double dt);

#ifdef MODEL_HAS_ME
/* Model Exchange: the continuous states, their nominals and derivatives, and the event
 * indicators; n is the importer's count (checked by the model). */
ModelStatus model_set_states(Model *model, const double x[], size_t n);
ModelStatus model_get_states(Model *model, double x[], size_t n);
ModelStatus model_get_nominals(Model *model, double nominals[], size_t n);
ModelStatus model_get_derivatives(Model *model, double dx[], size_t n);
ModelStatus model_get_event_indicators(Model *model, double z[], size_t n);
#ifdef MODEL_HAS_EVENTS
/* Model Exchange: an event at values[VR_TIME] (time events at next_event_time): update the
 * discrete state, next_event_time and terminate_requested. */
void model_event_update(Model *model);
#endif
#endif

/* --- Provided by the shared layer (model_api.c) -------------------------------------------- */

void model_init(Model *model, const char *instance_name, ModelLogHook hook);
void model_reset(Model *model);

/* printf-style logging; errors are always forwarded, "logCalls" only when enabled. */
void model_log_error(const Model *model, const char *format, ...);
void model_log_call(const Model *model, const char *format, ...);

/* Largest number of RK4 substeps one doStep may take (guards a tiny integration_step). */
#define MODEL_MAX_SUBSTEPS 10000000L

/* What every integrating model checks first in its doStep: the injected failure from
 * fail_at_time on (negative: never; the model then stays failed), and the substep count
 * n = ceil(dt / h - 1e-9), at least 1. Returns n, or 0 after logging an error. */
long model_rk4_substeps(Model *model, double t, double dt, double h, double fail_at_time);

/* Fails (and logs) unless the model is in one of the phases of the bit mask (1 << phase). */
ModelStatus model_require_phase(Model *model, const char *function, unsigned phase_mask);

ModelStatus model_get(Model *model, const unsigned int vr[], size_t n, double values[]);
ModelStatus model_set(Model *model, const unsigned int vr[], size_t n, const double values[]);

ModelStatus model_enter_initialization(Model *model, double start_time);
ModelStatus model_exit_initialization(Model *model);
/* Checks the communication step, then model_do_step. */
ModelStatus model_step(Model *model, double t, double dt);
ModelStatus model_terminate(Model *model);
#ifdef MODEL_HAS_ME
ModelStatus model_set_time(Model *model, double time);
#endif

#define PHASE_BIT(p) (1u << (p))
#define ANY_PHASE 0xffffu
/* Model Exchange modes after initialization, and the phases a model can be terminated in. */
#define ME_MODES (PHASE_BIT(PHASE_EVENT) | PHASE_BIT(PHASE_CONTINUOUS))
#define TERMINABLE (PHASE_BIT(PHASE_STEP) | ME_MODES | PHASE_BIT(PHASE_FAILED))

#endif
