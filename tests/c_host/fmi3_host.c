/*
 * fmi3_host.c - minimal non-Python FMI 3.0 co-simulation host, used by the FMI 3.0 FMU tests (tests/fmu3),
 * beside fmu_host.c for FMI 2.0. Only the standard's headers (fmu_src/c/fmi3/fmi3FunctionTypes.h).
 *
 *   fmi3_host <binary.so> <instantiationToken> <resourceDir/> <stop> <step> [item...]
 *     S<vr>=<n>        structural parameter (UInt64), set in Configuration Mode
 *     P<vr>=<x>        Float64 parameter or start value, set in the Instantiated state
 *     I<vr>=<x>        Float64 input, set in Initialization Mode and held
 *     O<vr>:<n>        Float64 output with n elements (an array when n > 1)
 *     R<t>             state round trip: at t, fmi3GetFMUState + fmi3SerializeFMUState; at the end,
 *                      a second instance deserializes and sets that state, runs t..stop, and every output
 *                      must be bit-identical to the first run's
 *
 * Prints "<t> <y...>" (%.17g) after every step, then "roundtrip: identical|DIFFERENT (...)".
 * Exit 0 on success, 2 on an FMI error or a difference, 3 if the binary cannot be loaded.
 * loggingOn = false: only errors reach the logger, which prints them to stderr.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3FunctionTypes.h"

typedef struct {
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3FreeInstanceTYPE *free_instance;
    fmi3EnterConfigurationModeTYPE *enter_config;
    fmi3ExitConfigurationModeTYPE *exit_config;
    fmi3EnterInitializationModeTYPE *enter_init;
    fmi3ExitInitializationModeTYPE *exit_init;
    fmi3SetUInt64TYPE *set_u64;
    fmi3SetFloat64TYPE *set_f64;
    fmi3GetFloat64TYPE *get_f64;
    fmi3DoStepTYPE *do_step;
    fmi3TerminateTYPE *terminate;
    fmi3GetFMUStateTYPE *get_state;
    fmi3SetFMUStateTYPE *set_state;
    fmi3FreeFMUStateTYPE *free_state;
    fmi3SerializedFMUStateSizeTYPE *state_size;
    fmi3SerializeFMUStateTYPE *serialize;
    fmi3DeserializeFMUStateTYPE *deserialize;
} Api;

typedef struct {
    char kind;
    fmi3ValueReference vr;
    double x;
    size_t n;
} Item;

static void log_message(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    fprintf(stderr, "[%s] status=%d %s: %s\n", env ? (const char *)env : "?", (int)status, category ? category : "",
            message);
}

static void *sym(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(3);
    }
    return f;
}

#define CHECK(call, what)                                                         \
    do {                                                                          \
        fmi3Status s_ = (call);                                                   \
        if (s_ > fmi3Warning) {                                                   \
            fprintf(stderr, "%s failed with status %d\n", what, (int)s_);         \
            exit(2);                                                              \
        }                                                                         \
    } while (0)

static Api api;
static Item items[64];
static int n_items;
static size_t n_out;

/* instantiate, configure, set parameters and inputs, initialize: an instance in Step Mode at t = 0 */
static fmi3Instance start(const char *name, const char *token, const char *resources, double stop) {
    fmi3Instance c = api.instantiate(name, token, resources, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0,
                                     (fmi3InstanceEnvironment)name, log_message, NULL);
    if (!c) {
        fprintf(stderr, "fmi3InstantiateCoSimulation failed\n");
        exit(2);
    }
    int any_structural = 0;
    for (int k = 0; k < n_items; k++) any_structural |= items[k].kind == 'S';
    if (any_structural) {
        CHECK(api.enter_config(c), "fmi3EnterConfigurationMode");
        for (int k = 0; k < n_items; k++)
            if (items[k].kind == 'S') {
                fmi3UInt64 n = (fmi3UInt64)items[k].x;
                CHECK(api.set_u64(c, &items[k].vr, 1, &n, 1), "fmi3SetUInt64");
            }
        CHECK(api.exit_config(c), "fmi3ExitConfigurationMode");
    }
    for (int k = 0; k < n_items; k++)
        if (items[k].kind == 'P') CHECK(api.set_f64(c, &items[k].vr, 1, &items[k].x, 1), "fmi3SetFloat64 (parameter)");
    CHECK(api.enter_init(c, fmi3False, 0.0, 0.0, fmi3True, stop), "fmi3EnterInitializationMode");
    for (int k = 0; k < n_items; k++)
        if (items[k].kind == 'I') CHECK(api.set_f64(c, &items[k].vr, 1, &items[k].x, 1), "fmi3SetFloat64 (input)");
    CHECK(api.exit_init(c), "fmi3ExitInitializationMode");
    return c;
}

/* all outputs, concatenated (arrays serialized), in one fmi3GetFloat64 call */
static void outputs(fmi3Instance c, double *y) {
    fmi3ValueReference vr[64];
    size_t nvr = 0;
    for (int k = 0; k < n_items; k++)
        if (items[k].kind == 'O') vr[nvr++] = items[k].vr;
    CHECK(api.get_f64(c, vr, nvr, y, n_out), "fmi3GetFloat64");
}

static void step(fmi3Instance c, double t, double h) {
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    CHECK(api.do_step(c, t, h, fmi3True, &event, &terminate, &early, &last), "fmi3DoStep");
    if (terminate || early || fabs(last - (t + h)) > 1e-9 * fmax(1.0, fabs(t + h))) {
        fprintf(stderr, "fmi3DoStep at t=%.17g: terminateSimulation=%d earlyReturn=%d lastSuccessfulTime=%.17g\n", t,
                terminate, early, last);
        exit(2);
    }
}

int main(int argc, char **argv) {
    if (argc < 6) {
        fprintf(stderr, "usage: %s <binary.so> <token> <resourceDir/> <stop> <step> [S<vr>=n P<vr>=x I<vr>=x "
                        "O<vr>:n R<t>]...\n", argv[0]);
        return 1;
    }
    const char *binary = argv[1], *token = argv[2], *resources = argv[3];
    double stop = atof(argv[4]), h = atof(argv[5]), t_save = -1.0;
    for (int a = 6; a < argc && n_items < 64; a++) {
        Item *it = &items[n_items];
        it->kind = argv[a][0];
        if (it->kind == 'R') {
            t_save = atof(argv[a] + 1);
            continue;
        }
        it->vr = (fmi3ValueReference)strtoul(argv[a] + 1, NULL, 10);
        const char *v = strpbrk(argv[a], "=:");
        if (!v) return 1;
        if (it->kind == 'O') it->n = strtoul(v + 1, NULL, 10), n_out += it->n;
        else it->x = atof(v + 1);
        n_items++;
    }
    void *lib = dlopen(binary, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 3;
    }
#define LOAD(field, name) api.field = (void *)sym(lib, name)
    LOAD(instantiate, "fmi3InstantiateCoSimulation"), LOAD(free_instance, "fmi3FreeInstance");
    LOAD(enter_config, "fmi3EnterConfigurationMode"), LOAD(exit_config, "fmi3ExitConfigurationMode");
    LOAD(enter_init, "fmi3EnterInitializationMode"), LOAD(exit_init, "fmi3ExitInitializationMode");
    LOAD(set_u64, "fmi3SetUInt64"), LOAD(set_f64, "fmi3SetFloat64"), LOAD(get_f64, "fmi3GetFloat64");
    LOAD(do_step, "fmi3DoStep"), LOAD(terminate, "fmi3Terminate");
    LOAD(get_state, "fmi3GetFMUState"), LOAD(set_state, "fmi3SetFMUState"), LOAD(free_state, "fmi3FreeFMUState");
    LOAD(state_size, "fmi3SerializedFMUStateSize"), LOAD(serialize, "fmi3SerializeFMUState");
    LOAD(deserialize, "fmi3DeserializeFMUState");

    long steps = lround(stop / h), k_save = t_save >= 0 ? lround(t_save / h) : -1;
    double *y = calloc(n_out + 1, sizeof *y), *ref = calloc((size_t)(steps + 1) * (n_out + 1), sizeof *ref);
    fmi3Byte *bytes = NULL;
    size_t n_bytes = 0;
    fmi3Instance c = start("fmi3_host_a", token, resources, stop);
    for (long k = 0; k < steps; k++) {
        if (k == k_save) { /* the state at the start of step k, serialized */
            fmi3FMUState s = NULL;
            CHECK(api.get_state(c, &s), "fmi3GetFMUState");
            CHECK(api.state_size(c, s, &n_bytes), "fmi3SerializedFMUStateSize");
            bytes = malloc(n_bytes);
            CHECK(api.serialize(c, s, bytes, n_bytes), "fmi3SerializeFMUState");
            CHECK(api.free_state(c, &s), "fmi3FreeFMUState");
        }
        double t = k * h;
        step(c, t, h);
        outputs(c, y);
        memcpy(ref + (size_t)k * n_out, y, n_out * sizeof *y);
        printf("%.17g", t + h);
        for (size_t j = 0; j < n_out; j++) printf(" %.17g", y[j]);
        printf("\n");
    }
    CHECK(api.terminate(c), "fmi3Terminate");
    api.free_instance(c);
    if (bytes) { /* a second instance continues from the serialized state */
        fmi3Instance d = start("fmi3_host_b", token, resources, stop);
        fmi3FMUState s = NULL;
        CHECK(api.deserialize(d, bytes, n_bytes, &s), "fmi3DeserializeFMUState");
        CHECK(api.set_state(d, s), "fmi3SetFMUState");
        CHECK(api.free_state(d, &s), "fmi3FreeFMUState");
        long differ = 0;
        for (long k = k_save; k < steps; k++) {
            step(d, k * h, h);
            outputs(d, y);
            differ += memcmp(ref + (size_t)k * n_out, y, n_out * sizeof *y) != 0;
        }
        CHECK(api.terminate(d), "fmi3Terminate");
        api.free_instance(d);
        printf("roundtrip: %s (%zu-byte state at t=%.17g, %ld steps compared, %ld differ)\n",
               differ ? "DIFFERENT" : "identical", n_bytes, k_save * h, steps - k_save, differ);
        if (differ) return 2;
    }
    free(bytes), free(y), free(ref);
    return 0;
}
