"""Our FMI binary (fmu_src/c/ + the runtime's Binding) and a modelDescription that tells the truth.

* the status of each error case, through fmpy with a logger and loggingOn = fmi2False: the status is the
  one FMI 2.0 defines, the message reaches the logger and names the variable and its valid range, and a fresh
  instance in the same process works afterwards;
* fmi2Instantiate failures (no Python, wrong Python, wrong GUID) return NULL with a message;
* fmi2Fatal only when the Python side itself breaks;
* input derivatives: a 10 ms communication step with the torque and its derivative against the library's
  continuous torque, and the held-speed drive;
* 200 processes that load both FMUs, step, free and exit; one valgrind run in each kind of host;
* the fallback to pythonfmu's binary when there is no C compiler.
"""
import concurrent.futures
import os
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave, fmi2LastSuccessfulTime, fmi2Terminated  # noqa: E402
from fmpy.util import read_csv  # noqa: E402

from fmu_support import (ROOT, FMI_DISCARD, FMI_ERROR, FMI_FATAL, FMI_OK, SC_OUT, SU_OUT, Instance,  # noqa: E402
                         Simulation, built_fmus, c_compiler, c_host_args, compile_c_host,
                         max_rel_error, scrubbed_env, slider_crank, spin_up, unzipped)
from ancf_model.mechanisms import SPIN_UP_CASES  # noqa: E402
from fmu_src.packaging import binary  # noqa: E402
from fmu_src.packaging.binary import compile_binary, prepare_binary, pythonfmu_binary  # noqa: E402
from fmu_src.packaging.build import build, package  # noqa: E402
from fmu_src.packaging.cross_check import write_input_file  # noqa: E402
from fmu_src.packaging.model_description import package_version  # noqa: E402
from fmu_src.packaging.python_config import CONFIG_FILE, ENV_PYTHON  # noqa: E402
from fmu_src.packaging.slaves import fmu_parameters  # noqa: E402
from ancf_model import selection  # noqa: E402
from ancf_model.modes import MAX_MODES  # noqa: E402


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    return built_fmus(tmp_path_factory)


@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    if c_compiler() is None:
        pytest.skip("no C compiler (cc, gcc, clang) on PATH")
    return compile_c_host(tmp_path_factory.mktemp("c_host"))


def fresh_instance_works(path, name):
    """A new instance in this process initializes and steps (after an error in another one)."""
    inst = Instance(path, name="fresh", logging_on=False)
    try:
        if name == "SliderCrank":
            inst.set(crank_torque=0.01)
        inst.step(1e-3)
        inst.step(1e-3)
        return all(np.isfinite(inst.get(SC_OUT if name == "SliderCrank" else SU_OUT))) and not inst.errors()
    finally:
        inst.close()


# ----------------------------------------------------------------------- modelDescription
def _variables(md):
    return {v.name: v for v in md.modelVariables}


@pytest.mark.parametrize("name", ["SliderCrank", "SpinUp"])
def test_model_description_tells_the_truth(fmus, name):
    _, paths = fmus
    md = read_model_description(str(paths[name]))
    var = _variables(md)
    cosim = md.coSimulation
    assert cosim.canInterpolateInputs and cosim.needsExecutionTool and cosim.maxOutputDerivativeOrder == 0
    assert cosim.canHandleVariableCommunicationStepSize and not cosim.canBeInstantiatedOnlyOncePerProcess
    assert float(md.defaultExperiment.tolerance) == float(var["tol"].start) == 1e-6
    assert md.version == package_version() and md.license == "MIT" and md.copyright
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    parameters = {v.name for v in md.modelVariables if v.causality == "parameter"}
    # no output depends directly on an input (it is computed at the end of a step, from that step's inputs)
    assert [u.variable for u in md.outputs] == outputs
    assert all(u.dependencies == [] for u in md.outputs)
    # initial outputs: the parameters (knowns with initial="exact"); SpinUp's drive torque is the torque input
    assert [u.variable for u in md.initialUnknowns] == outputs
    for u in md.initialUnknowns:
        deps = {d.name for d in u.dependencies}
        extra = {"hub_torque"} if (name, u.variable.name) == ("SpinUp", "hub_drive_torque") else set()
        assert deps == parameters | extra, u.variable.name
        assert not (deps - extra) & inputs
    # bounds
    assert (float(var["rho_inf"].min), float(var["rho_inf"].max)) == (0.0, 1.0)
    positive = ["h_max", "tol"] + (["crank_length", "rod_length", "area", "second_moment", "density", "E_crank",
                                     "E_rod"] if name == "SliderCrank" else
                                    ["length", "density", "area", "E", "second_moment", "T_s"])
    for p in positive:
        assert 0.0 < float(var[p].min) <= 1e-300 and var[p].max is None, p
    modes = ["crank_modes", "rod_modes"] if name == "SliderCrank" else ["modes"]
    for m in modes:
        assert (int(var[m].min), int(var[m].max)) == (0, MAX_MODES)
    for e in (["crank_elements", "rod_elements"] if name == "SliderCrank" else ["elements"]):
        assert int(var[e].min) == 1
    assert all(v.nominal is not None and float(v.nominal) > 0 for v in outputs)
    # start values are the values in use: model = auto, accuracy 0.03, the selection's configuration
    assert var["model"].start == "auto" and float(var["accuracy"].start) == 0.03
    assert 0.0 < float(var["accuracy"].min) <= 1e-300 and float(var["accuracy"].max) == 1.0
    if name == "SliderCrank":
        sel = selection.fmu_selection("slider-crank", 0.03)
        assert var["formulation"].start == sel.formulation
        assert [int(var[k].start) for k in ("crank_elements", "crank_modes", "rod_elements", "rod_modes")] == \
            [sel.crank_elements, 0, sel.elements, sel.modes]
    else:
        sel = selection.fmu_selection("spin-up-simo", 0.03)
        assert var["case"].start == "simo"
        for key, value in SPIN_UP_CASES["simo"].items():
            assert float(var[key].start) == value != 0.0, key
        assert (int(var["elements"].start), int(var["modes"].start)) == (sel.elements, sel.modes)
        assert var["formulation"].start == sel.formulation
    assert (var["method"].start, float(var["h_max"].start), float(var["rho_inf"].start)) == \
        (sel.method, sel.h_max, sel.rho_inf)


def test_start_values_are_the_values_in_use(fmus):
    """At its start values the SpinUp FMU is the library's Simo & Vu-Quoc case; case = wu replaces every beam
    and profile parameter that keeps its start value (and a parameter set to another value stays)."""
    _, paths = fmus
    for params, case_values, lib_kwargs in (
            ({}, SPIN_UP_CASES["simo"], {"case": "simo"}),
            ({"case": "wu"}, SPIN_UP_CASES["wu"], {"case": "wu"}),
            ({"case": "wu", "length": 9.0}, {**SPIN_UP_CASES["wu"], "length": 9.0}, {"case": "wu", "length": 9.0})):
        inst = Instance(paths["SpinUp"], params=params)
        sel = selection.fmu_selection(f"spin-up-{lib_kwargs['case']}", 0.03)      # model = auto for the case
        sim = Simulation(spin_up(model=sel.model, formulation=sel.formulation, elements=sel.elements,
                                 modes=sel.modes, **lib_kwargs), h_max=sel.h_max, rho_inf=sel.rho_inf)
        try:
            in_use = dict(zip(case_values, inst.get(list(case_values))))
            assert in_use == pytest.approx(case_values, rel=1e-15), params
            counts = (sel.elements, sel.modes)
            assert inst.fmu.getInteger([inst.vr["elements"], inst.vr["modes"]]) == list(counts)
            assert inst.get(["h_max"]) == [sel.h_max]
            for k in range(5):
                inst.step(1e-2)
                assert sim.advance_to((k + 1) * 1e-2).success
            ref = [sim.outputs()[o] for o in SU_OUT]
            assert np.allclose(inst.get(SU_OUT), ref, rtol=1e-9, atol=1e-13), params
        finally:
            inst.close()
    # the mesh follows the model letter unless it is set
    inst = Instance(paths["SliderCrank"], params={"model": "E"})
    try:
        assert inst.fmu.getInteger([inst.vr[k] for k in ("crank_elements", "crank_modes", "rod_elements",
                                                         "rod_modes")]) == [3, 0, 8, 0]
        assert inst.fmu.getString([inst.vr["formulation"]]) == [b"pinned_frame"]
    finally:
        inst.close()


def test_outputs_in_initialization_mode_follow_the_parameters(fmus):
    _, paths = fmus
    inst = Instance(paths["SliderCrank"], init=False)
    try:
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        assert inst.get(["slider_position"]) == [pytest.approx(0.1524 + 0.304)]
        inst.set(crank_length=0.2)
        assert inst.get(["slider_position"]) == [pytest.approx(0.2 + 0.304)]
        inst.fmu.exitInitializationMode()
        assert inst.get(["slider_position"]) == [pytest.approx(0.2 + 0.304)]
    finally:
        inst.close()


# ----------------------------------------------------------------------- statuses
def _init(inst, **params):
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.set(**params)
    inst.fmu.exitInitializationMode()


def _step_mode(inst):
    _init(inst)
    inst.set(crank_torque=0.01)
    inst.step(1e-3)


STATUS_CASES = {
    # case: (FMU, what to do in a fresh (not initialized) instance, expected status, words in the message)
    "invalid parameter E_rod": ("SliderCrank", lambda i: _init(i, E_rod=-1.0), FMI_ERROR, ["E_rod", "> 0"]),
    "invalid parameter rho_inf": ("SliderCrank", lambda i: _init(i, rho_inf=2.0), FMI_ERROR, ["rho_inf", "[0, 1]"]),
    "invalid parameter model": ("SliderCrank", lambda i: _init(i, model="Z"), FMI_ERROR, ["model", "'A'", "'E'"]),
    "invalid parameter rod_modes": ("SliderCrank", lambda i: _init(i, rod_modes=99), FMI_ERROR,
                                    ["rod_modes", f"[0, {MAX_MODES}]"]),
    "invalid parameter h_max": ("SliderCrank", lambda i: _init(i, h_max=float("nan")), FMI_ERROR, ["h_max", "> 0"]),
    "invalid parameter elements": ("SpinUp", lambda i: _init(i, elements=0), FMI_ERROR, ["elements", ">= 1"]),
    "invalid parameter E": ("SpinUp", lambda i: _init(i, E=-5.0), FMI_ERROR, ["E = -5.0", "> 0"]),
    "invalid parameter drive": ("SpinUp", lambda i: _init(i, drive="rocket"), FMI_ERROR, ["drive", "'torque'"]),
    "library check hub_inertia": ("SpinUp", lambda i: _init(i, drive="torque", hub_inertia=0.0), FMI_ERROR,
                                  ["hub_inertia", "> 0"]),
    "fixed parameter after init (Real)": ("SliderCrank", lambda i: (_step_mode(i), i.set(E_rod=1e8)), FMI_ERROR,
                                          ["E_rod", "fixed parameter", "50000000.0"]),
    "fixed parameter after init (String)": ("SliderCrank", lambda i: (_step_mode(i), i.set(model="C")), FMI_ERROR,
                                            ["model", "fixed parameter"]),
    "fixed parameter after init (Integer)": ("SliderCrank", lambda i: (_step_mode(i), i.set(rod_elements=4)),
                                             FMI_ERROR, ["rod_elements", "fixed parameter"]),
    "set an output": ("SliderCrank", lambda i: (_step_mode(i), i.set(crank_angle=1.0)), FMI_ERROR,
                      ["crank_angle", "output"]),
    "unknown value reference": ("SliderCrank", lambda i: (_step_mode(i), i.fmu.setReal([999], [1.0])), FMI_ERROR,
                                ["unknown value reference 999", "0..{last_vr}"]),
    "unknown value reference (get)": ("SpinUp", lambda i: (_init(i), i.fmu.getReal([999])), FMI_ERROR,
                                      ["unknown value reference 999"]),
    "wrong type": ("SliderCrank", lambda i: (_init(i), i.fmu.setReal([i.vr["model"]], [1.0])), FMI_ERROR,
                   ["model", "String"]),
    "non-finite input": ("SliderCrank", lambda i: (_step_mode(i), i.set(crank_torque=float("nan"))), FMI_ERROR,
                         ["crank_torque", "finite"]),
    "doStep before initialization": ("SliderCrank", lambda i: i.fmu.doStep(0.0, 1e-3), FMI_ERROR,
                                     ["fmi2DoStep", "instantiated", "step mode"]),
    "exit without enter": ("SliderCrank", lambda i: i.fmu.exitInitializationMode(), FMI_ERROR,
                           ["fmi2ExitInitializationMode", "instantiated"]),
    "enter twice": ("SpinUp", lambda i: (i.fmu.setupExperiment(startTime=0.0), i.fmu.enterInitializationMode(),
                                         i.fmu.enterInitializationMode()), FMI_ERROR, ["initialization mode"]),
    "set after terminate": ("SliderCrank", lambda i: (_step_mode(i), i.fmu.terminate(), i.set(crank_torque=0.0)),
                            FMI_ERROR, ["fmi2SetReal", "terminated"]),
    "doStep time mismatch": ("SliderCrank", lambda i: (_step_mode(i), i.fmu.doStep(0.5, 1e-3)), FMI_ERROR,
                             ["currentCommunicationPoint 0.5", "0.001"]),
    "doStep step size": ("SliderCrank", lambda i: (_step_mode(i), i.fmu.doStep(1e-3, -1e-3)), FMI_ERROR,
                         ["communicationStepSize", "> 0"]),
    "derivative of order 2": ("SliderCrank", lambda i: (_init(i), i.fmu.setRealInputDerivatives(
        [i.vr["crank_torque"]], [2], [1.0])), FMI_ERROR, ["order 2", "crank_torque"]),
    "derivative of a parameter": ("SliderCrank", lambda i: (_init(i), i.fmu.setRealInputDerivatives(
        [i.vr["E_rod"]], [1], [1.0])), FMI_ERROR, ["E_rod", "Real input"]),
    "output derivatives": ("SliderCrank", lambda i: (_step_mode(i), i.fmu.getRealOutputDerivatives(
        [i.vr["crank_angle"]], [1])), FMI_ERROR, ["maxOutputDerivativeOrder = 0"]),
    "Newton divergence": ("SliderCrank", lambda i: (_step_mode(i), i.set(crank_torque=3000.0), i.step(1e-3)),
                          FMI_DISCARD, ["discarded", "rolled back", "shorter"]),
    "unknown log category": ("SpinUp", lambda i: i.fmu.setDebugLogging(True, ["verbose"]), FMI_ERROR,
                             ["verbose", "logAll"]),
    "cancel step": ("SpinUp", lambda i: (_init(i), i.fmu.cancelStep()), FMI_ERROR, ["fmi2CancelStep"]),
}


@pytest.mark.parametrize("case", list(STATUS_CASES))
def test_status_and_message_with_logging_off(fmus, case):
    name, action, status, needles = STATUS_CASES[case]
    _, paths = fmus
    inst = Instance(paths[name], init=False, logging_on=False)
    try:
        with pytest.raises(FMICallException) as exc:
            action(inst)
        assert exc.value.status == status, inst.messages
        logged = [(s, c, m) for s, c, m in inst.messages if s == status]
        assert len(logged) >= 1, inst.messages
        text = " ".join(m for _, _, m in logged)
        for needle in needles:
            needle = needle.format(last_vr=max(inst.vr.values()))      # the FMU's own range of references
            assert needle in text, (needle, text)
        category = {FMI_ERROR: "logStatusError", FMI_DISCARD: "logStatusDiscard"}[status]
        assert all(c == category for _, c, _ in logged)
        assert not [m for s, _, m in inst.messages if s == FMI_OK]      # logging off: no debug messages
    finally:
        inst.fmu.freeInstance()
    assert fresh_instance_works(paths[name], name)


def test_rejected_calls_change_nothing(fmus):
    """A set that returns fmi2Error leaves the value, and the simulation, as they were."""
    _, paths = fmus
    inst = Instance(paths["SliderCrank"], logging_on=False)
    ref = Instance(paths["SliderCrank"], logging_on=False)
    try:
        for i in (inst, ref):
            i.set(crank_torque=0.01)
            i.step(1e-3)
        for action in (lambda: inst.set(E_rod=1e8), lambda: inst.set(crank_torque=float("inf")),
                       lambda: inst.fmu.setReal([inst.vr["crank_torque"], 999], [5.0, 1.0]),
                       lambda: inst.fmu.doStep(0.3, 1e-3)):
            with pytest.raises(FMICallException):
                action()
        assert inst.get(["E_rod", "crank_torque"]) == [5e7, 0.01]
        for i in (inst, ref):
            i.step(1e-3)
        assert inst.get(SC_OUT) == ref.get(SC_OUT)
    finally:
        inst.close()
        ref.close()


def test_discard_rolls_back_and_a_shorter_step_continues(fmus):
    _, paths = fmus
    inst = Instance(paths["SliderCrank"], logging_on=False)
    try:
        inst.set(crank_torque=0.01)
        inst.step(1e-3)
        before = inst.get(SC_OUT)
        inst.set(crank_torque=3000.0)          # 3 10^5 times the paper's torque
        with pytest.raises(FMICallException) as exc:
            inst.fmu.doStep(currentCommunicationPoint=inst.t, communicationStepSize=1e-3)
        assert exc.value.status == FMI_DISCARD
        assert inst.fmu.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(inst.t)
        assert inst.get(SC_OUT) == before                          # rolled back
        inst.step(1e-4)                                            # a shorter step succeeds
        assert inst.get(SC_OUT) != before
        assert inst.fmu.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(inst.t)
        assert inst.fmu.getBooleanStatus(fmi2Terminated) is False
    finally:
        inst.close()


def test_error_state_after_failed_initialization(fmus):
    """After fmi2Error from fmi2ExitInitializationMode: stepping is refused (error state), fmi2Reset brings
    the instance back to its start values, and fmi2FreeInstance is safe."""
    _, paths = fmus
    inst = Instance(paths["SliderCrank"], init=False, logging_on=False)
    try:
        with pytest.raises(FMICallException) as exc:
            _init(inst, E_rod=-1.0)
        assert exc.value.status == FMI_ERROR
        with pytest.raises(FMICallException) as exc:
            inst.fmu.doStep(0.0, 1e-3)
        assert exc.value.status == FMI_ERROR and "error state" in " ".join(inst.errors())
        assert inst.get(["E_rod"]) == [-1.0]                      # get is allowed in the error state
        inst.fmu.reset()
        _init(inst)
        assert inst.get(["E_rod"]) == [5e7]
        inst.set(crank_torque=0.01)
        inst.step(1e-3)
        assert inst.get(["crank_speed"])[0] != 0.0
    finally:
        inst.close()


def test_debug_messages_only_with_logging_on(fmus):
    _, paths = fmus
    quiet = Instance(paths["SpinUp"], logging_on=False)
    loud = Instance(paths["SpinUp"], logging_on=True)
    try:
        assert not quiet.messages
        assert any(s == FMI_OK and "built" in m for s, _, m in loud.messages)
        quiet.fmu.setDebugLogging(True, ["logAll"])
        quiet.fmu.terminate()
        quiet.fmu.reset()
        _init(quiet)
        assert any(s == FMI_OK and "built" in m for s, _, m in quiet.messages)
    finally:
        quiet.close()
        loud.close()


def test_messages_are_not_printf_formats(fmus):
    """The binary passes a message to the logger as its format with every '%' doubled (and no arguments): a
    logger that formats (most C tools) prints it as it was, one that does not (fmpy's raw callback) sees '%%'."""
    _, paths = fmus
    inst = Instance(paths["SliderCrank"], init=False, logging_on=False)
    try:
        with pytest.raises(FMICallException):
            _init(inst, model="100%s%n")
        assert any("'100%%s%%n'" in m for m in inst.errors()), inst.messages
    finally:
        inst.fmu.freeInstance()


def test_fmu_state_errors(fmus):
    _, paths = fmus
    a = Instance(paths["SliderCrank"], logging_on=False)
    b = Instance(paths["SpinUp"], logging_on=False)
    try:
        blob = b.fmu.serializeFMUstate(b.fmu.getFMUstate())
        with pytest.raises(FMICallException) as exc:
            a.fmu.deSerializeFMUstate(blob)                      # a state of the other FMU
        assert exc.value.status == FMI_ERROR and "SpinUp" in " ".join(a.errors())
        with pytest.raises(FMICallException) as exc:
            a.fmu.deSerializeFMUstate(b"not a state")
        assert exc.value.status == FMI_ERROR
        from fmpy.fmi2 import fmi2FMUstate
        with pytest.raises(FMICallException) as exc:
            a.fmu.setFMUstate(fmi2FMUstate(12345))              # a pointer the FMU never handed out
        assert exc.value.status == FMI_ERROR and "not an FMU state" in a.errors()[-1]
        a.step(1e-3)
    finally:
        a.close()
        b.close()


# ----------------------------------------------------------------------- fmi2Instantiate failures
def _copy_with_config(fmu_path, dest, **changes):
    """An unzipped copy of the FMU with entries of resources/fmu_python.cfg replaced."""
    unzip = Path(extract(str(fmu_path), unzipdir=str(dest)))
    cfg = unzip / "resources" / CONFIG_FILE
    lines = []
    for line in cfg.read_text().splitlines():
        key = line.split("=", 1)[0]
        lines.append(f"{key}={changes[key]}" if key in changes and "=" in line else line)
    cfg.write_text("\n".join(lines) + "\n")
    return unzip


def _instantiate_messages(fmu_path, unzip, guid=None):
    md = read_model_description(str(fmu_path))
    inst = Instance.__new__(Instance)
    inst.messages = []
    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(inst._log)
    fmu = FMU2Slave(guid=guid or md.guid, unzipDirectory=str(unzip), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="bad")
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(callbacks=cb, loggingOn=False)
    fmu.freeLibrary()
    return inst.messages


def test_instantiate_fails_with_a_message_in_a_python_host(fmus, tmp_path):
    _, paths = fmus
    path = paths["SliderCrank"]
    msgs = _instantiate_messages(path, _copy_with_config(path, tmp_path / "v", version="3.99"))
    assert msgs and msgs[0][0] == FMI_ERROR
    assert "built for Python 3.99" in msgs[0][2] and f"{sys.version_info[0]}.{sys.version_info[1]}" in msgs[0][2]
    msgs = _instantiate_messages(path, unzipped(path), guid="{not-the-guid}")
    assert "GUID {not-the-guid} does not match" in msgs[0][2]
    unzip = _copy_with_config(path, tmp_path / "s")
    (unzip / "resources" / CONFIG_FILE).unlink()
    msgs = _instantiate_messages(path, unzip)
    assert "fmu_python.cfg" in msgs[0][2]
    assert fresh_instance_works(path, "SliderCrank")


def test_instantiate_fails_with_a_message_when_python_is_missing(fmus, c_host, tmp_path):
    """A C tool, and the recorded libpython is gone (or the variable names a missing one): fmi2Instantiate
    returns NULL and the message names the path it tried and the variable to set."""
    _, paths = fmus
    path = paths["SliderCrank"]
    missing = "/nonexistent/lib/libpython3.11.so.1.0"
    cases = [(_copy_with_config(path, tmp_path / "cfg", libpython=missing), {}),
             (unzipped(path), {ENV_PYTHON: missing})]
    for unzip, env in cases:
        cmd = [str(c_host), "0.001", "0.001"] + c_host_args(path, "crank_torque", 0.0, SC_OUT, unzip=unzip)
        proc = subprocess.run(cmd, capture_output=True, text=True, env=scrubbed_env(**env), timeout=60)
        assert proc.returncode == 2, proc.stderr
        assert "fmi2Instantiate failed" in proc.stderr
        assert missing in proc.stderr and ENV_PYTHON in proc.stderr, proc.stderr


def test_a_broken_python_side_is_fatal_an_exception_is_an_error(fmus, tmp_path):
    """fmi2Fatal only when Python itself fails underneath the binding (here: a BaseException escapes the
    slave); an ordinary exception in the slave is fmi2Error with its traceback logged, and the instance goes
    to the error state."""
    script = tmp_path / "broken_slave.py"
    script.write_text(textwrap.dedent('''
        from pythonfmu import Fmi2Causality, Fmi2Slave, Real

        class Broken(Fmi2Slave):
            def __init__(self, **kwargs):
                super().__init__(**kwargs)
                self.u = 0.0
                self.register_variable(Real("u", causality=Fmi2Causality.input))

            def do_step(self, t, h):
                if self.u == 1.0:
                    raise ValueError("u = 1 is not allowed here")
                if self.u == 2.0:
                    raise KeyboardInterrupt("the Python side stops")
                return True
    '''))
    fmu = package(script, "Broken", tmp_path / "fmu", binary=("ours", _our_binary(tmp_path)))
    inst = Instance(fmu, logging_on=False)
    try:
        inst.step(0.1)
        inst.set(u=1.0)
        with pytest.raises(FMICallException) as exc:
            inst.step(0.1)
        assert exc.value.status == FMI_ERROR
        assert "ValueError: u = 1 is not allowed here" in inst.errors()[-1] and "Traceback" in inst.errors()[-1]
        with pytest.raises(FMICallException) as exc:
            inst.step(0.1)                                       # the error state refuses to step
        assert exc.value.status == FMI_ERROR
        inst.fmu.reset()
        _init(inst)
        inst.set(u=2.0)
        inst.t = 0.0
        with pytest.raises(FMICallException) as exc:
            inst.step(0.1)
        assert exc.value.status == FMI_FATAL
        assert any(s == FMI_FATAL and "KeyboardInterrupt" in m for s, _, m in inst.messages)
    finally:
        inst.fmu.freeInstance()
    again = Instance(fmu, logging_on=False)
    again.step(0.1)
    again.close()


_BINARY = {}


def _our_binary(tmp_path):
    if "so" not in _BINARY:
        _BINARY["so"] = compile_binary(tmp_path / "fmi2_cs.so")
    return _BINARY["so"]


# ----------------------------------------------------------------------- input derivatives
def _table_input(inp, t):
    """Value and slope of the input table at t, after any event at t (what fmpy's Input class computes)."""
    T, U = inp["time"], inp["crank_torque"]
    i = min(int(np.searchsorted(T, t + 1e-12, side="right")) - 1, len(T) - 2)
    slope = (U[i + 1] - U[i]) / (T[i + 1] - T[i])
    return U[i] + slope * (t - T[i]), slope


def test_torque_with_derivatives_at_10ms_against_the_continuous_torque(fmus, tmp_path):
    """SliderCrank at a 10 ms communication step, driven by the cross-check input file (the paper's torque
    law every 10 ms, both sides of the cut at 0.7 s) with the torque's value and its slope given at each step
    (fmi2SetRealInputDerivatives), against the library run with the continuous torque law at the same
    internal step (the default configuration, model = auto: h_max = 1 ms). Measured: the rod midpoint
    deflection is 0.040 % of its peak off for t <= 0.7 s; holding the torque over each step instead costs 9.3 %
    over the run. After the cut the FMU's step starts from accelerations consistent with the new torque
    (ga_load_jump), while the library's torque law jumps inside its own step: the whole run is therefore
    compared with a converged library run (h_max = 0.1 ms): the FMU with derivatives is 0.53 % off (crank
    angle 0.033 %), closer than the library run at 1 ms (1.26 %, 0.052 %).

    (fmpy 0.3.32's simulate_fmu(set_input_derivatives=True) cannot drive an FMU that has not exactly 9
    continuous inputs: it assigns the derivatives to an array of 9, "ValueError: Can only assign sequence of
    same size"; so this test does what that loop does, with FMU2Slave.)"""
    _, paths = fmus
    inp = read_csv(str(write_input_file("SliderCrank", tmp_path / "SliderCrank_in.csv", 1.6, 0.01)))
    params, integ = fmu_parameters("SliderCrank")       # the FMU's default configuration
    lib = Simulation(slider_crank(**params), **integ).run(1.6, 0.01)
    fine = Simulation(slider_crank(**params), **dict(integ, h_max=1e-4)).run(1.6, 0.01)
    outs = ("rod_midpoint_deflection", "crank_angle")
    errors, runs = {}, {}
    for derivatives in (True, False):
        inst = Instance(paths["SliderCrank"], logging_on=False)
        rows = [inst.get(outs)]
        try:
            for k in range(160):
                t = round(k * 0.01, 12)
                u, du = _table_input(inp, t)
                inst.set(crank_torque=u)
                if derivatives:
                    inst.fmu.setRealInputDerivatives([inst.vr["crank_torque"]], [1], [du])
                inst.fmu.doStep(k * 0.01, 0.01)
                rows.append(inst.get(outs))
        finally:
            inst.close()
        rows = runs[derivatives] = np.array(rows)
        smooth = lib["t"] <= 0.7 + 1e-9
        errors[derivatives] = {n: (max_rel_error(rows[:, j], lib[n]),
                                   np.max(np.abs(rows[smooth, j] - lib[n][smooth])) / np.max(np.abs(lib[n])))
                               for j, n in enumerate(outs)}
    assert errors[True]["rod_midpoint_deflection"][1] < 6e-4, errors
    to_fine = max_rel_error(runs[True][:, 0], fine["rod_midpoint_deflection"])
    assert to_fine < 1e-2 and to_fine < max_rel_error(lib["rod_midpoint_deflection"], fine["rod_midpoint_deflection"])
    angle_to_fine = max_rel_error(runs[True][:, 1], fine["crank_angle"])
    assert angle_to_fine < 1e-3 and angle_to_fine < max_rel_error(lib["crank_angle"], fine["crank_angle"]), errors
    assert errors[False]["rod_midpoint_deflection"][0] > 0.05, errors       # held: the 10 % of the issue


def test_speed_drive_follows_a_ramp_exactly_with_its_derivative(fmus):
    """SpinUp, drive = speed, commanded speed a t given with its derivative a at a 10 ms step: the hub speed is
    a t and the angle a t^2 / 2 at every communication point (the prescribed motion is integrated exactly)."""
    _, paths = fmus
    a = 0.4
    inst = Instance(paths["SpinUp"], params={"drive": "speed", "elements": 1, "modes": 1}, logging_on=False)
    try:
        for k in range(30):
            t = k * 0.01
            inst.set(hub_speed_command=a * t)
            inst.fmu.setRealInputDerivatives([inst.vr["hub_speed_command"]], [1], [a])
            inst.step(0.01)
            angle, speed = inst.get(["hub_angle", "hub_speed"])
            assert speed == pytest.approx(a * inst.t, rel=1e-9, abs=1e-12)
            assert angle == pytest.approx(0.5 * a * inst.t ** 2, rel=1e-9, abs=1e-14)
            assert inst.get(["hub_speed_command"]) == [pytest.approx(a * inst.t)]   # the input's line
    finally:
        inst.close()


# ----------------------------------------------------------------------- processes, exit, valgrind
_WORKER = r"""
import sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
out = []
for path, unzip in zip(sys.argv[1::2], sys.argv[2::2]):
    md = read_model_description(path)
    vr = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="p")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    for k in range(3):
        fmu.doStep(k * 1e-3, 1e-3)
    out.append(fmu.getReal(vr)[0])
    fmu.terminate()
    fmu.freeInstance()
print("ok", *out)
"""


_CTYPES_WORKER = r"""
import ctypes, sys
from _ctypes import dlclose
LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", ctypes.c_void_p), ("freeMemory", ctypes.c_void_p),
                ("stepFinished", ctypes.c_void_p), ("componentEnvironment", ctypes.c_void_p)]
def log(env, name, status, category, message):
    if status > 1:
        print("log", status, message.decode(), file=sys.stderr)
callbacks = Callbacks(LOGGER(log), None, None, None, None)
out = []
args = sys.argv[1:]
for binary, guid, resources, out_vr in zip(args[0::4], args[1::4], args[2::4], args[3::4]):
    lib = ctypes.CDLL(binary)
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    c = lib.fmi2Instantiate(b"p", 1, guid.encode(), resources.encode(), ctypes.byref(callbacks), 0, 0)
    assert c, "fmi2Instantiate failed"
    c = ctypes.c_void_p(c)
    assert lib.fmi2SetupExperiment(c, 0, ctypes.c_double(0), ctypes.c_double(0), 0, ctypes.c_double(0)) == 0
    assert lib.fmi2EnterInitializationMode(c) == 0 and lib.fmi2ExitInitializationMode(c) == 0
    for k in range(3):
        assert lib.fmi2DoStep(c, ctypes.c_double(k * 1e-3), ctypes.c_double(1e-3), 1) == 0
    vr, value = (ctypes.c_uint * 1)(int(out_vr)), (ctypes.c_double * 1)()
    assert lib.fmi2GetReal(c, vr, 1, value) == 0
    out.append(value[0])
    assert lib.fmi2Terminate(c) == 0
    lib.fmi2FreeInstance(c)
    dlclose(lib._handle)        # as fmpy's freeInstance does
print("ok", *out)
"""


def test_200_processes_load_step_free_and_exit_cleanly(fmus, c_host):
    """100 Python hosts (ctypes, unloading the binary after fmi2FreeInstance as fmpy does) and 100 C hosts,
    each loading both FMUs, stepping, freeing and exiting; two at a time. Every one exits with code 0
    (pythonfmu 0.7's binary aborted at exit in about 1 run in 4 on one machine)."""
    _, paths = fmus
    python_cmd = [sys.executable, "-c", _CTYPES_WORKER]
    c_cmd = [str(c_host), "0.003", "0.001"]
    for name, inp, outs in (("SliderCrank", "crank_torque", SC_OUT), ("SpinUp", None, SU_OUT)):
        args = c_host_args(paths[name], inp, 0.01, outs)
        python_cmd += args[:3] + [args[5]]
        c_cmd += args + ["--"]
    c_cmd = c_cmd[:-1]
    env = scrubbed_env()

    def run(k):
        cmd = python_cmd if k % 2 == 0 else c_cmd
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=None if k % 2 == 0 else env)
        return k, proc.returncode, proc.stdout, proc.stderr

    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(run, range(200)))
    failed = [(k, rc, err[-500:]) for k, rc, out, err in results if rc != 0]
    assert not failed, failed
    assert all(out.startswith("ok") for k, rc, out, err in results if k % 2 == 0)
    assert all(len(out.splitlines()) == 6 for k, rc, out, err in results if k % 2 == 1)
    assert len({out for k, rc, out, err in results if k % 2 == 0}) == 1       # the same numbers every time


def test_libcosim_instances_freed_after_the_interpreter_ends(fmus):
    """libcosimpy objects that live until the script ends are destroyed after Python has finalized: the
    binary then only frees its C memory (fmi2Terminate and fmi2FreeInstance return fmi2OK, nothing is
    logged, the process exits with 0)."""
    pytest.importorskip("libcosimpy")
    _, paths = fmus
    script = textwrap.dedent("""
        import sys
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimSlave import CosimLocalSlave
        log_output_level(CosimLogLevel.WARNING)
        ex = CosimExecution.from_step_size(step_size=1_000_000)
        slaves = [CosimLocalSlave(fmu_path=p, instance_name=f"s{i}") for i, p in enumerate(sys.argv[1:])]
        for s in slaves:
            ex.add_local_slave(s)
        assert ex.step(step_count=3)
        print("stepped")
    """)
    proc = subprocess.run([sys.executable, "-c", script, str(paths["SliderCrank"]), str(paths["SpinUp"])],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == "stepped", proc.stderr[-2000:]
    assert "fatal" not in proc.stderr.lower() and "error" not in proc.stderr.lower(), proc.stderr[-2000:]


def _valgrind_errors_in(binary, log):
    """valgrind's error blocks that concern ``binary``: memory errors (invalid read, write or free) with a
    frame of ``binary`` anywhere in their stack, and uses of uninitialised values with a frame of ``binary``
    except inside CPython's own start-up (Py_InitializeEx, which valgrind flags without us: CPython is not
    built for it). Returns (all error blocks, those)."""
    blocks, current = [], []
    for line in log.splitlines():
        body = line.split("== ", 1)[-1] if line.startswith("==") else line
        if not body.strip():
            if current:
                blocks.append(current)
            current = []
        else:
            current.append(body)
    if current:
        blocks.append(current)
    memory = ("Invalid read", "Invalid write", "Invalid free", "Mismatched free", "Source and destination overlap",
              "Syscall param")
    uninitialised = ("Use of uninitialised", "Conditional jump")
    errors = [b for b in blocks if b[0].startswith(memory + uninitialised)]
    ours = []
    for b in errors:
        frames = b[1:]
        mine = [i for i, f in enumerate(frames) if binary in f]
        if not mine:
            continue
        if b[0].startswith(memory) or not any("Py_InitializeEx" in f for f in frames[:mine[0]]):
            ours.append(b)
    return errors, ours


def test_valgrind_no_invalid_access_in_our_binary(c_host, tmp_path):
    """valgrind (PYTHONMALLOC=malloc) over load, three steps, free and exit of our binary, in a Python host (fmpy,
    which unloads the binary after fmi2FreeInstance; the host interpreter finalizes at exit) and in the C host
    (the binary starts Python and never finalizes it): no error that concerns the binary.

    The slave is the trivial y = u one (benchmarks/trivial_slave.py), packed by build_fmu with our binary: the
    binary is the same in every FMU, and under valgrind the mechanism FMUs' numba import alone takes many
    minutes. (Run by hand on SliderCrank and SpinUp; see the README. Measured: the runs report invalid reads
    inside ld.so's own rpath handling and uninitialised values inside CPython, none with a frame of ours;
    pythonfmu 0.7's binary shows an invalid read in its finalizer.)"""
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind not found on PATH (Debian: apt-get install valgrind)")
    fmu = package(ROOT / "benchmarks" / "trivial_slave.py", "Trivial", tmp_path / "trivial",
                            binary=prepare_binary("ours", tmp_path))
    base = [valgrind, "--error-limit=no", "--num-callers=40"]
    py = base + [sys.executable, "-c", _WORKER, str(fmu), str(unzipped(fmu))]
    c = base + [str(c_host), "0.003", "0.001"] + c_host_args(fmu, "u", 0.5, ("y",))
    runs = {"python": subprocess.Popen(py, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                       env=dict(os.environ, PYTHONMALLOC="malloc")),
            "c": subprocess.Popen(c, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                  env=scrubbed_env(PYTHONMALLOC="malloc"))}
    for host, proc in runs.items():
        out, err = proc.communicate(timeout=900)
        assert proc.returncode == 0, (host, err[-3000:])
        assert "ERROR SUMMARY" in err
        _, ours = _valgrind_errors_in("Trivial.so", err)
        assert not ours, (host, ["\n".join(b) for b in ours])
        assert out.strip(), host


# ----------------------------------------------------------------------- no C compiler
def test_fallback_to_pythonfmu_binary_without_a_compiler(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(binary, "find_c_compiler", lambda: None)
    with pytest.warns(RuntimeWarning, match="NO C COMPILER FOUND"):
        paths = build(["SliderCrank"], dest=tmp_path, cross_check=False, verbose=False)
    assert "NO C COMPILER FOUND" in capsys.readouterr().err
    with zipfile.ZipFile(paths["SliderCrank"]) as z:
        assert z.read("binaries/linux64/SliderCrank.so") == pythonfmu_binary().read_bytes()
    md = read_model_description(str(paths["SliderCrank"]), validate=True)
    assert not md.coSimulation.canInterpolateInputs          # pythonfmu's binary cannot
    # it still runs (in its own process: pythonfmu 0.7's binary may crash at exit)
    proc = subprocess.run([sys.executable, "-c", _WORKER, str(paths["SliderCrank"]),
                           extract(str(paths["SliderCrank"]), unzipdir=str(tmp_path / "u"))],
                          capture_output=True, text=True, timeout=120)
    assert proc.stdout.startswith("ok"), proc.stderr[-2000:]
    with pytest.raises(RuntimeError, match="no C compiler"):
        prepare_binary("ours")


def test_valgrind_filter_reports_errors_of_our_binary():
    """The valgrind filter above flags a memory error with a frame of the binary, an uninitialised value used
    in it, and leaves CPython's start-up noise and errors without a frame of ours alone."""
    log = "\n".join([
        "==1== Invalid read of size 8",
        "==1==    at 0x1: PyObject_GetAttr (object.c:1)",
        "==1==    by 0x2: fmi2DoStep (in /tmp/u/binaries/linux64/SliderCrank.so)",
        "==1== ",
        "==1== Conditional jump or move depends on uninitialised value(s)",
        "==1==    at 0x3: maybe_small_long (longobject.c:71)",
        "==1==    by 0x4: Py_InitializeEx (pylifecycle.c:1292)",
        "==1==    by 0x5: fmi2Instantiate (in /tmp/u/binaries/linux64/SliderCrank.so)",
        "==1== ",
        "==1== Use of uninitialised value of size 8",
        "==1==    at 0x6: fmi2GetReal (in /tmp/u/binaries/linux64/SliderCrank.so)",
        "==1== ",
        "==1== Invalid read of size 8",
        "==1==    at 0x7: strncmp (strcmp-sse2.S:160)",
        "==1==    by 0x8: is_dst (dl-load.c:216)",
        "==1== ",
    ])
    errors, ours = _valgrind_errors_in("SliderCrank.so", log)
    assert len(errors) == 4
    assert [b[0] for b in ours] == ["Invalid read of size 8", "Use of uninitialised value of size 8"]
    assert "fmi2DoStep" in ours[0][2] and "fmi2GetReal" in ours[1][1]
