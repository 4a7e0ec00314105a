/*
 * core3.c - the core's FMI 3.0 entries (core3.h): values counted by element, the independent variable,
 * configuration mode, and an error that terminates. The rules of get and set themselves stay values.c's
 * (the same checks, the same messages): these entries check FMI 3.0's counts and the value references the
 * FMI 2.0 table does not have (the independent variable), then call them.
 */
#include <stdlib.h>
#include <string.h>

#include "core3.h"
#include "instance.h"

void core3_mode(Instance *c) { c->get_in_instantiated = 1; }

void core3_error_terminates(Instance *c) {
    if (c->run.phase != P_FATAL) c->run.phase = P_TERMINATED;
}

uint32_t core3_time_vr(const Instance *c) { return c->model.n_vars; }

/* the number of elements of ``vr`` (1 for a scalar and for a value reference that is not a variable) */
static size_t elements(const Instance *c, uint32_t vr) {
    int array = vr < c->model.n_vars && c->model.vars[vr].type == T_REAL_ARRAY;
    return array ? (size_t)c->values[vr].i : 1;
}

/* the arguments' pointers and nValues: the elements of the value references */
static int counts(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, const void *values, size_t nvalues) {
    if (nvr && !vr) return core_error(c, "%s: valueReferences is NULL", fname);
    if (nvalues && !values) return core_error(c, "%s: values is NULL", fname);
    size_t total = 0;
    for (size_t k = 0; k < nvr; k++) total += elements(c, vr[k]);
    if (nvalues != total)
        return core_error(c, "%s: nValues = %zu, but the %zu value references have %zu elements; nothing was done",
                          fname, nvalues, nvr, total);
    return ST_OK;
}

static int is_array(const Instance *c, uint32_t vr) {
    return vr < c->model.n_vars && c->model.vars[vr].type == T_REAL_ARRAY;
}

/* whether a call has a value reference the FMI 2.0 get and set do not know: time or an array */
static int special(const Instance *c, const uint32_t vr[], size_t nvr) {
    for (size_t k = 0; k < nvr; k++)
        if (vr[k] == core3_time_vr(c) || is_array(c, vr[k])) return 1;
    return 0;
}

int core3_get_float64(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, double out[], size_t nvalues) {
    if (counts(c, fname, vr, nvr, out, nvalues) != ST_OK) return ST_ERROR;
    if (!special(c, vr, nvr)) return core_get_real(c, fname, vr, nvr, out);
    size_t at = 0;
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] == core3_time_vr(c)) {
            if (!allowed(c, fname, P_GET | P_INSTANTIATED)) return ST_ERROR;
            out[at++] = c->run.time;
        } else if (!is_array(c, vr[k])) {
            if (core_get_real(c, fname, &vr[k], 1, &out[at++]) != ST_OK) return ST_ERROR;
        } else { /* an array output: as any output (in initialization mode the model is built first) */
            if (!allowed(c, fname, P_GET | P_INSTANTIATED)) return ST_ERROR;
            if (c->run.phase == P_INIT && model_ready(c, fname) != ST_OK)
                return core_error(c, "%s: the outputs cannot be evaluated in initialization mode with these "
                                  "parameters (see the error above)", fname);
            const Value *v = &c->values[vr[k]];
            memcpy(&out[at], v->a, (size_t)v->i * sizeof *out);
            at += (size_t)v->i;
        }
    }
    return ST_OK;
}

int core3_set_float64(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, const double in[],
                      size_t nvalues) {
    if (counts(c, fname, vr, nvr, in, nvalues) != ST_OK) return ST_ERROR;
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] == core3_time_vr(c))
            return core_error(c, "%s: time (value reference %u) is the independent variable, which cannot be set; "
                              "nothing was set", fname, vr[k]);
        if (is_array(c, vr[k]))
            return core_error(c, "%s: %s is an output, which cannot be set; nothing was set", fname,
                              c->model.vars[vr[k]].name);
    }
    return core_set_real(c, fname, vr, nvr, in);
}

int core3_get_int32(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, int32_t out[], size_t nvalues) {
    if (counts(c, fname, vr, nvr, out, nvalues) != ST_OK) return ST_ERROR;
    return core_get_int(c, fname, vr, nvr, out);
}

int core3_set_int32(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, const int32_t in[],
                    size_t nvalues) {
    if (counts(c, fname, vr, nvr, in, nvalues) != ST_OK) return ST_ERROR;
    return core_set_int(c, fname, vr, nvr, in);
}

int core3_get_string(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, const char *out[],
                     size_t nvalues) {
    if (counts(c, fname, vr, nvr, out, nvalues) != ST_OK) return ST_ERROR;
    return core_get_string(c, fname, vr, nvr, out);
}

int core3_set_string(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, const char *const in[],
                     size_t nvalues) {
    if (counts(c, fname, vr, nvr, in, nvalues) != ST_OK) return ST_ERROR;
    return core_set_string(c, fname, vr, nvr, in);
}

/* ------------------------------------------------------------------ structural parameters */
/* the largest array this core allocates (the builder checks the declared range, with its message) */
#define MAX_ELEMENTS ((uint64_t)1 << 20)

static int check_uint64(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, const char *verb) {
    for (size_t k = 0; k < nvr; k++)
        if (vr[k] >= c->model.n_vars || c->model.vars[vr[k]].type != T_UINT64)
            return core_error(c, "%s: value reference %u is not a UInt64 variable (this FMU's are its structural "
                              "parameters); nothing was %s", fname, vr[k], verb);
    return ST_OK;
}

int core3_get_uint64(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, uint64_t out[], size_t nvalues) {
    if (counts(c, fname, vr, nvr, out, nvalues) != ST_OK) return ST_ERROR;
    if (!allowed(c, fname, P_GET | P_INSTANTIATED) || check_uint64(c, fname, vr, nvr, "read") != ST_OK)
        return ST_ERROR;
    for (size_t k = 0; k < nvr; k++) out[k] = (uint64_t)c->values[vr[k]].i;
    return ST_OK;
}

int core3_set_uint64(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, const uint64_t in[],
                     size_t nvalues) {
    if (counts(c, fname, vr, nvr, in, nvalues) != ST_OK) return ST_ERROR;
    if (check_uint64(c, fname, vr, nvr, "set") != ST_OK) return ST_ERROR;
    if (c->run.phase != P_CONFIG)
        return core_error(c, "%s: %s is a structural parameter: it can be set only in configuration mode "
                          "(fmi3EnterConfigurationMode from instantiated), not in %s; nothing was set", fname,
                          nvr ? c->model.vars[vr[0]].name : "?", phase_name(c->run.phase));
    for (size_t k = 0; k < nvr; k++)
        if (in[k] < 1 || in[k] > MAX_ELEMENTS)
            return core_error(c, "%s: %s = %llu is out of range (an array size: 1..%llu; the model's own range is in "
                              "modelDescription.xml); nothing was set", fname, c->model.vars[vr[k]].name,
                              (unsigned long long)in[k], (unsigned long long)MAX_ELEMENTS);
    for (size_t k = 0; k < nvr; k++) c->values[vr[k]].i = (int64_t)in[k];
    c->dirty = 1;
    return ST_OK;
}

static int has_structural(const Instance *c) {
    for (uint32_t vr = 0; vr < c->model.n_vars; vr++)
        if (c->model.vars[vr].causality == C_STRUCTURAL) return 1;
    return 0;
}

int core3_enter_configuration(Instance *c, const char *fname) {
    if (!allowed(c, fname, P_INSTANTIATED)) return ST_ERROR;
    if (!has_structural(c))
        return core_error(c, "%s: this FMU has no structural parameters, so no configuration mode", fname);
    c->run.phase = P_CONFIG;
    return ST_OK;
}

/* every array re-sized to its structural parameter's value: zeros (a new size invalidates the values) */
int core3_exit_configuration(Instance *c, const char *fname) {
    if (!allowed(c, fname, P_CONFIG)) return ST_ERROR;
    for (uint32_t vr = 0; vr < c->model.n_vars; vr++) {
        const Variable *var = &c->model.vars[vr];
        Value *v = &c->values[vr];
        if (var->type != T_REAL_ARRAY || v->i == c->values[var->dim].i) continue;
        int64_t n = c->values[var->dim].i;
        double *a = calloc((size_t)n + 1, sizeof *a);
        if (!a) return core_error(c, "%s: out of memory for %s (%lld elements)", fname, var->name, (long long)n);
        free(v->a);
        v->a = a;
        v->i = n;
    }
    c->run.phase = P_INSTANTIATED;
    c->dirty = 1;
    return ST_OK;
}
