"""The plan of one model instance: everything a caller of the native entries needs, as numpy arrays and plain
Python values (the FMU's builder serializes it for its C core; ``Simulation`` runs on it in process).

    build_plan(simulation)             the family "mechanism" of a ``Simulation`` (generalized-alpha on a
                                       fully compiled system)
    build_controller_plan(controller)  the family "controller" of a ``control.SampledController`` (or of a
                                       ``control.ControllerSystem``)

A ``Plan`` holds the family, F and I (constant), S0 and SI0 (the state as the builder writes it before
``init``: for a mechanism z0, v0 and the dynamic block; for the controller its PI array), the sizes of
every buffer (``abi.SZ_*``), the input names in the order of ``u`` with their start values, the output
names in the order of ``y``, the start time and the message templates (``abi.TEMPLATES``).
"""
from dataclasses import dataclass, field

import numpy as np

from ..compiled.layout import H_NOUT, H_OPTS, H_OUT, H_OUTF, H_UNWRAP, extended
from ..drives import LAW_PARAMS, PythonLaw
from .abi import ABI_VERSION, FAMILY_CONTROLLER, I_ABI, I_FAMILY, I_NF, I_NI, N_INFO, TEMPLATES
from .buffers import SI_HEADER, SI_X, SI_DYN, layout_arrays

#: the names of the sizes (``abi.SZ_*`` order)
SIZE_NAMES = ("n_S", "n_SI", "n_W", "n_WI", "n_inputs", "n_outputs", "n_info", "abi_version")


@dataclass(frozen=True)
class Plan:
    family: str
    F: np.ndarray
    I: np.ndarray
    S0: np.ndarray
    SI0: np.ndarray
    sizes: dict
    inputs: tuple
    outputs: tuple
    u0: np.ndarray
    t0: float
    templates: tuple = field(default=TEMPLATES)
    abi_version: int = ABI_VERSION


def native_reason(system, integrator, in_process=False):
    """Why a system with this integrator cannot run on the native entries ("" if it can): generalized-alpha
    on a ``System`` whose laws and outputs are all compiled and whose drives are held-speed drives. With
    ``in_process`` (the library's own ``Simulation``, not an FMU's binary) a time law may also be a Python
    function that the compiled step evaluates (``drives.PythonLaw``; not with evaluation "step")."""
    if getattr(integrator, "name", "") != "generalized_alpha":
        return f"the method is {getattr(integrator, 'name', type(integrator).__name__)!r}, not generalized_alpha"
    model = getattr(system, "compiled", None)
    if model is None or not hasattr(model, "dyn0"):
        return "the system has no compiled model"
    python = [law for law in model.laws if isinstance(law, PythonLaw)]
    if python and not in_process:
        return "a time law is a Python function"
    if any(law.evaluation == "step" for law in python):
        return "a time law is a Python function evaluated per step"
    if system._tables()[2]:
        return "an output is a Python function"
    if not model.native_drives:
        return "a drive other than a held-speed drive on a declared input"
    return ""


def mechanism_plan(system, integrator, t0=0.0, in_process=False) -> Plan:
    """The plan of ``system`` under ``integrator`` (a ``GeneralizedAlpha``) from t0; ValueError if the
    system cannot run natively (``native_reason``)."""
    reason = native_reason(system, integrator, in_process)
    if reason:
        raise ValueError(f"the system cannot run on the native entries: {reason}")
    model = system.compiled
    OI, OF, _ = system._tables()
    names = tuple(system.output_names)
    unwrap = set(system.unwrapped_outputs())
    flags = np.array([1 if name in unwrap else 0 for name in names], dtype=np.int64)
    F, I = extended(model.F, model.I, floats=[(H_OPTS, integrator._opts), (H_OUTF, OF)],
                    ints=[(H_OUT, OI), (H_UNWRAP, flags)])
    I[H_NOUT] = len(names)
    header, n_s, n_si, n_w, n_wi = layout_arrays(I)
    S0, SI0 = np.zeros(n_s), np.zeros(n_si, dtype=np.int64)
    SI0[:SI_HEADER] = header
    z0, v0 = system.initial_state()
    nz = z0.size
    o = int(header[SI_X])
    S0[o:o + nz], S0[o + nz:o + 2 * nz] = z0, v0
    dyn = model.dyn0.copy()
    model.sync(dyn=dyn)                          # the drives', controllers' and inputs' values now
    S0[int(header[SI_DYN]):int(header[SI_DYN]) + dyn.size] = dyn
    inputs = tuple(system.input_names)
    u0 = np.array([system.input_value(name, t0) for name in inputs], dtype=float)
    sizes = dict(zip(SIZE_NAMES, (n_s, n_si, n_w, n_wi, len(inputs), len(names), N_INFO, ABI_VERSION)))
    return Plan("mechanism", F, I, S0, SI0, sizes, inputs, names, u0, float(t0))


def build_plan(simulation) -> Plan:
    """The plan of a ``Simulation`` (its system, integrator and start time)."""
    return mechanism_plan(simulation.system, simulation.integrator, simulation.t0)


# ------------------------------------------------------------------ the family "controller"
CONTROLLER_INPUTS = ("speed_setpoint", "measured_speed")
CONTROLLER_OUTPUTS = ("torque",)


def build_controller_plan(controller, t0=None) -> Plan:
    """The plan of a ``control.SampledController`` (its gains, setpoint and time; or of a
    ``control.ControllerSystem`` from t0 = 0). Its state's PI array is the controller's now."""
    from ..control import ControllerSystem, controller_array
    from . import controller as family
    system = controller if isinstance(controller, ControllerSystem) else controller.system
    t0 = float(getattr(controller, "t", 0.0) if t0 is None else t0)
    law = system.setpoint
    if law is not None and law.mutable:
        raise ValueError(f"the controller cannot run on the native entries: its setpoint {type(law).__name__} "
                         f"is not a compiled law of time alone")
    F = np.zeros(LAW_PARAMS)
    if law is not None:
        p = law.params()
        F[:len(p)] = p
    I = np.zeros(family.C_HEADER, dtype=np.int64)
    I[I_ABI], I[I_FAMILY], I[I_NF], I[I_NI] = ABI_VERSION, FAMILY_CONTROLLER, F.size, I.size
    I[family.C_SETPOINT] = -1 if law is None else law.code
    S0 = np.zeros(family.N_S)
    S0[family.CS_T] = t0
    own = getattr(controller, "controller", None)
    S0[family.CS_P:] = own.get_state() if own is not None else controller_array(**system.gains)
    SI0 = np.array([ABI_VERSION], dtype=np.int64)
    sizes = dict(zip(SIZE_NAMES, (family.N_S, family.N_SI, 1, 1, family.N_IN, family.N_OUT, N_INFO, ABI_VERSION)))
    return Plan("controller", F, I, S0, SI0, sizes, CONTROLLER_INPUTS, CONTROLLER_OUTPUTS, np.zeros(2), t0)
