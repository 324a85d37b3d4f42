/* FMI 2.0 Co-Simulation and (for models with MODEL_HAS_ME) Model Exchange interfaces, shared
 * by every model: a thin layer over model_api.c and the model's model.c. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"

typedef struct {
    Model model; /* first member: an fmi2Component points at both */
    fmi2CallbackFunctions functions;
} Instance;

#define ALL_CATEGORIES_MSG "known categories are logStatusError and logCalls"

static void log_hook(const Model *m, int is_error, const char *category, const char *message) {
    const Instance *inst = (const Instance *)m;
    char escaped[1024];
    size_t i = 0, j = 0;
    if (inst->functions.logger == NULL) return;
    /* The FMI 2 logger treats the message as a printf format: escape '%'. */
    while (message[i] != '\0' && j + 2 < sizeof escaped) {
        if (message[i] == '%') escaped[j++] = '%';
        escaped[j++] = message[i++];
    }
    escaped[j] = '\0';
    inst->functions.logger(inst->functions.componentEnvironment, m->instance_name,
                           is_error ? fmi2Error : fmi2OK, category, escaped);
}

static fmi2Status status(ModelStatus s) { return s == MODEL_OK ? fmi2OK : fmi2Error; }

/* Fetch the instance and check the state; NULL components are refused without logging. */
#define ENTER(function, mask)                                                        \
    Instance *inst = (Instance *)c;                                                  \
    if (inst == NULL) return fmi2Error;                                              \
    model_log_call(&inst->model, "%s", function);                                    \
    if (model_require_phase(&inst->model, function, (mask)) != MODEL_OK) return fmi2Error

#define NOT_SUPPORTED(function)                                                      \
    ENTER(function, ANY_PHASE);                                                      \
    model_log_error(&inst->model, "%s is not supported by this FMU", function);      \
    return fmi2Error

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    size_t i;
    ENTER("fmi2SetDebugLogging", ANY_PHASE);
    inst->model.logging_on = loggingOn ? 1 : 0;
    if (nCategories == 0) {
        inst->model.log_calls = 1;
        return fmi2OK;
    }
    inst->model.log_calls = 0;
    for (i = 0; i < nCategories; i++) {
        if (categories[i] != NULL && strcmp(categories[i], "logCalls") == 0) {
            inst->model.log_calls = 1;
        } else if (categories[i] == NULL || strcmp(categories[i], "logStatusError") != 0) {
            model_log_error(&inst->model, "fmi2SetDebugLogging: unknown log category %s ("
                            ALL_CATEGORIES_MSG ")", categories[i] ? categories[i] : "(null)");
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    Instance *inst;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->logger == NULL) return NULL;
    if (instanceName == NULL || instanceName[0] == '\0') {
        functions->logger(functions->componentEnvironment, "?", fmi2Error, "logStatusError",
                          "fmi2Instantiate: missing instance name");
        return NULL;
    }
#ifdef MODEL_HAS_ME
    if (fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                          "logStatusError",
                          "fmi2Instantiate: unknown fmuType (use fmi2ModelExchange or "
                          "fmi2CoSimulation)");
        return NULL;
    }
#else
    if (fmuType != fmi2CoSimulation) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                          "logStatusError",
                          "fmi2Instantiate: only Co-Simulation is supported (no Model Exchange)");
        return NULL;
    }
#endif
    if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_TOKEN) != 0) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                          "logStatusError",
                          "fmi2Instantiate: GUID does not match this binary " MODEL_TOKEN);
        return NULL;
    }
    if (functions->allocateMemory != NULL) {
        inst = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    } else {
        inst = (Instance *)calloc(1, sizeof(Instance));
    }
    if (inst == NULL) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                          "logStatusError", "fmi2Instantiate: out of memory");
        return NULL;
    }
    inst->functions = *functions;
    model_init(&inst->model, instanceName, log_hook);
    inst->model.model_exchange = fmuType == fmi2ModelExchange;
    inst->model.logging_on = loggingOn ? 1 : 0;
    return (fmi2Component)inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (inst == NULL) return;
    model_log_call(&inst->model, "fmi2FreeInstance");
    if (inst->functions.allocateMemory != NULL && inst->functions.freeMemory != NULL) {
        inst->functions.freeMemory(inst);
    } else {
        free(inst);
    }
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    ENTER("fmi2SetupExperiment", PHASE_BIT(PHASE_INSTANTIATED));
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    inst->model.values[VR_TIME] = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ENTER("fmi2EnterInitializationMode", PHASE_BIT(PHASE_INSTANTIATED));
    return status(model_enter_initialization(&inst->model, inst->model.values[VR_TIME]));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ENTER("fmi2ExitInitializationMode", PHASE_BIT(PHASE_INITIALIZATION));
    return status(model_exit_initialization(&inst->model));
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ENTER("fmi2Terminate", TERMINABLE);
    return status(model_terminate(&inst->model));
}

fmi2Status fmi2Reset(fmi2Component c) {
    ENTER("fmi2Reset", ANY_PHASE);
    model_reset(&inst->model);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    ENTER("fmi2GetReal", ANY_PHASE);
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    return status(model_get(&inst->model, vr, nvr, value));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    ENTER("fmi2SetReal", PHASE_BIT(PHASE_INSTANTIATED) | PHASE_BIT(PHASE_INITIALIZATION) |
                             PHASE_BIT(PHASE_STEP) | ME_MODES);
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    return status(model_set(&inst->model, vr, nvr, value));
}

/* Models have only Real variables: any other type is an unknown value reference. */
#define NO_VARIABLES_OF_TYPE(function)                                               \
    ENTER(function, ANY_PHASE);                                                      \
    (void)value;                                                                     \
    if (nvr == 0) return fmi2OK;                                                     \
    model_log_error(&inst->model, "%s: unknown value reference %u", function, vr[0]); \
    return fmi2Error

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    NO_VARIABLES_OF_TYPE("fmi2GetInteger");
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    NO_VARIABLES_OF_TYPE("fmi2GetBoolean");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    NO_VARIABLES_OF_TYPE("fmi2GetString");
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    NO_VARIABLES_OF_TYPE("fmi2SetInteger");
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    NO_VARIABLES_OF_TYPE("fmi2SetBoolean");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    NO_VARIABLES_OF_TYPE("fmi2SetString");
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    NOT_SUPPORTED("fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    (void)FMUstate;
    NOT_SUPPORTED("fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    NOT_SUPPORTED("fmi2FreeFMUstate");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    (void)size;
    NOT_SUPPORTED("fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serialized[],
                                 size_t size) {
    (void)FMUstate;
    (void)serialized;
    (void)size;
    NOT_SUPPORTED("fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serialized[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    (void)serialized;
    (void)size;
    (void)FMUstate;
    NOT_SUPPORTED("fmi2DeSerializeFMUstate");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    NOT_SUPPORTED("fmi2GetDirectionalDerivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    NOT_SUPPORTED("fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    NOT_SUPPORTED("fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    fmi2Status result;
    ENTER("fmi2DoStep", PHASE_BIT(PHASE_STEP));
    (void)noSetFMUStatePriorToCurrentPoint;
    result = status(model_step(&inst->model, currentCommunicationPoint, communicationStepSize));
    /* The standard's way to end the simulation: discard, then fmi2Terminated is true. */
    if (result == fmi2OK && inst->model.terminate_requested) return fmi2Discard;
    return result;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    NOT_SUPPORTED("fmi2CancelStep");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    ENTER("fmi2GetStatus", ANY_PHASE);
    (void)s;
    (void)value;
    /* doStep never runs asynchronously, so there is no pending status to report. */
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    ENTER("fmi2GetRealStatus", ANY_PHASE);
    if (s != fmi2LastSuccessfulTime || value == NULL) return fmi2Discard;
    *value = inst->model.values[VR_TIME];
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    ENTER("fmi2GetIntegerStatus", ANY_PHASE);
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    ENTER("fmi2GetBooleanStatus", ANY_PHASE);
    if (s != fmi2Terminated || value == NULL) return fmi2Discard;
    *value = inst->model.terminate_requested ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    ENTER("fmi2GetStringStatus", ANY_PHASE);
    (void)s;
    (void)value;
    return fmi2Discard;
}

#ifdef MODEL_HAS_ME
/* --- Model Exchange ------------------------------------------------------------------------
 * The calling sequence of the standard: after fmi2ExitInitializationMode the instance is in
 * event mode; fmi2NewDiscreteStates (models have nothing discrete: it converges at once, no
 * time event), fmi2EnterContinuousTimeMode, then fmi2SetTime / fmi2SetContinuousStates /
 * fmi2GetDerivatives while the importer integrates, fmi2CompletedIntegratorStep after each
 * accepted step. Every function checks the mode it may be called in. */

#define ME_ENTER(function, mask)                                                     \
    ENTER(function, mask);                                                           \
    if (!inst->model.model_exchange) {                                               \
        model_log_error(&inst->model, "%s: this instance was created for Co-Simulation", \
                        function);                                                   \
        return fmi2Error;                                                            \
    }

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    ME_ENTER("fmi2EnterEventMode", ME_MODES);
    inst->model.phase = PHASE_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    ME_ENTER("fmi2NewDiscreteStates", PHASE_BIT(PHASE_EVENT));
    if (eventInfo == NULL) return fmi2Error;
#ifdef MODEL_HAS_EVENTS
    model_event_update(&inst->model);
#endif
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = inst->model.terminate_requested ? fmi2True : fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = inst->model.next_event_time >= 0.0 ? fmi2True : fmi2False;
    eventInfo->nextEventTime = inst->model.next_event_time >= 0.0 ? inst->model.next_event_time
                                                                   : 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    ME_ENTER("fmi2EnterContinuousTimeMode", PHASE_BIT(PHASE_EVENT));
    inst->model.phase = PHASE_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                       fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation) {
    ME_ENTER("fmi2CompletedIntegratorStep", PHASE_BIT(PHASE_CONTINUOUS));
    (void)noSetFMUStatePriorToCurrentPoint;
    if (enterEventMode == NULL || terminateSimulation == NULL) return fmi2Error;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    ME_ENTER("fmi2SetTime", ME_MODES);
    return status(model_set_time(&inst->model, time));
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    ME_ENTER("fmi2SetContinuousStates", PHASE_BIT(PHASE_CONTINUOUS));
    if (x == NULL) return fmi2Error;
    return status(model_set_states(&inst->model, x, nx));
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    ME_ENTER("fmi2GetDerivatives", ME_MODES | PHASE_BIT(PHASE_TERMINATED));
    if (derivatives == NULL) return fmi2Error;
    return status(model_get_derivatives(&inst->model, derivatives, nx));
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    ME_ENTER("fmi2GetEventIndicators", PHASE_BIT(PHASE_INITIALIZATION) | ME_MODES |
                                           PHASE_BIT(PHASE_TERMINATED));
    return status(model_get_event_indicators(&inst->model, eventIndicators, ni));
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    ME_ENTER("fmi2GetContinuousStates", PHASE_BIT(PHASE_INITIALIZATION) | ME_MODES |
                                            PHASE_BIT(PHASE_TERMINATED));
    if (x == NULL) return fmi2Error;
    return status(model_get_states(&inst->model, x, nx));
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    ME_ENTER("fmi2GetNominalsOfContinuousStates", PHASE_BIT(PHASE_INSTANTIATED) | ME_MODES |
                                                      PHASE_BIT(PHASE_TERMINATED));
    if (x_nominal == NULL) return fmi2Error;
    return status(model_get_nominals(&inst->model, x_nominal, nx));
}
#endif
