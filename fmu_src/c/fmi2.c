/*
 * fmi2.c - the FMI 2.0 co-simulation layer over the core (core.h): every fmi2* function, translating FMI 2.0
 * types, status kinds and the resource URI; the core does the rest (phases, values, steps, states, logging).
 *
 * Logging: a message is passed to the host's logger as its format with every '%' doubled and no arguments,
 * so it is never interpreted as a printf directive; a logger that does not format shows '%%'.
 */
#define _GNU_SOURCE
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "fmi2Functions.h"

#include "core.h"

typedef struct {
    fmi2CallbackFunctions cb;
} Layer;

static void log_fmi2(void *env, const char *instance, int status, const char *category, const char *text) {
    const fmi2CallbackFunctions *cb = env;
    if (!cb->logger) return;
    size_t n = 0;
    for (const char *p = text; *p; p++) n += (*p == '%') ? 2 : 1;
    char *fmt = malloc(n + 1), *q = fmt;
    if (!fmt) return;
    for (const char *p = text; *p; p++) {
        *q++ = *p;
        if (*p == '%') *q++ = '%';
    }
    *q = '\0';
    cb->logger(cb->componentEnvironment, instance, (fmi2Status)status, category, fmt);
    free(fmt);
}

/* fmuResourceLocation (file:///path, file:/path, file://localhost/path, or a plain path) -> a path */
static char *uri_to_path(const char *uri) {
    if (!uri) return NULL;
    const char *p = uri;
    if (strncasecmp(p, "file:", 5) == 0) {
        p += 5;
        if (strncmp(p, "///", 3) == 0) p += 2;
        else if (strncasecmp(p, "//localhost/", 12) == 0) p += 11;
        else if (strncmp(p, "//", 2) == 0) return NULL; /* a remote host */
    }
    char *out = malloc(strlen(p) + 1), *q = out;
    if (!out) return NULL;
    for (; *p; p++) {
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0}, *end;
            long v = strtol(hex, &end, 16);
            if (*end == '\0') {
                *q++ = (char)v;
                p += 2;
                continue;
            }
        }
        *q++ = *p;
    }
    *q = '\0';
    while (q > out + 1 && q[-1] == '/') *--q = '\0';
    return out;
}

#define INSTANCE()                                                  \
    Instance *c = (Instance *)comp;                                 \
    if (!c) return fmi2Error;                                       \
    if (core_is_fatal(c)) return fmi2Fatal

/* ------------------------------------------------------------------ common functions */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)visible;
    if (!functions) return NULL;
    Layer *layer = malloc(sizeof *layer);
    if (!layer) return NULL;
    layer->cb = *functions;
    const char *name = instanceName ? instanceName : "";
    char *resources = uri_to_path(fmuResourceLocation);
    Instance *c = NULL;
    if (fmuType != fmi2CoSimulation) {
        log_fmi2(&layer->cb, name, fmi2Error, "logStatusError",
                 "fmi2Instantiate: this FMU supports co-simulation only (fmuType is not fmi2CoSimulation)");
    } else if (!resources) {
        log_fmi2(&layer->cb, name, fmi2Error, "logStatusError",
                 "fmi2Instantiate: fmuResourceLocation is not a local file URI or path");
    } else {
        c = core_instantiate("fmi2Instantiate", name, fmuGUID, resources, log_fmi2, &layer->cb, loggingOn != fmi2False);
    }
    free(resources);
    if (!c) free(layer);
    return c; /* the layer (its callbacks) lives as the instance's logger environment until fmi2FreeInstance */
}

void fmi2FreeInstance(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (!c) return;
    void *layer = core_log_env(c);
    core_free(c);
    free(layer);
}

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    INSTANCE();
    if (nCategories > 0 && !categories) return core_error(c, "fmi2SetDebugLogging: categories is NULL");
    for (size_t i = 0; i < nCategories; i++)
        if (!categories[i]) return core_error(c, "fmi2SetDebugLogging: categories[%zu] is NULL", i);
    return core_set_debug_logging(c, "fmi2SetDebugLogging", loggingOn != fmi2False, nCategories, categories);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    INSTANCE();
    return core_setup_experiment(c, "fmi2SetupExperiment", toleranceDefined != fmi2False, tolerance, startTime,
                                 stopTimeDefined != fmi2False, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    INSTANCE();
    return core_enter_initialization(c, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    INSTANCE();
    return core_exit_initialization(c, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    INSTANCE();
    return core_terminate(c, "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component comp) {
    INSTANCE();
    return core_reset(c, "fmi2Reset");
}

/* ------------------------------------------------------------------ get and set */
#define GETTER(fn, TYPE, core_fn)                                                                 \
    fmi2Status fn(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, TYPE value[]) { \
        INSTANCE();                                                                               \
        return core_fn(c, #fn, vr, nvr, value);                                                   \
    }

#define SETTER(fn, TYPE, core_fn)                                                                       \
    fmi2Status fn(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const TYPE value[]) { \
        INSTANCE();                                                                                     \
        return core_fn(c, #fn, vr, nvr, value);                                                         \
    }

GETTER(fmi2GetReal, fmi2Real, core_get_real)
GETTER(fmi2GetInteger, fmi2Integer, core_get_int)
GETTER(fmi2GetBoolean, fmi2Boolean, core_get_bool)
GETTER(fmi2GetString, fmi2String, core_get_string)
SETTER(fmi2SetReal, fmi2Real, core_set_real)
SETTER(fmi2SetInteger, fmi2Integer, core_set_int)
SETTER(fmi2SetBoolean, fmi2Boolean, core_set_bool)
SETTER(fmi2SetString, fmi2String, core_set_string)

/* ------------------------------------------------------------------ FMU state */
fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    INSTANCE();
    return core_get_state(c, "fmi2GetFMUstate", (FmuState **)FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate) {
    INSTANCE();
    return core_set_state(c, "fmi2SetFMUstate", (FmuState *)FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    INSTANCE();
    return core_free_state(c, "fmi2FreeFMUstate", (FmuState **)FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t *size) {
    INSTANCE();
    return core_state_size(c, "fmi2SerializedFMUstateSize", (FmuState *)FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    INSTANCE();
    return core_serialize_state(c, "fmi2SerializeFMUstate", (FmuState *)FMUstate, (uint8_t *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    INSTANCE();
    return core_deserialize_state(c, "fmi2DeSerializeFMUstate", (const uint8_t *)serializedState, size,
                                  (FmuState **)FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    INSTANCE();
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return core_error(c, "fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative = false)");
}

/* ------------------------------------------------------------------ co-simulation */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    INSTANCE();
    return core_set_input_derivatives(c, "fmi2SetRealInputDerivatives", vr, nvr, order, value);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    INSTANCE();
    (void)vr, (void)nvr, (void)order, (void)value;
    return core_error(c, "fmi2GetRealOutputDerivatives: output derivatives are not provided "
                      "(maxOutputDerivativeOrder = 0)");
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    INSTANCE();
    (void)noSetFMUStatePriorToCurrentPoint;
    return core_do_step(c, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component comp) {
    INSTANCE();
    return core_error(c, "fmi2CancelStep: there is no step to cancel: fmi2DoStep computes synchronously and never "
                      "returns fmi2Pending");
}

static fmi2Status no_status(Instance *c, const char *fname, fmi2StatusKind s) {
    static const char *kinds[] = {"fmi2DoStepStatus", "fmi2PendingStatus", "fmi2LastSuccessfulTime", "fmi2Terminated"};
    return core_log_status(c, ST_DISCARD, "%s: no value for %s (fmi2DoStep never returns fmi2Pending; the time is "
                           "fmi2GetRealStatus(fmi2LastSuccessfulTime), fmi2Terminated is fmi2GetBooleanStatus)",
                           fname, (unsigned)s < 4 ? kinds[s] : "this status kind");
}

/* the status getters with no value of any kind */
#define NO_STATUS(fn, TYPE)                                                  \
    fmi2Status fn(fmi2Component comp, const fmi2StatusKind s, TYPE *value) { \
        INSTANCE();                                                          \
        (void)value;                                                         \
        return no_status(c, #fn, s);                                         \
    }

NO_STATUS(fmi2GetStatus, fmi2Status)
NO_STATUS(fmi2GetIntegerStatus, fmi2Integer)
NO_STATUS(fmi2GetStringStatus, fmi2String)

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    INSTANCE();
    if (s != fmi2LastSuccessfulTime) return no_status(c, "fmi2GetRealStatus", s);
    if (!value) return core_error(c, "fmi2GetRealStatus: value is NULL");
    return core_last_successful_time(c, "fmi2GetRealStatus", value);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value) {
    INSTANCE();
    if (s != fmi2Terminated) return no_status(c, "fmi2GetBooleanStatus", s);
    if (!value) return core_error(c, "fmi2GetBooleanStatus: value is NULL");
    int terminated = 0;
    fmi2Status st = core_terminated(c, "fmi2GetBooleanStatus", &terminated);
    *value = terminated ? fmi2True : fmi2False;
    return st;
}

/* ------------------------------------------------------------------ model exchange: not supported */
#define NOT_ME(fname)                                                                               \
    Instance *c = (Instance *)comp;                                                                 \
    if (!c) return fmi2Error;                                                                       \
    return core_error(c, "%s: this FMU supports co-simulation only (no model exchange)", fname)

fmi2Status fmi2EnterEventMode(fmi2Component comp) { NOT_ME("fmi2EnterEventMode"); }

fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *fmi2eventInfo) {
    (void)fmi2eventInfo;
    NOT_ME("fmi2NewDiscreteStates");
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp) { NOT_ME("fmi2EnterContinuousTimeMode"); }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    NOT_ME("fmi2CompletedIntegratorStep");
}

fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real time) {
    (void)time;
    NOT_ME("fmi2SetTime");
}

#define NOT_ME_ARRAY(fn, TYPE)                                   \
    fmi2Status fn(fmi2Component comp, TYPE values[], size_t n) { \
        (void)values, (void)n;                                   \
        NOT_ME(#fn);                                             \
    }

NOT_ME_ARRAY(fmi2SetContinuousStates, const fmi2Real)
NOT_ME_ARRAY(fmi2GetDerivatives, fmi2Real)
NOT_ME_ARRAY(fmi2GetEventIndicators, fmi2Real)
NOT_ME_ARRAY(fmi2GetContinuousStates, fmi2Real)
NOT_ME_ARRAY(fmi2GetNominalsOfContinuousStates, fmi2Real)
