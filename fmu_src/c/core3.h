/*
 * core3.h - what an FMI 3.0 layer (fmi3.c) needs of the core beyond core.h: the same instances, values,
 * steps and states, with FMI 3.0's counting of values (nValues: the elements of every value reference, an
 * array counting its elements), its independent variable, its configuration mode and its rule that an error
 * terminates the instance. The FMI 2.0 layer never calls these; the FMI 2.0 binary behaves as before.
 */
#ifndef ANCF_FMU_CORE3_H
#define ANCF_FMU_CORE3_H

#include "core.h"

/* the FMI 3.0 rules for this instance: a get in instantiated reads the start values */
void core3_mode(Instance *c);
/* after a call that returned ST_ERROR: the instance is terminated (FMI 3.0, 2.3.1); fatal stays fatal */
void core3_error_terminates(Instance *c);

/* get and set with FMI 3.0's counts: ``nvalues`` must be the number of elements of the value references.
 * The independent variable ``time`` (value reference core3_time_vr) reads the instance's time. */
uint32_t core3_time_vr(const Instance *c);
int core3_get_float64(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, double out[], size_t nvalues);
int core3_set_float64(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, const double in[],
                      size_t nvalues);
int core3_get_int32(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, int32_t out[], size_t nvalues);
int core3_set_int32(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, const int32_t in[],
                    size_t nvalues);
int core3_get_uint64(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, uint64_t out[], size_t nvalues);
int core3_set_uint64(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, const uint64_t in[],
                     size_t nvalues);
int core3_get_string(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, const char *out[],
                     size_t nvalues);
int core3_set_string(Instance *c, const char *fname, const uint32_t vr[], size_t nvr, const char *const in[],
                     size_t nvalues);

/* configuration mode (from instantiated, back to instantiated): structural parameters are set only there */
int core3_enter_configuration(Instance *c, const char *fname);
int core3_exit_configuration(Instance *c, const char *fname);

#endif
