/*
 * fmi3.c - the FMI 3.0 co-simulation layer over the core (core.h, core3.h), beside fmi2.c: every fmi3*
 * function, translating FMI 3.0 types and statuses; the core does the rest (phases, values, steps, states,
 * logging). What this layer owns: the signatures; FMI 3.0's rule that an fmi3Error moves the instance to
 * Terminated (2.3.1); the functions of modes this FMU does not have (Event Mode, clocks, model exchange,
 * scheduled execution: fmi3Error); message delivery to logMessage as plain text with '#' doubled (2.3.1:
 * '#' escapes value references); fmi3DoStep's output arguments.
 *
 * A step that cannot be taken is an fmi3Error with terminateSimulation = true and lastSuccessfulTime = the
 * time of the last converged state, which the FMU keeps (outputs and FMU states readable in Terminated):
 * FMI 3.0 (4.2.1) forbids signalling a failed step by earlyReturn, and fmi3Discard means "the same state
 * as before the call", which a partly taken step is not.
 */
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#include "core.h"
#include "core3.h"

typedef struct {
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    int stepping;  /* in fmi3DoStep: a discard's message waits for the step's status (held) */
    char *held;
} Layer;

static void log_fmi3(void *env, const char *instance, int status, const char *category, const char *text) {
    (void)instance;
    Layer *L = env;
    if (!L->log) return;
    if (L->stepping && status == ST_DISCARD && !L->held) {
        size_t n = strlen(text) + 1;
        if ((L->held = malloc(n))) memcpy(L->held, text, n);
        if (L->held) return;
    }
    size_t n = 0;
    for (const char *p = text; *p; p++) n += (*p == '#') ? 2 : 1;
    char *msg = malloc(n + 1), *q = msg;
    if (!msg) return;
    for (const char *p = text; *p; p++) {
        *q++ = *p;
        if (*p == '#') *q++ = '#';
    }
    *q = '\0';
    L->log(L->env, (fmi3Status)status, category, msg);
    free(msg);
}

/* FMI 3.0: an fmi3Error terminates the instance */
static fmi3Status finish(Instance *c, int status) {
    if (status == ST_ERROR) core3_error_terminates(c);
    return (fmi3Status)status;
}

#define INSTANCE()                                                  \
    Instance *c = (Instance *)instance;                             \
    if (!c) return fmi3Error;                                       \
    if (core_is_fatal(c)) return fmi3Fatal

#define FAIL(...) finish(c, core_error(c, __VA_ARGS__))

/* ------------------------------------------------------------------ common functions */
const char *fmi3GetVersion(void) { return fmi3Version; }

static void log_direct(fmi3LogMessageCallback log, fmi3InstanceEnvironment env, const char *text) {
    if (log) log(env, fmi3Error, "logStatusError", text);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)visible, (void)earlyReturnAllowed, (void)requiredIntermediateVariables, (void)intermediateUpdate;
    const char *fname = "fmi3InstantiateCoSimulation";
    if (eventModeUsed) {
        log_direct(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation: eventModeUsed = true, but this "
                   "FMU has no Event Mode (hasEventMode = false)");
        return NULL;
    }
    if (!resourcePath || !*resourcePath) {
        log_direct(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation: resourcePath is NULL: this FMU "
                   "reads its model from resources/");
        return NULL;
    }
    Layer *L = calloc(1, sizeof *L);
    if (!L) return NULL;
    L->env = instanceEnvironment;
    L->log = logMessage;
    /* resourcePath is a plain path that ends with a separator; the core joins names with '/' */
    size_t n = strlen(resourcePath);
    char *resources = malloc(n + 1);
    if (!resources) return free(L), NULL;
    memcpy(resources, resourcePath, n + 1);
    while (n > 1 && resources[n - 1] == '/') resources[--n] = '\0';
    Instance *c = core_instantiate(fname, instanceName ? instanceName : "", instantiationToken ? instantiationToken : "",
                                   resources, log_fmi3, L, loggingOn != fmi3False);
    free(resources);
    if (!c) return free(L), NULL;
    core3_mode(c);
    if (nRequiredIntermediateVariables > 0)
        core_log_status(c, ST_WARNING, "%s: %zu requiredIntermediateVariables ignored: this FMU provides no "
                        "intermediate update (providesIntermediateUpdate = false)", fname,
                        nRequiredIntermediateVariables);
    return c;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    log_direct(logMessage, instanceEnvironment, "fmi3InstantiateModelExchange: this FMU supports co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    log_direct(logMessage, instanceEnvironment, "fmi3InstantiateScheduledExecution: this FMU supports co-simulation "
               "only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Instance *c = (Instance *)instance;
    if (!c) return;
    Layer *layer = core_log_env(c);
    core_free(c);
    free(layer->held);
    free(layer);
}

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    INSTANCE();
    if (nCategories > 0 && !categories) return FAIL("fmi3SetDebugLogging: categories is NULL");
    for (size_t i = 0; i < nCategories; i++)
        if (!categories[i]) return FAIL("fmi3SetDebugLogging: categories[%zu] is NULL", i);
    return finish(c, core_set_debug_logging(c, "fmi3SetDebugLogging", loggingOn != fmi3False, nCategories,
                                            categories));
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    INSTANCE();
    const char *fname = "fmi3EnterInitializationMode";
    int st = core_setup_experiment(c, fname, toleranceDefined != fmi3False, tolerance, startTime,
                                   stopTimeDefined != fmi3False, stopTime);
    if (st != ST_OK) return finish(c, st);
    return finish(c, core_enter_initialization(c, fname));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    INSTANCE();
    return finish(c, core_exit_initialization(c, "fmi3ExitInitializationMode"));
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    INSTANCE();
    return finish(c, core_terminate(c, "fmi3Terminate"));
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    INSTANCE();
    return finish(c, core_reset(c, "fmi3Reset"));
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    INSTANCE();
    return finish(c, core3_enter_configuration(c, "fmi3EnterConfigurationMode"));
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    INSTANCE();
    return finish(c, core3_exit_configuration(c, "fmi3ExitConfigurationMode"));
}

/* ------------------------------------------------------------------ get and set */
#define GETSET(T, CTYPE, get_fn, set_fn)                                                                    \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],                \
                          size_t nValueReferences, CTYPE values[], size_t nValues) {                        \
        INSTANCE();                                                                                         \
        return finish(c, get_fn(c, "fmi3Get" #T, valueReferences, nValueReferences, values, nValues));      \
    }                                                                                                       \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],                \
                          size_t nValueReferences, const CTYPE values[], size_t nValues) {                  \
        INSTANCE();                                                                                         \
        return finish(c, set_fn(c, "fmi3Set" #T, valueReferences, nValueReferences, values, nValues));      \
    }

GETSET(Float64, fmi3Float64, core3_get_float64, core3_set_float64)
GETSET(Int32, fmi3Int32, core3_get_int32, core3_set_int32)
GETSET(UInt64, fmi3UInt64, core3_get_uint64, core3_set_uint64)
GETSET(String, fmi3String, core3_get_string, core3_set_string)

/* the types this FMU has no variable of */
static fmi3Status no_such_type(Instance *c, const char *fname, const char *type, const fmi3ValueReference vr[],
                               size_t nvr) {
    if (nvr == 0) return fmi3OK;
    if (!vr) return FAIL("%s: valueReferences is NULL", fname);
    return FAIL("%s: value reference %u is not a %s variable: this FMU has none", fname, vr[0], type);
}

#define NONE(T, CTYPE)                                                                                      \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],                \
                          size_t nValueReferences, CTYPE values[], size_t nValues) {                        \
        INSTANCE();                                                                                         \
        (void)values, (void)nValues;                                                                        \
        return no_such_type(c, "fmi3Get" #T, #T, valueReferences, nValueReferences);                        \
    }                                                                                                       \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],                \
                          size_t nValueReferences, const CTYPE values[], size_t nValues) {                  \
        INSTANCE();                                                                                         \
        (void)values, (void)nValues;                                                                        \
        return no_such_type(c, "fmi3Set" #T, #T, valueReferences, nValueReferences);                        \
    }

NONE(Float32, fmi3Float32)
NONE(Int8, fmi3Int8)
NONE(UInt8, fmi3UInt8)
NONE(Int16, fmi3Int16)
NONE(UInt16, fmi3UInt16)
NONE(UInt32, fmi3UInt32)
NONE(Int64, fmi3Int64)
NONE(Boolean, fmi3Boolean)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    INSTANCE();
    (void)valueSizes, (void)values, (void)nValues;
    return no_such_type(c, "fmi3GetBinary", "Binary", valueReferences, nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    INSTANCE();
    (void)valueSizes, (void)values, (void)nValues;
    return no_such_type(c, "fmi3SetBinary", "Binary", valueReferences, nValueReferences);
}

/* ------------------------------------------------------------------ FMU state */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    INSTANCE();
    if (!FMUState) return FAIL("fmi3GetFMUState: FMUState is NULL");
    return finish(c, core_get_state(c, "fmi3GetFMUState", (FmuState **)FMUState));
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    INSTANCE();
    return finish(c, core_set_state(c, "fmi3SetFMUState", (FmuState *)FMUState));
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    INSTANCE();
    if (!FMUState || !*FMUState) return fmi3OK;
    return finish(c, core_free_state(c, "fmi3FreeFMUState", (FmuState **)FMUState));
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    INSTANCE();
    if (!size) return FAIL("fmi3SerializedFMUStateSize: size is NULL");
    return finish(c, core_state_size(c, "fmi3SerializedFMUStateSize", (FmuState *)FMUState, size));
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    INSTANCE();
    if (size > 0 && !serializedState) return FAIL("fmi3SerializeFMUState: serializedState is NULL");
    return finish(c, core_serialize_state(c, "fmi3SerializeFMUState", (FmuState *)FMUState, serializedState, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    INSTANCE();
    if (!FMUState || (size > 0 && !serializedState))
        return FAIL("fmi3DeserializeFMUState: serializedState or FMUState is NULL");
    return finish(c, core_deserialize_state(c, "fmi3DeserializeFMUState", serializedState, size,
                                            (FmuState **)FMUState));
}

/* ------------------------------------------------------------------ co-simulation */
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    INSTANCE();
    (void)noSetFMUStatePriorToCurrentPoint;
    const char *fname = "fmi3DoStep";
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return FAIL("%s: an output argument (eventHandlingNeeded, terminateSimulation, earlyReturn, "
                    "lastSuccessfulTime) is NULL", fname);
    *eventHandlingNeeded = *terminateSimulation = *earlyReturn = fmi3False;
    Layer *L = core_log_env(c);
    L->stepping = 1;
    int st = core_do_step(c, fname, currentCommunicationPoint, communicationStepSize);
    L->stepping = 0;
    int terminated = 0;
    double t = currentCommunicationPoint;
    if (st <= ST_DISCARD) {
        core_terminated(c, fname, &terminated);
        core_last_successful_time(c, fname, &t);
    }
    *lastSuccessfulTime = t;
    if (st == ST_DISCARD && terminated) { /* the step failed: the last converged state is kept */
        *terminateSimulation = fmi3True;
        st = ST_ERROR;
    }
    if (L->held) { /* the reason, with the status the step returns */
        char *text = L->held;
        L->held = NULL;
        log_fmi3(L, "", st, st == ST_ERROR ? "logStatusError" : "logStatusDiscard", text);
        free(text);
    }
    return finish(c, st); /* a discard that changed nothing (an input not finite) stays a discard */
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    INSTANCE();
    (void)valueReferences, (void)nValueReferences, (void)orders, (void)values, (void)nValues;
    return FAIL("fmi3GetOutputDerivatives: not provided (maxOutputDerivativeOrder = 0)");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    INSTANCE();
    (void)valueReference, (void)nDependencies;
    return FAIL("fmi3GetNumberOfVariableDependencies: not provided (providesPerElementDependencies = false)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    INSTANCE();
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents;
    (void)dependencyKinds, (void)nDependencies;
    return FAIL("fmi3GetVariableDependencies: not provided (providesPerElementDependencies = false)");
}

#define U __attribute__((unused))
#define DERIVATIVE(fn, flag)                                                                                 \
    fmi3Status fn(fmi3Instance instance, U const fmi3ValueReference unknowns[], U size_t nUnknowns,          \
                  U const fmi3ValueReference knowns[], U size_t nKnowns, U const fmi3Float64 seed[],         \
                  U size_t nSeed, U fmi3Float64 sensitivity[], U size_t nSensitivity) {                      \
        INSTANCE();                                                                                          \
        return FAIL("%s: not provided (%s = false)", #fn, flag);                                             \
    }

DERIVATIVE(fmi3GetDirectionalDerivative, "providesDirectionalDerivatives")
DERIVATIVE(fmi3GetAdjointDerivative, "providesAdjointDerivatives")

/* ------------------------------------------------------------------ Event Mode, clocks, model exchange: none */
#define NEVER(fn, why, ...)                                                                                  \
    fmi3Status fn(fmi3Instance instance, __VA_ARGS__) {                                                      \
        INSTANCE();                                                                                          \
        return FAIL("%s: not allowed: %s", #fn, why);                                                        \
    }

#define NEVER0(fn, why)                                                                                      \
    fmi3Status fn(fmi3Instance instance) {                                                                   \
        INSTANCE();                                                                                          \
        return FAIL("%s: not allowed: %s", #fn, why);                                                        \
    }

#define NO_EVENTS "this FMU has no Event Mode (hasEventMode = false)"
#define NO_CLOCKS "this FMU has no clocks"
#define CS_ONLY "this FMU supports co-simulation only"
NEVER0(fmi3EnterEventMode, NO_EVENTS)
NEVER0(fmi3EnterStepMode, NO_EVENTS)
NEVER0(fmi3EvaluateDiscreteStates, NO_EVENTS)
NEVER(fmi3UpdateDiscreteStates, NO_EVENTS, U fmi3Boolean *a, U fmi3Boolean *b, U fmi3Boolean *d, U fmi3Boolean *e,
      U fmi3Boolean *f, U fmi3Float64 *g)
NEVER(fmi3GetClock, NO_CLOCKS, U const fmi3ValueReference v[], U size_t n, U fmi3Clock values[])
NEVER(fmi3SetClock, NO_CLOCKS, U const fmi3ValueReference v[], U size_t n, U const fmi3Clock values[])
NEVER(fmi3GetIntervalDecimal, NO_CLOCKS, U const fmi3ValueReference v[], U size_t n, U fmi3Float64 i[],
      U fmi3IntervalQualifier q[])
NEVER(fmi3GetIntervalFraction, NO_CLOCKS, U const fmi3ValueReference v[], U size_t n, U fmi3UInt64 cnt[],
      U fmi3UInt64 r[], U fmi3IntervalQualifier q[])
NEVER(fmi3GetShiftDecimal, NO_CLOCKS, U const fmi3ValueReference v[], U size_t n, U fmi3Float64 s[])
NEVER(fmi3GetShiftFraction, NO_CLOCKS, U const fmi3ValueReference v[], U size_t n, U fmi3UInt64 cnt[],
      U fmi3UInt64 r[])
NEVER(fmi3SetIntervalDecimal, NO_CLOCKS, U const fmi3ValueReference v[], U size_t n, U const fmi3Float64 i[])
NEVER(fmi3SetIntervalFraction, NO_CLOCKS, U const fmi3ValueReference v[], U size_t n, U const fmi3UInt64 cnt[],
      U const fmi3UInt64 r[])
NEVER(fmi3SetShiftDecimal, NO_CLOCKS, U const fmi3ValueReference v[], U size_t n, U const fmi3Float64 s[])
NEVER(fmi3SetShiftFraction, NO_CLOCKS, U const fmi3ValueReference v[], U size_t n, U const fmi3UInt64 cnt[],
      U const fmi3UInt64 r[])
NEVER(fmi3ActivateModelPartition, NO_CLOCKS, U fmi3ValueReference clockReference, U fmi3Float64 activationTime)
NEVER0(fmi3EnterContinuousTimeMode, CS_ONLY)
NEVER(fmi3CompletedIntegratorStep, CS_ONLY, U fmi3Boolean a, U fmi3Boolean *b, U fmi3Boolean *d)
NEVER(fmi3SetTime, CS_ONLY, U fmi3Float64 t)
NEVER(fmi3SetContinuousStates, CS_ONLY, U const fmi3Float64 x[], U size_t n)
NEVER(fmi3GetContinuousStateDerivatives, CS_ONLY, U fmi3Float64 d[], U size_t n)
NEVER(fmi3GetEventIndicators, CS_ONLY, U fmi3Float64 z[], U size_t n)
NEVER(fmi3GetContinuousStates, CS_ONLY, U fmi3Float64 x[], U size_t n)
NEVER(fmi3GetNominalsOfContinuousStates, CS_ONLY, U fmi3Float64 x[], U size_t n)
NEVER(fmi3GetNumberOfEventIndicators, CS_ONLY, U size_t *n)
NEVER(fmi3GetNumberOfContinuousStates, CS_ONLY, U size_t *n)
