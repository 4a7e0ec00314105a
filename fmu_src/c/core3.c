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

/* nValues of a call with only scalars: one value per value reference */
static int counts(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, const void *values, size_t nvalues) {
    if (nvr && !vr) return core_error(c, "%s: valueReferences is NULL", fname);
    if (nvalues && !values) return core_error(c, "%s: values is NULL", fname);
    if (nvalues != nvr)
        return core_error(c, "%s: nValues = %zu, but the %zu value references have %zu elements; nothing was done",
                          fname, nvalues, nvr, nvr);
    return ST_OK;
}

static int has_time(const Instance *c, const uint32_t vr[], size_t nvr) {
    for (size_t k = 0; k < nvr; k++)
        if (vr[k] == core3_time_vr(c)) return 1;
    return 0;
}

int core3_get_float64(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, double out[], size_t nvalues) {
    if (counts(c, fname, vr, nvr, out, nvalues) != ST_OK) return ST_ERROR;
    if (!has_time(c, vr, nvr)) return core_get_real(c, fname, vr, nvr, out);
    /* the independent variable among others: each other value reference through the core's get */
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] != core3_time_vr(c)) continue;
        if (!allowed(c, fname, P_GET | P_INSTANTIATED)) return ST_ERROR;
    }
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] == core3_time_vr(c)) out[k] = c->run.time;
        else if (core_get_real(c, fname, &vr[k], 1, &out[k]) != ST_OK) return ST_ERROR;
    }
    return ST_OK;
}

int core3_set_float64(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, const double in[],
                      size_t nvalues) {
    if (counts(c, fname, vr, nvr, in, nvalues) != ST_OK) return ST_ERROR;
    if (has_time(c, vr, nvr))
        return core_error(c, "%s: time (value reference %u) is the independent variable, which cannot be set; "
                          "nothing was set", fname, core3_time_vr(c));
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
static int structural_count(const Instance *c) {
    (void)c;
    return 0;
}

int core3_get_uint64(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, uint64_t out[], size_t nvalues) {
    if (counts(c, fname, vr, nvr, out, nvalues) != ST_OK) return ST_ERROR;
    if (!allowed(c, fname, P_GET | P_INSTANTIATED)) return ST_ERROR;
    if (nvr) return core_error(c, "%s: value reference %u: this FMU has no UInt64 variables", fname, vr[0]);
    return ST_OK;
}

int core3_set_uint64(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, const uint64_t in[],
                     size_t nvalues) {
    if (counts(c, fname, vr, nvr, in, nvalues) != ST_OK) return ST_ERROR;
    if (nvr) return core_error(c, "%s: value reference %u: this FMU has no UInt64 variables", fname, vr[0]);
    return ST_OK;
}

int core3_enter_configuration(Instance *c, const char *fname) {
    if (!allowed(c, fname, P_INSTANTIATED)) return ST_ERROR;
    if (!structural_count(c))
        return core_error(c, "%s: this FMU has no structural parameters, so no configuration mode", fname);
    return ST_OK;
}

int core3_exit_configuration(Instance *c, const char *fname) {
    return core_error(c, "%s: the FMU is not in configuration mode", fname);
}
