/*
 * instance.h - inside the core: the instance, its phases, logging, and the pieces the core's files share
 * (values.c, native.c, builder.c, state.c, state_bytes.c). The FMI layers see only core.h.
 */
#ifndef ANCF_FMU_INSTANCE_H
#define ANCF_FMU_INSTANCE_H

#include "core.h"
#include "model.h"
#include "native.h"
#include "plan.h"

/* phases, as bits (a set of phases is a mask) */
enum {
    P_INSTANTIATED = 1, /* FMI 2.0: instantiated */
    P_INIT = 2,         /* initialization mode */
    P_STEP = 4,         /* step mode (stepComplete) */
    P_FAILED = 8,       /* the last step failed (stepFailed; fmi2Terminated is true) */
    P_TERMINATED = 16,
    P_ERROR = 32,
    P_FATAL = 64,
    P_CONFIG = 128      /* FMI 3.0: configuration mode (structural parameters) */
};
#define P_GET (P_INIT | P_STEP | P_FAILED | P_TERMINATED | P_ERROR)
#define P_SET (P_INSTANTIATED | P_INIT | P_STEP)
#define P_ANY (P_INSTANTIATED | P_INIT | P_STEP | P_FAILED | P_TERMINATED | P_ERROR | P_CONFIG)

/* |currentCommunicationPoint - FMU time| <= TIME_TOLERANCE * max(1, |time|); the same for stopTime */
#define TIME_TOLERANCE 1e-9

/* where an instance is: its phase and times (an FMU state copies it whole) */
typedef struct {
    int phase, terminated, stop_defined, tol_defined;
    double time, t0, last_ok, stop, tolerance;
} Run;

struct Instance {
    char *name, *resources;
    Model model;
    LogFn log;
    void *env;
    int logging_on, all_categories;
    uint64_t categories; /* bit k: model.categories[k] is switched on */
    Run run;
    Value *values; /* by value reference */
    double *du;    /* input derivatives, by model.inputs index */
    int dirty;     /* a parameter or an input changed since the model was initialised */
    Plan *prebuilt, *built[2]; /* resources/plan.bin (for the start values); the builder's last two answers */
    int prebuilt_read;
    Native nat;    /* the model in use: its plan (one of the two above) and buffers */
    FmuState *states; /* the FMU states handed out, freed with the instance */
    int get_in_instantiated; /* the FMI 3.0 layer: a get in instantiated reads the start values */
};

/* messages: ``category`` NULL means the status's own (logStatusError, ...) */
void core_log(Instance *c, int status, const char *category, const char *fmt, ...) __attribute__((format(printf, 4, 5)));
/* a call in a phase that does not allow it: logged, ST_ERROR */
int refuse(Instance *c, const char *fname, int allowed);
/* the phase check of every call: 1 when allowed, else 0 (refused and logged) */
int allowed(Instance *c, const char *fname, int mask);
const char *phase_name(int phase);

/* values.c: the values at their start values; the name of a value reference */
int values_reset(Instance *c);
void values_free(Value *values, const Model *m);
Value *values_copy(const Value *src, const Model *m);

/* native.c: the model for the current parameters, initialised at t0 (plan, buffers, native init; in
 * initialization mode again after a parameter or input changed). ST_OK or ST_ERROR (logged). */
int model_ready(Instance *c, const char *fname);
/* the plan for the parameters ``values`` (the prebuilt one, the last built, or the builder's): NULL and logged
 * when there is none */
const Plan *plan_for(Instance *c, const char *fname, const Value *values);
/* the outputs and calculated parameters from the native buffers */
void publish_outputs(Instance *c);

/* builder.c: run the builder for the instance's current values; the plan's bytes (malloc'd) or 0 and ``err``;
 * ``tried``: which Python it used (for messages) */
int builder_run(Instance *c, uint8_t **plan, size_t *n, char *tried, size_t n_tried, char *err, size_t n_err);

/* state.c */
void states_free_all(Instance *c);

#endif
