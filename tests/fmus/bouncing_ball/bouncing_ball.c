/*
 * Bouncing ball, a Model Exchange test FMU (FMI 2.0 with -DFMI_VERSION=2, FMI 3.0 with
 * -DFMI_VERSION=3) for the importer's event handling (tests/test_model_exchange.py):
 *
 *     der(h) = v, der(v) = -g while flying; event indicator z = h.
 *
 * - state event: h crosses 0 falling -> v := -e v (a bounce, counted in `bounces`); below
 *   v_min the ball rests (h = v = 0, z = 1);
 * - time event at t_push (if >= 0): v := v + push (announced as nextEventTime);
 * - step events: with step_event_every = n > 0, every n-th completedIntegratorStep asks for
 *   event mode (`step_events_requested`); an event iteration that follows serves it
 *   (`step_events_served`).
 *
 * It checks the calling sequence strictly and fails, with a logged message, on a function
 * called in the wrong mode, on time going back over the last completed step or event, and
 * on a step event left unserved: an importer that passes its tests follows the standard.
 * After a bounce h is set to DBL_MIN, so z > 0 at the restart as the standard requires.
 */
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if FMI_VERSION == 2
#include "fmi2Functions.h"
typedef fmi2Status Status;
#define S_OK fmi2OK
#define S_ERROR fmi2Error
#elif FMI_VERSION == 3
#include "fmi3FunctionTypes.h"
typedef fmi3Status Status;
#define S_OK fmi3OK
#define S_ERROR fmi3Error
#else
#error "compile with -DFMI_VERSION=2 or -DFMI_VERSION=3"
#endif

#define TOKEN "{3b7c0d6e-5f2a-4c1b-9e8d-bouncing-ball-01}"

enum {
    VR_TIME, VR_H, VR_DER_H, VR_V, VR_DER_V, VR_G, VR_E, VR_V_MIN, VR_T_PUSH, VR_PUSH,
    VR_STEP_EVERY, VR_BOUNCES, VR_REQUESTED, VR_SERVED, VR_Z, VR_COUNT
};

static const double DEFAULTS[VR_COUNT] = {
    0.0, 1.0, 0.0, 0.0, 0.0, 9.81, 0.7, 0.5, -1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0,
};

typedef enum { INSTANTIATED, INITIALIZATION, EVENT, CONTINUOUS, TERMINATED, FAILED } Mode;

static const char *const MODE_NAMES[] = {
    "instantiated", "initialization mode", "event mode", "continuous-time mode",
    "terminated", "failed",
};

typedef struct {
    double x[VR_COUNT];
    Mode mode;
    int resting;
    int pushed;
    int step_event_pending;
    long completed_calls;
    double accepted_time; /* last completedIntegratorStep or event: time may not go back */
    char name[64];
#if FMI_VERSION == 2
    fmi2CallbackFunctions cb;
#else
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
#endif
} Ball;

static void fail(Ball *b, const char *format, ...) {
    char message[400];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
#if FMI_VERSION == 2
    if (b->cb.logger) b->cb.logger(b->cb.componentEnvironment, b->name, fmi2Error,
                                   "logStatusError", "%s", message);
#else
    if (b->log) b->log(b->env, fmi3Error, "logStatusError", message);
#endif
}

#define BIT(m) (1u << (m))
#define ANY 0xffu
#define ENTER(fn, mask)                                                               \
    Ball *b = (Ball *)c;                                                              \
    if (b == NULL) return S_ERROR;                                                    \
    if (!(BIT(b->mode) & (mask))) {                                                   \
        fail(b, "%s must not be called in %s", fn, MODE_NAMES[b->mode]);              \
        return S_ERROR;                                                               \
    }

static void compute(Ball *b) {
    double *x = b->x;
    x[VR_DER_H] = b->resting ? 0.0 : x[VR_V];
    x[VR_DER_V] = b->resting ? 0.0 : -x[VR_G];
    x[VR_Z] = b->resting ? 1.0 : x[VR_H];
}

static void reset(Ball *b) {
    memcpy(b->x, DEFAULTS, sizeof b->x);
    b->mode = INSTANTIATED;
    b->resting = 0;
    b->pushed = 0;
    b->step_event_pending = 0;
    b->completed_calls = 0;
    b->accepted_time = -INFINITY;
    compute(b);
}

static Ball *create(const char *name, const char *token) {
    Ball *b;
    if (name == NULL || token == NULL || strcmp(token, TOKEN) != 0) return NULL;
    b = (Ball *)calloc(1, sizeof(Ball));
    if (b == NULL) return NULL;
    snprintf(b->name, sizeof b->name, "%s", name);
    reset(b);
    return b;
}

static int next_event_defined(const Ball *b) { return b->x[VR_T_PUSH] >= 0.0 && !b->pushed; }

/* One event iteration; the event mode's discrete-state update. */
static Status update(Ball *b, int *values_changed) {
    double *x = b->x;
    *values_changed = 0;
    if (b->step_event_pending) {
        b->step_event_pending = 0;
        x[VR_SERVED] += 1.0;
    }
    if (next_event_defined(b) && x[VR_TIME] >= x[VR_T_PUSH] - 1e-9) {
        b->pushed = 1;
        b->resting = 0;
        x[VR_V] += x[VR_PUSH];
        *values_changed = 1;
    }
    if (!b->resting && x[VR_H] <= 0.0 && x[VR_V] < 0.0) {
        x[VR_BOUNCES] += 1.0;
        x[VR_V] = -x[VR_E] * x[VR_V];
        x[VR_H] = DBL_MIN;
        if (x[VR_V] < x[VR_V_MIN]) {
            b->resting = 1;
            x[VR_V] = 0.0;
            x[VR_H] = 0.0;
        }
        *values_changed = 1;
    }
    b->accepted_time = x[VR_TIME];
    compute(b);
    return S_OK;
}

static Status get_real(Ball *b, const unsigned vr[], size_t n, double v[]) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= VR_COUNT) {
            fail(b, "get: unknown value reference %u", vr[i]);
            return S_ERROR;
        }
        v[i] = b->x[vr[i]];
    }
    return S_OK;
}

static Status set_real(Ball *b, const unsigned vr[], size_t n, const double v[]) {
    size_t i;
    for (i = 0; i < n; i++) {
        int is_parameter = vr[i] >= VR_G && vr[i] <= VR_STEP_EVERY;
        int is_start = vr[i] == VR_H || vr[i] == VR_V;
        if (!((is_parameter || is_start) && (b->mode == INSTANTIATED ||
                                             b->mode == INITIALIZATION))) {
            fail(b, "set: value reference %u cannot be set in %s", vr[i], MODE_NAMES[b->mode]);
            return S_ERROR;
        }
        b->x[vr[i]] = v[i];
    }
    compute(b);
    return S_OK;
}

static Status set_time(Ball *b, double t) {
    if (t < b->accepted_time) {
        fail(b, "setTime(%.17g) goes back before the last completed step or event at %.17g",
             t, b->accepted_time);
        b->mode = FAILED;
        return S_ERROR;
    }
    b->x[VR_TIME] = t;
    return S_OK;
}

static Status set_states(Ball *b, const double s[], size_t n) {
    if (n != 2) {
        fail(b, "setContinuousStates: nx must be 2, got %lu", (unsigned long)n);
        return S_ERROR;
    }
    b->x[VR_H] = s[0];
    b->x[VR_V] = s[1];
    compute(b);
    return S_OK;
}

static Status get_states(Ball *b, double s[], size_t n) {
    if (n != 2) return S_ERROR;
    s[0] = b->x[VR_H];
    s[1] = b->x[VR_V];
    return S_OK;
}

static Status get_derivatives(Ball *b, double d[], size_t n) {
    if (n != 2) return S_ERROR;
    d[0] = b->x[VR_DER_H];
    d[1] = b->x[VR_DER_V];
    return S_OK;
}

static Status get_indicators(Ball *b, double z[], size_t n) {
    if (n != 1) {
        fail(b, "getEventIndicators: nz must be 1, got %lu", (unsigned long)n);
        return S_ERROR;
    }
    z[0] = b->x[VR_Z];
    return S_OK;
}

static Status completed_step(Ball *b, int *enter_event_mode) {
    const long every = (long)b->x[VR_STEP_EVERY];
    if (b->step_event_pending) {
        fail(b, "completedIntegratorStep at t=%.17g: the step event asked for earlier was "
             "not handled (enter event mode first)", b->x[VR_TIME]);
        b->mode = FAILED;
        return S_ERROR;
    }
    b->completed_calls += 1;
    b->accepted_time = b->x[VR_TIME];
    *enter_event_mode = every > 0 && b->completed_calls % every == 0;
    if (*enter_event_mode) {
        b->step_event_pending = 1;
        b->x[VR_REQUESTED] += 1.0;
    }
    return S_OK;
}

#define ME_STATES (BIT(EVENT) | BIT(CONTINUOUS))
#define READABLE (BIT(INITIALIZATION) | ME_STATES | BIT(TERMINATED))

#if FMI_VERSION == 2
/* ---------------------------------------------------------------- FMI 2.0 Model Exchange */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String k[]) {
    ENTER("fmi2SetDebugLogging", ANY);
    (void)on; (void)n; (void)k;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Ball *b;
    (void)resources; (void)visible; (void)loggingOn;
    if (type != fmi2ModelExchange || cb == NULL) return NULL;
    b = create(name, guid);
    if (b != NULL) b->cb = *cb;
    return b;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop) {
    ENTER("fmi2SetupExperiment", BIT(INSTANTIATED));
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    b->x[VR_TIME] = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ENTER("fmi2EnterInitializationMode", BIT(INSTANTIATED));
    b->mode = INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ENTER("fmi2ExitInitializationMode", BIT(INITIALIZATION));
    b->mode = EVENT;
    b->accepted_time = b->x[VR_TIME];
    compute(b);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ENTER("fmi2Terminate", ME_STATES | BIT(FAILED));
    b->mode = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    ENTER("fmi2Reset", ANY);
    reset(b);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    ENTER("fmi2GetReal", ANY);
    return get_real(b, vr, n, v);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    ENTER("fmi2SetReal", ANY);
    return set_real(b, vr, n, v);
}

#define NONE(Name, T)                                                                 \
    fmi2Status fmi2##Name(fmi2Component c, const fmi2ValueReference vr[], size_t n, T v) { \
        ENTER("fmi2" #Name, ANY);                                                     \
        (void)vr; (void)v;                                                            \
        return n == 0 ? fmi2OK : fmi2Error;                                           \
    }
NONE(GetInteger, fmi2Integer *)
NONE(GetBoolean, fmi2Boolean *)
NONE(GetString, fmi2String *)
NONE(SetInteger, const fmi2Integer *)
NONE(SetBoolean, const fmi2Boolean *)
NONE(SetString, const fmi2String *)

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c; (void)s; return fmi2Error;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)c; (void)s; return fmi2Error;
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c; (void)s; return fmi2Error;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s; (void)n; return fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte d[], size_t n) {
    (void)c; (void)s; (void)d; (void)n; return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte d[], size_t n,
                                   fmi2FMUstate *s) {
    (void)c; (void)s; (void)d; (void)n; return fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference k[], size_t nk,
                                        const fmi2Real dk[], fmi2Real du[]) {
    (void)c; (void)u; (void)nu; (void)k; (void)nk; (void)dk; (void)du; return fmi2Error;
}

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    ENTER("fmi2EnterEventMode", ME_STATES);
    b->mode = EVENT;
    b->accepted_time = b->x[VR_TIME];
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    int changed;
    ENTER("fmi2NewDiscreteStates", BIT(EVENT));
    if (update(b, &changed) != fmi2OK) return fmi2Error;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = next_event_defined(b) ? fmi2True : fmi2False;
    info->nextEventTime = b->x[VR_T_PUSH];
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    ENTER("fmi2EnterContinuousTimeMode", BIT(EVENT));
    b->mode = CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSet, fmi2Boolean *enter,
                                       fmi2Boolean *terminate) {
    int event;
    ENTER("fmi2CompletedIntegratorStep", BIT(CONTINUOUS));
    (void)noSet;
    if (completed_step(b, &event) != fmi2OK) return fmi2Error;
    *enter = event ? fmi2True : fmi2False;
    *terminate = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) {
    ENTER("fmi2SetTime", ME_STATES);
    return set_time(b, t);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n) {
    ENTER("fmi2SetContinuousStates", BIT(CONTINUOUS));
    return set_states(b, x, n);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real d[], size_t n) {
    ENTER("fmi2GetDerivatives", READABLE);
    return get_derivatives(b, d, n);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n) {
    ENTER("fmi2GetEventIndicators", READABLE);
    return get_indicators(b, z, n);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    ENTER("fmi2GetContinuousStates", READABLE);
    return get_states(b, x, n);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    ENTER("fmi2GetNominalsOfContinuousStates", BIT(INSTANTIATED) | READABLE);
    if (n != 2) return fmi2Error;
    x[0] = x[1] = 1.0;
    return fmi2OK;
}

#else
/* ---------------------------------------------------------------- FMI 3.0 Model Exchange */

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token,
                                          fmi3String resources, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback log) {
    Ball *b;
    (void)resources; (void)visible; (void)loggingOn;
    b = create(name, token);
    if (b != NULL) {
        b->env = env;
        b->log = log;
    }
    return b;
}

const char *fmi3GetVersion(void) { return "3.0"; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String k[]) {
    ENTER("fmi3SetDebugLogging", ANY);
    (void)on; (void)n; (void)k;
    return fmi3OK;
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDefined, fmi3Float64 tol,
                                       fmi3Float64 start, fmi3Boolean stopDefined,
                                       fmi3Float64 stop) {
    ENTER("fmi3EnterInitializationMode", BIT(INSTANTIATED));
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    b->x[VR_TIME] = start;
    b->mode = INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    ENTER("fmi3ExitInitializationMode", BIT(INITIALIZATION));
    b->mode = EVENT;
    b->accepted_time = b->x[VR_TIME];
    compute(b);
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance c) {
    ENTER("fmi3EnterEventMode", ME_STATES);
    b->mode = EVENT;
    b->accepted_time = b->x[VR_TIME];
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance c) {
    ENTER("fmi3Terminate", ME_STATES | BIT(FAILED));
    b->mode = TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance c) {
    ENTER("fmi3Reset", ANY);
    reset(b);
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          fmi3Float64 v[], size_t nv) {
    ENTER("fmi3GetFloat64", ANY);
    if (nv != n) return fmi3Error;
    return get_real(b, vr, n, v);
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          const fmi3Float64 v[], size_t nv) {
    ENTER("fmi3SetFloat64", ANY);
    if (nv != n) return fmi3Error;
    return set_real(b, vr, n, v);
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *needUpdate,
                                    fmi3Boolean *terminate, fmi3Boolean *nominalsChanged,
                                    fmi3Boolean *valuesChanged, fmi3Boolean *nextDefined,
                                    fmi3Float64 *nextTime) {
    int changed;
    ENTER("fmi3UpdateDiscreteStates", BIT(EVENT));
    if (update(b, &changed) != fmi3OK) return fmi3Error;
    *needUpdate = fmi3False;
    *terminate = fmi3False;
    *nominalsChanged = fmi3False;
    *valuesChanged = changed ? fmi3True : fmi3False;
    *nextDefined = next_event_defined(b) ? fmi3True : fmi3False;
    *nextTime = b->x[VR_T_PUSH];
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) {
    ENTER("fmi3EnterContinuousTimeMode", BIT(EVENT));
    b->mode = CONTINUOUS;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSet, fmi3Boolean *enter,
                                       fmi3Boolean *terminate) {
    int event;
    ENTER("fmi3CompletedIntegratorStep", BIT(CONTINUOUS));
    (void)noSet;
    if (completed_step(b, &event) != fmi3OK) return fmi3Error;
    *enter = event ? fmi3True : fmi3False;
    *terminate = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) {
    ENTER("fmi3SetTime", ME_STATES);
    return set_time(b, t);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n) {
    ENTER("fmi3SetContinuousStates", BIT(CONTINUOUS));
    return set_states(b, x, n);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 d[], size_t n) {
    ENTER("fmi3GetContinuousStateDerivatives", READABLE);
    return get_derivatives(b, d, n);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t n) {
    ENTER("fmi3GetEventIndicators", READABLE);
    return get_indicators(b, z, n);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n) {
    ENTER("fmi3GetContinuousStates", READABLE);
    return get_states(b, x, n);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n) {
    ENTER("fmi3GetNominalsOfContinuousStates", BIT(INSTANTIATED) | READABLE);
    if (n != 2) return fmi3Error;
    x[0] = x[1] = 1.0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) {
    ENTER("fmi3GetNumberOfEventIndicators", ANY);
    *n = 1;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) {
    ENTER("fmi3GetNumberOfContinuousStates", ANY);
    *n = 2;
    return fmi3OK;
}

/* The implemented functions against the standard's function types (fmi3Functions.h is not
 * included, so the compiler checks them here). */
static void *const TYPE_CHECKS[] = {
    (void *)(fmi3InstantiateModelExchangeTYPE *)fmi3InstantiateModelExchange,
    (void *)(fmi3EnterInitializationModeTYPE *)fmi3EnterInitializationMode,
    (void *)(fmi3UpdateDiscreteStatesTYPE *)fmi3UpdateDiscreteStates,
    (void *)(fmi3CompletedIntegratorStepTYPE *)fmi3CompletedIntegratorStep,
    (void *)(fmi3GetFloat64TYPE *)fmi3GetFloat64,
    (void *)(fmi3SetFloat64TYPE *)fmi3SetFloat64,
    (void *)(fmi3SetContinuousStatesTYPE *)fmi3SetContinuousStates,
    (void *)(fmi3GetContinuousStateDerivativesTYPE *)fmi3GetContinuousStateDerivatives,
    (void *)(fmi3GetNumberOfContinuousStatesTYPE *)fmi3GetNumberOfContinuousStates,
};

void *bouncing_ball_type_checks(void) { return (void *)TYPE_CHECKS; }

/* The rest of the FMI 3.0 API only has to exist (importers resolve every symbol); none is
 * called by a Model Exchange importer of this model, and each returns fmi3Error. */
#define STUB(name) int name(void); int name(void) { return 3; }
STUB(fmi3InstantiateCoSimulation) STUB(fmi3InstantiateScheduledExecution)
STUB(fmi3EnterConfigurationMode) STUB(fmi3ExitConfigurationMode)
STUB(fmi3EnterStepMode) STUB(fmi3DoStep) STUB(fmi3ActivateModelPartition)
STUB(fmi3EvaluateDiscreteStates) STUB(fmi3GetOutputDerivatives)
STUB(fmi3GetFloat32) STUB(fmi3GetInt8) STUB(fmi3GetUInt8) STUB(fmi3GetInt16)
STUB(fmi3GetUInt16) STUB(fmi3GetInt32) STUB(fmi3GetUInt32) STUB(fmi3GetInt64)
STUB(fmi3GetUInt64) STUB(fmi3GetBoolean) STUB(fmi3GetString) STUB(fmi3GetBinary)
STUB(fmi3GetClock) STUB(fmi3SetFloat32) STUB(fmi3SetInt8) STUB(fmi3SetUInt8)
STUB(fmi3SetInt16) STUB(fmi3SetUInt16) STUB(fmi3SetInt32) STUB(fmi3SetUInt32)
STUB(fmi3SetInt64) STUB(fmi3SetUInt64) STUB(fmi3SetBoolean) STUB(fmi3SetString)
STUB(fmi3SetBinary) STUB(fmi3SetClock) STUB(fmi3GetNumberOfVariableDependencies)
STUB(fmi3GetVariableDependencies) STUB(fmi3GetFMUState) STUB(fmi3SetFMUState)
STUB(fmi3FreeFMUState) STUB(fmi3SerializedFMUStateSize) STUB(fmi3SerializeFMUState)
STUB(fmi3DeserializeFMUState) STUB(fmi3GetDirectionalDerivative)
STUB(fmi3GetAdjointDerivative) STUB(fmi3GetIntervalDecimal) STUB(fmi3GetIntervalFraction)
STUB(fmi3GetShiftDecimal) STUB(fmi3GetShiftFraction) STUB(fmi3SetIntervalDecimal)
STUB(fmi3SetIntervalFraction) STUB(fmi3SetShiftDecimal) STUB(fmi3SetShiftFraction)
#endif
