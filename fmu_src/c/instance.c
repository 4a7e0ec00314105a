/*
 * instance.c - instances, their phases and life cycle, and logging.
 *
 * Phases: instantiated -> (setup) -> initialization mode -> step mode <-> step failed -> terminated, and the
 * error state; reset goes back to instantiated from any of them. A call in a phase that does not allow it is
 * an error that changes nothing (refuse). The model is built (plan and native init) at the first read of an
 * output or calculated parameter in initialization mode, or at the end of initialization (native.c).
 *
 * Logging: errors, discards and warnings always reach the host's logger; debug messages (status OK) only
 * when logging is on and their category is switched on (loggingOn, SetDebugLogging: no categories means
 * all of them, "logAll" too).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "instance.h"

static char *dup_str(const char *s) {
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d) memcpy(d, s, n);
    return d;
}

/* ------------------------------------------------------------------ logging */
static const char *status_category(int status) {
    switch (status) {
    case ST_WARNING: return "logStatusWarning";
    case ST_DISCARD: return "logStatusDiscard";
    case ST_ERROR: return "logStatusError";
    case ST_FATAL: return "logStatusFatal";
    default: return "logEvents";
    }
}

static int category_index(const Instance *c, const char *name) {
    for (uint32_t k = 0; k < c->model.n_categories && k < 64; k++)
        if (!strcmp(c->model.categories[k], name)) return (int)k;
    return -1;
}

static int debug_enabled(const Instance *c, const char *category) {
    if (!c->logging_on) return 0;
    if (c->all_categories) return 1;
    int k = category_index(c, category);
    return k >= 0 && (c->categories >> k & 1);
}

static void vlog(Instance *c, int status, const char *category, const char *fmt, va_list ap) {
    if (!category) category = status_category(status);
    if ((status == ST_OK && !debug_enabled(c, category)) || !c->log) return;
    va_list copy;
    va_copy(copy, ap);
    int n = vsnprintf(NULL, 0, fmt, copy);
    va_end(copy);
    char *text = n >= 0 ? malloc((size_t)n + 1) : NULL;
    if (!text) return;
    vsnprintf(text, (size_t)n + 1, fmt, ap);
    c->log(c->env, c->name, status, category, text);
    free(text);
}

void core_log(Instance *c, int status, const char *category, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(c, status, category, fmt, ap);
    va_end(ap);
}

int core_error(Instance *c, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(c, ST_ERROR, NULL, fmt, ap);
    va_end(ap);
    return ST_ERROR;
}

int core_log_status(Instance *c, int status, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(c, status, NULL, fmt, ap);
    va_end(ap);
    return status;
}

/* ------------------------------------------------------------------ phases */
const char *phase_name(int phase) {
    switch (phase) {
    case P_INSTANTIATED: return "instantiated";
    case P_INIT: return "initialization mode";
    case P_STEP: return "step mode";
    case P_FAILED: return "step failed";
    case P_TERMINATED: return "terminated";
    case P_ERROR: return "error";
    case P_CONFIG: return "configuration mode";
    default: return "fatal";
    }
}

int refuse(Instance *c, const char *fname, int mask) {
    char list[200] = "";
    for (int bit = P_INSTANTIATED; bit <= P_CONFIG; bit <<= 1) {
        if (!(mask & bit)) continue;
        if (*list) strncat(list, ", ", sizeof list - strlen(list) - 1);
        strncat(list, phase_name(bit), sizeof list - strlen(list) - 1);
    }
    const char *next = c->run.phase == P_ERROR ? "; after an error: reset, restore an FMU state or free the instance"
                       : c->run.phase == P_FAILED ? "; the last step failed and the FMU cannot go on from there "
                                               "(terminated): restore an earlier FMU state, reset or terminate"
                                             : "";
    core_log(c, ST_ERROR, NULL, "%s: illegal call in the %s state (allowed in: %s); nothing was done%s", fname,
             phase_name(c->run.phase), list, next);
    return ST_ERROR;
}

int allowed(Instance *c, const char *fname, int mask) {
    if (c->run.phase & mask) return 1;
    if (c->run.phase != P_FATAL) refuse(c, fname, mask);
    return 0;
}

int core_is_fatal(const Instance *c) { return c->run.phase == P_FATAL; }

void *core_log_env(const Instance *c) { return c->env; }

/* ------------------------------------------------------------------ instantiation */
static int instantiate(Instance *c, const char *fname, const char *guid) {
    char err[1024];
    if (!model_load(c->resources, &c->model, err, sizeof err))
        return core_error(c, "%s: %s", fname, err), 0;
    if (guid && strcmp(guid, c->model.guid) != 0)
        return core_error(c, "%s: GUID %s does not match this FMU's %s (modelDescription.xml and resources/ come "
                          "from different builds)", fname, guid, c->model.guid), 0;
    if (!family_find(c->model.family))
        return core_error(c, "%s: this binary has no native entries of family %s (it was built for another "
                          "FMU)", fname, c->model.family), 0;
    if (!values_reset(c)) return core_error(c, "%s: out of memory", fname), 0;
    return 1;
}

Instance *core_instantiate(const char *fname, const char *name, const char *guid, const char *resources, LogFn log,
                           void *env, int logging_on) {
    Instance *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->log = log;
    c->env = env;
    c->logging_on = logging_on;
    c->all_categories = 1;
    c->run.phase = P_INSTANTIATED;
    c->name = dup_str(name ? name : "");
    c->resources = resources ? dup_str(resources) : NULL;
    if (!c->name || !c->resources) {
        if (c->name && !resources) core_error(c, "%s: no resource location", fname);
        core_free(c);
        return NULL;
    }
    if (!instantiate(c, fname, guid)) {
        core_free(c);
        return NULL;
    }
    core_log(c, ST_OK, "logEvents", "%s: %s instantiated from %s", fname, c->model.name, c->resources);
    return c;
}

void core_free(Instance *c) {
    if (!c) return;
    states_free_all(c);
    native_close(&c->nat);
    plan_free(c->prebuilt);
    plan_free(c->built[0]);
    plan_free(c->built[1]);
    if (c->values) values_free(c->values, &c->model);
    free(c->du);
    model_free(&c->model);
    free(c->resources);
    free(c->name);
    free(c);
}

int core_set_debug_logging(Instance *c, const char *fname, int on, size_t n, const char *const categories[]) {
    if (!allowed(c, fname, P_ANY)) return ST_ERROR;
    uint64_t mask = 0;
    int all = n == 0;
    for (size_t i = 0; i < n; i++) {
        int k = category_index(c, categories[i]);
        if (k < 0) {
            char known[512] = "";
            for (uint32_t j = 0; j < c->model.n_categories; j++) {
                if (j) strncat(known, ", ", sizeof known - strlen(known) - 1);
                strncat(known, c->model.categories[j], sizeof known - strlen(known) - 1);
            }
            return core_error(c, "%s: unknown log category '%s'; this FMU has %s. Nothing was changed", fname,
                              categories[i], known);
        }
        mask |= (uint64_t)1 << k;
        all |= !strcmp(categories[i], "logAll");
    }
    c->logging_on = on;
    c->all_categories = all;
    c->categories = mask;
    return ST_OK;
}

/* ------------------------------------------------------------------ life cycle */
int core_setup_experiment(Instance *c, const char *fname, int tol_defined, double tolerance, double t0,
                          int stop_defined, double stop) {
    if (!allowed(c, fname, P_INSTANTIATED)) return ST_ERROR;
    if (!isfinite(t0)) return core_error(c, "%s: startTime must be finite, got %g; nothing was set", fname, t0);
    if (tol_defined && !(isfinite(tolerance) && tolerance > 0))
        return core_error(c, "%s: tolerance must be a finite number > 0, got %g; nothing was set", fname, tolerance);
    if (stop_defined && !(isfinite(stop) && stop >= t0))
        return core_error(c, "%s: stopTime must be finite and >= startTime %g, got %g; nothing was set", fname, t0,
                          stop);
    c->run.t0 = c->run.time = c->run.last_ok = t0;
    c->run.tol_defined = tol_defined;
    c->run.tolerance = tol_defined ? tolerance : 0.0;
    c->run.stop_defined = stop_defined;
    c->run.stop = stop_defined ? stop : 0.0;
    c->dirty = 1;
    return ST_OK;
}

int core_enter_initialization(Instance *c, const char *fname) {
    if (!allowed(c, fname, P_INSTANTIATED)) return ST_ERROR;
    c->run.phase = P_INIT;
    c->dirty = 1;
    return ST_OK;
}

int core_exit_initialization(Instance *c, const char *fname) {
    if (!allowed(c, fname, P_INIT)) return ST_ERROR;
    if (model_ready(c, fname) != ST_OK) {
        c->run.phase = P_ERROR;
        return ST_ERROR;
    }
    c->run.phase = P_STEP;
    c->run.time = c->run.last_ok = c->run.t0;
    c->run.terminated = 0;
    return ST_OK;
}

int core_terminate(Instance *c, const char *fname) {
    if (!allowed(c, fname, P_STEP | P_FAILED)) return ST_ERROR;
    c->run.phase = P_TERMINATED;
    return ST_OK;
}

int core_reset(Instance *c, const char *fname) {
    if (!allowed(c, fname, P_ANY)) return ST_ERROR;
    if (!values_reset(c)) {
        c->run.phase = P_FATAL;
        return core_log_status(c, ST_FATAL, "%s: out of memory", fname);
    }
    native_close(&c->nat); /* the plans are kept: the same parameters need no builder again */
    Plan *plans[] = {c->prebuilt, c->built[0], c->built[1]};
    for (int k = 0; k < 3; k++)
        if (plans[k]) plans[k]->logged = 0; /* their messages again for the new initialization */
    c->run.phase = P_INSTANTIATED;
    c->run.t0 = c->run.time = c->run.last_ok = 0.0;
    c->run.stop_defined = c->run.tol_defined = c->run.terminated = 0;
    c->dirty = 1;
    return ST_OK;
}

int core_last_successful_time(Instance *c, const char *fname, double *t) {
    if (!allowed(c, fname, P_STEP | P_FAILED | P_TERMINATED)) return ST_ERROR;
    *t = c->run.last_ok;
    return ST_OK;
}

int core_terminated(Instance *c, const char *fname, int *terminated) {
    if (!allowed(c, fname, P_STEP | P_FAILED | P_TERMINATED)) return ST_ERROR;
    *terminated = c->run.terminated;
    return ST_OK;
}
