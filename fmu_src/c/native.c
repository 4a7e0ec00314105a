/*
 * native.c - the model of an instance: its plan (the prebuilt one for the start values, the last one the
 * builder made, or a new one from the builder), its buffers, the native init, and the native doStep.
 *
 * doStep checks the time (currentCommunicationPoint equals the FMU's time within TIME_TOLERANCE), the step
 * (finite, > 0), stopTime (a step past it is an error that changes nothing) and the inputs (not finite: a
 * discard that changes nothing, naming the input), then calls the family's step once. A step that fails
 * (status > 0) is a discard: the state is the last good one (where the native step left it), the last
 * successful time says where, the reason is logged once, and the instance is terminated (step failed: the
 * step halving inside the native step has failed already, so going on cannot succeed; restoring an earlier
 * FMU state or a reset clears it).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "instance.h"

/* the native entries: the object compiled ahead of time (fmu_src/packaging/native.py) declares them */
#include "native/ancf_native.h"

_Static_assert(NATIVE_RAISED == ANCF_NATIVE_RAISED, "the raised status of the native ABI");
_Static_assert((int)SZ_ABI == (int)ANCF_SIZE_ABI && (int)N_SIZES == (int)ANCF_N_SIZES, "the sizes of the native ABI");

static const Family FAMILIES[] = {
    {"mechanism", ancf_mechanism_sizes, ancf_mechanism_init, ancf_mechanism_step},
    {"controller", ancf_controller_sizes, ancf_controller_init, ancf_controller_step},
};

const Family *family_find(const char *name) {
    for (size_t k = 0; k < sizeof FAMILIES / sizeof FAMILIES[0]; k++)
        if (!strcmp(FAMILIES[k].name, name)) return &FAMILIES[k];
    return NULL;
}

/* ------------------------------------------------------------------ buffers */
static void *numbers(int64_t n) { return calloc((size_t)(n > 0 ? n : 1), 8); }

int native_open(Native *n, const Plan *p, uint64_t digest, char *err, size_t n_err) {
    memset(n, 0, sizeof *n);
    const Family *fam = family_find(p->family);
    int64_t *s = n->sizes;
    int64_t status = fam ? fam->sizes(p->F, p->I, s) : -1;
    if (status != 0) {
        snprintf(err, n_err, "the native %s entries refuse the plan's model (sizes: status %lld)", p->family,
                 (long long)status);
        return 0;
    }
    for (int k = 0; k < N_SIZES; k++) {
        if (s[k] < 0 || s[k] > MAX_BUFFER) {
            snprintf(err, n_err, "the native sizes are out of range (size %d is %lld)", k, (long long)s[k]);
            return 0;
        }
    }
    if (s[SZ_ABI] != NATIVE_ABI_VERSION || (uint64_t)s[SZ_S] != p->nS0 || (uint64_t)s[SZ_SI] != p->nSI0 ||
        s[SZ_IN] != p->n_in || s[SZ_OUT] != p->n_out || p->info_t >= (uint64_t)s[SZ_INFO]) {
        snprintf(err, n_err, "the plan and the native entries disagree (ABI %lld, this binary %d; S %lld/%llu, "
                 "SI %lld/%llu, inputs %lld/%u, outputs %lld/%u, info %lld)", (long long)s[SZ_ABI],
                 NATIVE_ABI_VERSION, (long long)s[SZ_S], (unsigned long long)p->nS0, (long long)s[SZ_SI],
                 (unsigned long long)p->nSI0, (long long)s[SZ_IN], p->n_in, (long long)s[SZ_OUT], p->n_out,
                 (long long)s[SZ_INFO]);
        return 0;
    }
    n->S = numbers(s[SZ_S]);
    n->SI = numbers(s[SZ_SI]);
    n->W = numbers(s[SZ_W]);
    n->WI = numbers(s[SZ_WI]);
    n->u = numbers(s[SZ_IN]);
    n->du = numbers(s[SZ_IN]);
    n->y = numbers(s[SZ_OUT]);
    n->info = numbers(s[SZ_INFO]);
    if (!n->S || !n->SI || !n->W || !n->WI || !n->u || !n->du || !n->y || !n->info) {
        native_close(n);
        snprintf(err, n_err, "out of memory for the model's buffers (%lld + %lld numbers)", (long long)s[SZ_S],
                 (long long)s[SZ_W]);
        return 0;
    }
    n->fam = fam;
    n->plan = p;
    n->digest = digest;
    native_rewind(n);
    return 1;
}

void native_rewind(Native *n) {
    memcpy(n->S, n->plan->S0, (size_t)n->plan->nS0 * 8);
    memcpy(n->SI, n->plan->SI0, (size_t)n->plan->nSI0 * 8);
    n->initialised = 0;
}

void native_close(Native *n) {
    free(n->S);
    free(n->SI);
    free(n->W);
    free(n->WI);
    free(n->u);
    free(n->du);
    free(n->y);
    free(n->info);
    memset(n, 0, sizeof *n);
}

/* ------------------------------------------------------------------ the plan */
static int plan_fits(const Instance *c, const Plan *p, uint64_t digest) {
    return p && p->has_digest && p->digest == digest && (!p->has_t0 || p->t0 == c->run.t0);
}

static Plan *read_prebuilt(Instance *c, const char *fname) {
    char err[512];
    uint8_t *data = NULL;
    size_t n;
    int missing = 0;
    char *path = path_join(c->resources, PLAN_FILE);
    if (path && read_file(path, &data, &n, &missing, err, sizeof err)) {
        c->prebuilt = plan_parse(data, n, &c->model, err, sizeof err);
        if (!c->prebuilt) core_error(c, "%s: %s is corrupt: %s", fname, path, err);
    } else if (!missing) {
        core_error(c, "%s: %s", fname, err);
    }
    c->prebuilt_read = c->prebuilt || missing;
    free(data);
    free(path);
    return c->prebuilt;
}

/* a plan that says why there is no model (kept like any plan: the same parameters do not retry) */
static Plan *error_plan(uint64_t digest, const char *text) {
    Plan *p = calloc(1, sizeof *p);
    size_t n = strlen(text) + 1;
    if (p && (p->error = malloc(n))) {
        memcpy(p->error, text, n);
        p->has_digest = 1;
        p->digest = digest;
        return p;
    }
    free(p);
    return NULL;
}

static Plan *keep(Instance *c, Plan *p) {
    int slot = c->built[0] == c->nat.plan; /* keep the plan in use (an FMU state may still need it) */
    plan_free(c->built[slot]);
    return c->built[slot] = p;
}

static Plan *build(Instance *c, const char *fname, uint64_t digest) {
    char err[4096], tried[4400], text[8800];
    uint8_t *data = NULL;
    size_t n = 0;
    if (!builder_run(c, &data, &n, tried, sizeof tried, err, sizeof err)) {
        Plan *p = error_plan(digest, err);
        return p ? keep(c, p) : (core_error(c, "%s: %s", fname, err), NULL);
    }
    Plan *p = plan_parse(data, n, &c->model, err, sizeof err);
    free(data);
    if (!p) return core_error(c, "%s: the builder's plan is corrupt: %s", fname, err), NULL;
    if (!p->has_digest || p->digest != digest) {
        plan_free(p);
        return core_error(c, "%s: the builder answered for other parameter values", fname), NULL;
    }
    if (p->env_error) {
        snprintf(text, sizeof text, "parameters other than the start values need a Python process to build the "
                 "model: %s: %s. Set ANCF_FMU_PYTHON to a python executable that has them", tried, p->env_error);
        plan_free(p);
        if (!(p = error_plan(digest, text))) return core_error(c, "%s: %s", fname, text), NULL;
    }
    return keep(c, p);
}

const Plan *plan_for(Instance *c, const char *fname, const Value *values) {
    uint64_t digest = params_digest(&c->model, values);
    if (c->nat.plan && c->nat.digest == digest && plan_fits(c, c->nat.plan, digest)) return c->nat.plan;
    if (!c->prebuilt_read && !read_prebuilt(c, fname) && !c->prebuilt_read) return NULL;
    if (plan_fits(c, c->prebuilt, digest)) return c->prebuilt;
    for (int k = 0; k < 2; k++)
        if (plan_fits(c, c->built[k], digest)) return c->built[k];
    return build(c, fname, digest);
}

/* ------------------------------------------------------------------ init */
static void log_plan_messages(Instance *c, Plan *p) {
    if (p->logged) return;
    p->logged = 1;
    for (uint32_t k = 0; k < p->n_msgs; k++) core_log(c, p->msgs[k].status, NULL, "%s", p->msgs[k].text);
}

void publish_outputs(Instance *c) {
    const Plan *p = c->nat.plan;
    int64_t element = 0; /* an array's elements are consecutive outputs of the same value reference */
    for (uint32_t k = 0; k < p->n_out; k++) {
        uint32_t vr = p->out_vr[k];
        if (vr == NO_VARIABLE) continue;
        element = (k > 0 && p->out_vr[k - 1] == vr) ? element + 1 : 0;
        Value *v = &c->values[vr];
        if (c->model.vars[vr].type != T_REAL_ARRAY) v->r = c->nat.y[k];
        else if (element < v->i) v->a[element] = c->nat.y[k];
    }
}

static int set_calculated(Instance *c, const Plan *p) {
    for (uint32_t k = 0; k < p->n_calc; k++) {
        Value v;
        if (!value_copy(&v, &p->calc[k].value, p->calc[k].type)) return 0;
        value_free(&c->values[p->calc[k].vr], p->calc[k].type);
        c->values[p->calc[k].vr] = v;
    }
    return 1;
}

/* u and du from the input values; the index of the first one that is not finite, or -1 */
static int gather_inputs(Instance *c) {
    Native *n = &c->nat;
    int bad = -1;
    for (uint32_t k = 0; k < n->plan->n_in; k++) {
        uint32_t vr = n->plan->in_vr[k];
        n->u[k] = c->values[vr].r;
        n->du[k] = c->du[input_index(&c->model, vr)];
        if (bad < 0 && !(isfinite(n->u[k]))) bad = (int)k;
    }
    return bad;
}

static const char *native_reason(Instance *c, int64_t status, char *buf, size_t n) {
    Native *nat = &c->nat;
    if (!plan_format(nat->plan, status, nat->info, (size_t)nat->sizes[SZ_INFO], buf, n))
        snprintf(buf, n, "the native %s entry failed with status %lld", nat->fam->name, (long long)status);
    return buf;
}

int model_ready(Instance *c, const char *fname) {
    uint64_t digest = params_digest(&c->model, c->values);
    if (c->nat.initialised && !c->dirty && c->nat.digest == digest) return ST_OK;
    Plan *p = (Plan *)plan_for(c, fname, c->values);
    if (!p) return ST_ERROR;
    log_plan_messages(c, p);
    if (p->error) return core_error(c, "%s: %s", fname, p->error);
    char err[1024];
    if (c->nat.plan == p) native_rewind(&c->nat);
    else if ((native_close(&c->nat), !native_open(&c->nat, p, digest, err, sizeof err)))
        return core_error(c, "%s: %s", fname, err);
    if (!set_calculated(c, p)) return core_error(c, "%s: out of memory", fname);
    int bad = gather_inputs(c);
    if (bad >= 0)
        return core_error(c, "%s: input %s is %g: the model cannot start from an input that is not finite", fname,
                          c->model.vars[p->in_vr[bad]].name, c->nat.u[bad]);
    Native *n = &c->nat;
    int64_t status = n->fam->init(p->F, p->I, n->S, n->SI, n->W, n->WI, c->run.t0, n->u, n->du, n->y, n->info);
    if (status != 0) return core_error(c, "%s: the initial state cannot be computed: %s", fname,
                                       native_reason(c, status, err, sizeof err));
    publish_outputs(c);
    n->initialised = 1;
    c->dirty = 0;
    core_log(c, ST_OK, "logEvents", "%s: %s initialised at t=%g (%lld state numbers)", fname, c->model.name, c->run.t0,
             (long long)n->sizes[SZ_S]);
    return ST_OK;
}

/* ------------------------------------------------------------------ doStep */
static int step_checks(Instance *c, const char *fname, double t, double h) {
    if (!(isfinite(h) && h > 0.0))
        return core_error(c, "%s: communicationStepSize must be a finite number > 0, got %g; nothing was done",
                          fname, h);
    if (!isfinite(t) || fabs(t - c->run.time) > TIME_TOLERANCE * fmax(1.0, fabs(c->run.time)))
        return core_error(c, "%s: currentCommunicationPoint %.17g is not the FMU's time %.17g (the end of the "
                          "last step); nothing was done", fname, t, c->run.time);
    if (c->run.stop_defined && c->run.time + h > c->run.stop + TIME_TOLERANCE * fmax(1.0, fabs(c->run.stop)))
        return core_error(c, "%s: a step of %g from t=%.17g ends past stopTime %.17g; nothing was done", fname, h,
                          c->run.time, c->run.stop);
    return ST_OK;
}

/* the inputs move along their derivatives by ``dt`` */
static void advance_inputs(Instance *c, double dt) {
    for (uint32_t k = 0; k < c->model.n_inputs; k++) c->values[c->model.inputs[k]].r += c->du[k] * dt;
}

static int step_failed(Instance *c, const char *fname, double h, int64_t status) {
    Native *n = &c->nat;
    double t = c->run.time, reached = n->info[n->plan->info_t];
    char reason[1024];
    if (!(isfinite(reached) && reached >= t && reached <= t + h)) reached = t;
    if (reached > t) {
        publish_outputs(c);
        advance_inputs(c, reached - t);
    }
    c->run.time = c->run.last_ok = reached;
    c->run.terminated = 1;
    c->run.phase = P_FAILED;
    core_log(c, ST_DISCARD, NULL, "%s from t=%.15g with step %g discarded: %s. The state is the last good one, at "
             "t=%.15g (the last successful time); the FMU cannot go on from there (terminated): restore an earlier "
             "FMU state and retry with a shorter step, or reset", fname, t, h,
             native_reason(c, status, reason, sizeof reason), reached);
    return ST_DISCARD;
}

/* a warning the step reports (an error estimate passed the stated accuracy: once, the state remembers it),
 * logged with the template it names: ST_WARNING, else ST_OK */
static int step_warning(Instance *c, const char *fname) {
    Native *n = &c->nat;
    const Plan *p = n->plan;
    if (n->sizes[SZ_INFO] <= INFO_WARNING || !(n->info[INFO_WARNING] > 0.0)) return ST_OK;
    char text[1024];
    double named = p->has_info_message ? n->info[p->info_message] : 0.0;
    if (p->has_info_message) n->info[p->info_message] = n->info[INFO_WARNING];
    int ok = plan_format(p, (int64_t)n->info[INFO_WARNING], n->info, (size_t)n->sizes[SZ_INFO], text, sizeof text);
    if (p->has_info_message) n->info[p->info_message] = named;
    if (!ok) return ST_OK;
    core_log(c, ST_WARNING, NULL, "%s: %s", fname, text);
    return ST_WARNING;
}

int core_do_step(Instance *c, const char *fname, double t, double h) {
    if (!allowed(c, fname, P_STEP) || step_checks(c, fname, t, h) != ST_OK) return ST_ERROR;
    Native *n = &c->nat;
    const Plan *p = n->plan;
    int bad = gather_inputs(c);
    if (bad >= 0)
        return core_log_status(c, ST_DISCARD, "%s: input %s is %g, not a finite number: the step was not taken "
                               "(nothing changed); set a finite value and step again", fname,
                               c->model.vars[p->in_vr[bad]].name, n->u[bad]);
    int64_t status = n->fam->step(p->F, p->I, n->S, n->SI, n->W, n->WI, c->run.time, h, n->u, n->du, n->y, n->info);
    if (status > 0) return step_failed(c, fname, h, status);
    if (status == NATIVE_RAISED) {
        c->run.phase = P_FATAL;
        return core_log_status(c, ST_FATAL, "%s: the native step raised an exception at t=%.17g, h=%g (a defect: "
                               "its state may be partly written); this instance cannot be used any more, free it",
                               fname, c->run.time, h);
    }
    if (status < 0) {
        char reason[1024];
        c->run.phase = P_ERROR;
        return core_error(c, "%s: the native step refused its arguments at t=%.17g, h=%g: %s", fname, c->run.time, h,
                          native_reason(c, status, reason, sizeof reason));
    }
    for (uint32_t k = 0; k < p->n_out; k++) {
        if (p->out_vr[k] != NO_VARIABLE && !isfinite(n->y[k])) {
            c->run.terminated = 1;
            c->run.phase = P_FAILED;
            return core_log_status(c, ST_DISCARD, "%s from t=%.17g with step %g: output %s is not finite; the "
                                   "FMU cannot go on (terminated): restore an earlier FMU state, or reset", fname,
                                   c->run.time, h, c->model.vars[p->out_vr[k]].name);
        }
    }
    publish_outputs(c);
    advance_inputs(c, h);
    c->run.time = c->run.time + h;
    c->run.last_ok = c->run.time;
    return step_warning(c, fname);
}
