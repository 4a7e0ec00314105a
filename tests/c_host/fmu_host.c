/*
 * Minimal non-Python FMI 2.0 co-simulation host, used by tests/test_fmu.py.
 *
 *   fmu_host <binary.so> <guid> <resource-uri> <stop> <step> <in_vr> <in_value> <out_vr>...
 *
 * dlopens the FMU binary, instantiates it, runs setupExperiment / enter / exit
 * initialization, sets one Real input, then calls fmi2DoStep until <stop> and prints
 * "t y1 y2 ..." (%.17g) after every step. Exit code 0 on success, 2 on an FMI error.
 * pythonfmu FMUs need libpython in the process: run with LD_PRELOAD=libpython3.x.so and
 * PYTHONPATH pointing at site-packages with numpy and scipy.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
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

typedef fmi2Component (*fInstantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                      const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*fSetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
typedef fmi2Status (*fComponent)(fmi2Component);
typedef void (*fFree)(fmi2Component);
typedef fmi2Status (*fSetGetReal)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*fDoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    va_list args;
    (void)env;
    fprintf(stderr, "[%s] status=%d %s: ", name, (int)status, category ? category : "");
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

static void *sym(void *lib, const char *name)
{
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "missing symbol %s: %s\n", name, dlerror());
        exit(3);
    }
    return f;
}

/* on an FMI error: report, free the instance (pythonfmu FMUs crash at exit otherwise), exit 2 */
#define CHECK(call, what)                                                 \
    do {                                                                  \
        fmi2Status s_ = (call);                                           \
        if (s_ > fmi2Warning) {                                           \
            fprintf(stderr, "%s failed with status %d\n", what, (int)s_); \
            free_instance(c);                                             \
            return 2;                                                     \
        }                                                                 \
    } while (0)

int main(int argc, char **argv)
{
    if (argc < 9) {
        fprintf(stderr, "usage: %s <binary.so> <guid> <resource-uri> <stop> <step> <in_vr> <in_value> <out_vr>...\n",
                argv[0]);
        return 1;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen failed: %s\n", dlerror());
        return 3;
    }
    fInstantiate instantiate = (fInstantiate)sym(lib, "fmi2Instantiate");
    fSetupExperiment setup = (fSetupExperiment)sym(lib, "fmi2SetupExperiment");
    fComponent enter = (fComponent)sym(lib, "fmi2EnterInitializationMode");
    fComponent exit_init = (fComponent)sym(lib, "fmi2ExitInitializationMode");
    fComponent terminate = (fComponent)sym(lib, "fmi2Terminate");
    fFree free_instance = (fFree)sym(lib, "fmi2FreeInstance");
    fSetGetReal set_real = (fSetGetReal)sym(lib, "fmi2SetReal");
    fSetGetReal get_real = (fSetGetReal)sym(lib, "fmi2GetReal");
    fDoStep do_step = (fDoStep)sym(lib, "fmi2DoStep");

    double stop = atof(argv[4]), step = atof(argv[5]);
    fmi2ValueReference in_vr = (fmi2ValueReference)atoi(argv[6]);
    double in_value = atof(argv[7]);
    int n_out = argc - 8;
    fmi2ValueReference *out_vr = calloc((size_t)n_out, sizeof *out_vr);
    double *out = calloc((size_t)n_out, sizeof *out);
    for (int i = 0; i < n_out; i++) out_vr[i] = (fmi2ValueReference)atoi(argv[8 + i]);

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("c_host", fmi2CoSimulation, argv[2], argv[3], &cb, 0, 1);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate failed\n");
        return 2;
    }
    CHECK(setup(c, 0, 0.0, 0.0, 1, stop), "fmi2SetupExperiment");
    CHECK(enter(c), "fmi2EnterInitializationMode");
    CHECK(set_real(c, &in_vr, 1, &in_value), "fmi2SetReal");
    CHECK(exit_init(c), "fmi2ExitInitializationMode");

    long n = (long)(stop / step + 0.5);
    for (long k = 0; k < n; k++) {
        double t = k * step;
        CHECK(do_step(c, t, step, 1), "fmi2DoStep");
        CHECK(get_real(c, out_vr, (size_t)n_out, out), "fmi2GetReal");
        printf("%.17g", (k + 1) * step);
        for (int i = 0; i < n_out; i++) printf(" %.17g", out[i]);
        printf("\n");
    }
    CHECK(terminate(c), "fmi2Terminate");
    free_instance(c);
    free(out);
    free(out_vr);
    return 0;
}
