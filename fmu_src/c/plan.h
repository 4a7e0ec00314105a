/*
 * plan.h - the plan: what the builder answers for one set of parameter values (and what
 * resources/plan.bin holds for the start values), read by the core. Written by
 * fmu_src/runtime/plan_format.py; the layout is documented in docs/fmu.md ("The plan").
 *
 * A container (records.h), magic "ANCFPLAN", version 1, records (repeatable ones marked *):
 *    1 FAMILY str          2 F f64[]            3 I i64[]           4 S0 f64[]         5 SI0 i64[]
 *    6 INPUTS u32[]: value references in the order of u       7 OUTPUTS u32[]: in the order of y
 *      (NO_VARIABLE for an output of the library that the FMU does not declare)
 *    8 CALCULATED* u32 vr, u8 type, value                     9 MESSAGE* u32 status, str text
 *   10 TEMPLATE* i64 number, u32 n, u32 info index[n], str printf text (%g %e %f %d with flags, width,
 *      precision; one info slot per directive)
 *   11 ERROR str (instead of everything else: the parameters make no model, and why)
 *   12 T0 f64 (the plan holds for this start time only)   13 DIGEST u64 (of the parameters it was built for)
 *   14 INFO_T u32 (the info slot holding the time the step reached)
 *   16 ENV_ERROR str (instead of everything else: the builder's Python lacks something it needs)
 *   17 INFO_MESSAGE u32 (the info slot that names a message's template; without it: the status names it)
 *   15 CHECKSUM u64, the last record: CRC-32 (zlib's) of every byte before this record (header
 *      included)
 * Arrays are the record's whole payload (length a multiple of the element size).
 */
#ifndef ANCF_FMU_PLAN_H
#define ANCF_FMU_PLAN_H

#include <stddef.h>
#include <stdint.h>

#include "model.h"

#define NO_VARIABLE 0xFFFFFFFFu

typedef struct {
    uint32_t vr;
    uint8_t type;
    Value value;
} Calculated;

typedef struct {
    int status;
    char *text;
} PlanMessage;

typedef struct {
    int64_t code;
    uint32_t n_args;
    uint32_t *args;
    char *text;
} Template;

typedef struct {
    char *family, *error, *env_error;
    double *F, *S0;
    int64_t *I, *SI0;
    uint64_t nF, nI, nS0, nSI0;
    uint32_t *in_vr, *out_vr;
    uint32_t n_in, n_out;
    Calculated *calc;
    uint32_t n_calc;
    PlanMessage *msgs;
    uint32_t n_msgs;
    Template *tpl;
    uint32_t n_tpl;
    int has_t0, has_digest, has_info_t, has_info_message;
    double t0;
    uint64_t digest;
    uint32_t info_t, info_message;
    int logged; /* its messages were delivered */
} Plan;

/* Parse and check a plan against the model (value references, types, templates). A new Plan, or NULL
 * and ``err``. */
Plan *plan_parse(const uint8_t *data, size_t n, const Model *m, char *err, size_t n_err);
void plan_free(Plan *p);

/* The message of the entries' call that returned ``status``, from its template (the one info[INFO_MESSAGE]
 * names, else the one of ``status``) and the values of ``info`` (n_info slots) into ``out``; 0 if the plan has
 * no such template. */
int plan_format(const Plan *p, int64_t status, const double *info, size_t n_info, char *out, size_t n_out);

#endif
