/*
 * A stand-in for the library's native entries (until the ahead-of-time build lands): the ABI of the native
 * step contract (ancf_mechanism_*, ancf_controller_*) over the feasibility prototype's AOT objects
 * (/work/proto/native/build/generic). Test support only; the layout of F, I and S is this file's own, made
 * by standin_plan.py.
 *
 * mechanism: I = [header (16) | I of the model | OI + unwrap flags], F = [F of the model | OF | options],
 *   S = [Xs | last outputs | inputs (3 per input)], SI = Xi. The prototype keeps the inputs in F: they are
 *   copied from S into F before each call and back after it (F is per instance).
 * controller: I = [law code, U slot, nF], S = the prototype's mutable F.
 * info = [status, t reached, t, h].
 */
#include <stdint.h>
#include <string.h>

int32_t ancf_do_step(double *, int64_t, int64_t *, int64_t, double *, int64_t, int64_t *, int64_t, double *,
                     double *, int64_t, int64_t *, int64_t, double *, int64_t, int64_t *, int64_t, double, double,
                     const double *, int64_t, double *, int64_t);
int32_t ancf_init(double *, int64_t, int64_t *, int64_t, double *, int64_t, int64_t *, int64_t, double *,
                  double *, int64_t, int64_t *, int64_t, double *, int64_t, int64_t *, int64_t, double, int32_t,
                  double *, int64_t);
int32_t ancf_sizes(int64_t *, int64_t, int64_t *);
int32_t proto_controller_step(double *, int64_t, int64_t *, int64_t, double, double, const double *, int64_t,
                              double *, int64_t);

enum { H_NF, H_NOF, H_NOPT, H_NI, H_NOI, H_NY, H_NIN, H_OI, H_NXS, H_NXI, H_ST, HDR = 16 };

typedef struct {
    double *F, *OF, *opts;
    int64_t *I, *OI;
    int64_t nF, nOF, nI, nOI, ny, nin, oi, nXs, nXi, st, sz[4];
} View;

static View view(const double *F, const int64_t *I) {
    View v;
    v.nF = I[H_NF], v.nOF = I[H_NOF], v.nI = I[H_NI], v.nOI = I[H_NOI], v.ny = I[H_NY], v.nin = I[H_NIN];
    v.oi = I[H_OI], v.nXs = I[H_NXS], v.nXi = I[H_NXI], v.st = I[H_ST];
    v.F = (double *)F;
    v.OF = v.F + v.nF;
    v.opts = v.OF + v.nOF;
    v.I = (int64_t *)I + HDR;
    v.OI = v.I + v.nI;
    ancf_sizes(v.I, v.nI, v.sz);
    return v;
}

int64_t ancf_mechanism_sizes(const double *F, const int64_t *I, int64_t *sizes) {
    View v = view(F, I);
    sizes[0] = v.nXs + v.ny + 3 * v.nin;
    sizes[1] = v.nXi;
    sizes[2] = v.sz[2];
    sizes[3] = v.sz[3];
    sizes[4] = v.nin;
    sizes[5] = v.ny;
    sizes[6] = 4;
    sizes[7] = 1;
    return v.sz[0] == v.nXs && v.sz[1] == v.nXi ? 0 : -1;
}

int64_t ancf_mechanism_init(const double *F, const int64_t *I, double *S, int64_t *SI, double *W, int64_t *WI,
                            double t0, const double *u, const double *du, double *y, double *info) {
    View v = view(F, I);
    (void)du;
    for (int64_t k = 0; k < v.nin; k++) {
        v.F[v.oi + 3 * k] = u[k];
        v.F[v.oi + 3 * k + 1] = 0.0;
        v.F[v.oi + 3 * k + 2] = t0;
    }
    int32_t st = ancf_init(v.F, v.nF, v.I, v.nI, v.OF, v.nOF, v.OI, v.nOI, v.opts, S, v.nXs, SI, v.nXi, W, v.sz[2],
                           WI, v.sz[3], t0, 0, y, v.ny);
    memcpy(S + v.nXs, y, 8 * v.ny);
    memcpy(S + v.nXs + v.ny, v.F + v.oi, 8 * 3 * v.nin);
    info[0] = st, info[1] = t0, info[2] = t0, info[3] = 0.0;
    return st;
}

int64_t ancf_mechanism_step(const double *F, const int64_t *I, double *S, int64_t *SI, double *W, int64_t *WI,
                            double t, double h, const double *u, const double *du, double *y, double *info) {
    View v = view(F, I);
    (void)du;
    memcpy(v.F + v.oi, S + v.nXs + v.ny, 8 * 3 * v.nin);
    memcpy(y, S + v.nXs, 8 * v.ny);
    int32_t st = ancf_do_step(v.F, v.nF, v.I, v.nI, v.OF, v.nOF, v.OI, v.nOI, v.opts, S, v.nXs, SI, v.nXi, W,
                              v.sz[2], WI, v.sz[3], t, h, u, v.nin, y, v.ny);
    if (st == 0) {
        memcpy(S + v.nXs, y, 8 * v.ny);
        memcpy(S + v.nXs + v.ny, v.F + v.oi, 8 * 3 * v.nin);
    }
    info[0] = st, info[1] = S[v.st], info[2] = t, info[3] = h;
    return st;
}

int64_t ancf_controller_sizes(const double *F, const int64_t *I, int64_t *sizes) {
    (void)F;
    int64_t s[8] = {I[2], 1, 1, 1, 2, 1, 4, 1};
    memcpy(sizes, s, sizeof s);
    return 0;
}

int64_t ancf_controller_init(const double *F, const int64_t *I, double *S, int64_t *SI, double *W, int64_t *WI,
                             double t0, const double *u, const double *du, double *y, double *info) {
    (void)F, (void)SI, (void)W, (void)WI, (void)u, (void)du;
    S[I[2] - 1] = t0;
    y[0] = S[I[1]];
    info[0] = 0, info[1] = t0, info[2] = t0, info[3] = 0;
    return 0;
}

int64_t ancf_controller_step(const double *F, const int64_t *I, double *S, int64_t *SI, double *W, int64_t *WI,
                             double t, double h, const double *u, const double *du, double *y, double *info) {
    (void)F, (void)SI, (void)W, (void)WI, (void)du;
    int32_t st = proto_controller_step(S, I[2], (int64_t *)I, 1, t, h, u, 2, y, 1);
    info[0] = st, info[1] = S[I[2] - 1], info[2] = t, info[3] = h;
    return st;
}
