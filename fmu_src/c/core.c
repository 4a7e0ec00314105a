/*
 * core.c - instances, the state machine, the message queue, the FMU states handed out, the configuration.
 *
 * State machine: instantiated, initialization mode, step mode, terminated, error (and fatal). The FMI layer
 * checks every call against the states that allow it; a call in the wrong state is an error that changes
 * nothing (bad_state).
 *
 * Logging: messages are queued while the GIL is held and delivered to the host's logger after it is
 * released (flush_msgs). Messages with status Warning or worse always reach the logger; OK messages only
 * when logging is on (the Python binding filters them).
 */
#define _GNU_SOURCE
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core.h"

char *str_dup(const char *s) {
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d) memcpy(d, s, n);
    return d;
}

Instance *instance_new(const char *name, LogFn log, void *layer) {
    Instance *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->name = str_dup(name ? name : "");
    c->state = S_INSTANTIATED;
    c->log = log;
    if (!c->name) {
        free(c);
        return NULL;
    }
    c->layer = layer;
    return c;
}

void instance_free(Instance *c) {
    flush_msgs(c);
    free(c->msgs);
    free(c->name);
    free(c->layer);
    free(c);
}

/* ------------------------------------------------------------------ messages */
void queue_msg(Instance *c, int status, const char *category, const char *text) {
    if (c->n_msgs == c->cap_msgs) {
        size_t cap = c->cap_msgs ? 2 * c->cap_msgs : 8;
        Msg *m = realloc(c->msgs, cap * sizeof *m);
        if (!m) return;
        c->msgs = m;
        c->cap_msgs = cap;
    }
    Msg *m = &c->msgs[c->n_msgs];
    m->status = status;
    m->category = str_dup(category ? category : "logAll");
    m->text = str_dup(text ? text : "");
    if (m->category && m->text) {
        c->n_msgs++;
    } else {
        free(m->category);
        free(m->text);
    }
}

const char *status_category(int status) {
    switch (status) {
    case ST_WARNING: return "logStatusWarning";
    case ST_DISCARD: return "logStatusDiscard";
    case ST_ERROR: return "logStatusError";
    case ST_FATAL: return "logStatusFatal";
    default: return "logAll";
    }
}

void queue_fmt(Instance *c, int status, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(NULL, 0, fmt, ap);
    va_end(ap);
    if (n < 0) return;
    char *buf = malloc((size_t)n + 1);
    if (!buf) return;
    va_start(ap, fmt);
    vsnprintf(buf, (size_t)n + 1, fmt, ap);
    va_end(ap);
    queue_msg(c, status, status_category(status), buf);
    free(buf);
}

void flush_msgs(Instance *c) {
    for (size_t i = 0; i < c->n_msgs; i++) {
        Msg *m = &c->msgs[i];
        if (c->log) c->log(c, m->status, m->category, m->text);
        free(m->category);
        free(m->text);
    }
    c->n_msgs = 0;
}

int c_error(Instance *c, const char *fmt, ...) {
    va_list ap;
    char buf[1024];
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    queue_msg(c, ST_ERROR, "logStatusError", buf);
    flush_msgs(c);
    return ST_ERROR;
}

/* ------------------------------------------------------------------ the state machine */
const char *state_name(int state) {
    switch (state) {
    case S_INSTANTIATED: return "instantiated";
    case S_INIT: return "initialization mode";
    case S_STEP: return "step mode";
    case S_TERMINATED: return "terminated";
    case S_ERROR: return "error";
    default: return "fatal";
    }
}

int bad_state(Instance *c, const char *fname, int mask) {
    char allowed[160] = "";
    const int all[] = {S_INSTANTIATED, S_INIT, S_STEP, S_TERMINATED, S_ERROR};
    for (size_t i = 0; i < sizeof all / sizeof all[0]; i++) {
        if (mask & all[i]) {
            if (*allowed) strncat(allowed, ", ", sizeof allowed - strlen(allowed) - 1);
            strncat(allowed, state_name(all[i]), sizeof allowed - strlen(allowed) - 1);
        }
    }
    queue_fmt(c, ST_ERROR, "%s: illegal call in the %s state (allowed in: %s); nothing was done", fname,
              state_name(c->state), allowed);
    return ST_ERROR;
}

/* ------------------------------------------------------------------ FMU states handed to the host */
static pthread_mutex_t state_lock = PTHREAD_MUTEX_INITIALIZER;
static PyObject **states = NULL;
static size_t n_states = 0, cap_states = 0;

int state_known(PyObject *s) {
    int found = 0;
    pthread_mutex_lock(&state_lock);
    for (size_t i = 0; i < n_states && !found; i++) found = states[i] == s;
    pthread_mutex_unlock(&state_lock);
    return found;
}

int state_add(PyObject *s) {
    int ok = 1;
    pthread_mutex_lock(&state_lock);
    if (n_states == cap_states) {
        size_t cap = cap_states ? 2 * cap_states : 16;
        PyObject **p = realloc(states, cap * sizeof *p);
        if (p) {
            states = p;
            cap_states = cap;
        } else {
            ok = 0;
        }
    }
    if (ok) states[n_states++] = s;
    pthread_mutex_unlock(&state_lock);
    return ok;
}

int state_remove(PyObject *s) {
    int found = 0;
    pthread_mutex_lock(&state_lock);
    for (size_t i = 0; i < n_states; i++) {
        if (states[i] == s) {
            states[i] = states[--n_states];
            found = 1;
            break;
        }
    }
    pthread_mutex_unlock(&state_lock);
    return found;
}

/* ------------------------------------------------------------------ resources/fmu_python.cfg */
void config_free(Config *cfg) {
    free(cfg->guid);
    free(cfg->version);
    free(cfg->libpython);
    free(cfg->home);
    free(cfg->module);
    memset(cfg, 0, sizeof *cfg);
}

static char *trim(char *s) {
    while (*s == ' ' || *s == '\t') s++;
    char *e = s + strlen(s);
    while (e > s && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\n' || e[-1] == '\r')) *--e = '\0';
    return s;
}

/* key=value lines (written by the build, fmu_src/packaging/python_config.py) */
int config_read(const char *resources, Config *cfg, char *err, size_t n_err) {
    memset(cfg, 0, sizeof *cfg);
    size_t len = strlen(resources) + sizeof(CONFIG_FILE) + 2;
    char *path = malloc(len);
    if (!path) return 0;
    snprintf(path, len, "%s/%s", resources, CONFIG_FILE);
    FILE *f = fopen(path, "r");
    if (!f) {
        snprintf(err, n_err, "cannot open %s: the FMU's resources are incomplete (was it built with build_fmu.py?)",
                 path);
        free(path);
        return 0;
    }
    char *line = NULL;
    size_t cap = 0;
    while (getline(&line, &cap, f) != -1) {
        char *s = trim(line);
        char *eq = strchr(s, '=');
        if (*s == '#' || !eq) continue;
        *eq = '\0';
        char *key = trim(s), *value = trim(eq + 1);
        char **slot = !strcmp(key, "guid") ? &cfg->guid
                      : !strcmp(key, "version") ? &cfg->version
                      : !strcmp(key, "libpython") ? &cfg->libpython
                      : !strcmp(key, "home") ? &cfg->home
                      : !strcmp(key, "module") ? &cfg->module
                      : NULL;
        if (slot && !*slot) *slot = str_dup(value);
    }
    free(line);
    fclose(f);
    if (!cfg->version || !cfg->module) {
        snprintf(err, n_err, "%s has no 'version' or no 'module' entry", path);
        free(path);
        config_free(cfg);
        return 0;
    }
    free(path);
    return 1;
}
