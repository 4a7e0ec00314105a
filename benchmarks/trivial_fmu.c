/*
 * trivial_fmu.c - the FMI 2.0 co-simulation entries a host calls per step, with nothing to compute (y = u):
 * the floor of a doStep through tests/c_host/portable_host.c, which benchmarks/fmu.py compares the FMUs with.
 * Value references: 0 = u (input), 1 = y (output). Not a complete FMU (no modelDescription.xml): fmpy loads
 * it with fmpy.fmi2.FMU2Slave.
 *
 *   cc -O2 -shared -fPIC -o trivial.so benchmarks/trivial_fmu.c
 */
#include <stdlib.h>

typedef struct { double u, y; } Trivial;

void *fmi2Instantiate(const char *name, int type, const char *guid, const char *uri, const void *cb, int visible,
                      int logging) {
    (void)name, (void)type, (void)guid, (void)uri, (void)cb, (void)visible, (void)logging;
    return calloc(1, sizeof(Trivial));
}
int fmi2SetupExperiment(void *c, int tol_defined, double tol, double t0, int stop_defined, double stop) {
    (void)c, (void)tol_defined, (void)tol, (void)t0, (void)stop_defined, (void)stop;
    return 0;
}
int fmi2EnterInitializationMode(void *c) { return (void)c, 0; }
int fmi2ExitInitializationMode(void *c) { return (void)c, 0; }
int fmi2Terminate(void *c) { return (void)c, 0; }
void fmi2FreeInstance(void *c) { free(c); }
int fmi2SetReal(void *c, const unsigned *vr, size_t n, const double *v) {
    Trivial *m = c;
    for (size_t i = 0; i < n; i++)
        if (vr[i] == 0) m->u = v[i];
    return 0;
}
int fmi2GetReal(void *c, const unsigned *vr, size_t n, double *v) {
    Trivial *m = c;
    for (size_t i = 0; i < n; i++) v[i] = vr[i] == 1 ? m->y : m->u;
    return 0;
}
int fmi2DoStep(void *c, double t, double h, int no_prior) {
    Trivial *m = c;
    (void)t, (void)h, (void)no_prior;
    m->y = m->u;
    return 0;
}

/* the other FMI 2.0 co-simulation entries, so that a master that binds them all (fmpy) can load it; they
   are never called in the benchmark and refuse (fmi2Error) if they are */
const char *fmi2GetTypesPlatform(void) { return "default"; }
const char *fmi2GetVersion(void) { return "2.0"; }
#define REFUSE(name) int name(void *c) { return (void)c, 3; }
REFUSE(fmi2SetDebugLogging) REFUSE(fmi2Reset) REFUSE(fmi2GetInteger) REFUSE(fmi2GetBoolean) REFUSE(fmi2GetString)
REFUSE(fmi2SetInteger) REFUSE(fmi2SetBoolean) REFUSE(fmi2SetString) REFUSE(fmi2GetFMUstate) REFUSE(fmi2SetFMUstate)
REFUSE(fmi2FreeFMUstate) REFUSE(fmi2SerializedFMUstateSize) REFUSE(fmi2SerializeFMUstate)
REFUSE(fmi2DeSerializeFMUstate) REFUSE(fmi2GetDirectionalDerivative) REFUSE(fmi2SetRealInputDerivatives)
REFUSE(fmi2GetRealOutputDerivatives) REFUSE(fmi2CancelStep) REFUSE(fmi2GetStatus) REFUSE(fmi2GetRealStatus)
REFUSE(fmi2GetIntegerStatus) REFUSE(fmi2GetBooleanStatus) REFUSE(fmi2GetStringStatus)
