"""Helpers of the native-ABI tests: a caller of the compiled C entries as the FMU's C core uses them (ctypes on
the cfuncs' addresses, buffers of the sizes the entries report), and the models at the FMUs' defaults."""
import ctypes

import numpy as np

from ancf_model.mechanisms import slider_crank, spin_up
from ancf_model.native.abi import SZ_NIN, SZ_NINFO, SZ_NOUT, SZ_NS, SZ_NSI, SZ_NW, SZ_NWI
from ancf_model.selection import fmu_selection
from ancf_model.simulation import Simulation

_P, _D, _R = ctypes.c_void_p, ctypes.c_double, ctypes.c_int64
SIZES = ctypes.CFUNCTYPE(_R, _P, _P, _P)
INIT = ctypes.CFUNCTYPE(_R, _P, _P, _P, _P, _P, _P, _D, _P, _P, _P, _P)
STEP = ctypes.CFUNCTYPE(_R, _P, _P, _P, _P, _P, _P, _D, _D, _P, _P, _P, _P)


def _ptr(a):
    return a.ctypes.data


class CCaller:
    """A plan's buffers driven through the C entries of its family: what the FMU's C core does. The scratch
    starts as NaN (the entries must not read anything a previous call left there)."""

    def __init__(self, cfuncs, plan):
        family = plan.family
        self._sizes = SIZES(cfuncs[f"ancf_{family}_sizes"].address)
        self._init = INIT(cfuncs[f"ancf_{family}_init"].address)
        self._step = STEP(cfuncs[f"ancf_{family}_step"].address)
        self.F, self.I = plan.F.copy(), plan.I.copy()
        n = np.zeros(8, dtype=np.int64)
        assert self._sizes(_ptr(self.F), _ptr(self.I), _ptr(n)) == 0
        self.n = n
        self.S, self.SI = plan.S0.copy(), plan.SI0.copy()
        assert (self.S.size, self.SI.size) == (n[SZ_NS], n[SZ_NSI])
        self.W, self.WI = np.full(n[SZ_NW], np.nan), np.full(n[SZ_NWI], -(2 ** 40), dtype=np.int64)
        self.u, self.du = np.zeros(max(1, n[SZ_NIN])), np.zeros(max(1, n[SZ_NIN]))
        self.y, self.info = np.zeros(max(1, n[SZ_NOUT])), np.zeros(n[SZ_NINFO])

    def _inputs(self, u, du):
        k = int(self.n[SZ_NIN])
        self.u[:k] = u
        self.du[:k] = 0.0 if du is None else du

    def init(self, t0, u, du=None):
        self._inputs(u, du)
        return self._init(_ptr(self.F), _ptr(self.I), _ptr(self.S), _ptr(self.SI), _ptr(self.W), _ptr(self.WI), t0,
                          _ptr(self.u), _ptr(self.du), _ptr(self.y), _ptr(self.info))

    def step(self, t, h, u, du=None):
        self._inputs(u, du)
        return self._step(_ptr(self.F), _ptr(self.I), _ptr(self.S), _ptr(self.SI), _ptr(self.W), _ptr(self.WI), t, h,
                          _ptr(self.u), _ptr(self.du), _ptr(self.y), _ptr(self.info))

    @property
    def outputs(self):
        return self.y[:int(self.n[SZ_NOUT])].copy()


def slider_crank_default():
    """SliderCrank.fmu at its defaults (model = auto, accuracy 0.03): crank torque input."""
    sel = fmu_selection("slider-crank", 0.03)
    system = slider_crank(sel.model, formulation=sel.formulation, rod_elements=sel.elements, rod_modes=sel.modes,
                          crank_elements=sel.crank_elements, crank_torque="input")
    return Simulation(system, method=sel.method, rho_inf=sel.rho_inf, h_max=sel.h_max, tol=sel.tol)


def spin_up_default(drive="profile"):
    """SpinUp.fmu at its defaults (the Simo case, model = auto, accuracy 0.03) with ``drive``."""
    sel = fmu_selection("spin-up-simo", 0.03)
    system = spin_up("simo", sel.model, drive, formulation=sel.formulation, elements=sel.elements, modes=sel.modes)
    return Simulation(system, method=sel.method, rho_inf=sel.rho_inf, h_max=sel.h_max, tol=sel.tol)


def lockstep(sim, caller, steps, h, inputs=lambda t: {}, slopes=lambda t: {}):
    """Step ``sim`` (a Simulation) and ``caller`` (a CCaller of its plan) side by side, as an FMU master would:
    the inputs set at each communication point t, then t -> t + h. Returns the two output histories."""
    names = list(sim.system.input_names)
    a, b = [], []
    for _ in range(steps):
        t = sim.t
        values, rates = inputs(t), slopes(t)
        for name in names:
            sim.set_input(name, values.get(name, 0.0), rates.get(name, 0.0))
        assert sim.advance_to(t + h).success
        status = caller.step(t, h, [values.get(n, 0.0) for n in names], [rates.get(n, 0.0) for n in names])
        assert status == 0, status
        a.append(list(sim.outputs().values()))
        b.append(caller.outputs)
    return np.array(a), np.array(b)
