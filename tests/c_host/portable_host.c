/*
 * A plain C FMI 2.0 co-simulation host for the self-contained FMU tests (tests/fmu/test_portable.py) and the
 * start-time benchmark (benchmarks/fmu.py): links nothing but libc and libdl.
 *
 *   portable_host <binary.so> <guid> <resource-uri> <stop> <step> <in_vr> <in_value> <out_vr>...
 *                 [-p <vr>=<value>]...
 *
 * Instantiates one instance (loggingOn, messages to stderr), fmi2SetupExperiment, fmi2EnterInitializationMode,
 * sets each -p Real parameter, sets the input (in_vr = -1: none), fmi2ExitInitializationMode, then steps to
 * <stop>, setting the input before every step. Prints on stdout
 *     first_step <seconds from before fmi2Instantiate to the end of the first fmi2DoStep>
 *     per_step <mean seconds of one set-input + fmi2DoStep after the first step>
 *     y <t> <y1> <y2> ...            (%.17g, at the end)
 * Exit code 0 on success, 2 on an FMI error, 3 if the binary cannot be loaded.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef void *fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef int fmi2Status;
typedef struct {
    void (*logger)(void *, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*InstantiateFn)(fmi2String, int, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                       fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*SetupFn)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
typedef fmi2Status (*PhaseFn)(fmi2Component);
typedef void (*FreeFn)(fmi2Component);
typedef fmi2Status (*SetRealFn)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *);
typedef fmi2Status (*GetRealFn)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*DoStepFn)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);

static void logger(void *env, fmi2String name, fmi2Status status, fmi2String category, fmi2String message, ...) {
    va_list args;
    (void)env;
    fprintf(stderr, "[%s] status=%d %s: ", name, status, category ? category : "");
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

#define SYM(type, name) type name = (type)dlsym(lib, #name)
#define CHECK(call) do { if ((call) > 1) { fprintf(stderr, "%s failed\n", #call); return 2; } } while (0)

int main(int argc, char **argv) {
    if (argc < 9) {
        fprintf(stderr, "usage: %s binary guid uri stop step in_vr in_value out_vr... [-p vr=value]...\n", argv[0]);
        return 1;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 3;
    }
    SYM(InstantiateFn, fmi2Instantiate);
    SYM(SetupFn, fmi2SetupExperiment);
    SYM(PhaseFn, fmi2EnterInitializationMode);
    SYM(PhaseFn, fmi2ExitInitializationMode);
    SYM(PhaseFn, fmi2Terminate);
    SYM(FreeFn, fmi2FreeInstance);
    SYM(SetRealFn, fmi2SetReal);
    SYM(GetRealFn, fmi2GetReal);
    SYM(DoStepFn, fmi2DoStep);
    if (!fmi2Instantiate || !fmi2DoStep || !fmi2GetReal || !fmi2SetReal || !fmi2FreeInstance) return 3;
    double stop = atof(argv[4]), h = atof(argv[5]), u = atof(argv[7]);
    int in_vr = atoi(argv[6]), n_out = 0, first = 1;
    fmi2ValueReference out[64];
    int k = 8;
    for (; k < argc && strcmp(argv[k], "-p") != 0 && n_out < 64; k++) out[n_out++] = (fmi2ValueReference)atol(argv[k]);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    double t_start = now();
    fmi2Component c = fmi2Instantiate("portable", 1, argv[2], argv[3], &cb, 0, 1);
    if (!c) return 2;
    CHECK(fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, stop));
    CHECK(fmi2EnterInitializationMode(c));
    for (; k + 1 < argc; k += 2) {
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[k + 1], NULL, 10);
        const char *eq = strchr(argv[k + 1], '=');
        double v = eq ? atof(eq + 1) : 0.0;
        CHECK(fmi2SetReal(c, &vr, 1, &v));
    }
    fmi2ValueReference uvr = (fmi2ValueReference)in_vr;
    if (in_vr >= 0) CHECK(fmi2SetReal(c, &uvr, 1, &u));
    CHECK(fmi2ExitInitializationMode(c));
    long n = (long)(stop / h + 0.5);
    double t = 0.0, y[64], t_loop = 0.0;
    for (long i = 0; i < n; i++) {
        if (in_vr >= 0) CHECK(fmi2SetReal(c, &uvr, 1, &u));
        CHECK(fmi2DoStep(c, t, h, 1));
        t = (i + 1) * h;
        if (first) printf("first_step %.6f\n", now() - t_start), first = 0, t_loop = now();
    }
    if (n > 1) printf("per_step %.9f\n", (now() - t_loop) / (double)(n - 1));
    CHECK(fmi2GetReal(c, out, (size_t)n_out, y));
    printf("y %.17g", t);
    for (int i = 0; i < n_out; i++) printf(" %.17g", y[i]);
    printf("\n");
    fmi2Terminate(c);
    fmi2FreeInstance(c);
    return 0;
}
