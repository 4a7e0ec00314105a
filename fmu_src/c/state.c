/*
 * state.c - FMU states in memory: get (into a new handle, or overwriting one this instance handed out),
 * set, free, and the FMI calls around their bytes. A state handle is valid only for the instance that
 * handed it out (each instance keeps a list of its own; pointers the instance does not know are refused,
 * never dereferenced), and every state still held is freed with the instance.
 */
#include <stdlib.h>
#include <string.h>

#include "state.h"

void state_clear(FmuState *s, const Model *m) {
    if (s->values) values_free(s->values, m);
    free(s->du);
    free(s->S);
    free(s->SI);
    FmuState *next = s->next;
    memset(s, 0, sizeof *s);
    s->next = next;
}

int state_known(const Instance *c, const FmuState *s) {
    for (const FmuState *k = c->states; k; k = k->next)
        if (k == s) return 1;
    return 0;
}

void state_store(Instance *c, FmuState *tmp, FmuState **s) {
    if (*s && state_known(c, *s)) {
        FmuState *next = (*s)->next;
        state_clear(*s, &c->model);
        **s = *tmp;
        (*s)->next = next;
        return;
    }
    FmuState *n = malloc(sizeof *n);
    if (!n) { /* the caller checked the allocation of tmp; a failure here loses nothing of the instance */
        state_clear(tmp, &c->model);
        *s = NULL;
        return;
    }
    *n = *tmp;
    n->next = c->states;
    c->states = n;
    *s = n;
}

/* a copy of the instance now into ``s`` (zeroed); 0 when out of memory */
static int capture(const Instance *c, FmuState *s) {
    const Native *n = &c->nat;
    s->run = c->run;
    s->has_model = n->initialised && !c->dirty;
    s->values = values_copy(c->values, &c->model);
    s->du = malloc((c->model.n_inputs + 1) * sizeof *s->du);
    s->digest = params_digest(&c->model, c->values);
    s->nS = s->has_model ? (uint64_t)n->sizes[SZ_S] : 0;
    s->nSI = s->has_model ? (uint64_t)n->sizes[SZ_SI] : 0;
    s->S = malloc((size_t)(s->nS + 1) * 8);
    s->SI = malloc((size_t)(s->nSI + 1) * 8);
    if (!s->values || !s->du || !s->S || !s->SI) return 0;
    memcpy(s->du, c->du, c->model.n_inputs * sizeof *s->du);
    if (s->has_model) {
        memcpy(s->S, n->S, (size_t)s->nS * 8);
        memcpy(s->SI, n->SI, (size_t)s->nSI * 8);
    }
    return 1;
}

int core_get_state(Instance *c, const char *fname, FmuState **s) {
    if (!allowed(c, fname, P_ANY)) return ST_ERROR;
    if (!s) return core_error(c, "%s: FMUstate is NULL", fname);
    if (*s && !state_known(c, *s))
        return core_error(c, "%s: %p is not an FMU state of this instance (or it was freed): pass NULL for a new "
                          "one", fname, (void *)*s);
    FmuState tmp;
    memset(&tmp, 0, sizeof tmp);
    if (!capture(c, &tmp)) {
        state_clear(&tmp, &c->model);
        return core_error(c, "%s: out of memory", fname);
    }
    FmuState *before = *s;
    state_store(c, &tmp, s);
    if (!*s) {
        *s = before;
        return core_error(c, "%s: out of memory", fname);
    }
    return ST_OK;
}

/* the buffers for restoring ``s`` (the plan for its parameters, its sizes checked) into ``n``; 0 logged */
static int prepare_model(Instance *c, const char *fname, const FmuState *s, Native *n) {
    const Plan *p = plan_for(c, fname, s->values);
    char err[1024];
    if (!p) return 0;
    if (p->error || p->env_error)
        return core_error(c, "%s: the state's parameters make no model: %s", fname, p->error ? p->error : ""), 0;
    if (!native_open(n, p, s->digest, err, sizeof err)) return core_error(c, "%s: %s", fname, err), 0;
    if ((uint64_t)n->sizes[SZ_S] != s->nS || (uint64_t)n->sizes[SZ_SI] != s->nSI) {
        native_close(n);
        return core_error(c, "%s: the state holds %llu + %llu state numbers, this model has %lld + %lld", fname,
                          (unsigned long long)s->nS, (unsigned long long)s->nSI, (long long)n->sizes[SZ_S],
                          (long long)n->sizes[SZ_SI]), 0;
    }
    memcpy(n->S, s->S, (size_t)s->nS * 8);
    memcpy(n->SI, s->SI, (size_t)s->nSI * 8);
    n->initialised = 1;
    return 1;
}

int core_set_state(Instance *c, const char *fname, FmuState *s) {
    if (!allowed(c, fname, P_ANY)) return ST_ERROR;
    if (!s || !state_known(c, s))
        return core_error(c, "%s: %p is not an FMU state of this instance (from its get or deserialize, and not "
                          "freed); nothing was changed", fname, (void *)s);
    Native n;
    memset(&n, 0, sizeof n);
    if (s->has_model && !prepare_model(c, fname, s, &n)) return ST_ERROR;
    Value *values = values_copy(s->values, &c->model);
    if (!values) {
        native_close(&n);
        return core_error(c, "%s: out of memory; nothing was changed", fname);
    }
    values_free(c->values, &c->model);
    c->values = values;
    memcpy(c->du, s->du, c->model.n_inputs * sizeof *c->du);
    if (s->has_model) {
        native_close(&c->nat);
        c->nat = n;
    } else {
        c->nat.initialised = 0;
    }
    c->run = s->run;
    c->dirty = !s->has_model;
    return ST_OK;
}

int core_free_state(Instance *c, const char *fname, FmuState **s) {
    if (!allowed(c, fname, P_ANY)) return ST_ERROR;
    if (!s || !*s) return ST_OK;
    for (FmuState **k = &c->states; *k; k = &(*k)->next) {
        if (*k == *s) {
            *k = (*s)->next;
            state_clear(*s, &c->model);
            free(*s);
            *s = NULL;
            return ST_OK;
        }
    }
    return core_error(c, "%s: %p is not an FMU state of this instance (or it was freed already)", fname, (void *)*s);
}

void states_free_all(Instance *c) {
    size_t n = 0;
    while (c->states) {
        FmuState *next = c->states->next;
        state_clear(c->states, &c->model);
        free(c->states);
        c->states = next;
        n++;
    }
    if (n) core_log(c, ST_OK, "logEvents", "freed %zu FMU state%s the host still held", n, n == 1 ? "" : "s");
}

/* ------------------------------------------------------------------ bytes */
int core_state_size(Instance *c, const char *fname, FmuState *s, size_t *size) {
    if (!allowed(c, fname, P_ANY)) return ST_ERROR;
    if (!size) return core_error(c, "%s: size is NULL", fname);
    if (!s || !state_known(c, s)) return core_error(c, "%s: %p is not an FMU state of this instance", fname, (void *)s);
    *size = state_bytes_size(c, s);
    return ST_OK;
}

int core_serialize_state(Instance *c, const char *fname, FmuState *s, uint8_t *out, size_t size) {
    if (!allowed(c, fname, P_ANY)) return ST_ERROR;
    if (!s || !state_known(c, s)) return core_error(c, "%s: %p is not an FMU state of this instance", fname, (void *)s);
    size_t need = state_bytes_size(c, s);
    if (size < need || !out)
        return core_error(c, "%s: the buffer has %zu bytes, the state needs %zu (the serialized size)", fname, size,
                          need);
    state_write(c, s, out);
    return ST_OK;
}

int core_deserialize_state(Instance *c, const char *fname, const uint8_t *data, size_t size, FmuState **s) {
    if (!allowed(c, fname, P_ANY)) return ST_ERROR;
    if (!s || (size && !data)) return core_error(c, "%s: serializedState or FMUstate is NULL", fname);
    FmuState tmp, *before = *s;
    char err[1024];
    memset(&tmp, 0, sizeof tmp);
    if (!state_read(c, data, size, &tmp, err, sizeof err)) {
        state_clear(&tmp, &c->model);
        return core_error(c, "%s: %s; nothing was changed", fname, err);
    }
    state_store(c, &tmp, s);
    if (!*s) {
        *s = before;
        return core_error(c, "%s: out of memory", fname);
    }
    return ST_OK;
}
