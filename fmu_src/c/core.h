/*
 * core.h - the model-agnostic core of the cms-ancf-fmu binaries: instances, their state machine, the
 * message queue and logging, the FMU states handed out, the FMU's configuration file.
 *
 * Nothing here knows an FMI version: statuses are the numbers FMI 2.0 and FMI 3.0 share (OK 0 .. Fatal 4),
 * and the FMI layer (fmi2.c) delivers messages to its host through the instance's ``log`` function.
 */
#ifndef ANCF_FMU_CORE_H
#define ANCF_FMU_CORE_H

#include <stddef.h>

/* statuses: the same numbers in FMI 2.0 (fmi2Status) and FMI 3.0 (fmi3Status) */
enum { ST_OK = 0, ST_WARNING = 1, ST_DISCARD = 2, ST_ERROR = 3, ST_FATAL = 4 };

/* instance states, as bits (fmu_src/runtime/status.py: PHASE_BITS uses the same values) */
enum { S_INSTANTIATED = 1, S_INIT = 2, S_STEP = 4, S_TERMINATED = 16, S_ERROR = 32, S_FATAL = 64 };
#define S_ANY (S_INSTANTIATED | S_INIT | S_STEP | S_TERMINATED | S_ERROR)
#define S_GET (S_INIT | S_STEP | S_TERMINATED | S_ERROR)
#define S_SET (S_INSTANTIATED | S_INIT | S_STEP)

typedef struct _object PyObject; /* opaque here: the Python link (python_link.c) owns these objects */

typedef struct {
    int status;
    char *category;
    char *text;
} Msg;

typedef struct Instance Instance;

/* Deliver one message to the host (the FMI layer's logger); called without the GIL. */
typedef void (*LogFn)(Instance *c, int status, const char *category, const char *text);

struct Instance {
    char *name;
    int state;
    LogFn log;
    void *layer;                                             /* the FMI layer's data (malloc'd; freed with c) */
    PyObject *binding, *queue;                               /* Binding, and its log queue (a list) */
    PyObject *m_do_step, *m_get_real, *m_set_real, *m_ders;  /* bound methods of the hot calls */
    PyObject *strings;                                       /* owns the strings of the last string get */
    PyObject *ser_state, *ser_bytes;                         /* last serialized state and its bytes */
    Msg *msgs;
    size_t n_msgs, cap_msgs;
};

char *str_dup(const char *s);

/* A new instance in the instantiated state (NULL when out of memory; ``layer`` is then not freed). */
Instance *instance_new(const char *name, LogFn log, void *layer);
/* Deliver the queued messages and free the C memory (the Python objects must be released before). */
void instance_free(Instance *c);

/* ------------------------------------------------------------------ messages */
void queue_msg(Instance *c, int status, const char *category, const char *text);
void queue_fmt(Instance *c, int status, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
const char *status_category(int status);
/* Deliver the queued messages to the host (never with the GIL held). */
void flush_msgs(Instance *c);
/* Log an error and deliver it: returns ST_ERROR. */
int c_error(Instance *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* ------------------------------------------------------------------ the state machine */
const char *state_name(int state);
/* Queue the error of a call not allowed in the instance's state (``mask``: the states that allow it);
 * returns ST_ERROR. The FMI layer adds what to do next and delivers the messages. */
int bad_state(Instance *c, const char *fname, int mask);

/* ------------------------------------------------------------------ FMU states handed to the host */
int state_known(PyObject *s);
int state_add(PyObject *s);
int state_remove(PyObject *s);

/* ------------------------------------------------------------------ resources/fmu_python.cfg */
#define CONFIG_FILE "fmu_python.cfg"

typedef struct {
    char *guid, *version, *libpython, *home, *module;
} Config;

int config_read(const char *resources, Config *cfg, char *err, size_t n_err);
void config_free(Config *cfg);

#endif
