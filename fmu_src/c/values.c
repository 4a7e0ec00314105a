/*
 * values.c - every variable's value, by value reference, and the rules of get and set.
 *
 * Get: in initialization mode, step mode, step failed, terminated and error. In initialization mode a read of
 * an output or calculated parameter first builds the model for the values set so far (native.c).
 * Set: parameters before the end of initialization, inputs up to and in step mode; calculated parameters and
 * outputs never. A call with one bad value reference (unknown, another type, not settable now) changes
 * nothing. A set of a parameter or an input before the end of initialization re-initialises the model at
 * the next read of an output; a set of an input removes its derivative.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "instance.h"

void values_free(Value *values, const Model *m) {
    for (uint32_t vr = 0; vr < m->n_vars; vr++) value_free(&values[vr], m->vars[vr].type);
    free(values);
}

Value *values_copy(const Value *src, const Model *m) {
    Value *v = calloc(m->n_vars, sizeof *v);
    for (uint32_t vr = 0; v && vr < m->n_vars; vr++) {
        if (!value_copy(&v[vr], &src[vr], m->vars[vr].type)) {
            values_free(v, m);
            return NULL;
        }
    }
    return v;
}

int values_reset(Instance *c) {
    const Model *m = &c->model;
    Value *starts = calloc(m->n_vars, sizeof *starts);
    if (!starts) return 0;
    for (uint32_t vr = 0; vr < m->n_vars; vr++) starts[vr] = m->vars[vr].start;
    Value *v = values_copy(starts, m);
    free(starts);
    double *du = calloc(m->n_inputs + 1, sizeof *du);
    if (!v || !du) {
        if (v) values_free(v, m);
        free(du);
        return 0;
    }
    if (c->values) values_free(c->values, m);
    free(c->du);
    c->values = v;
    c->du = du;
    return 1;
}

/* why ``vr`` cannot be set now, or NULL */
static const char *set_refusal(const Instance *c, uint32_t vr) {
    int causality = c->model.vars[vr].causality;
    if (causality == C_INPUT) return NULL;
    if (causality == C_PARAMETER) return (c->run.phase & (P_INSTANTIATED | P_INIT)) ? NULL : "fixed";
    return "never";
}

static int check_refs(Instance *c, const char *fname, const uint32_t vr[], size_t n, int type, int setting) {
    const char *verb = setting ? "set" : "read";
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= c->model.n_vars)
            return core_error(c, "%s: unknown value reference %u; this FMU has value references 0..%u. Nothing "
                              "was %s.", fname, vr[k], c->model.n_vars - 1, verb);
        const Variable *v = &c->model.vars[vr[k]];
        if (v->type != type)
            return core_error(c, "%s: value reference %u is %s, a %s variable, not %s; use the %s functions. "
                              "Nothing was %s.", fname, vr[k], v->name, type_name(v->type), type_name(type),
                              type_name(v->type), verb);
        const char *why = setting ? set_refusal(c, vr[k]) : NULL;
        if (why && !strcmp(why, "fixed")) {
            const Value *x = &c->values[vr[k]];
            char now[64];
            if (type == T_REAL) snprintf(now, sizeof now, "%.17g", x->r);
            else if (type == T_STRING) snprintf(now, sizeof now, "'%.60s'", x->s);
            else snprintf(now, sizeof now, "%lld", (long long)x->i);
            return core_error(c, "%s: %s is a fixed parameter: it can be set only before the end of "
                              "initialization (the simulation keeps %s = %s). Nothing was set.", fname, v->name,
                              v->name, now);
        }
        if (why)
            return core_error(c, "%s: %s is an %s, which cannot be set; only parameters and inputs can. Nothing "
                              "was set.", fname, v->name, causality_name(v->causality));
    }
    return ST_OK;
}

/* the checks of a get: phase, references; in initialization mode the model behind outputs */
static int begin_get(Instance *c, const char *fname, const uint32_t vr[], size_t n, int type, const void *out) {
    if (!allowed(c, fname, P_GET | (c->get_in_instantiated ? P_INSTANTIATED : 0))) return ST_ERROR;
    if (n && (!vr || !out)) return core_error(c, "%s: vr or value is NULL", fname);
    if (check_refs(c, fname, vr, n, type, 0) != ST_OK) return ST_ERROR;
    if (c->run.phase != P_INIT) return ST_OK;
    for (size_t k = 0; k < n; k++) {
        int causality = c->model.vars[vr[k]].causality;
        if (causality == C_OUTPUT || causality == C_CALCULATED) {
            if (model_ready(c, fname) != ST_OK)
                return core_error(c, "%s: the outputs and calculated parameters cannot be evaluated in "
                                  "initialization mode with these parameters (see the error above)", fname);
            break;
        }
    }
    return ST_OK;
}

static int begin_set(Instance *c, const char *fname, const uint32_t vr[], size_t n, int type, const void *in) {
    if (!allowed(c, fname, P_SET)) return ST_ERROR;
    if (n && (!vr || !in)) return core_error(c, "%s: vr or value is NULL", fname);
    return check_refs(c, fname, vr, n, type, 1);
}

/* after a set of ``vr``: re-initialise before the end of initialization; an input loses its derivative */
static void touched(Instance *c, uint32_t vr) {
    if (c->run.phase & (P_INSTANTIATED | P_INIT)) c->dirty = 1;
    int k = input_index(&c->model, vr);
    if (k >= 0) c->du[k] = 0.0;
}

int core_get_real(Instance *c, const char *fname, const uint32_t vr[], size_t n, double out[]) {
    if (begin_get(c, fname, vr, n, T_REAL, out) != ST_OK) return ST_ERROR;
    for (size_t k = 0; k < n; k++) out[k] = c->values[vr[k]].r;
    return ST_OK;
}

int core_get_int(Instance *c, const char *fname, const uint32_t vr[], size_t n, int32_t out[]) {
    if (begin_get(c, fname, vr, n, T_INTEGER, out) != ST_OK) return ST_ERROR;
    for (size_t k = 0; k < n; k++) out[k] = (int32_t)c->values[vr[k]].i;
    return ST_OK;
}

int core_get_bool(Instance *c, const char *fname, const uint32_t vr[], size_t n, int out[]) {
    if (begin_get(c, fname, vr, n, T_BOOLEAN, out) != ST_OK) return ST_ERROR;
    for (size_t k = 0; k < n; k++) out[k] = c->values[vr[k]].i != 0;
    return ST_OK;
}

int core_get_string(Instance *c, const char *fname, const uint32_t vr[], size_t n, const char *out[]) {
    if (begin_get(c, fname, vr, n, T_STRING, out) != ST_OK) return ST_ERROR;
    for (size_t k = 0; k < n; k++) out[k] = c->values[vr[k]].s;
    return ST_OK;
}

int core_set_real(Instance *c, const char *fname, const uint32_t vr[], size_t n, const double in[]) {
    if (begin_set(c, fname, vr, n, T_REAL, in) != ST_OK) return ST_ERROR;
    for (size_t k = 0; k < n; k++) {
        c->values[vr[k]].r = in[k];
        touched(c, vr[k]);
    }
    return ST_OK;
}

int core_set_int(Instance *c, const char *fname, const uint32_t vr[], size_t n, const int32_t in[]) {
    if (begin_set(c, fname, vr, n, T_INTEGER, in) != ST_OK) return ST_ERROR;
    for (size_t k = 0; k < n; k++) {
        c->values[vr[k]].i = in[k];
        touched(c, vr[k]);
    }
    return ST_OK;
}

int core_set_bool(Instance *c, const char *fname, const uint32_t vr[], size_t n, const int in[]) {
    if (begin_set(c, fname, vr, n, T_BOOLEAN, in) != ST_OK) return ST_ERROR;
    for (size_t k = 0; k < n; k++) {
        c->values[vr[k]].i = in[k] != 0;
        touched(c, vr[k]);
    }
    return ST_OK;
}

int core_set_string(Instance *c, const char *fname, const uint32_t vr[], size_t n, const char *const in[]) {
    if (begin_set(c, fname, vr, n, T_STRING, in) != ST_OK) return ST_ERROR;
    char **copies = calloc(n + 1, sizeof *copies);
    for (size_t k = 0; copies && k < n; k++) {
        if (!in[k]) {
            for (size_t j = 0; j < k; j++) free(copies[j]);
            free(copies);
            return core_error(c, "%s: value %zu is NULL; nothing was set", fname, k);
        }
        size_t len = strlen(in[k]);
        if (!(copies[k] = malloc(len + 1))) {
            for (size_t j = 0; j < k; j++) free(copies[j]);
            free(copies);
            copies = NULL;
            break;
        }
        memcpy(copies[k], in[k], len + 1);
    }
    if (!copies) return core_error(c, "%s: out of memory; nothing was set", fname);
    for (size_t k = 0; k < n; k++) {
        free(c->values[vr[k]].s);
        c->values[vr[k]].s = copies[k];
        touched(c, vr[k]);
    }
    free(copies);
    return ST_OK;
}

int core_set_input_derivatives(Instance *c, const char *fname, const uint32_t vr[], size_t n, const int32_t order[],
                               const double value[]) {
    if (!allowed(c, fname, P_SET)) return ST_ERROR;
    if (n && (!vr || !order || !value)) return core_error(c, "%s: vr, order or value is NULL", fname);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= c->model.n_vars)
            return core_error(c, "%s: unknown value reference %u; nothing was set", fname, vr[k]);
        const char *name = c->model.vars[vr[k]].name;
        if (input_index(&c->model, vr[k]) < 0)
            return core_error(c, "%s: value reference %u is %s, not a Real input; derivatives can be set for Real "
                              "inputs only. Nothing was set.", fname, vr[k], name);
        if (order[k] != 1)
            return core_error(c, "%s: order %d for input %s: only first derivatives (order 1) are supported, the "
                              "input is linear over the step. Nothing was set.", fname, (int)order[k], name);
        if (!isfinite(value[k]))
            return core_error(c, "%s: the derivative of input %s must be finite, got %g; nothing was set", fname,
                              name, value[k]);
    }
    for (size_t k = 0; k < n; k++) c->du[input_index(&c->model, vr[k])] = value[k];
    if (c->run.phase & (P_INSTANTIATED | P_INIT)) c->dirty = 1;
    return ST_OK;
}
