/*
 * Minimal non-Python FMI 2.0 co-simulation host, used by the FMU tests.
 *
 *   fmu_host [-threads N] [-states] [-runs R] <stop> <step> <binary.so> <guid> <resource-uri> <in_vr> <in_value>
 *            <out_vr>... [-- <binary.so> ...]
 *
 * Loads every FMU given (separated by "--") into this one process with dlopen. Without -threads: instantiates
 * each (loggingOn = false), runs fmi2SetupExperiment (stopTime = <stop>), fmi2EnterInitializationMode, sets
 * one Real input (in_vr = -1: none), fmi2ExitInitializationMode, then steps all of them side by side with
 * fmi2DoStep until <stop> and prints "<fmu index> <t> <y1> <y2> ..." (%.17g) after every step; at the end
 * fmi2Terminate and fmi2FreeInstance for each.
 *
 * -threads N: N threads start at the same moment (a barrier) and thread k runs FMU k mod (number of FMUs)
 * through the whole life cycle (instantiate ... free) on its own instance, R times (-runs); each prints
 * "thread <k> <fmu index> <y1> ..." with its last outputs.
 * -states: after half the steps, each instance takes an FMU state, serializes it, deserializes it into a new
 * handle, steps on, restores the deserialized state, steps the second half again, and checks that the outputs
 * are bit-identical; then frees one state and leaves the other to fmi2FreeInstance.
 *
 * Exit code 0 on success, 2 on an FMI error, 3 if a binary cannot be loaded, 4 if a restored run differs.
 * The logger prints every message to stderr, formatted as printf formats (as most C tools do).
 */
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef char fmi2Byte;
typedef const char *fmi2String;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;

typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef struct {
    void *lib;
    fmi2Component (*instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                 fmi2Boolean, fmi2Boolean);
    fmi2Status (*setup)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
    fmi2Status (*enter)(fmi2Component), (*exit_init)(fmi2Component), (*terminate)(fmi2Component);
    void (*free_instance)(fmi2Component);
    fmi2Status (*set_real)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *);
    fmi2Status (*get_real)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
    fmi2Status (*do_step)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
    fmi2Status (*get_state)(fmi2Component, fmi2FMUstate *), (*set_state)(fmi2Component, fmi2FMUstate);
    fmi2Status (*free_state)(fmi2Component, fmi2FMUstate *);
    fmi2Status (*state_size)(fmi2Component, fmi2FMUstate, size_t *);
    fmi2Status (*serialize)(fmi2Component, fmi2FMUstate, fmi2Byte *, size_t);
    fmi2Status (*deserialize)(fmi2Component, const fmi2Byte *, size_t, fmi2FMUstate *);
    const char *binary, *guid, *resources;
    int has_input;
    fmi2ValueReference in_vr;
    double in_value;
    int n_out;
    fmi2ValueReference *out_vr;
} Fmu;

static double stop_time, step_size;
static int with_states, runs = 1;
static pthread_barrier_t barrier;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list args;
    (void)env;
    fprintf(stderr, "[%s] status=%d %s: ", name, (int)status, category ? category : "");
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

static void *sym(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "missing symbol %s: %s\n", name, dlerror());
        exit(3);
    }
    return f;
}

#define SYM(field, name) *(void **)(&f->field) = sym(f->lib, name)

static int load(Fmu *f) {
    f->lib = dlopen(f->binary, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        fprintf(stderr, "dlopen failed: %s\n", dlerror());
        return 0;
    }
    SYM(instantiate, "fmi2Instantiate");
    SYM(setup, "fmi2SetupExperiment");
    SYM(enter, "fmi2EnterInitializationMode");
    SYM(exit_init, "fmi2ExitInitializationMode");
    SYM(terminate, "fmi2Terminate");
    SYM(free_instance, "fmi2FreeInstance");
    SYM(set_real, "fmi2SetReal");
    SYM(get_real, "fmi2GetReal");
    SYM(do_step, "fmi2DoStep");
    SYM(get_state, "fmi2GetFMUstate");
    SYM(set_state, "fmi2SetFMUstate");
    SYM(free_state, "fmi2FreeFMUstate");
    SYM(state_size, "fmi2SerializedFMUstateSize");
    SYM(serialize, "fmi2SerializeFMUstate");
    SYM(deserialize, "fmi2DeSerializeFMUstate");
    return 1;
}

#define CHECK(call, what)                                                                   \
    do {                                                                                    \
        fmi2Status s_ = (call);                                                             \
        if (s_ > fmi2Warning) {                                                             \
            fprintf(stderr, "FMU %s: %s failed with status %d\n", f->binary, what, (int)s_); \
            return 2;                                                                       \
        }                                                                                   \
    } while (0)

static int start(Fmu *f, fmi2Component *c, const char *name) {
    static const fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    *c = f->instantiate(name, fmi2CoSimulation, f->guid, f->resources, &cb, 0, 0);
    if (!*c) {
        fprintf(stderr, "FMU %s: fmi2Instantiate failed\n", f->binary);
        return 2;
    }
    CHECK(f->setup(*c, 0, 0.0, 0.0, 1, stop_time), "fmi2SetupExperiment");
    CHECK(f->enter(*c), "fmi2EnterInitializationMode");
    if (f->has_input) CHECK(f->set_real(*c, &f->in_vr, 1, &f->in_value), "fmi2SetReal");
    CHECK(f->exit_init(*c), "fmi2ExitInitializationMode");
    return 0;
}

static int steps(Fmu *f, fmi2Component c, long from, long to, double *out) {
    for (long k = from; k < to; k++) {
        CHECK(f->do_step(c, k * step_size, step_size, 1), "fmi2DoStep");
        CHECK(f->get_real(c, f->out_vr, (size_t)f->n_out, out), "fmi2GetReal");
    }
    return 0;
}

/* get a state, serialize it, deserialize it, step on, restore, step again: the same outputs */
static int state_round_trip(Fmu *f, fmi2Component c, long half, long n, double *out) {
    fmi2FMUstate state = NULL, copy = NULL;
    size_t size = 0;
    double *first = calloc((size_t)f->n_out + 1, sizeof *first);
    CHECK(f->get_state(c, &state), "fmi2GetFMUstate");
    CHECK(f->state_size(c, state, &size), "fmi2SerializedFMUstateSize");
    fmi2Byte *bytes = malloc(size);
    CHECK(f->serialize(c, state, bytes, size), "fmi2SerializeFMUstate");
    CHECK(f->deserialize(c, bytes, size, &copy), "fmi2DeSerializeFMUstate");
    free(bytes);
    if (steps(f, c, half, n, first)) return 2;
    CHECK(f->set_state(c, copy), "fmi2SetFMUstate");
    if (steps(f, c, half, n, out)) return 2;
    int same = memcmp(first, out, (size_t)f->n_out * sizeof *out) == 0;
    free(first);
    CHECK(f->free_state(c, &state), "fmi2FreeFMUstate"); /* ``copy`` stays: fmi2FreeInstance frees it */
    if (!same) fprintf(stderr, "FMU %s: the restored run differs\n", f->binary);
    return same ? 0 : 4;
}

static int life_cycle(Fmu *f, const char *name, double *out) {
    fmi2Component c;
    long n = (long)(stop_time / step_size + 0.5);
    int rc = start(f, &c, name);
    if (rc) return rc;
    rc = steps(f, c, 0, with_states ? n / 2 : n, out);
    if (!rc && with_states) rc = state_round_trip(f, c, n / 2, n, out);
    if (rc) return rc;
    CHECK(f->terminate(c), "fmi2Terminate");
    f->free_instance(c);
    return 0;
}

typedef struct {
    Fmu *fmu;
    int index, fmu_index, rc;
    double out[64];
} Job;

static void *thread_main(void *arg) {
    Job *j = arg;
    char name[32];
    snprintf(name, sizeof name, "thread%d", j->index);
    pthread_barrier_wait(&barrier);
    for (int r = 0; r < runs && !j->rc; r++) j->rc = life_cycle(j->fmu, name, j->out);
    return NULL;
}

static int run_threads(Fmu *fmus, int n_fmus, int n_threads) {
    Job *jobs = calloc((size_t)n_threads, sizeof *jobs);
    pthread_t *tids = calloc((size_t)n_threads, sizeof *tids);
    pthread_barrier_init(&barrier, NULL, (unsigned)n_threads);
    for (int k = 0; k < n_threads; k++) {
        jobs[k] = (Job){&fmus[k % n_fmus], k, k % n_fmus, 0, {0}};
        pthread_create(&tids[k], NULL, thread_main, &jobs[k]);
    }
    int rc = 0;
    for (int k = 0; k < n_threads; k++) {
        pthread_join(tids[k], NULL);
        if (jobs[k].rc && !rc) rc = jobs[k].rc;
        printf("thread %d %d", k, jobs[k].fmu_index);
        for (int i = 0; i < jobs[k].fmu->n_out; i++) printf(" %.17g", jobs[k].out[i]);
        printf("\n");
    }
    pthread_barrier_destroy(&barrier);
    free(jobs);
    free(tids);
    return rc;
}

/* the FMU arguments from argv[a]: binary guid uri in_vr in_value out_vr... [--] */
static int parse_fmu(Fmu *f, int argc, char **argv, int a) {
    memset(f, 0, sizeof *f);
    f->binary = argv[a];
    f->guid = argv[a + 1];
    f->resources = argv[a + 2];
    long in_vr = atol(argv[a + 3]);
    f->has_input = in_vr >= 0;
    f->in_vr = (fmi2ValueReference)(in_vr < 0 ? 0 : in_vr);
    f->in_value = atof(argv[a + 4]);
    a += 5;
    int first = a;
    while (a < argc && strcmp(argv[a], "--") != 0) a++;
    f->n_out = a - first < 64 ? a - first : 64;
    f->out_vr = calloc((size_t)f->n_out + 1, sizeof *f->out_vr);
    for (int k = 0; k < f->n_out; k++) f->out_vr[k] = (fmi2ValueReference)atoi(argv[first + k]);
    return a < argc ? a + 1 : a;
}

static int run_side_by_side(Fmu *fmus, int n) {
    fmi2Component c[8];
    double out[8][64];
    for (int i = 0; i < n; i++) {
        char name[32];
        snprintf(name, sizeof name, "c_host%d", i);
        int rc = start(&fmus[i], &c[i], name);
        if (rc) return rc;
    }
    long n_steps = (long)(stop_time / step_size + 0.5);
    for (long k = 0; k < n_steps; k++) {
        for (int i = 0; i < n; i++) {
            if (steps(&fmus[i], c[i], k, k + 1, out[i])) return 2;
            printf("%d %.17g", i, (k + 1) * step_size);
            for (int j = 0; j < fmus[i].n_out; j++) printf(" %.17g", out[i][j]);
            printf("\n");
        }
    }
    for (int i = 0; i < n; i++) {
        Fmu *f = &fmus[i];
        CHECK(f->terminate(c[i]), "fmi2Terminate");
        f->free_instance(c[i]);
    }
    return 0;
}

int main(int argc, char **argv) {
    int a = 1, n_threads = 0;
    while (a < argc && argv[a][0] == '-' && argv[a][1] && !(argv[a][1] >= '0' && argv[a][1] <= '9')) {
        if (!strcmp(argv[a], "-threads") && a + 1 < argc) n_threads = atoi(argv[++a]);
        else if (!strcmp(argv[a], "-runs") && a + 1 < argc) runs = atoi(argv[++a]);
        else if (!strcmp(argv[a], "-states")) with_states = 1;
        a++;
    }
    if (argc - a < 8) {
        fprintf(stderr, "usage: %s [-threads N] [-states] [-runs R] <stop> <step> <binary.so> <guid> <resource-uri> "
                        "<in_vr> <in_value> <out_vr>... [-- <binary.so> ...]\n", argv[0]);
        return 1;
    }
    stop_time = atof(argv[a]);
    step_size = atof(argv[a + 1]);
    Fmu fmus[8];
    int n = 0;
    for (a += 2; a < argc && n < 8; n++) {
        if (argc - a < 6) {
            fprintf(stderr, "incomplete FMU arguments\n");
            return 1;
        }
        a = parse_fmu(&fmus[n], argc, argv, a);
        if (!load(&fmus[n])) return 3;
    }
    int rc = n_threads > 0 ? run_threads(fmus, n, n_threads) : run_side_by_side(fmus, n);
    for (int i = 0; i < n; i++) {
        free(fmus[i].out_vr);
        dlclose(fmus[i].lib);
    }
    fflush(stdout);
    return rc;
}
