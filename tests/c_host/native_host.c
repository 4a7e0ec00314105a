/* A plain C host of the native entries: no Python anywhere. Loads the shared library of the native build,
 * reads a plan dumped from Python (F.bin, I.bin, S0.bin, SI0.bin: raw float64 / int64) and the inputs of
 * every step (U.bin: steps x n_inputs float64), calls <family>_init at t = 0 (inputs 0: their start
 * values) and <family>_step from t to
 * t + h for each step, and writes the outputs after init and after every step to Y.bin
 * ((steps + 1) x n_outputs float64).
 *
 *   native_host LIBRARY PLAN_DIR FAMILY H STEPS      (FAMILY: mechanism or controller)
 *
 * Exit status 0; 1 with a message on stderr when an entry returns a status other than 0; 2 on bad usage,
 * files or sizes. */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

#include "ancf_native.h"

static void *read_file(const char *dir, const char *name, size_t item, size_t *count) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "rb");
    if (!f) { perror(path); exit(2); }
    fseek(f, 0, SEEK_END);
    long bytes = ftell(f);
    fseek(f, 0, SEEK_SET);
    if (bytes < 0 || bytes % (long)item) { fprintf(stderr, "%s: %ld bytes, not a multiple of %zu\n", path, bytes, item); exit(2); }
    void *p = malloc(bytes ? (size_t)bytes : item);
    if (!p || fread(p, 1, (size_t)bytes, f) != (size_t)bytes) { fprintf(stderr, "%s: short read\n", path); exit(2); }
    fclose(f);
    *count = (size_t)bytes / item;
    return p;
}

static void *entry(void *lib, const char *family, const char *what) {
    char name[128];
    snprintf(name, sizeof name, "ancf_%s_%s", family, what);
    void *fn = dlsym(lib, name);
    if (!fn) { fprintf(stderr, "%s: %s\n", name, dlerror()); exit(2); }
    return fn;
}

int main(int argc, char **argv) {
    if (argc != 6) { fprintf(stderr, "usage: %s LIBRARY PLAN_DIR FAMILY H STEPS\n", argv[0]); return 2; }
    const char *dir = argv[2], *family = argv[3];
    double h = strtod(argv[4], NULL);
    long steps = strtol(argv[5], NULL, 10);
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    ancf_sizes_fn *sizes_fn = (ancf_sizes_fn *)entry(lib, family, "sizes");
    ancf_init_fn *init_fn = (ancf_init_fn *)entry(lib, family, "init");
    ancf_step_fn *step_fn = (ancf_step_fn *)entry(lib, family, "step");

    size_t nF, nI, nS0, nSI0, nU;
    double *F = read_file(dir, "F.bin", 8, &nF);
    int64_t *I = read_file(dir, "I.bin", 8, &nI);
    double *S = read_file(dir, "S0.bin", 8, &nS0);
    int64_t *SI = read_file(dir, "SI0.bin", 8, &nSI0);
    double *U = read_file(dir, "U.bin", 8, &nU);
    int64_t sz[ANCF_N_SIZES];
    int64_t st = sizes_fn(F, I, sz);
    if (st != 0) { fprintf(stderr, "sizes: status %lld\n", (long long)st); return 1; }
    int64_t nu = sz[ANCF_SIZE_INPUTS], ny = sz[ANCF_SIZE_OUTPUTS];
    if ((int64_t)nS0 != sz[ANCF_SIZE_S] || (int64_t)nSI0 != sz[ANCF_SIZE_SI] || (int64_t)nU != nu * steps) {
        fprintf(stderr, "sizes: S0 %zu (expected %lld), SI0 %zu (%lld), U %zu (%lld)\n", nS0,
                (long long)sz[ANCF_SIZE_S], nSI0, (long long)sz[ANCF_SIZE_SI], nU, (long long)(nu * steps));
        return 2;
    }
    double *W = calloc((size_t)sz[ANCF_SIZE_W] + 1, 8), *du = calloc((size_t)nu + 1, 8);
    int64_t *WI = calloc((size_t)sz[ANCF_SIZE_WI] + 1, 8);
    double *info = calloc((size_t)sz[ANCF_SIZE_INFO] + 1, 8);
    double *Y = malloc(8 * (size_t)ny * (size_t)(steps + 1));
    double *u0 = calloc((size_t)nu + 1, 8);
    st = init_fn(F, I, S, SI, W, WI, 0.0, u0, du, Y, info);
    if (st != 0) { fprintf(stderr, "init: status %lld\n", (long long)st); return 1; }
    double t = 0.0;
    for (long k = 0; k < steps; k++) {
        st = step_fn(F, I, S, SI, W, WI, t, h, U + k * nu, du, Y + (k + 1) * ny, info);
        if (st != 0) { fprintf(stderr, "step %ld at t=%.17g: status %lld\n", k, t, (long long)st); return 1; }
        t += h;
    }
    char path[4096];
    snprintf(path, sizeof path, "%s/Y.bin", dir);
    FILE *f = fopen(path, "wb");
    if (!f || fwrite(Y, 8, (size_t)(ny * (steps + 1)), f) != (size_t)(ny * (steps + 1))) { perror(path); return 2; }
    fclose(f);
    printf("%ld steps, %lld outputs, t = %.17g\n", steps, (long long)ny, t);
    return 0;
}
