/*
 * model.c - reading resources/model.bin (model.h), values, and the parameter digest.
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "records.h"

#define MODEL_MAGIC "ANCFMODL"
#define MODEL_VERSION 1
#define MAX_FILE ((size_t)1 << 34) /* 16 GiB: larger is not a file of ours */

char *path_join(const char *dir, const char *name) {
    size_t n = strlen(dir) + strlen(name) + 2;
    char *p = malloc(n);
    if (p) snprintf(p, n, "%s/%s", dir, name);
    return p;
}

int read_file(const char *path, uint8_t **data, size_t *n, int *missing, char *err, size_t n_err) {
    *missing = 0;
    FILE *f = fopen(path, "rb");
    if (!f) {
        *missing = errno == ENOENT;
        snprintf(err, n_err, "cannot open %s: %s", path, error_text(errno));
        return 0;
    }
    long size = fseek(f, 0, SEEK_END) == 0 ? ftell(f) : -1;
    if (size < 0 || (size_t)size > MAX_FILE || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        snprintf(err, n_err, "cannot read %s (size %ld)", path, size);
        return 0;
    }
    *data = malloc(size ? (size_t)size : 1);
    if (!*data) {
        fclose(f);
        snprintf(err, n_err, "out of memory reading %s (%ld bytes)", path, size);
        return 0;
    }
    size_t got = fread(*data, 1, (size_t)size, f);
    fclose(f);
    if (got != (size_t)size) {
        free(*data);
        snprintf(err, n_err, "cannot read %s: %zu of %ld bytes", path, got, size);
        return 0;
    }
    *n = (size_t)size;
    return 1;
}

/* ------------------------------------------------------------------ values */
int value_copy(Value *dst, const Value *src, int type) {
    dst->r = src->r;
    dst->i = src->i;
    dst->s = NULL;
    dst->a = NULL;
    if (type == T_REAL_ARRAY) {
        size_t n = dst->i > 0 ? (size_t)dst->i : 0;
        if (!(dst->a = calloc(n + 1, sizeof *dst->a))) return 0;
        if (src->a) memcpy(dst->a, src->a, n * sizeof *dst->a);
    }
    if (type == T_STRING) {
        const char *s = src->s ? src->s : "";
        size_t n = strlen(s) + 1;
        if (!(dst->s = malloc(n))) return 0;
        memcpy(dst->s, s, n);
    }
    return 1;
}

void value_free(Value *v, int type) {
    if (type == T_STRING) free(v->s);
    if (type == T_REAL_ARRAY) free(v->a);
    v->s = NULL;
    v->a = NULL;
}

const char *type_name(int type) {
    static const char *names[] = {"?", "Real", "Integer", "Boolean", "String", "UInt64", "Float64 array"};
    return names[type >= T_REAL && type <= T_REAL_ARRAY ? type : 0];
}

const char *causality_name(int causality) {
    static const char *names[] = {"?", "parameter", "calculated parameter", "input", "output",
                                  "structural parameter"};
    return names[causality >= C_PARAMETER && causality <= C_STRUCTURAL ? causality : 0];
}

uint64_t params_digest(const Model *m, const Value *values) {
    uint64_t h = FNV_OFFSET;
    for (uint32_t vr = 0; vr < m->n_vars; vr++) {
        const Variable *v = &m->vars[vr];
        if (v->causality != C_PARAMETER && v->causality != C_STRUCTURAL) continue;
        uint8_t type = v->type;
        h = fnv1a(h, &vr, 4);
        h = fnv1a(h, &type, 1);
        if (type == T_REAL) {
            h = fnv1a(h, &values[vr].r, 8);
        } else if (type == T_STRING) {
            uint32_t n = (uint32_t)strlen(values[vr].s);
            h = fnv1a(h, &n, 4);
            h = fnv1a(h, values[vr].s, n);
        } else {
            h = fnv1a(h, &values[vr].i, 8);
        }
    }
    return h;
}

int input_index(const Model *m, uint32_t vr) {
    for (uint32_t k = 0; k < m->n_inputs; k++)
        if (m->inputs[k] == vr) return (int)k;
    return -1;
}

/* ------------------------------------------------------------------ model.bin */
static int read_value(Cursor *c, int type, Value *v) {
    memset(v, 0, sizeof *v);
    if (type == T_REAL) return cur_f64(c, &v->r);
    if (type == T_STRING) return cur_str(c, &v->s);
    if (type == T_REAL_ARRAY) return 1; /* its size: read_variable */
    return cur_i64(c, &v->i);
}

/* an array's size is a structural parameter declared before it; its start value holds the start size */
static int read_dimension(Model *m, Cursor *p, Variable *v) {
    if (v->type != T_REAL_ARRAY) return v->type != T_UINT64 || (v->causality == C_STRUCTURAL && v->start.i >= 0);
    if (!cur_u32(p, &v->dim) || v->dim >= m->n_vars || m->vars[v->dim].type != T_UINT64 ||
        v->causality != C_OUTPUT)
        return 0;
    v->start.i = m->vars[v->dim].start.i;
    return 1;
}

static int read_variable(Model *m, Cursor *p, char *err, size_t n_err) {
    uint32_t vr;
    uint8_t type, causality;
    Variable v;
    memset(&v, 0, sizeof v);
    int ok = cur_u32(p, &vr) && cur_u8(p, &type) && cur_u8(p, &causality) && cur_str(p, &v.name) &&
             type >= T_REAL && type <= T_REAL_ARRAY && causality >= C_PARAMETER && causality <= C_STRUCTURAL &&
             read_value(p, type, &v.start) && vr == m->n_vars;
    v.type = type;
    v.causality = causality;
    if (!ok || !read_dimension(m, p, &v)) {
        free(v.name);
        snprintf(err, n_err, "variable record %u is corrupt", m->n_vars);
        return 0;
    }
    v.type = type;
    v.causality = causality;
    Variable *vars = realloc(m->vars, (m->n_vars + 1) * sizeof *vars);
    uint32_t *inputs = realloc(m->inputs, (m->n_inputs + 1) * sizeof *inputs);
    if (vars) m->vars = vars;
    if (inputs) m->inputs = inputs;
    if (!vars || !inputs) {
        free(v.name);
        value_free(&v.start, type);
        snprintf(err, n_err, "out of memory");
        return 0;
    }
    m->vars[m->n_vars++] = v;
    if (causality == C_INPUT && type == T_REAL) m->inputs[m->n_inputs++] = vr;
    return 1;
}

static int read_record(Model *m, uint32_t tag, Cursor *p, char *err, size_t n_err) {
    int ok = 1;
    if (tag == 1) ok = cur_str(p, &m->name);
    else if (tag == 2) ok = cur_str(p, &m->guid);
    else if (tag == 3) ok = cur_str(p, &m->family);
    else if (tag == 4) ok = cur_str(p, &m->runtime_module) && cur_str(p, &m->slave_module) && cur_str(p, &m->slave_class);
    else if (tag == 5) return read_variable(m, p, err, n_err);
    else if (tag == 7) ok = !m->requires && cur_str(p, &m->requires);
    else if (tag == 6) {
        char **cats = realloc(m->categories, (m->n_categories + 1) * sizeof *cats);
        if (!cats) return snprintf(err, n_err, "out of memory"), 0;
        m->categories = cats;
        ok = cur_str(p, &m->categories[m->n_categories]);
        if (ok) m->n_categories++;
    }
    if (!ok) snprintf(err, n_err, "record %u is corrupt", tag);
    return ok;
}

static int model_parse(const uint8_t *data, size_t n, Model *m, char *err, size_t n_err) {
    uint32_t version, count, tag;
    Cursor records, payload;
    if (!container_open(data, n, MODEL_MAGIC, MODEL_VERSION, &version, &count, &records, err, n_err)) return 0;
    for (uint32_t k = 0; k < count; k++) {
        if (!next_record(&records, &tag, &payload)) {
            snprintf(err, n_err, "record %u of %u is truncated", k, count);
            return 0;
        }
        if (!read_record(m, tag, &payload, err, n_err)) return 0;
    }
    if (!m->name || !m->guid || !m->family || !m->runtime_module || !m->n_vars) {
        snprintf(err, n_err, "incomplete: no name, GUID, family, builder or variables");
        return 0;
    }
    return 1;
}

int model_load(const char *resources, Model *m, char *err, size_t n_err) {
    memset(m, 0, sizeof *m);
    char *path = path_join(resources, MODEL_FILE), detail[512];
    uint8_t *data = NULL;
    size_t n = 0;
    int missing, ok = path && read_file(path, &data, &n, &missing, detail, sizeof detail);
    if (ok) ok = model_parse(data, n, m, detail, sizeof detail);
    if (!ok) {
        snprintf(err, n_err, "%s: %s (the FMU's resources are incomplete or come from another build)",
                 path ? path : MODEL_FILE, detail);
        model_free(m);
    }
    free(data);
    free(path);
    return ok;
}

void model_free(Model *m) {
    for (uint32_t k = 0; k < m->n_vars; k++) {
        free(m->vars[k].name);
        value_free(&m->vars[k].start, m->vars[k].type);
    }
    for (uint32_t k = 0; k < m->n_categories; k++) free(m->categories[k]);
    free(m->vars);
    free(m->inputs);
    free(m->categories);
    free(m->name);
    free(m->guid);
    free(m->family);
    free(m->runtime_module);
    free(m->slave_module);
    free(m->slave_class);
    free(m->requires);
    memset(m, 0, sizeof *m);
}
