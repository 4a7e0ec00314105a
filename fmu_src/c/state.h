/*
 * state.h - FMU states: a complete copy of an instance (every variable's value, the phase, the times, the
 * input derivatives, and the native state S, SI), and their bytes (state_bytes.c; the layout is in
 * docs/fmu.md, "FMU states").
 */
#ifndef ANCF_FMU_STATE_H
#define ANCF_FMU_STATE_H

#include "instance.h"

struct FmuState {
    FmuState *next; /* the instance's list of the states it handed out */
    Run run;
    int has_model;
    Value *values;
    double *du;
    uint64_t digest; /* of the parameters in ``values`` */
    uint64_t nS, nSI;
    double *S;
    int64_t *SI;
};

void state_clear(FmuState *s, const Model *m);
int state_known(const Instance *c, const FmuState *s);
/* a new state in the list of ``c`` with the contents of ``tmp`` (moved), or the contents moved into
 * ``*s`` when it is one of them */
void state_store(Instance *c, FmuState *tmp, FmuState **s);

/* state_bytes.c */
size_t state_bytes_size(const Instance *c, const FmuState *s);
void state_write(const Instance *c, const FmuState *s, uint8_t *out);
/* the state in ``data``, checked before anything is taken from it: 0 and ``err`` when it is not a state this
 * instance can restore */
int state_read(const Instance *c, const uint8_t *data, size_t size, FmuState *s, char *err, size_t n_err);

#endif
