/*
 * native.h - the native entries compiled ahead of time into the binary (the library's families, the ABI of
 * the native-step contract) and the buffers of one model instance.
 *
 *   sizes(F, I, sizes): sizes[0..7] = nS, nSI, nW, nWI, n_inputs, n_outputs, n_info, abi_version
 *   init(F, I, S, SI, W, WI, t0, u, du, y, info): the consistent initial state at t0 from the S, SI the builder
 *       wrote, and the outputs y
 *   step(F, I, S, SI, W, WI, t, h, u, du, y, info): one communication step from t to t + h
 * Status 0: done; > 0: the step failed (S, SI hold the last good state, at info[INFO_T]); < 0: bad arguments
 * (nothing changed). F and I are read only; S and SI are the whole dynamic state; W and WI are scratch.
 */
#ifndef ANCF_FMU_NATIVE_H
#define ANCF_FMU_NATIVE_H

#include <stddef.h>
#include <stdint.h>

#include "plan.h"

#define NATIVE_ABI_VERSION 7
/* info[INFO_WARNING] after a successful step: the template of a warning to log (0: none; abi.INFO_WARNING) */
#define INFO_WARNING 22
#define NATIVE_RAISED (-1000) /* the compiled code raised an exception: a defect, the instance is unusable */
enum { SZ_S, SZ_SI, SZ_W, SZ_WI, SZ_IN, SZ_OUT, SZ_INFO, SZ_ABI, N_SIZES };
/* largest buffer the core allocates, in 8-byte numbers (the builder's memory check refuses far less) */
#define MAX_BUFFER ((int64_t)1 << 31)

typedef int64_t (*SizesFn)(const double *F, const int64_t *I, int64_t *sizes);
typedef int64_t (*InitFn)(const double *F, const int64_t *I, double *S, int64_t *SI, double *W, int64_t *WI,
                          double t0, const double *u, const double *du, double *y, double *info);
typedef int64_t (*StepFn)(const double *F, const int64_t *I, double *S, int64_t *SI, double *W, int64_t *WI,
                          double t, double h, const double *u, const double *du, double *y, double *info);

typedef struct {
    const char *name;
    SizesFn sizes;
    InitFn init;
    StepFn step;
} Family;

/* the family called ``name`` in this binary, or NULL */
const Family *family_find(const char *name);

typedef struct {
    const Family *fam;
    const Plan *plan; /* owned by the instance (prebuilt or built) */
    uint64_t digest;  /* of the parameters the plan is for */
    int64_t sizes[N_SIZES];
    double *S, *W, *u, *du, *y, *info;
    int64_t *SI, *WI;
    int initialised;  /* the native init ran for the current values */
} Native;

/* Buffers for ``plan`` (its sizes checked against the plan), S and SI at S0 and SI0. 0 and ``err``. */
int native_open(Native *n, const Plan *plan, uint64_t digest, char *err, size_t n_err);
void native_close(Native *n);
/* S and SI back to the plan's S0 and SI0 */
void native_rewind(Native *n);

#endif
