/*
 * state_bytes.c - the serialized FMU state: a versioned, code-free format of plain little-endian numbers
 * (docs/fmu.md, "FMU states"):
 *
 *   magic "ANCFSTAT"  u32 version (1)  u32 0  u64 total size
 *   str FMU name  str GUID  u64 digest of the parameters  u32 variables  u32 Real inputs  u64 nS  u64 nSI
 *   u32 phase  u32 flags (1 model, 2 terminated, 4 stopTime defined, 8 tolerance defined)
 *   f64 time, start time, last successful time, stopTime, tolerance
 *   per variable, in value-reference order: u8 type, value (f64 | i64 | str | FMI 3.0's Float64 array:
 *   i64 count, f64[count]; UInt64 as i64)
 *   f64 input derivatives[Real inputs]   f64 S[nS]   i64 SI[nSI]
 *
 * Reading checks everything before anything is taken: the size, the magic and version, the FMU name and
 * GUID, the counts, each variable's type, the digest (of the values it holds, and equal to the instance's
 * parameters: a state of other fixed parameters is refused), the phase, the flags, and that the numbers are
 * finite where they must be.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "records.h"
#include "state.h"

#define STATE_MAGIC "ANCFSTAT"
#define STATE_VERSION 1
enum { F_MODEL = 1, F_TERMINATED = 2, F_STOP = 4, F_TOL = 8 };
#define PHASES (P_INSTANTIATED | P_INIT | P_STEP | P_FAILED | P_TERMINATED | P_ERROR | P_CONFIG)

static void write_all(const Instance *c, const FmuState *s, Buf *b) {
    const Model *m = &c->model;
    buf_raw(b, STATE_MAGIC, 8);
    buf_u32(b, STATE_VERSION);
    buf_u32(b, 0);
    buf_u64(b, 0); /* the total size, below */
    buf_str(b, m->name);
    buf_str(b, m->guid);
    buf_u64(b, s->digest);
    buf_u32(b, m->n_vars);
    buf_u32(b, m->n_inputs);
    buf_u64(b, s->nS);
    buf_u64(b, s->nSI);
    buf_u32(b, (uint32_t)s->run.phase);
    buf_u32(b, (s->has_model ? F_MODEL : 0) | (s->run.terminated ? F_TERMINATED : 0) | (s->run.stop_defined ? F_STOP : 0) |
                   (s->run.tol_defined ? F_TOL : 0));
    double times[] = {s->run.time, s->run.t0, s->run.last_ok, s->run.stop, s->run.tolerance};
    buf_raw(b, times, sizeof times);
    for (uint32_t vr = 0; vr < m->n_vars; vr++) {
        int type = m->vars[vr].type;
        buf_u8(b, (uint8_t)type);
        if (type == T_REAL) buf_f64(b, s->values[vr].r);
        else if (type == T_STRING) buf_str(b, s->values[vr].s);
        else if (type == T_REAL_ARRAY) buf_i64(b, s->values[vr].i), buf_raw(b, s->values[vr].a, (size_t)s->values[vr].i * 8);
        else buf_i64(b, s->values[vr].i);
    }
    buf_raw(b, s->du, m->n_inputs * 8);
    buf_raw(b, s->S, (size_t)s->nS * 8);
    buf_raw(b, s->SI, (size_t)s->nSI * 8);
    if (!b->oom) {
        uint64_t total = b->n;
        memcpy(b->p + 16, &total, 8);
    }
}

size_t state_bytes_size(const Instance *c, const FmuState *s) {
    const Model *m = &c->model;
    size_t n = 8 + 4 + 4 + 8 + 4 + strlen(m->name) + 4 + strlen(m->guid) + 8 + 4 + 4 + 8 + 8 + 4 + 4 + 5 * 8;
    for (uint32_t vr = 0; vr < m->n_vars; vr++)
        n += 1 + (m->vars[vr].type == T_STRING ? 4 + strlen(s->values[vr].s) : 8) +
             (m->vars[vr].type == T_REAL_ARRAY ? (size_t)s->values[vr].i * 8 : 0);
    return n + m->n_inputs * 8 + (size_t)(s->nS + s->nSI) * 8;
}

void state_write(const Instance *c, const FmuState *s, uint8_t *out) {
    Buf b = {0};
    write_all(c, s, &b);
    if (!b.oom) memcpy(out, b.p, b.n);
    buf_free(&b);
}

/* ------------------------------------------------------------------ reading */
#define FAIL(...) return snprintf(err, n_err, __VA_ARGS__), 0

static int read_header(const Instance *c, Cursor *k, size_t size, FmuState *s, uint32_t counts[2], char *err,
                       size_t n_err) {
    const uint8_t *magic;
    uint32_t version, zero;
    uint64_t total;
    char *name = NULL, *guid = NULL;
    if (!cur_bytes(k, 8, &magic) || memcmp(magic, STATE_MAGIC, 8) != 0)
        FAIL("the %zu bytes are not a serialized state of this kind of FMU (no %s header)", size, STATE_MAGIC);
    if (!cur_u32(k, &version) || !cur_u32(k, &zero) || !cur_u64(k, &total)) FAIL("truncated header (%zu bytes)", size);
    if (version != STATE_VERSION) FAIL("state format version %u; this FMU reads version %d", version, STATE_VERSION);
    if (total != size) FAIL("the state says it has %llu bytes, %zu were given (truncated or corrupt)",
                            (unsigned long long)total, size);
    int ok = cur_str(k, &name) && cur_str(k, &guid);
    int same_name = ok && !strcmp(name, c->model.name), same_guid = ok && !strcmp(guid, c->model.guid);
    if (ok && !same_name) snprintf(err, n_err, "the state belongs to FMU %s, not %s", name, c->model.name);
    else if (ok && !same_guid)
        snprintf(err, n_err, "the state comes from another build of %s (GUID %s, this FMU's is %s)", name, guid,
                 c->model.guid);
    free(name);
    free(guid);
    if (!ok) FAIL("truncated header");
    if (!same_name || !same_guid) return 0;
    if (!cur_u64(k, &s->digest) || !cur_u32(k, &counts[0]) || !cur_u32(k, &counts[1]) || !cur_u64(k, &s->nS) ||
        !cur_u64(k, &s->nSI))
        FAIL("truncated header");
    if (counts[0] != c->model.n_vars || counts[1] != c->model.n_inputs)
        FAIL("the state has %u variables and %u inputs, this FMU %u and %u", counts[0], counts[1], c->model.n_vars,
             c->model.n_inputs);
    if (s->digest != params_digest(&c->model, c->values))
        FAIL("the state was taken with other fixed parameter values than this instance has (parameter digest "
             "%016llx, this instance %016llx); set the same parameters first", (unsigned long long)s->digest,
             (unsigned long long)params_digest(&c->model, c->values));
    return 1;
}

static int read_scalars(Cursor *k, FmuState *s, char *err, size_t n_err) {
    uint32_t phase, flags;
    double t[5];
    if (!cur_u32(k, &phase) || !cur_u32(k, &flags)) FAIL("truncated");
    for (int i = 0; i < 5; i++)
        if (!cur_f64(k, &t[i])) FAIL("truncated");
    if (!(phase & PHASES) || (phase & (phase - 1))) FAIL("phase %u is not a phase of this FMU", phase);
    if (flags & ~(uint32_t)(F_MODEL | F_TERMINATED | F_STOP | F_TOL)) FAIL("unknown flags %#x", flags);
    for (int i = 0; i < 5; i++)
        if (!isfinite(t[i])) FAIL("time %d of the state is not finite", i);
    s->run.phase = (int)phase;
    s->has_model = !!(flags & F_MODEL);
    s->run.terminated = !!(flags & F_TERMINATED);
    s->run.stop_defined = !!(flags & F_STOP);
    s->run.tol_defined = !!(flags & F_TOL);
    s->run.time = t[0], s->run.t0 = t[1], s->run.last_ok = t[2], s->run.stop = t[3], s->run.tolerance = t[4];
    int stepping = (phase & (P_STEP | P_FAILED | P_TERMINATED)) != 0;
    if ((stepping && !s->has_model) || (s->has_model && (s->nS == 0 || s->run.time < s->run.t0)))
        FAIL("phase %u and its model (flags %#x, %llu state numbers) do not go together", phase, flags,
             (unsigned long long)s->nS);
    if ((s->run.stop_defined && s->run.stop < s->run.t0) || (s->run.tol_defined && !(s->run.tolerance > 0)))
        FAIL("the stopTime or tolerance of the state is out of range");
    return 1;
}

static int read_values(const Instance *c, Cursor *k, FmuState *s, char *err, size_t n_err) {
    const Model *m = &c->model;
    if (!(s->values = calloc(m->n_vars, sizeof *s->values))) FAIL("out of memory");
    for (uint32_t vr = 0; vr < m->n_vars; vr++) {
        const Variable *v = &m->vars[vr];
        uint8_t type;
        Value *x = &s->values[vr];
        if (!cur_u8(k, &type) || type != v->type) FAIL("value %u (%s) is not a %s", vr, v->name, type_name(v->type));
        int ok = type == T_REAL ? cur_f64(k, &x->r) : type == T_STRING ? cur_str(k, &x->s) : cur_i64(k, &x->i);
        if (ok && type == T_REAL_ARRAY) /* its size is the value of its structural parameter, read before */
            ok = x->i == s->values[v->dim].i && cur_f64s(k, (uint64_t)x->i, &x->a);
        if (!ok) FAIL("value %u (%s) is truncated or corrupt", vr, v->name);
        if (type == T_REAL && v->causality != C_INPUT && !isfinite(x->r) && (s->has_model || v->causality != C_PARAMETER))
            FAIL("%s = %g: not a finite number", v->name, x->r);
        if (type == T_BOOLEAN && x->i != 0 && x->i != 1) FAIL("%s = %lld is not a Boolean", v->name, (long long)x->i);
        if (type == T_INTEGER && (x->i < INT32_MIN || x->i > INT32_MAX)) FAIL("%s is out of range", v->name);
    }
    if (params_digest(m, s->values) != s->digest) FAIL("the parameter digest does not match its values (corrupt)");
    return 1;
}

static int read_arrays(const Instance *c, Cursor *k, FmuState *s, char *err, size_t n_err) {
    const Native *n = &c->nat;
    if (!cur_f64s(k, c->model.n_inputs, &s->du)) FAIL("the input derivatives are truncated");
    for (uint32_t i = 0; i < c->model.n_inputs; i++)
        if (!isfinite(s->du[i])) FAIL("input derivative %u is not finite", i);
    if (n->plan && n->digest == s->digest &&
        ((uint64_t)n->sizes[SZ_S] != s->nS || (uint64_t)n->sizes[SZ_SI] != s->nSI) && s->has_model)
        FAIL("the state holds %llu + %llu state numbers, this model has %lld + %lld", (unsigned long long)s->nS,
             (unsigned long long)s->nSI, (long long)n->sizes[SZ_S], (long long)n->sizes[SZ_SI]);
    if (!cur_f64s(k, s->nS, &s->S) || !cur_i64s(k, s->nSI, &s->SI)) FAIL("the model state is truncated");
    for (uint64_t i = 0; i < s->nS; i++)
        if (!isfinite(s->S[i])) FAIL("model state number %llu is not finite", (unsigned long long)i);
    if (cur_left(k)) FAIL("%zu bytes after the end of the state", cur_left(k));
    return 1;
}

int state_read(const Instance *c, const uint8_t *data, size_t size, FmuState *s, char *err, size_t n_err) {
    Cursor k = cursor(data, size);
    uint32_t counts[2];
    return read_header(c, &k, size, s, counts, err, n_err) && read_scalars(&k, s, err, n_err) &&
           read_values(c, &k, s, err, n_err) && read_arrays(c, &k, s, err, n_err);
}
