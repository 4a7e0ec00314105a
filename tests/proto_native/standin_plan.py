"""The stand-in's native model (fmu_src/runtime/native_model.py loads this file when ANCF_FMU_NATIVE_STANDIN
names it): the buffers of standin.c from the feasibility prototype's library (/work/proto/native/src), built
with the FMU's own keyword arguments. Test support only, until the library's native entries exist.
"""
import os
import sys

PROTO = os.environ.get("ANCF_FMU_PROTO", "/work/proto/native")
for _p in (PROTO, os.path.join(PROTO, "src")):
    if _p not in sys.path:
        sys.path.insert(0, _p)

import numpy as np  # noqa: E402

HDR = 16
#: the prototype's generalized-alpha statuses (its MESSAGES), with the step's start time and size
_REASONS = {1: "Newton iteration diverged", 2: "Newton iteration did not converge", 3: "non-finite state",
            4: "singular or non-finite iteration matrix", 5: "the step reached its minimum",
            6: "the model could not be evaluated"}
TEMPLATES = tuple((s, f"{text} in the step from t=%.6g with h=%g", (2, 3)) for s, text in _REASONS.items())


def _mechanism(slave, mech, integ):
    from ancf_model.integrators import make_integrator
    from ancf_model.integrators.generalized_alpha import S_T
    from ancf_model.compiled.layout import H_INPUTS, H_NIN
    import native_export
    if slave == "SliderCrank":
        from ancf_model.mechanisms import slider_crank
        system = slider_crank(crank_torque="input", **mech).finalize()
    else:
        from ancf_model.mechanisms import spin_up
        system = spin_up(**mech).finalize()
    integrator = make_integrator(system, "generalized_alpha", rho_inf=integ["rho_inf"], h_max=integ["h_max"])
    model = system.compiled
    model.sync()
    z0, v0 = system.initial_state()
    OI, OF, _ = system._tables()
    OIx = native_export.output_table(system)
    opts = np.asarray(integrator._opts, dtype=float)
    nXs, nXi, nW, nWi = native_export.sizes(model.I)
    nz, m = system.n_reduced, system.n_constraints
    ny, nin = len(system.output_names), int(model.I[H_NIN])
    header = np.zeros(HDR, dtype=np.int64)
    header[:11] = [model.F.size, OF.size, opts.size, model.I.size, OIx.size, ny, nin, int(model.I[H_INPUTS]), nXs,
                   nXi, 5 * nz + m + S_T]
    S0 = np.zeros(nXs + ny + 3 * nin)
    S0[:2 * nz] = np.concatenate([z0, v0])
    return dict(family="mechanism", F=np.concatenate([model.F, np.ravel(OF).astype(float), opts]),
                I=np.concatenate([header, model.I, OIx]).astype(np.int64), S0=S0, SI0=np.zeros(nXi, dtype=np.int64),
                inputs=tuple(system.input_names), outputs=tuple(system.output_names), templates=tuple(TEMPLATES),
                info_t=1)


def _controller(mech, t0):
    from ancf_model.control import SampledController, speed_controller
    from ancf_model.drives import LAW_PARAMS
    ctrl = SampledController(speed_controller(**mech))
    F = np.zeros(2 * LAW_PARAMS + 7)
    F[:LAW_PARAMS] = ctrl.controller.p
    law = ctrl.system.setpoint
    if law is not None:
        p = law.params()
        F[LAW_PARAMS:LAW_PARAMS + len(p)] = p
    F[-1] = t0
    I = np.array([-1 if law is None else law.code, 0, F.size], dtype=np.int64)
    return dict(family="controller", F=F, I=I, S0=F.copy(), SI0=np.zeros(1, dtype=np.int64),
                inputs=("speed_setpoint", "measured_speed"), outputs=("torque",), templates=(), info_t=1)


def native_model(slave, family, mech, integ, t0):
    return _controller(mech, t0) if family == "controller" else _mechanism(slave, mech, integ)


if os.environ.get("ANCF_FMU_STANDIN_SLEEP"):            # tests: a builder that takes its time
    import time
    _native_model = native_model

    def native_model(slave, family, mech, integ, t0):  # noqa: F811
        time.sleep(float(os.environ["ANCF_FMU_STANDIN_SLEEP"]))
        return _native_model(slave, family, mech, integ, t0)
