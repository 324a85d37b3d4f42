/* FMI 3.0 Co-Simulation and (for models with MODEL_HAS_ME) Model Exchange interfaces, shared
 * by every model: a thin layer over model_api.c and the model's model.c. Every function of
 * the FMI 3.0 API is exported (importers such as FMPy resolve them all); those of Scheduled
 * Execution, clocks, FMU states, variable types the models do not have and, without
 * MODEL_HAS_ME, Model Exchange fail with a logged message. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "model.h"

typedef struct {
    Model model; /* first member: an fmi3Instance points at both */
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
} Instance;

static void log_hook(const Model *m, int is_error, const char *category, const char *message) {
    const Instance *inst = (const Instance *)m;
    if (inst->log_message == NULL) return;
    inst->log_message(inst->environment, is_error ? fmi3Error : fmi3OK, category, message);
}

static fmi3Status status(ModelStatus s) { return s == MODEL_OK ? fmi3OK : fmi3Error; }

#define ENTER(function, mask)                                                        \
    Instance *inst = (Instance *)instance;                                           \
    if (inst == NULL) return fmi3Error;                                              \
    model_log_call(&inst->model, "%s", function);                                    \
    if (model_require_phase(&inst->model, function, (mask)) != MODEL_OK) return fmi3Error

#define NOT_SUPPORTED(function)                                                      \
    ENTER(function, ANY_PHASE);                                                      \
    model_log_error(&inst->model, "%s is not supported by this FMU", function);      \
    return fmi3Error

#define SETTABLE_PHASES                                                              \
    (PHASE_BIT(PHASE_INSTANTIATED) | PHASE_BIT(PHASE_INITIALIZATION) | PHASE_BIT(PHASE_STEP) | \
     ME_MODES)

#ifdef MODEL_HAS_ME
/* Model Exchange functions: refused on an instance created for Co-Simulation. */
#define ME_ENTER(function, mask)                                                     \
    ENTER(function, mask);                                                           \
    if (!inst->model.model_exchange) {                                               \
        model_log_error(&inst->model, "%s: this instance was created for Co-Simulation", \
                        function);                                                   \
        return fmi3Error;                                                            \
    }
#endif

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    size_t i;
    ENTER("fmi3SetDebugLogging", ANY_PHASE);
    inst->model.logging_on = loggingOn ? 1 : 0;
    if (nCategories == 0) {
        inst->model.log_calls = 1;
        return fmi3OK;
    }
    inst->model.log_calls = 0;
    for (i = 0; i < nCategories; i++) {
        if (categories[i] != NULL && strcmp(categories[i], "logCalls") == 0) {
            inst->model.log_calls = 1;
        } else if (categories[i] == NULL || strcmp(categories[i], "logStatusError") != 0) {
            model_log_error(&inst->model, "fmi3SetDebugLogging: unknown log category %s "
                            "(known categories are logStatusError and logCalls)",
                            categories[i] ? categories[i] : "(null)");
            return fmi3Error;
        }
    }
    return fmi3OK;
}

/* The checks and allocation shared by both instantiate functions; NULL (after logging)
 * when the arguments are unusable. */
static Instance *instantiate(const char *function, fmi3String instanceName,
                             fmi3String instantiationToken, fmi3Boolean loggingOn,
                             fmi3InstanceEnvironment instanceEnvironment,
                             fmi3LogMessageCallback logMessage, int model_exchange) {
    Instance *inst;
    char message[256];
    if (instanceName == NULL || instanceName[0] == '\0') {
        if (logMessage != NULL) {
            snprintf(message, sizeof message, "%s: missing instance name", function);
            logMessage(instanceEnvironment, fmi3Error, "logStatusError", message);
        }
        return NULL;
    }
    if (instantiationToken == NULL || strcmp(instantiationToken, MODEL_TOKEN) != 0) {
        if (logMessage != NULL) {
            snprintf(message, sizeof message, "%s: instantiationToken does not match this "
                     "binary " MODEL_TOKEN, function);
            logMessage(instanceEnvironment, fmi3Error, "logStatusError", message);
        }
        return NULL;
    }
    inst = (Instance *)calloc(1, sizeof(Instance));
    if (inst == NULL) {
        if (logMessage != NULL) {
            snprintf(message, sizeof message, "%s: out of memory", function);
            logMessage(instanceEnvironment, fmi3Error, "logStatusError", message);
        }
        return NULL;
    }
    inst->environment = instanceEnvironment;
    inst->log_message = logMessage;
    model_init(&inst->model, instanceName, log_hook);
    inst->model.model_exchange = model_exchange;
    inst->model.logging_on = loggingOn ? 1 : 0;
    return inst;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName,
                                          fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)resourcePath;
    (void)visible;
#ifdef MODEL_HAS_ME
    return (fmi3Instance)instantiate("fmi3InstantiateModelExchange", instanceName,
                                     instantiationToken, loggingOn, instanceEnvironment,
                                     logMessage, 1);
#else
    (void)instanceName;
    (void)instantiationToken;
    (void)loggingOn;
    if (logMessage != NULL) {
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateModelExchange: only Co-Simulation is supported");
    }
    return NULL;
#endif
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed; /* never returns early: nothing to do */
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    if (eventModeUsed && instanceName != NULL && instanceName[0] != '\0' &&
        instantiationToken != NULL && strcmp(instantiationToken, MODEL_TOKEN) == 0) {
        if (logMessage != NULL) {
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       "fmi3InstantiateCoSimulation: event mode is not supported "
                       "(hasEventMode=false)");
        }
        return NULL;
    }
    return (fmi3Instance)instantiate("fmi3InstantiateCoSimulation", instanceName,
                                     instantiationToken, loggingOn, instanceEnvironment,
                                     logMessage, 0);
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    if (logMessage != NULL) {
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: only Co-Simulation is supported");
    }
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Instance *inst = (Instance *)instance;
    if (inst == NULL) return;
    model_log_call(&inst->model, "fmi3FreeInstance");
    free(inst);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    ENTER("fmi3EnterInitializationMode", PHASE_BIT(PHASE_INSTANTIATED));
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    return status(model_enter_initialization(&inst->model, startTime));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    ENTER("fmi3ExitInitializationMode", PHASE_BIT(PHASE_INITIALIZATION));
    return status(model_exit_initialization(&inst->model));
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
#ifdef MODEL_HAS_ME
    /* Co-Simulation runs without event mode (hasEventMode=false): ME instances only. */
    ME_ENTER("fmi3EnterEventMode", ME_MODES);
    inst->model.phase = PHASE_EVENT;
    return fmi3OK;
#else
    NOT_SUPPORTED("fmi3EnterEventMode");
#endif
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    ENTER("fmi3Terminate", TERMINABLE);
    return status(model_terminate(&inst->model));
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    ENTER("fmi3Reset", ANY_PHASE);
    model_reset(&inst->model);
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    ENTER("fmi3GetFloat64", ANY_PHASE);
    if (nValues != nValueReferences) {
        model_log_error(&inst->model, "fmi3GetFloat64: nValues (%lu) must equal "
                        "nValueReferences (%lu), all variables are scalars",
                        (unsigned long)nValues, (unsigned long)nValueReferences);
        return fmi3Error;
    }
    if (nValueReferences > 0 && (valueReferences == NULL || values == NULL)) return fmi3Error;
    return status(model_get(&inst->model, valueReferences, nValueReferences, values));
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    ENTER("fmi3SetFloat64", SETTABLE_PHASES);
    if (nValues != nValueReferences) {
        model_log_error(&inst->model, "fmi3SetFloat64: nValues (%lu) must equal "
                        "nValueReferences (%lu), all variables are scalars",
                        (unsigned long)nValues, (unsigned long)nValueReferences);
        return fmi3Error;
    }
    if (nValueReferences > 0 && (valueReferences == NULL || values == NULL)) return fmi3Error;
    return status(model_set(&inst->model, valueReferences, nValueReferences, values));
}

/* Models have only Float64 variables: any other type is an unknown value reference. */
#define NO_VARIABLES_OF_TYPE(function)                                                  \
    ENTER(function, ANY_PHASE);                                                         \
    (void)values;                                                                       \
    if (nValueReferences == 0) return fmi3OK;                                           \
    model_log_error(&inst->model, "%s: unknown value reference %u", function,           \
                    valueReferences[0]);                                                \
    return fmi3Error

#define GETTER(Type)                                                                    \
    fmi3Status fmi3Get##Type(fmi3Instance instance,                                     \
                             const fmi3ValueReference valueReferences[],                \
                             size_t nValueReferences, fmi3##Type values[], size_t nValues) { \
        (void)nValues;                                                                  \
        NO_VARIABLES_OF_TYPE("fmi3Get" #Type);                                          \
    }

#define SETTER(Type)                                                                    \
    fmi3Status fmi3Set##Type(fmi3Instance instance,                                     \
                             const fmi3ValueReference valueReferences[],                \
                             size_t nValueReferences, const fmi3##Type values[],        \
                             size_t nValues) {                                          \
        (void)nValues;                                                                  \
        NO_VARIABLES_OF_TYPE("fmi3Set" #Type);                                          \
    }

GETTER(Float32)
GETTER(Int8)
GETTER(UInt8)
GETTER(Int16)
GETTER(UInt16)
GETTER(Int32)
GETTER(UInt32)
GETTER(Int64)
GETTER(UInt64)
GETTER(Boolean)
GETTER(String)
SETTER(Float32)
SETTER(Int8)
SETTER(UInt8)
SETTER(Int16)
SETTER(UInt16)
SETTER(Int32)
SETTER(UInt32)
SETTER(Int64)
SETTER(UInt64)
SETTER(Boolean)
SETTER(String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues) {
    (void)valueSizes;
    (void)nValues;
    NO_VARIABLES_OF_TYPE("fmi3GetBinary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    (void)nValues;
    NO_VARIABLES_OF_TYPE("fmi3SetBinary");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[]) {
    NO_VARIABLES_OF_TYPE("fmi3GetClock");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[]) {
    NO_VARIABLES_OF_TYPE("fmi3SetClock");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference;
    (void)nDependencies;
    NOT_SUPPORTED("fmi3GetNumberOfVariableDependencies");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    NOT_SUPPORTED("fmi3GetVariableDependencies");
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    (void)FMUState;
    NOT_SUPPORTED("fmi3GetFMUState");
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    (void)FMUState;
    NOT_SUPPORTED("fmi3SetFMUState");
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    (void)FMUState;
    NOT_SUPPORTED("fmi3FreeFMUState");
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState,
                                      size_t *size) {
    (void)FMUState;
    (void)size;
    NOT_SUPPORTED("fmi3SerializedFMUStateSize");
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size) {
    (void)FMUState;
    (void)serializedState;
    (void)size;
    NOT_SUPPORTED("fmi3SerializeFMUState");
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState) {
    (void)serializedState;
    (void)size;
    (void)FMUState;
    NOT_SUPPORTED("fmi3DeserializeFMUState");
}

#define DERIVATIVE_FUNCTION(Name)                                                       \
    fmi3Status fmi3Get##Name(fmi3Instance instance, const fmi3ValueReference unknowns[], \
                             size_t nUnknowns, const fmi3ValueReference knowns[],       \
                             size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,    \
                             fmi3Float64 sensitivity[], size_t nSensitivity) {          \
        (void)unknowns;                                                                 \
        (void)nUnknowns;                                                                \
        (void)knowns;                                                                   \
        (void)nKnowns;                                                                  \
        (void)seed;                                                                     \
        (void)nSeed;                                                                    \
        (void)sensitivity;                                                              \
        (void)nSensitivity;                                                             \
        NOT_SUPPORTED("fmi3Get" #Name);                                                 \
    }

DERIVATIVE_FUNCTION(DirectionalDerivative)
DERIVATIVE_FUNCTION(AdjointDerivative)

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    NOT_SUPPORTED("fmi3EnterConfigurationMode");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    NOT_SUPPORTED("fmi3ExitConfigurationMode");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance,
                                  const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    (void)qualifiers;
    NOT_SUPPORTED("fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    NOT_SUPPORTED("fmi3GetIntervalFraction");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    NOT_SUPPORTED("fmi3GetShiftDecimal");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance,
                                const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    NOT_SUPPORTED("fmi3GetShiftFraction");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance,
                                  const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    NOT_SUPPORTED("fmi3SetIntervalDecimal");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    NOT_SUPPORTED("fmi3SetIntervalFraction");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    NOT_SUPPORTED("fmi3SetShiftDecimal");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance,
                                const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    NOT_SUPPORTED("fmi3SetShiftFraction");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    NOT_SUPPORTED("fmi3EvaluateDiscreteStates");
}

#ifdef MODEL_HAS_ME
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance,
                                    fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    /* The event iteration converges at once; time events and the request to end the
     * simulation only for models with MODEL_HAS_EVENTS. */
    ME_ENTER("fmi3UpdateDiscreteStates", PHASE_BIT(PHASE_EVENT));
#ifdef MODEL_HAS_EVENTS
    model_event_update(&inst->model);
#endif
    if (discreteStatesNeedUpdate != NULL) *discreteStatesNeedUpdate = fmi3False;
    if (terminateSimulation != NULL)
        *terminateSimulation = inst->model.terminate_requested ? fmi3True : fmi3False;
    if (nominalsOfContinuousStatesChanged != NULL) *nominalsOfContinuousStatesChanged = fmi3False;
    if (valuesOfContinuousStatesChanged != NULL) *valuesOfContinuousStatesChanged = fmi3False;
    if (nextEventTimeDefined != NULL)
        *nextEventTimeDefined = inst->model.next_event_time >= 0.0 ? fmi3True : fmi3False;
    if (nextEventTime != NULL)
        *nextEventTime = inst->model.next_event_time >= 0.0 ? inst->model.next_event_time : 0.0;
    return fmi3OK;
}

/* --- Model Exchange ------------------------------------------------------------------------
 * After fmi3ExitInitializationMode an ME instance is in event mode; fmi3UpdateDiscreteStates,
 * fmi3EnterContinuousTimeMode, then fmi3SetTime / fmi3SetContinuousStates /
 * fmi3GetContinuousStateDerivatives while the importer integrates. */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    ME_ENTER("fmi3EnterContinuousTimeMode", PHASE_BIT(PHASE_EVENT));
    inst->model.phase = PHASE_CONTINUOUS;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    ME_ENTER("fmi3CompletedIntegratorStep", PHASE_BIT(PHASE_CONTINUOUS));
    (void)noSetFMUStatePriorToCurrentPoint;
    if (enterEventMode == NULL || terminateSimulation == NULL) return fmi3Error;
    *enterEventMode = fmi3False;
    *terminateSimulation = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    ME_ENTER("fmi3SetTime", ME_MODES);
    return status(model_set_time(&inst->model, time));
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    ME_ENTER("fmi3SetContinuousStates", PHASE_BIT(PHASE_CONTINUOUS));
    if (continuousStates == NULL) return fmi3Error;
    return status(model_set_states(&inst->model, continuousStates, nContinuousStates));
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    ME_ENTER("fmi3GetContinuousStateDerivatives", PHASE_BIT(PHASE_INITIALIZATION) | ME_MODES |
                                                      PHASE_BIT(PHASE_TERMINATED));
    if (derivatives == NULL) return fmi3Error;
    return status(model_get_derivatives(&inst->model, derivatives, nContinuousStates));
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators) {
    ME_ENTER("fmi3GetEventIndicators", PHASE_BIT(PHASE_INITIALIZATION) | ME_MODES |
                                           PHASE_BIT(PHASE_TERMINATED));
    return status(model_get_event_indicators(&inst->model, eventIndicators, nEventIndicators));
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    ME_ENTER("fmi3GetContinuousStates", PHASE_BIT(PHASE_INITIALIZATION) | ME_MODES |
                                            PHASE_BIT(PHASE_TERMINATED));
    if (continuousStates == NULL) return fmi3Error;
    return status(model_get_states(&inst->model, continuousStates, nContinuousStates));
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    ME_ENTER("fmi3GetNominalsOfContinuousStates", PHASE_BIT(PHASE_INSTANTIATED) |
                                                      PHASE_BIT(PHASE_INITIALIZATION) |
                                                      ME_MODES | PHASE_BIT(PHASE_TERMINATED));
    if (nominals == NULL) return fmi3Error;
    return status(model_get_nominals(&inst->model, nominals, nContinuousStates));
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    ENTER("fmi3GetNumberOfEventIndicators", ANY_PHASE);
    if (nEventIndicators == NULL) return fmi3Error;
    *nEventIndicators = MODEL_N_EVENT_INDICATORS;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    ENTER("fmi3GetNumberOfContinuousStates", ANY_PHASE);
    if (nContinuousStates == NULL) return fmi3Error;
    *nContinuousStates = MODEL_N_STATES;
    return fmi3OK;
}
#else
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance,
                                    fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate;
    (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined;
    (void)nextEventTime;
    NOT_SUPPORTED("fmi3UpdateDiscreteStates");
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    NOT_SUPPORTED("fmi3EnterContinuousTimeMode");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    (void)enterEventMode;
    (void)terminateSimulation;
    NOT_SUPPORTED("fmi3CompletedIntegratorStep");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    NOT_SUPPORTED("fmi3SetTime");
}

#define STATE_VECTOR_FUNCTION(Name, Const)                                              \
    fmi3Status fmi3##Name(fmi3Instance instance, Const fmi3Float64 vector[], size_t n) { \
        (void)vector;                                                                   \
        (void)n;                                                                        \
        NOT_SUPPORTED("fmi3" #Name);                                                    \
    }

STATE_VECTOR_FUNCTION(SetContinuousStates, const)
STATE_VECTOR_FUNCTION(GetContinuousStateDerivatives, )
STATE_VECTOR_FUNCTION(GetEventIndicators, )
STATE_VECTOR_FUNCTION(GetContinuousStates, )
STATE_VECTOR_FUNCTION(GetNominalsOfContinuousStates, )

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)nEventIndicators;
    NOT_SUPPORTED("fmi3GetNumberOfEventIndicators");
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)nContinuousStates;
    NOT_SUPPORTED("fmi3GetNumberOfContinuousStates");
}
#endif

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    /* Without event mode the FMU is in step mode right after initialization. */
    ENTER("fmi3EnterStepMode", PHASE_BIT(PHASE_STEP));
    return fmi3OK;
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                    const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    NOT_SUPPORTED("fmi3GetOutputDerivatives");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    fmi3Status result;
    ENTER("fmi3DoStep", PHASE_BIT(PHASE_STEP));
    (void)noSetFMUStatePriorToCurrentPoint;
    result = status(model_step(&inst->model, currentCommunicationPoint,
                               communicationStepSize));
    if (eventHandlingNeeded != NULL) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation != NULL)
        *terminateSimulation = inst->model.terminate_requested ? fmi3True : fmi3False;
    if (earlyReturn != NULL) *earlyReturn = fmi3False;
    if (lastSuccessfulTime != NULL) {
        *lastSuccessfulTime = result == fmi3OK ? inst->model.values[VR_TIME]
                                               : currentCommunicationPoint;
    }
    return result;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference;
    (void)activationTime;
    NOT_SUPPORTED("fmi3ActivateModelPartition");
}
