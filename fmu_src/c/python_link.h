/*
 * python_link.h - the link between a binary and the FMU's Python runtime (fmu_src/runtime/): the CPython
 * C API resolved with dlsym, starting or joining the interpreter, the GIL, and calling the runtime's
 * Binding object of an instance. No FMI version here: values are plain C types (double, int, const char *),
 * statuses the ST_* numbers of core.h.
 */
#ifndef ANCF_FMU_PYTHON_LINK_H
#define ANCF_FMU_PYTHON_LINK_H

#include <sys/types.h>
#include <wchar.h>

#include "core.h"

#define ENV_PYTHON "ANCF_FMU_PYTHON"
#define ENTRY_FUNCTION "_fmi2_instantiate"
#define ERROR_STATE 13 /* binding: an error, and the instance is now in the error state */

typedef ssize_t Py_ssize_t;
typedef int PyGILState_STATE;

typedef struct {
    int (*IsInitialized)(void);
    int (*IsFinalizing)(void); /* optional: Py_IsFinalizing (3.13+) or _Py_IsFinalizing */
    void (*InitializeEx)(int);
    void (*SetPythonHome)(const wchar_t *); /* optional (removed in Python 3.13) */
    wchar_t *(*DecodeLocale)(const char *, size_t *);
    const char *(*GetVersion)(void);
    void *(*EvalSaveThread)(void);
    PyGILState_STATE (*GILEnsure)(void);
    void (*GILRelease)(PyGILState_STATE);
    PyObject *(*ImportModule)(const char *);
    PyObject *(*GetAttrString)(PyObject *, const char *);
    PyObject *(*CallObject)(PyObject *, PyObject *);
    void (*IncRef)(PyObject *);
    void (*DecRef)(PyObject *);
    PyObject *(*TupleNew)(Py_ssize_t);
    int (*TupleSetItem)(PyObject *, Py_ssize_t, PyObject *);
    PyObject *(*TupleGetItem)(PyObject *, Py_ssize_t);
    Py_ssize_t (*TupleSize)(PyObject *);
    Py_ssize_t (*ListSize)(PyObject *);
    int (*ListInsert)(PyObject *, Py_ssize_t, PyObject *);
    PyObject *(*SysGetObject)(const char *);
    PyObject *(*FloatFromDouble)(double);
    double (*FloatAsDouble)(PyObject *);
    PyObject *(*LongFromLong)(long);
    long (*LongAsLong)(PyObject *);
    PyObject *(*UnicodeFromString)(const char *);
    PyObject *(*UnicodeDecodeFSDefault)(const char *);
    const char *(*UnicodeAsUTF8)(PyObject *);
    char *(*BytesAsString)(PyObject *);
    Py_ssize_t (*BytesSize)(PyObject *);
    PyObject *(*BytesFromStringAndSize)(const char *, Py_ssize_t);
    PyObject *(*ErrOccurred)(void);
    void (*ErrFetch)(PyObject **, PyObject **, PyObject **);
    void (*ErrNormalize)(PyObject **, PyObject **, PyObject **);
    void (*ErrClear)(void);
    PyObject *(*ObjectStr)(PyObject *);
} PyApi;

extern PyApi py; /* filled once by python_ensure */

/* ------------------------------------------------------------------ the interpreter */
/* Start or join the interpreter for an FMU built for Python cfg->version. 0 and ``err`` on failure. */
int python_ensure(const Config *cfg, char *err, size_t n_err);
/* Python can be used: it runs and is not finalizing (a thread that takes the GIL then may hang forever). */
int python_alive(void);
/* Take the GIL for a call of ``c``; 0 (the instance is then fatal, the message delivered) if Python is gone. */
int gil_take(Instance *c, const char *fname, PyGILState_STATE *g);
/* Move the binding's log messages to the instance, release the GIL, deliver the messages. */
void gil_give(Instance *c, PyGILState_STATE g);

/* ------------------------------------------------------------------ calling the binding (GIL held) */
void xdecref(PyObject *o);
/* Python failed underneath the binding: ST_FATAL for this instance. */
int fatal(Instance *c, const char *fname);
/* A status from the binding -> the status of the call, updating the instance state. */
int status_of(Instance *c, PyObject *status_obj, const char *fname);
/* binding.<method>(*args) (``fn``: its bound method, or NULL to look it up); ``args`` is consumed, may be NULL. */
PyObject *call(Instance *c, const char *method, PyObject *fn, PyObject *args);
/* call() whose result is a status: the status of the call. */
int call_status(Instance *c, const char *fname, const char *method, PyObject *fn, PyObject *args);
/* binding.<method>(args) -> (status, object): a new reference to object on ST_OK */
int call_pair(Instance *c, const char *fname, const char *method, PyObject *args, PyObject **obj);
/* A life-cycle call without arguments that moves the instance to ``next`` on success (takes the GIL). */
int simple_call(Instance *c, const char *fname, const char *method, int next);
/* A tuple of ``n`` new references (stolen; NULL items make it NULL). */
PyObject *tuple(int n, ...);
PyObject *vr_tuple(const unsigned int vr[], size_t nvr);

/* The Python half of instantiation (GIL held): import the runtime, create the Binding. 1: done. */
int instantiate_python(Instance *c, const char *fname, const Config *cfg, const char *resources, int visible,
                       int logging_on);
/* Free the binding and every reference the instance holds (GIL held). */
void release_refs(Instance *c);

/* value kinds, with the C type of their values: double, int, int (0 or 1), const char * */
enum { T_REAL, T_INTEGER, T_BOOLEAN, T_STRING };
int get_values(Instance *c, const char *fname, int type, const unsigned int vr[], size_t nvr, void *out);
int set_values(Instance *c, const char *fname, int type, const unsigned int vr[], size_t nvr, const void *in);

/* FMU states (GIL held): release one handed out; the serialized bytes of one (cached in c->ser_bytes) */
void drop_state(PyObject *s);
int serialized(Instance *c, const char *fname, PyObject *state);

#endif
