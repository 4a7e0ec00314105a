/* The native entries of the library's models (the native ABI), compiled ahead of time into one object
 * (fmu_src/packaging/native.py). Every family ("mechanism": a System under generalized-alpha;
 * "controller": the sampled PI law) has the same three entries:
 *
 *   sizes  sizes[0..7] = nS, nSI, nW, nWI, n_inputs, n_outputs, n_info, abi_version of the model (F, I)
 *   init   S, SI hold the initial state written by the builder (z0, v0, ...); computes the consistent
 *          state at t0 with the inputs u (+ slopes du) and the outputs y
 *   step   one communication step from t to t + h: the inputs u held from t (or linear: u + du (s - t)),
 *          a jump of the inputs at t handled, sub-steps, the outputs y at the end
 *
 * F, I: the model (constant during a run); S, SI: the complete dynamic state (copying them is an FMU
 * state); W, WI: scratch (not part of the state). No entry allocates, takes a lock or calls Python.
 * Status: 0 ok; > 0 the step failed (S, SI hold the last good state, the reason in info); < 0 bad
 * arguments (nothing changed); ANCF_NATIVE_RAISED: the compiled code raised an exception, which no
 * expected failure does (a defect: S and SI may be partly written, the instance is unusable).
 */
#ifndef ANCF_NATIVE_H
#define ANCF_NATIVE_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define ANCF_NATIVE_RAISED (-1000)

enum { ANCF_SIZE_S, ANCF_SIZE_SI, ANCF_SIZE_W, ANCF_SIZE_WI, ANCF_SIZE_INPUTS, ANCF_SIZE_OUTPUTS,
       ANCF_SIZE_INFO, ANCF_SIZE_ABI, ANCF_N_SIZES };

typedef int64_t ancf_sizes_fn(const double *F, const int64_t *I, int64_t *sizes);
typedef int64_t ancf_init_fn(const double *F, const int64_t *I, double *S, int64_t *SI, double *W, int64_t *WI,
                             double t0, const double *u, const double *du, double *y, double *info);
typedef int64_t ancf_step_fn(const double *F, const int64_t *I, double *S, int64_t *SI, double *W, int64_t *WI,
                             double t, double h, const double *u, const double *du, double *y, double *info);

int64_t ancf_mechanism_sizes(const double *F, const int64_t *I, int64_t *sizes);
int64_t ancf_mechanism_init(const double *F, const int64_t *I, double *S, int64_t *SI, double *W, int64_t *WI,
                            double t0, const double *u, const double *du, double *y, double *info);
int64_t ancf_mechanism_step(const double *F, const int64_t *I, double *S, int64_t *SI, double *W, int64_t *WI,
                            double t, double h, const double *u, const double *du, double *y, double *info);

int64_t ancf_controller_sizes(const double *F, const int64_t *I, int64_t *sizes);
int64_t ancf_controller_init(const double *F, const int64_t *I, double *S, int64_t *SI, double *W, int64_t *WI,
                             double t0, const double *u, const double *du, double *y, double *info);
int64_t ancf_controller_step(const double *F, const int64_t *I, double *S, int64_t *SI, double *W, int64_t *WI,
                             double t, double h, const double *u, const double *du, double *y, double *info);

#ifdef __cplusplus
}
#endif

#endif
