/*
 * python_link.c - the FMU's Python runtime, seen from C: the C API by dlsym, starting or joining the
 * interpreter, the GIL, and calling the instance's Binding (fmu_src/runtime/binding.py), which returns a
 * status for every call.
 *
 *   - No link against libpython, no Python headers: the functions of the C API used here are resolved
 *     with dlsym, so one binary serves any CPython 3 (the FMU itself is tied to the major.minor that built it).
 *   - If the process already has an interpreter (fmpy, libcosimpy, any Python tool), its symbols are
 *     found with dlsym(RTLD_DEFAULT, ...) and the binary joins it (PyGILState_Ensure/Release around every
 *     call). Otherwise it dlopens the libpython recorded in resources/fmu_python.cfg (RTLD_NOW |
 *     RTLD_GLOBAL), or the one named by the environment variable ANCF_FMU_PYTHON, initializes it once
 *     (Py_InitializeEx(0): no signal handlers), and releases the GIL.
 *   - The interpreter is never finalized, and there is no destructor: nothing runs at process exit, so
 *     nothing can touch memory that the exit handlers have freed. Python is touched only while
 *     Py_IsInitialized() holds and the interpreter is not finalizing (a host interpreter that has
 *     finalized is left alone: the FMI layer then only frees C memory at terminate and free, and reports
 *     any other call as fatal).
 *   - A Python major.minor other than the one recorded is an error with a message.
 *   - Fatal only when Python itself fails (an exception escaped the binding, or the interpreter is gone).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "python_link.h"

PyApi py;

static pthread_mutex_t py_lock = PTHREAD_MUTEX_INITIALIZER;
static int py_ready = 0;         /* the table above is filled and an interpreter runs */
static int py_started = 0;       /* this binary started that interpreter (a C host) */
static char py_version[16] = ""; /* major.minor of that interpreter */


/* ------------------------------------------------------------------ starting or joining Python */
#define SYM(field, name)                                                                             \
    do {                                                                                             \
        *(void **)(&py.field) = dlsym(h, name);                                                      \
        if (!py.field) {                                                                             \
            snprintf(err, n_err, "the Python library %s has no symbol %s (not a CPython 3 library?)", \
                     where, name);                                                                   \
            return 0;                                                                                \
        }                                                                                            \
    } while (0)

/* The Python library to use: the host's (RTLD_DEFAULT), else the one the environment or the configuration
 * names, dlopened. 0 and ``err`` on failure. */
static int python_open(const Config *cfg, void **h, const char **where, int *from_env, char *err, size_t n_err) {
    const char *env = getenv(ENV_PYTHON);
    *where = "of the host process";
    *from_env = 0;
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized")) {
        *h = RTLD_DEFAULT; /* the host has a Python: use (and join) it */
        return 1;
    }
    const char *path = (env && *env) ? env : cfg->libpython;
    *from_env = env && *env;
    if (!path || !*path) {
        snprintf(err, n_err,
                 "no Python library to load: the Python %s that built this FMU has no shared libpython. "
                 "Set %s to the path of a shared libpython%s (with numpy and scipy installed for it)",
                 cfg->version, ENV_PYTHON, cfg->version);
        return 0;
    }
    *h = dlopen(path, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE);
    if (!*h) {
        snprintf(err, n_err,
                 "cannot load Python: dlopen(\"%s\") failed: %s. Set %s to the shared library of a "
                 "Python %s that has numpy and scipy (find it with: python%s -c \"import sysconfig, os; "
                 "print(os.path.join(sysconfig.get_config_var('LIBDIR'), "
                 "sysconfig.get_config_var('INSTSONAME')))\")",
                 path, dlerror(), ENV_PYTHON, cfg->version, cfg->version);
        return 0;
    }
    *where = path;
    return 1;
}

/* The C API from the library ``h`` into ``py``. 0 and ``err`` if a symbol is missing. */
static int python_symbols(void *h, const char *where, char *err, size_t n_err) {
    SYM(IsInitialized, "Py_IsInitialized");
    SYM(InitializeEx, "Py_InitializeEx");
    SYM(DecodeLocale, "Py_DecodeLocale");
    SYM(GetVersion, "Py_GetVersion");
    SYM(EvalSaveThread, "PyEval_SaveThread");
    SYM(GILEnsure, "PyGILState_Ensure");
    SYM(GILRelease, "PyGILState_Release");
    SYM(ImportModule, "PyImport_ImportModule");
    SYM(GetAttrString, "PyObject_GetAttrString");
    SYM(CallObject, "PyObject_CallObject");
    SYM(IncRef, "Py_IncRef");
    SYM(DecRef, "Py_DecRef");
    SYM(TupleNew, "PyTuple_New");
    SYM(TupleSetItem, "PyTuple_SetItem");
    SYM(TupleGetItem, "PyTuple_GetItem");
    SYM(TupleSize, "PyTuple_Size");
    SYM(ListSize, "PyList_Size");
    SYM(ListInsert, "PyList_Insert");
    SYM(SysGetObject, "PySys_GetObject");
    SYM(FloatFromDouble, "PyFloat_FromDouble");
    SYM(FloatAsDouble, "PyFloat_AsDouble");
    SYM(LongFromLong, "PyLong_FromLong");
    SYM(LongAsLong, "PyLong_AsLong");
    SYM(UnicodeFromString, "PyUnicode_FromString");
    SYM(UnicodeDecodeFSDefault, "PyUnicode_DecodeFSDefault");
    SYM(UnicodeAsUTF8, "PyUnicode_AsUTF8");
    SYM(BytesAsString, "PyBytes_AsString");
    SYM(BytesSize, "PyBytes_Size");
    SYM(BytesFromStringAndSize, "PyBytes_FromStringAndSize");
    SYM(ErrOccurred, "PyErr_Occurred");
    SYM(ErrFetch, "PyErr_Fetch");
    SYM(ErrNormalize, "PyErr_NormalizeException");
    SYM(ErrClear, "PyErr_Clear");
    SYM(ObjectStr, "PyObject_Str");
    *(void **)(&py.SetPythonHome) = dlsym(h, "Py_SetPythonHome");
    *(void **)(&py.IsFinalizing) = dlsym(h, "Py_IsFinalizing");
    if (!py.IsFinalizing) *(void **)(&py.IsFinalizing) = dlsym(h, "_Py_IsFinalizing");
    return 1;
}

/* py_version: the library's major.minor; 0 and ``err`` if it is not the one that built the FMU. */
static int python_version_matches(const Config *cfg, int host, const char *where, char *err, size_t n_err) {
    /* "3.11.7 (main, ...)" -> "3.11" */
    const char *v = py.GetVersion();
    size_t i = 0;
    int dots = 0;
    while (v[i] && v[i] != ' ' && i + 1 < sizeof py_version) {
        if (v[i] == '.' && ++dots == 2) break;
        py_version[i] = v[i];
        i++;
    }
    py_version[i] = '\0';
    if (strcmp(py_version, cfg->version) == 0) return 1;
    snprintf(err, n_err,
             "this FMU was built for Python %s, but the Python %s is %s: the bundled code, numpy and "
             "scipy need the Python minor version that built the FMU. %s",
             cfg->version, host ? "running in this process" : where, py_version,
             host ? "Load it in a process that runs that Python, or rebuild the FMU with "
                    "this one (python build_fmu.py)."
                  : "Set " ENV_PYTHON " to a libpython of that version.");
    py_version[0] = '\0';
    return 0;
}

/* Start the interpreter unless one runs (a C host); it then runs without the GIL held. */
static int python_start(const Config *cfg, int from_env, const char *where, char *err, size_t n_err) {
    if (py.IsInitialized()) return 1;
    if (!from_env && cfg->home && *cfg->home && py.SetPythonHome) {
        wchar_t *home = py.DecodeLocale(cfg->home, NULL); /* kept for the life of the process */
        if (home) py.SetPythonHome(home);
    }
    py.InitializeEx(0);
    if (!py.IsInitialized()) {
        snprintf(err, n_err, "Py_InitializeEx failed for the Python library %s", where);
        return 0;
    }
    py.EvalSaveThread(); /* release the GIL; every FMI call takes it with PyGILState_Ensure */
    py_started = 1;
    return 1;
}

static int python_load(const Config *cfg, char *err, size_t n_err) {
    void *h = NULL;
    const char *where;
    int from_env;
    if (!python_open(cfg, &h, &where, &from_env, err, n_err) || !python_symbols(h, where, err, n_err) ||
        !python_version_matches(cfg, h == RTLD_DEFAULT, where, err, n_err) ||
        !python_start(cfg, from_env, where, err, n_err))
        return 0;
    py_ready = 1;
    return 1;
}

int python_ensure(const Config *cfg, char *err, size_t n_err) {
    pthread_mutex_lock(&py_lock);
    int ok;
    if (!py_ready) {
        ok = python_load(cfg, err, n_err);
    } else if (strcmp(py_version, cfg->version) != 0) {
        snprintf(err, n_err,
                 "this FMU was built for Python %s, but this process runs Python %s (another FMU started "
                 "or joined it); rebuild the FMU with that Python",
                 cfg->version, py_version);
        ok = 0;
    } else {
        ok = 1;
    }
    pthread_mutex_unlock(&py_lock);
    return ok;
}

int python_alive(void) {
    return py_ready && py.IsInitialized() && !(py.IsFinalizing && py.IsFinalizing());
}

/* ------------------------------------------------------------------ the GIL and the binding's messages */
void xdecref(PyObject *o) {
    if (o) py.DecRef(o);
}

/* The pending Python exception as a queued message. */
static void queue_pyerr(Instance *c, int status, const char *context) {
    PyObject *type = NULL, *value = NULL, *tb = NULL;
    py.ErrFetch(&type, &value, &tb);
    if (type) py.ErrNormalize(&type, &value, &tb);
    PyObject *name = type ? py.GetAttrString(type, "__name__") : NULL;
    const char *type_text = name ? py.UnicodeAsUTF8(name) : NULL;
    if (!type_text) py.ErrClear();
    PyObject *str = value ? py.ObjectStr(value) : NULL;
    const char *value_text = str ? py.UnicodeAsUTF8(str) : NULL;
    if (!value_text) py.ErrClear();
    queue_fmt(c, status, "%s: %s: %s", context, type_text ? type_text : "Python error", value_text ? value_text : "");
    xdecref(str);
    xdecref(name);
    xdecref(type);
    xdecref(value);
    xdecref(tb);
}

int fatal(Instance *c, const char *fname) {
    if (py.ErrOccurred()) queue_pyerr(c, ST_FATAL, fname);
    else queue_fmt(c, ST_FATAL, "%s: the FMU's Python side returned an invalid result", fname);
    c->state = S_FATAL;
    return ST_FATAL;
}

int gil_take(Instance *c, const char *fname, PyGILState_STATE *g) {
    if (!python_alive()) {
        queue_fmt(c, ST_FATAL, "%s: the Python interpreter of this process is no longer running", fname);
        c->state = S_FATAL;
        flush_msgs(c);
        return 0;
    }
    *g = py.GILEnsure();
    return 1;
}

/* Move the binding's queued log messages to the instance (GIL held). */
static void drain(Instance *c) {
    if (!c->queue || py.ListSize(c->queue) <= 0) return;
    PyObject *fn = py.GetAttrString(c->binding, "pop_messages");
    PyObject *r = fn ? py.CallObject(fn, NULL) : NULL;
    xdecref(fn);
    if (!r) {
        queue_pyerr(c, ST_ERROR, "logging");
        return;
    }
    Py_ssize_t n = py.TupleSize(r);
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *item = py.TupleGetItem(r, i);
        PyObject *s = item ? py.TupleGetItem(item, 0) : NULL;
        PyObject *cat = item ? py.TupleGetItem(item, 1) : NULL;
        PyObject *text = item ? py.TupleGetItem(item, 2) : NULL;
        if (!s || !cat || !text) break;
        long status = py.LongAsLong(s);
        const char *cat_text = py.UnicodeAsUTF8(cat);
        const char *msg_text = cat_text ? py.UnicodeAsUTF8(text) : NULL;
        if (!msg_text) {
            py.ErrClear();
            msg_text = "(a log message that is not valid UTF-8)";
            cat_text = status_category((int)status);
        }
        queue_msg(c, (int)status, cat_text, msg_text);
    }
    py.ErrClear();
    py.DecRef(r);
}

void gil_give(Instance *c, PyGILState_STATE g) {
    drain(c);
    py.GILRelease(g);
    flush_msgs(c);
}

/* ------------------------------------------------------------------ calling the binding */
int status_of(Instance *c, PyObject *status_obj, const char *fname) {
    long s = status_obj ? py.LongAsLong(status_obj) : -1;
    if (s == ERROR_STATE) {
        c->state = S_ERROR;
        return ST_ERROR;
    }
    if (s < ST_OK || s > ST_FATAL) return fatal(c, fname);
    if (s == ST_FATAL) c->state = S_FATAL;
    return (int)s;
}

PyObject *call(Instance *c, const char *method, PyObject *fn, PyObject *args) {
    if (py.ErrOccurred()) { /* building the arguments failed (out of memory): do not call */
        xdecref(args);
        return NULL;
    }
    PyObject *f = fn ? fn : py.GetAttrString(c->binding, method);
    PyObject *r = f ? py.CallObject(f, args) : NULL;
    if (!fn) xdecref(f);
    xdecref(args);
    return r;
}

int call_status(Instance *c, const char *fname, const char *method, PyObject *fn, PyObject *args) {
    PyObject *r = call(c, method, fn, args);
    int st = r ? status_of(c, r, fname) : fatal(c, fname);
    xdecref(r);
    return st;
}

int call_pair(Instance *c, const char *fname, const char *method, PyObject *args, PyObject **obj) {
    *obj = NULL;
    PyObject *r = call(c, method, NULL, args);
    if (!r) return fatal(c, fname);
    PyObject *s = py.TupleGetItem(r, 0), *o = py.TupleGetItem(r, 1);
    int st = s ? status_of(c, s, fname) : fatal(c, fname);
    if (st == ST_OK) {
        if (!o) {
            st = fatal(c, fname);
        } else {
            py.IncRef(o);
            *obj = o;
        }
    }
    py.DecRef(r);
    return st;
}

int simple_call(Instance *c, const char *fname, const char *method, int next) {
    PyGILState_STATE g;
    if (!gil_take(c, fname, &g)) return ST_FATAL;
    int st = call_status(c, fname, method, NULL, NULL);
    if (st <= ST_WARNING) c->state = next;
    gil_give(c, g);
    return st;
}

PyObject *tuple(int n, ...) {
    va_list ap;
    PyObject *t = py.TupleNew(n);
    va_start(ap, n);
    for (int i = 0; i < n; i++) {
        PyObject *item = va_arg(ap, PyObject *);
        if (!t || !item) {
            xdecref(item);
            continue;
        }
        py.TupleSetItem(t, i, item); /* steals item */
    }
    va_end(ap);
    if (t && py.ErrOccurred()) {
        py.DecRef(t);
        t = NULL;
    }
    return t;
}

PyObject *vr_tuple(const unsigned int vr[], size_t nvr) {
    PyObject *t = py.TupleNew((Py_ssize_t)nvr);
    for (size_t i = 0; t && i < nvr; i++) {
        PyObject *v = py.LongFromLong((long)vr[i]);
        if (!v) {
            py.DecRef(t);
            return NULL;
        }
        py.TupleSetItem(t, (Py_ssize_t)i, v);
    }
    return t;
}

/* ------------------------------------------------------------------ an instance's binding */
/* Import the runtime's entry module and call its entry function (GIL held): its (status, object), or NULL. */
static PyObject *call_entry(Instance *c, const char *fname, const Config *cfg, const char *resources, int visible,
                            int logging_on) {
    char context[160];
    PyObject *path = py.SysGetObject("path"); /* borrowed */
    PyObject *res = py.UnicodeDecodeFSDefault(resources);
    if (!path || !res || py.ListInsert(path, 0, res) != 0) {
        xdecref(res);
        snprintf(context, sizeof context, "%s: sys.path", fname);
        fatal(c, context);
        return NULL;
    }
    PyObject *module = py.ImportModule(cfg->module);
    if (!module) {
        snprintf(context, sizeof context, "%s: cannot import the FMU's Python module", fname);
        queue_pyerr(c, ST_ERROR, context);
        PyObject *rm = py.GetAttrString(path, "remove");
        PyObject *args = tuple(1, res);
        PyObject *r = (rm && args) ? py.CallObject(rm, args) : NULL;
        xdecref(args);
        xdecref(rm);
        xdecref(r);
        py.ErrClear();
        return NULL;
    }
    PyObject *entry = py.GetAttrString(module, ENTRY_FUNCTION);
    py.DecRef(module);
    PyObject *args = tuple(5, py.UnicodeFromString(c->name), res, py.LongFromLong(logging_on),
                           py.LongFromLong(visible), py.LongFromLong(py_started));
    PyObject *r = (entry && args) ? py.CallObject(entry, args) : NULL;
    xdecref(entry);
    xdecref(args);
    if (!r) fatal(c, fname);
    return r;
}

int instantiate_python(Instance *c, const char *fname, const Config *cfg, const char *resources, int visible,
                       int logging_on) {
    PyObject *r = call_entry(c, fname, cfg, resources, visible, logging_on);
    if (!r) return 0;
    PyObject *s = py.TupleGetItem(r, 0), *obj = py.TupleGetItem(r, 1);
    long status = s ? py.LongAsLong(s) : -1;
    if (status != ST_OK || !obj) {
        const char *text = obj ? py.UnicodeAsUTF8(obj) : NULL;
        if (!text) py.ErrClear();
        char failed[160];
        snprintf(failed, sizeof failed, "%s failed", fname);
        queue_msg(c, ST_ERROR, "logStatusError", text ? text : failed);
        py.DecRef(r);
        return 0;
    }
    py.IncRef(obj);
    c->binding = obj;
    py.DecRef(r);
    c->queue = py.GetAttrString(obj, "log_queue");
    c->m_do_step = py.GetAttrString(obj, "do_step");
    c->m_get_real = py.GetAttrString(obj, "get_real");
    c->m_set_real = py.GetAttrString(obj, "set_real");
    c->m_ders = py.GetAttrString(obj, "set_real_input_derivatives");
    if (!c->queue || !c->m_do_step || !c->m_get_real || !c->m_set_real || !c->m_ders) {
        char context[160];
        snprintf(context, sizeof context, "%s: the binding", fname);
        fatal(c, context);
        return 0;
    }
    return 1;
}

void release_refs(Instance *c) {
    xdecref(c->m_do_step);
    xdecref(c->m_get_real);
    xdecref(c->m_set_real);
    xdecref(c->m_ders);
    xdecref(c->strings);
    xdecref(c->ser_bytes);
    xdecref(c->queue);
    if (c->binding) {
        PyObject *r = call(c, "free", NULL, NULL);
        if (!r) py.ErrClear();
        xdecref(r);
        py.DecRef(c->binding);
    }
    c->m_do_step = c->m_get_real = c->m_set_real = c->m_ders = NULL;
    c->strings = c->ser_bytes = c->queue = c->binding = NULL;
    c->ser_state = NULL;
}

/* ------------------------------------------------------------------ values */
int get_values(Instance *c, const char *fname, int type, const unsigned int vr[], size_t nvr, void *out) {
    static const char *methods[] = {"get_real", "get_integer", "get_boolean", "get_string"};
    PyObject *vrs = vr_tuple(vr, nvr);
    if (!vrs) return fatal(c, fname);
    PyObject *r = call(c, methods[type], type == T_REAL ? c->m_get_real : NULL, tuple(1, vrs));
    if (!r) return fatal(c, fname);
    PyObject *s = py.TupleGetItem(r, 0), *values = py.TupleGetItem(r, 1);
    int st = s ? status_of(c, s, fname) : fatal(c, fname);
    if (st == ST_OK) {
        if (!values || py.TupleSize(values) != (Py_ssize_t)nvr) {
            st = fatal(c, fname);
        } else {
            for (size_t i = 0; i < nvr; i++) {
                PyObject *v = py.TupleGetItem(values, (Py_ssize_t)i);
                if (type == T_REAL) ((double *)out)[i] = py.FloatAsDouble(v);
                else if (type == T_INTEGER) ((int *)out)[i] = (int)py.LongAsLong(v);
                else if (type == T_BOOLEAN) ((int *)out)[i] = py.LongAsLong(v) ? 1 : 0;
                else ((const char **)out)[i] = py.BytesAsString(v);
            }
            if (py.ErrOccurred()) {
                st = fatal(c, fname);
            } else if (type == T_STRING) { /* the strings stay valid until the next string get */
                xdecref(c->strings);
                py.IncRef(values);
                c->strings = values;
            }
        }
    }
    py.DecRef(r);
    return st;
}

int set_values(Instance *c, const char *fname, int type, const unsigned int vr[], size_t nvr, const void *in) {
    static const char *methods[] = {"set_real", "set_integer", "set_boolean", "set_string"};
    PyObject *vrs = vr_tuple(vr, nvr);
    PyObject *values = vrs ? py.TupleNew((Py_ssize_t)nvr) : NULL;
    for (size_t i = 0; values && i < nvr; i++) {
        PyObject *v;
        if (type == T_REAL) v = py.FloatFromDouble(((const double *)in)[i]);
        else if (type == T_INTEGER) v = py.LongFromLong(((const int *)in)[i]);
        else if (type == T_BOOLEAN) v = py.LongFromLong(((const int *)in)[i] != 0);
        else {
            const char *text = ((const char *const *)in)[i];
            if (!text) {
                xdecref(vrs);
                py.DecRef(values);
                return c_error(c, "%s: value[%zu] is NULL; nothing was set", fname, i);
            }
            v = py.UnicodeFromString(text);
            if (!v) {
                py.ErrClear();
                xdecref(vrs);
                py.DecRef(values);
                return c_error(c, "%s: value[%zu] is not valid UTF-8; nothing was set", fname, i);
            }
        }
        if (!v) {
            py.DecRef(values);
            values = NULL;
            break;
        }
        py.TupleSetItem(values, (Py_ssize_t)i, v);
    }
    if (!values) {
        xdecref(vrs);
        return fatal(c, fname);
    }
    return call_status(c, fname, methods[type], type == T_REAL ? c->m_set_real : NULL, tuple(2, vrs, values));
}

/* ------------------------------------------------------------------ FMU states */
void drop_state(PyObject *s) {
    if (state_remove(s)) py.DecRef(s);
}

int serialized(Instance *c, const char *fname, PyObject *state) {
    if (c->ser_state == state && c->ser_bytes) return ST_OK;
    xdecref(c->ser_bytes);
    c->ser_bytes = NULL;
    c->ser_state = NULL;
    py.IncRef(state);
    PyObject *bytes;
    int st = call_pair(c, fname, "serialize_fmu_state", tuple(1, state), &bytes);
    if (st == ST_OK) {
        c->ser_bytes = bytes;
        c->ser_state = state;
    }
    return st;
}
