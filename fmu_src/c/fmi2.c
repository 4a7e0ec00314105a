/*
 * fmi2.c - the FMI 2.0 co-simulation layer of the cms-ancf-fmu binaries (replaces pythonfmu's
 * libpythonfmu-export.so): every fmi2* function, over the model-agnostic core (core.c) and the Python
 * link (python_link.c). The build (fmu_src/packaging/binary.py) compiles the three into
 * binaries/linux64/<modelIdentifier>.so:
 *
 *     cc -O2 -fPIC -shared -fvisibility=hidden -I<FMI 2.0 headers> core.c python_link.c fmi2.c -o <id>.so \
 *        -ldl -pthread
 *
 * The binary holds no model: every FMI call goes to the instance's Python Binding (fmu_src/runtime/), which
 * returns a status. This layer checks each call against the FMI 2.0 state machine (a call in the wrong
 * state is fmi2Error and changes nothing) and the pointers it gets; fmi2Fatal only when Python itself
 * fails. Once a host interpreter has finalized, fmi2Terminate, fmi2FreeFMUstate and fmi2FreeInstance only
 * free C memory and return fmi2OK; any other call is fmi2Fatal.
 *
 * Logging: a message is passed as the logger's format with every '%' doubled and no arguments, so it is
 * never interpreted as a printf directive, and a logger that does not format prints it unchanged unless it
 * contains '%'. The logger is called after the GIL is released.
 */
#define _GNU_SOURCE
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "fmi2Functions.h"

#include "core.h"
#include "python_link.h"

/* The host's logger (the instance's callbacks are its layer data). */
static void log_fmi2(Instance *c, int status, const char *category, const char *text) {
    const fmi2CallbackFunctions *cb = c->layer;
    if (!cb->logger) return;
    size_t n = 0;
    for (const char *p = text; *p; p++) n += (*p == '%') ? 2 : 1;
    char *fmt = malloc(n + 1);
    if (!fmt) return;
    char *q = fmt;
    for (const char *p = text; *p; p++) {
        *q++ = *p;
        if (*p == '%') *q++ = '%';
    }
    *q = '\0';
    cb->logger(cb->componentEnvironment, c->name, (fmi2Status)status, category, fmt);
    free(fmt);
}

/* A call in a state that does not allow it: fmi2Error, and what to do next. */
static fmi2Status refuse(Instance *c, const char *fname, int mask) {
    bad_state(c, fname, mask);
    if (c->state == S_ERROR)
        queue_fmt(c, ST_ERROR, "%s: the instance is in the error state after an earlier fmi2Error: call "
                  "fmi2Reset, fmi2SetFMUstate or fmi2FreeInstance", fname);
    flush_msgs(c);
    return fmi2Error;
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

#define BEGIN(fname, mask)                                           \
    Instance *c = (Instance *)comp;                                  \
    const char *FNAME = fname;                                       \
    if (!c) return fmi2Error;                                        \
    if (c->state == S_FATAL) return fmi2Fatal;                       \
    if (!(c->state & (mask))) return refuse(c, FNAME, (mask));       \
    PyGILState_STATE gil_;                                           \
    (void)gil_

#define TAKE_GIL() \
    if (!gil_take(c, FNAME, &gil_)) return fmi2Fatal

/* ------------------------------------------------------------------ common functions */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

/* The checks and the Python half of fmi2Instantiate; 1: done (the messages are queued either way). */
static int instantiate(Instance *c, fmi2Type fmuType, fmi2String fmuGUID, fmi2String fmuResourceLocation,
                       int visible, int logging_on) {
    char err[2048];
    Config cfg;
    char *resources = NULL;
    int ok = 0;
    if (fmuType != fmi2CoSimulation) {
        queue_fmt(c, ST_ERROR, "fmi2Instantiate: this FMU supports co-simulation only (fmuType = %d)", (int)fmuType);
    } else if (!(resources = uri_to_path(fmuResourceLocation))) {
        queue_fmt(c, ST_ERROR, "fmi2Instantiate: fmuResourceLocation %s%s%s is not a local file URI or path",
                  fmuResourceLocation ? "'" : "", fmuResourceLocation ? fmuResourceLocation : "NULL",
                  fmuResourceLocation ? "'" : "");
    } else if (!config_read(resources, &cfg, err, sizeof err)) {
        queue_fmt(c, ST_ERROR, "fmi2Instantiate: %s", err);
    } else {
        if (fmuGUID && cfg.guid && strcmp(fmuGUID, cfg.guid) != 0) {
            queue_fmt(c, ST_ERROR, "fmi2Instantiate: GUID %s does not match this FMU's %s "
                      "(modelDescription.xml and resources/ come from different builds)", fmuGUID, cfg.guid);
        } else if (!python_ensure(&cfg, err, sizeof err)) {
            queue_fmt(c, ST_ERROR, "fmi2Instantiate: %s", err);
        } else {
            PyGILState_STATE g = py.GILEnsure();
            ok = instantiate_python(c, "fmi2Instantiate", &cfg, resources, visible, logging_on);
            if (!ok) release_refs(c);
            gil_give(c, g);
        }
        config_free(&cfg);
    }
    free(resources);
    return ok;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    if (!functions) return NULL;
    fmi2CallbackFunctions *cb = malloc(sizeof *cb);
    if (!cb) return NULL;
    *cb = *functions;
    Instance *c = instance_new(instanceName, log_fmi2, cb);
    if (!c) {
        free(cb);
        return NULL;
    }
    if (!instantiate(c, fmuType, fmuGUID, fmuResourceLocation, visible != fmi2False, loggingOn != fmi2False)) {
        instance_free(c);
        return NULL;
    }
    flush_msgs(c);
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (!c) return;
    if (c->binding && python_alive()) {
        PyGILState_STATE g = py.GILEnsure();
        release_refs(c);
        py.ErrClear();
        py.GILRelease(g);
    }
    instance_free(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    BEGIN("fmi2SetDebugLogging", S_ANY);
    if (nCategories > 0 && !categories) return c_error(c, "%s: categories is NULL", FNAME);
    for (size_t i = 0; i < nCategories; i++)
        if (!categories[i]) return c_error(c, "%s: categories[%zu] is NULL", FNAME, i);
    TAKE_GIL();
    PyObject *cats = py.TupleNew((Py_ssize_t)nCategories);
    for (size_t i = 0; cats && i < nCategories; i++) {
        PyObject *s = py.UnicodeFromString(categories[i]);
        if (!s) {
            py.DecRef(cats);
            cats = NULL;
            break;
        }
        py.TupleSetItem(cats, (Py_ssize_t)i, s);
    }
    fmi2Status st;
    if (!cats) {
        py.ErrClear();
        st = c_error(c, "%s: a category name is not valid UTF-8", FNAME);
    } else {
        st = call_status(c, FNAME, "set_debug_logging", NULL,
                         tuple(2, py.LongFromLong(loggingOn != fmi2False), cats));
    }
    gil_give(c, gil_);
    return st;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    BEGIN("fmi2SetupExperiment", S_INSTANTIATED);
    TAKE_GIL();
    fmi2Status st = call_status(c, FNAME, "setup_experiment", NULL,
                                tuple(5, py.LongFromLong(toleranceDefined != fmi2False), py.FloatFromDouble(tolerance),
                                      py.FloatFromDouble(startTime), py.LongFromLong(stopTimeDefined != fmi2False),
                                      py.FloatFromDouble(stopTime)));
    gil_give(c, gil_);
    return st;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    BEGIN("fmi2EnterInitializationMode", S_INSTANTIATED);
    return simple_call(c, FNAME, "enter_initialization_mode", S_INIT);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    BEGIN("fmi2ExitInitializationMode", S_INIT);
    return simple_call(c, FNAME, "exit_initialization_mode", S_STEP);
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    BEGIN("fmi2Terminate", S_STEP);
    if (!python_alive()) { /* the host's interpreter has ended (a tool's destructors at exit): nothing to do */
        c->state = S_TERMINATED;
        return fmi2OK;
    }
    return simple_call(c, FNAME, "terminate", S_TERMINATED);
}

fmi2Status fmi2Reset(fmi2Component comp) {
    BEGIN("fmi2Reset", S_ANY);
    return simple_call(c, FNAME, "reset", S_INSTANTIATED);
}

/* ------------------------------------------------------------------ get and set */
#define GETTER(fn, TYPE, tag)                                                                  \
    fmi2Status fn(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, TYPE value[]) { \
        BEGIN(#fn, S_GET);                                                                     \
        if (nvr == 0) return fmi2OK;                                                           \
        if (!vr || !value) return c_error(c, "%s: vr or value is NULL", FNAME);                \
        TAKE_GIL();                                                                            \
        fmi2Status st = get_values(c, FNAME, tag, vr, nvr, value);                              \
        gil_give(c, gil_);                                                                     \
        return st;                                                                             \
    }

#define SETTER(fn, TYPE, tag)                                                                        \
    fmi2Status fn(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const TYPE value[]) { \
        BEGIN(#fn, S_SET);                                                                           \
        if (nvr == 0) return fmi2OK;                                                                 \
        if (!vr || !value) return c_error(c, "%s: vr or value is NULL", FNAME);                      \
        TAKE_GIL();                                                                                  \
        fmi2Status st = set_values(c, FNAME, tag, vr, nvr, value);                                    \
        gil_give(c, gil_);                                                                           \
        return st;                                                                                   \
    }

GETTER(fmi2GetReal, fmi2Real, T_REAL)
GETTER(fmi2GetInteger, fmi2Integer, T_INTEGER)
GETTER(fmi2GetBoolean, fmi2Boolean, T_BOOLEAN)
GETTER(fmi2GetString, fmi2String, T_STRING)
SETTER(fmi2SetReal, fmi2Real, T_REAL)
SETTER(fmi2SetInteger, fmi2Integer, T_INTEGER)
SETTER(fmi2SetBoolean, fmi2Boolean, T_BOOLEAN)
SETTER(fmi2SetString, fmi2String, T_STRING)

/* ------------------------------------------------------------------ FMU state */
fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    BEGIN("fmi2GetFMUstate", S_ANY);
    if (!FMUstate) return c_error(c, "%s: FMUstate is NULL", FNAME);
    TAKE_GIL();
    PyObject *handle;
    fmi2Status st = call_pair(c, FNAME, "get_fmu_state", NULL, &handle);
    if (st == fmi2OK) {
        if (*FMUstate && state_known((PyObject *)*FMUstate)) drop_state((PyObject *)*FMUstate);
        if (state_add(handle)) {
            *FMUstate = handle;
        } else {
            py.DecRef(handle);
            queue_fmt(c, fmi2Error, "%s: out of memory", FNAME);
            st = fmi2Error;
        }
    }
    gil_give(c, gil_);
    return st;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate) {
    BEGIN("fmi2SetFMUstate", S_ANY);
    if (!FMUstate || !state_known((PyObject *)FMUstate))
        return c_error(c, "%s: %p is not an FMU state from fmi2GetFMUstate or fmi2DeSerializeFMUstate of this "
                       "FMU (or it was freed)", FNAME, (void *)FMUstate);
    TAKE_GIL();
    py.IncRef((PyObject *)FMUstate);
    PyObject *phase;
    fmi2Status st = call_pair(c, FNAME, "set_fmu_state", tuple(1, (PyObject *)FMUstate), &phase);
    if (st == fmi2OK) {
        long bits = py.LongAsLong(phase);
        if (bits == S_INSTANTIATED || bits == S_INIT || bits == S_STEP || bits == S_TERMINATED || bits == S_ERROR)
            c->state = (int)bits;
        py.DecRef(phase);
        py.ErrClear();
    }
    gil_give(c, gil_);
    return st;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    BEGIN("fmi2FreeFMUstate", S_ANY);
    if (!FMUstate || !*FMUstate) return fmi2OK;
    if (!python_alive()) { /* the interpreter has ended: the state's memory went with it */
        state_remove((PyObject *)*FMUstate);
        *FMUstate = NULL;
        return fmi2OK;
    }
    if (!state_known((PyObject *)*FMUstate))
        return c_error(c, "%s: %p is not an FMU state of this FMU (or it was freed already)", FNAME, *FMUstate);
    TAKE_GIL();
    if (c->ser_state == (PyObject *)*FMUstate) {
        xdecref(c->ser_bytes);
        c->ser_bytes = NULL;
        c->ser_state = NULL;
    }
    drop_state((PyObject *)*FMUstate);
    *FMUstate = NULL;
    gil_give(c, gil_);
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t *size) {
    BEGIN("fmi2SerializedFMUstateSize", S_ANY);
    if (!size) return c_error(c, "%s: size is NULL", FNAME);
    if (!FMUstate || !state_known((PyObject *)FMUstate))
        return c_error(c, "%s: %p is not an FMU state of this FMU", FNAME, (void *)FMUstate);
    TAKE_GIL();
    fmi2Status st = serialized(c, FNAME, (PyObject *)FMUstate);
    if (st == fmi2OK) *size = (size_t)py.BytesSize(c->ser_bytes);
    gil_give(c, gil_);
    return st;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    BEGIN("fmi2SerializeFMUstate", S_ANY);
    if (!FMUstate || !state_known((PyObject *)FMUstate))
        return c_error(c, "%s: %p is not an FMU state of this FMU", FNAME, (void *)FMUstate);
    if (size > 0 && !serializedState) return c_error(c, "%s: serializedState is NULL", FNAME);
    TAKE_GIL();
    fmi2Status st = serialized(c, FNAME, (PyObject *)FMUstate);
    if (st == fmi2OK) {
        size_t n = (size_t)py.BytesSize(c->ser_bytes);
        if (size < n) {
            queue_fmt(c, fmi2Error, "%s: the buffer has %zu bytes, the state needs %zu (fmi2SerializedFMUstateSize)",
                      FNAME, size, n);
            st = fmi2Error;
        } else {
            memcpy(serializedState, py.BytesAsString(c->ser_bytes), n);
        }
    }
    gil_give(c, gil_);
    return st;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    BEGIN("fmi2DeSerializeFMUstate", S_ANY);
    if (!FMUstate || (size > 0 && !serializedState))
        return c_error(c, "%s: serializedState or FMUstate is NULL", FNAME);
    TAKE_GIL();
    PyObject *handle;
    fmi2Status st = call_pair(c, FNAME, "deserialize_fmu_state",
                              tuple(1, py.BytesFromStringAndSize(serializedState, (Py_ssize_t)size)), &handle);
    if (st == fmi2OK) {
        if (*FMUstate && state_known((PyObject *)*FMUstate)) drop_state((PyObject *)*FMUstate);
        if (state_add(handle)) {
            *FMUstate = handle;
        } else {
            py.DecRef(handle);
            st = fmi2Error;
        }
    }
    gil_give(c, gil_);
    return st;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    BEGIN("fmi2GetDirectionalDerivative", S_ANY);
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return c_error(c, "%s: not provided (providesDirectionalDerivative = false)", FNAME);
}

/* ------------------------------------------------------------------ co-simulation */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    BEGIN("fmi2SetRealInputDerivatives", S_SET);
    if (nvr == 0) return fmi2OK;
    if (!vr || !order || !value) return c_error(c, "%s: vr, order or value is NULL", FNAME);
    TAKE_GIL();
    PyObject *vrs = vr_tuple(vr, nvr), *orders = py.TupleNew((Py_ssize_t)nvr), *values = py.TupleNew((Py_ssize_t)nvr);
    for (size_t i = 0; orders && values && i < nvr; i++) {
        py.TupleSetItem(orders, (Py_ssize_t)i, py.LongFromLong(order[i]));
        py.TupleSetItem(values, (Py_ssize_t)i, py.FloatFromDouble(value[i]));
    }
    fmi2Status st;
    if (!vrs || !orders || !values || py.ErrOccurred()) {
        xdecref(vrs);
        xdecref(orders);
        xdecref(values);
        st = fatal(c, FNAME);
    } else {
        st = call_status(c, FNAME, "set_real_input_derivatives", c->m_ders, tuple(3, vrs, orders, values));
    }
    gil_give(c, gil_);
    return st;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    BEGIN("fmi2GetRealOutputDerivatives", S_ANY);
    (void)vr, (void)nvr, (void)order, (void)value;
    return c_error(c, "%s: output derivatives are not provided (maxOutputDerivativeOrder = 0)", FNAME);
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    BEGIN("fmi2DoStep", S_STEP);
    (void)noSetFMUStatePriorToCurrentPoint;
    TAKE_GIL();
    fmi2Status st = call_status(c, FNAME, "do_step", c->m_do_step,
                                tuple(2, py.FloatFromDouble(currentCommunicationPoint),
                                      py.FloatFromDouble(communicationStepSize)));
    gil_give(c, gil_);
    return st;
}

fmi2Status fmi2CancelStep(fmi2Component comp) {
    BEGIN("fmi2CancelStep", S_ANY);
    return c_error(c, "%s: there is no step to cancel: fmi2DoStep computes synchronously and never returns "
                   "fmi2Pending", FNAME);
}

static fmi2Status no_status(Instance *c, const char *fname, fmi2StatusKind s) {
    static const char *kinds[] = {"fmi2DoStepStatus", "fmi2PendingStatus", "fmi2LastSuccessfulTime", "fmi2Terminated"};
    queue_fmt(c, fmi2Discard, "%s: no value for %s (fmi2DoStep never returns fmi2Pending; the time is "
              "fmi2GetRealStatus(fmi2LastSuccessfulTime), fmi2Terminated is fmi2GetBooleanStatus)", fname,
              (unsigned)s < 4 ? kinds[s] : "this status kind");
    flush_msgs(c);
    return fmi2Discard;
}

/* the status getters with no value of any kind */
#define NO_STATUS(fn, TYPE)                                                  \
    fmi2Status fn(fmi2Component comp, const fmi2StatusKind s, TYPE *value) { \
        BEGIN(#fn, S_STEP | S_TERMINATED);                                   \
        (void)value;                                                         \
        return no_status(c, FNAME, s);                                       \
    }

NO_STATUS(fmi2GetStatus, fmi2Status)
NO_STATUS(fmi2GetIntegerStatus, fmi2Integer)
NO_STATUS(fmi2GetStringStatus, fmi2String)

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    BEGIN("fmi2GetRealStatus", S_STEP | S_TERMINATED);
    if (s != fmi2LastSuccessfulTime) return no_status(c, FNAME, s);
    if (!value) return c_error(c, "%s: value is NULL", FNAME);
    TAKE_GIL();
    PyObject *t;
    fmi2Status st = call_pair(c, FNAME, "last_successful_time", NULL, &t);
    if (st == fmi2OK) {
        *value = py.FloatAsDouble(t);
        py.DecRef(t);
    }
    gil_give(c, gil_);
    return st;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value) {
    BEGIN("fmi2GetBooleanStatus", S_STEP | S_TERMINATED);
    if (s != fmi2Terminated) return no_status(c, FNAME, s);
    if (!value) return c_error(c, "%s: value is NULL", FNAME);
    *value = fmi2False; /* the FMU never asks to end the simulation */
    return fmi2OK;
}

/* ------------------------------------------------------------------ model exchange: not supported */
#define NOT_ME(fname)                                                                          \
    Instance *c = (Instance *)comp;                                                            \
    if (!c) return fmi2Error;                                                                  \
    return c_error(c, "%s: this FMU supports co-simulation only (no model exchange)", fname)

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

/* the model-exchange functions on an array of values */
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
