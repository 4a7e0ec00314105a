/*
 * plan.c - reading a plan (plan.h): every record bounds-checked, every value reference checked against the
 * model, every message template checked before it is used (only %g %G %e %E %f %d %i and %% with flags
 * "-+ 0#", a width and a precision of at most two digits; one info slot per directive), so a corrupt plan is
 * an error with a reason and a template can never read past its arguments.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "plan.h"
#include "records.h"

#define PLAN_MAGIC "ANCFPLAN"
#define PLAN_VERSION 1
#define TAG_CHECKSUM 15

/* One printf directive at ``s`` (after its '%'): its length, or 0 if it is not an allowed one. ``conv``: the
 * conversion character. */
static size_t directive(const char *s, char *conv) {
    size_t k = strspn(s, "-+ 0#");
    if (k > 5) return 0;
    for (int part = 0; part < 2; part++) {
        if (part == 1) {
            if (s[k] != '.') break;
            k++;
        }
        size_t d = strspn(s + k, "0123456789");
        if (d > 2) return 0;
        k += d;
    }
    if (!s[k] || !strchr("gGeEfdi", s[k])) return 0;
    *conv = s[k];
    return k + 1;
}

/* the number of directives of ``text``, or -1 if one is not allowed */
static long count_directives(const char *text) {
    long n = 0;
    char conv;
    for (const char *p = text; *p; p++) {
        if (*p != '%') continue;
        if (p[1] == '%') {
            p++;
            continue;
        }
        size_t len = directive(p + 1, &conv);
        if (!len) return -1;
        p += len;
        n++;
    }
    return n;
}

static void append(char *out, size_t n_out, size_t *at, const char *s, size_t n) {
    if (*at + 1 >= n_out) return;
    if (n > n_out - 1 - *at) n = n_out - 1 - *at;
    memcpy(out + *at, s, n);
    *at += n;
    out[*at] = '\0';
}

/* one directive of length ``len`` at ``d`` (after '%') with ``value`` */
static void format_one(const char *d, size_t len, char conv, double value, char *buf, size_t n_buf) {
    char fmt[16] = "%";
    memcpy(fmt + 1, d, len - 1);
    fmt[len] = '\0';
    if ((conv == 'd' || conv == 'i') && isfinite(value) && fabs(value) < 9e18) {
        strcat(fmt, "lld");
        snprintf(buf, n_buf, fmt, (long long)value);
    } else {
        fmt[len] = (conv == 'd' || conv == 'i') ? 'g' : conv;
        fmt[len + 1] = '\0';
        snprintf(buf, n_buf, fmt, value);
    }
}

int plan_format(const Plan *p, int64_t status, const double *info, size_t n_info, char *out, size_t n_out) {
    const Template *t = NULL;
    int64_t code = status;
    if (p->has_info_message) {
        double named = p->info_message < n_info ? info[p->info_message] : -1.0;
        if (!(named >= 0 && named < 1e9)) return 0;
        code = (int64_t)named;
    }
    for (uint32_t k = 0; k < p->n_tpl && !t; k++)
        if (p->tpl[k].code == code) t = &p->tpl[k];
    if (!t || n_out == 0) return 0;
    size_t at = 0, arg = 0;
    char conv, piece[64];
    out[0] = '\0';
    for (const char *s = t->text; *s; s++) {
        if (*s != '%') {
            append(out, n_out, &at, s, 1);
        } else if (s[1] == '%') {
            append(out, n_out, &at, "%", 1);
            s++;
        } else {
            size_t len = directive(s + 1, &conv);
            uint32_t slot = arg < t->n_args ? t->args[arg] : UINT32_MAX;
            double value = slot < n_info ? info[slot] : NAN;
            format_one(s + 1, len, conv, value, piece, sizeof piece);
            append(out, n_out, &at, piece, strlen(piece));
            s += len;
            arg++;
        }
    }
    return 1;
}

/* ------------------------------------------------------------------ parsing */
static int read_calculated(Plan *p, Cursor *c) {
    Calculated *calc = realloc(p->calc, (p->n_calc + 1) * sizeof *calc);
    if (!calc) return 0;
    p->calc = calc;
    Calculated *x = &calc[p->n_calc];
    memset(x, 0, sizeof *x);
    if (!cur_u32(c, &x->vr) || !cur_u8(c, &x->type)) return 0;
    int ok = x->type == T_REAL ? cur_f64(c, &x->value.r)
             : x->type == T_STRING ? cur_str(c, &x->value.s)
             : (x->type == T_INTEGER || x->type == T_BOOLEAN) ? cur_i64(c, &x->value.i) : 0;
    if (ok) p->n_calc++;
    return ok;
}

static int read_message(Plan *p, Cursor *c) {
    PlanMessage *m = realloc(p->msgs, (p->n_msgs + 1) * sizeof *m);
    if (!m) return 0;
    p->msgs = m;
    uint32_t status;
    if (!cur_u32(c, &status) || status > 4 || !cur_str(c, &m[p->n_msgs].text)) return 0;
    m[p->n_msgs++].status = (int)status;
    return 1;
}

static int read_template(Plan *p, Cursor *c) {
    Template *t = realloc(p->tpl, (p->n_tpl + 1) * sizeof *t);
    if (!t) return 0;
    p->tpl = t;
    Template *x = &t[p->n_tpl];
    memset(x, 0, sizeof *x);
    if (!cur_i64(c, &x->code) || !cur_u32(c, &x->n_args) || x->n_args > 64 || !cur_u32s(c, x->n_args, &x->args)) {
        free(x->args);
        return 0;
    }
    if (!cur_str(c, &x->text) || count_directives(x->text) != (long)x->n_args) {
        free(x->args);
        free(x->text);
        return 0;
    }
    p->n_tpl++;
    return 1;
}

/* an array record: the whole payload, ``size`` bytes per element */
static int read_array(Cursor *c, size_t size, void **out, uint64_t *count) {
    size_t n = cur_left(c);
    if (n % size || *out) return 0;
    *count = n / size;
    return size == 4 ? cur_u32s(c, *count, (uint32_t **)out) : cur_f64s(c, *count, (double **)out);
}

static int read_record(Plan *p, uint32_t tag, Cursor *c) {
    uint64_t n = 0;
    int ok;
    switch (tag) {
    case 1: ok = !p->family && cur_str(c, &p->family); break;
    case 2: ok = read_array(c, 8, (void **)&p->F, &p->nF); break;
    case 3: ok = read_array(c, 8, (void **)&p->I, &p->nI); break;
    case 4: ok = read_array(c, 8, (void **)&p->S0, &p->nS0); break;
    case 5: ok = read_array(c, 8, (void **)&p->SI0, &p->nSI0); break;
    case 6: ok = read_array(c, 4, (void **)&p->in_vr, &n) && n < UINT32_MAX; p->n_in = (uint32_t)n; break;
    case 7: ok = read_array(c, 4, (void **)&p->out_vr, &n) && n < UINT32_MAX; p->n_out = (uint32_t)n; break;
    case 8: ok = read_calculated(p, c); break;
    case 9: ok = read_message(p, c); break;
    case 10: ok = read_template(p, c); break;
    case 11: ok = !p->error && cur_str(c, &p->error); break;
    case 12: ok = cur_f64(c, &p->t0) && isfinite(p->t0); p->has_t0 = 1; break;
    case 13: ok = cur_u64(c, &p->digest); p->has_digest = 1; break;
    case 14: ok = cur_u32(c, &p->info_t); p->has_info_t = 1; break;
    case 16: ok = !p->env_error && cur_str(c, &p->env_error); break;
    case 17: ok = cur_u32(c, &p->info_message); p->has_info_message = 1; break;
    default: ok = 1; /* an unknown record of a newer writer: skipped */
    }
    return ok && cur_left(c) == 0;
}

/* the plan's value references and types agree with the model */
static int check_against(const Plan *p, const Model *m, char *err, size_t n_err) {
    for (uint32_t k = 0; k < p->n_in; k++) {
        uint32_t vr = p->in_vr[k];
        if (vr >= m->n_vars || m->vars[vr].causality != C_INPUT || m->vars[vr].type != T_REAL) {
            snprintf(err, n_err, "input %u of the plan (value reference %u) is not a Real input of %s", k, vr, m->name);
            return 0;
        }
    }
    for (uint32_t k = 0; k < p->n_out; k++) {
        uint32_t vr = p->out_vr[k];
        if (vr == NO_VARIABLE) continue;
        if (vr >= m->n_vars || m->vars[vr].causality != C_OUTPUT ||
            (m->vars[vr].type != T_REAL && m->vars[vr].type != T_REAL_ARRAY)) {
            snprintf(err, n_err, "output %u of the plan (value reference %u) is not a Real output of %s", k, vr,
                     m->name);
            return 0;
        }
    }
    for (uint32_t k = 0; k < p->n_calc; k++) {
        const Calculated *x = &p->calc[k];
        if (x->vr >= m->n_vars || m->vars[x->vr].causality != C_CALCULATED || m->vars[x->vr].type != x->type) {
            snprintf(err, n_err, "calculated value %u (value reference %u) is not a %s calculated parameter of %s", k,
                     x->vr, type_name(x->type), m->name);
            return 0;
        }
    }
    return 1;
}

static int plan_complete(const Plan *p, const Model *m, char *err, size_t n_err) {
    if (p->error || p->env_error) return 1;
    if (!p->family || !p->F || !p->I || !p->S0 || !p->SI0 || !p->in_vr || !p->out_vr || !p->has_info_t) {
        snprintf(err, n_err, "incomplete: a family, F, I, S0, SI0, the inputs, the outputs and INFO_T are needed");
        return 0;
    }
    if (strcmp(p->family, m->family) != 0) {
        snprintf(err, n_err, "a plan of family %s for an FMU of family %s", p->family, m->family);
        return 0;
    }
    return check_against(p, m, err, n_err);
}

Plan *plan_parse(const uint8_t *data, size_t n, const Model *m, char *err, size_t n_err) {
    uint32_t version, count, tag;
    Cursor records, payload;
    if (!container_open(data, n, PLAN_MAGIC, PLAN_VERSION, &version, &count, &records, err, n_err)) return NULL;
    Plan *p = calloc(1, sizeof *p);
    if (!p) {
        snprintf(err, n_err, "out of memory");
        return NULL;
    }
    int checked = 0;
    for (uint32_t k = 0; k < count; k++) {
        size_t start = CONTAINER_HEADER + records.off;
        tag = 0;
        int ok = next_record(&records, &tag, &payload);
        if (ok && tag == TAG_CHECKSUM) {
            uint64_t sum;
            ok = k == count - 1 && cur_u64(&payload, &sum) && sum == crc32_of(data, start);
            checked = ok;
        } else if (ok) {
            ok = read_record(p, tag, &payload);
        }
        if (!ok) {
            snprintf(err, n_err, "record %u of %u (tag %u) is corrupt or truncated", k, count, tag);
            plan_free(p);
            return NULL;
        }
    }
    if (!checked || cur_left(&records) || !plan_complete(p, m, err, n_err)) {
        if (!checked) snprintf(err, n_err, "no checksum record at its end (truncated or not a plan of ours)");
        else if (cur_left(&records)) snprintf(err, n_err, "%zu bytes after the last record", cur_left(&records));
        plan_free(p);
        return NULL;
    }
    return p;
}

void plan_free(Plan *p) {
    if (!p) return;
    for (uint32_t k = 0; k < p->n_calc; k++) value_free(&p->calc[k].value, p->calc[k].type);
    for (uint32_t k = 0; k < p->n_msgs; k++) free(p->msgs[k].text);
    for (uint32_t k = 0; k < p->n_tpl; k++) {
        free(p->tpl[k].args);
        free(p->tpl[k].text);
    }
    free(p->calc);
    free(p->msgs);
    free(p->tpl);
    free(p->family);
    free(p->error);
    free(p->env_error);
    free(p->F);
    free(p->I);
    free(p->S0);
    free(p->SI0);
    free(p->in_vr);
    free(p->out_vr);
    free(p);
}
