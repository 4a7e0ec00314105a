/*
 * core.h - the version-agnostic core of the cms-ancf-fmu binaries, as an FMI layer (fmi2.c; an FMI 3.0 layer
 * later) sees it: instances, their variables and values, the co-simulation life cycle and its phases,
 * logging, FMU states and their serialization, the native step. No FMI type or name here: values are plain
 * C types, statuses the numbers FMI 2.0 and 3.0 share (OK 0 .. Fatal 4).
 *
 * Every function checks the phase it is called in and its arguments, logs the reason of a refusal through
 * the instance's logger and returns a status; a refused call changes nothing. An instance is used by one
 * thread at a time (as FMI requires); different instances share nothing (no global state in the core).
 */
#ifndef ANCF_FMU_CORE_H
#define ANCF_FMU_CORE_H

#include <stddef.h>
#include <stdint.h>

enum { ST_OK = 0, ST_WARNING = 1, ST_DISCARD = 2, ST_ERROR = 3, ST_FATAL = 4 };

typedef struct Instance Instance;
typedef struct FmuState FmuState;

/* The host's logger: one message, already formatted (never a printf format). */
typedef void (*LogFn)(void *env, const char *instance, int status, const char *category, const char *text);

/* A new instance for the FMU whose resources are at ``resources`` (a local path), or NULL (the reason was
 * logged). ``guid``: the host's, checked against the FMU's (NULL: not checked). */
Instance *core_instantiate(const char *fname, const char *name, const char *guid, const char *resources, LogFn log,
                           void *env, int logging_on);
/* Free the instance and every FMU state it handed out (the logger's ``env`` is the layer's to free after). */
void core_free(Instance *c);
void *core_log_env(const Instance *c);

/* ``fname`` names the FMI function in messages */
int core_set_debug_logging(Instance *c, const char *fname, int on, size_t n, const char *const categories[]);
int core_setup_experiment(Instance *c, const char *fname, int tol_defined, double tolerance, double t0,
                          int stop_defined, double stop);
int core_enter_initialization(Instance *c, const char *fname);
int core_exit_initialization(Instance *c, const char *fname);
int core_terminate(Instance *c, const char *fname);
int core_reset(Instance *c, const char *fname);

/* get and set by value reference */
int core_get_real(Instance *c, const char *fname, const uint32_t vr[], size_t n, double out[]);
int core_get_int(Instance *c, const char *fname, const uint32_t vr[], size_t n, int32_t out[]);
int core_get_bool(Instance *c, const char *fname, const uint32_t vr[], size_t n, int out[]);
int core_get_string(Instance *c, const char *fname, const uint32_t vr[], size_t n, const char *out[]);
int core_set_real(Instance *c, const char *fname, const uint32_t vr[], size_t n, const double in[]);
int core_set_int(Instance *c, const char *fname, const uint32_t vr[], size_t n, const int32_t in[]);
int core_set_bool(Instance *c, const char *fname, const uint32_t vr[], size_t n, const int in[]);
int core_set_string(Instance *c, const char *fname, const uint32_t vr[], size_t n, const char *const in[]);
int core_set_input_derivatives(Instance *c, const char *fname, const uint32_t vr[], size_t n, const int32_t order[],
                               const double value[]);

/* one communication step from ``t`` (the FMU's time, within TIME_TOLERANCE) to t + h */
int core_do_step(Instance *c, const char *fname, double t, double h);
/* where the last step ended (the end of a failed step: the last point it reached) */
int core_last_successful_time(Instance *c, const char *fname, double *t);
/* true after a step that failed and cannot succeed from here */
int core_terminated(Instance *c, const char *fname, int *terminated);

/* FMU states: get into a new handle (*s NULL) or overwrite one of this instance's */
int core_get_state(Instance *c, const char *fname, FmuState **s);
int core_set_state(Instance *c, const char *fname, FmuState *s);
int core_free_state(Instance *c, const char *fname, FmuState **s);
int core_state_size(Instance *c, const char *fname, FmuState *s, size_t *size);
int core_serialize_state(Instance *c, const char *fname, FmuState *s, uint8_t *out, size_t size);
int core_deserialize_state(Instance *c, const char *fname, const uint8_t *data, size_t size, FmuState **s);

/* what a layer logs itself (a NULL pointer, an unsupported function): ST_ERROR or ``status`` */
int core_error(Instance *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
int core_log_status(Instance *c, int status, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
/* the instance cannot be used any more (fmi2Fatal before): every call but free is refused */
int core_is_fatal(const Instance *c);

#endif
