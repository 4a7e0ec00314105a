"""The status of each error case, through fmpy with a logger and loggingOn = fmi2False: the status is the
one FMI 2.0 defines, the message reaches the logger and names the variable and its valid range, and a fresh
instance in the same process works afterwards. A rejected call changes nothing; a step that fails is a
discard that leaves the last good state and terminates the instance until an FMU state is restored."""
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated  # noqa: E402

from fmu_support import (FMI_DISCARD, FMI_ERROR, FMI_OK, SC_OUT, Instance,  # noqa: E402
                         fresh_instance_works)
from ancf_model.modes import MAX_MODES  # noqa: E402


def _init(inst, start_time=0.0, stop_time=None, **params):
    inst.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
    inst.fmu.enterInitializationMode()
    inst.set(**params)
    inst.fmu.exitInitializationMode()


def _step_mode(inst):
    _init(inst)
    inst.set(crank_torque=0.01)
    inst.step(1e-3)


def _after_discard(inst):
    _step_mode(inst)
    inst.set(crank_torque=3000.0)
    try:
        inst.step(1e-3)
    except FMICallException:
        pass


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
                                          ["E_rod", "fixed parameter", "E_rod = 50000000"]),
    "fixed parameter after init (String)": ("SliderCrank", lambda i: (_step_mode(i), i.set(model="C")), FMI_ERROR,
                                            ["model", "fixed parameter", "model = 'auto'"]),
    "fixed parameter after init (Integer)": ("SliderCrank", lambda i: (_step_mode(i), i.set(rod_elements=4)),
                                             FMI_ERROR, ["rod_elements", "fixed parameter"]),
    "set an output": ("SliderCrank", lambda i: (_step_mode(i), i.set(crank_angle=1.0)), FMI_ERROR,
                      ["crank_angle", "output"]),
    "set a calculated parameter": ("SliderCrank", lambda i: (_init(i), i.set(h_max_in_use=1e-3)), FMI_ERROR,
                                   ["h_max_in_use", "calculated parameter", "cannot be set"]),
    "unknown value reference": ("SliderCrank", lambda i: (_step_mode(i), i.fmu.setReal([999], [1.0])), FMI_ERROR,
                                ["unknown value reference 999", "0..{last_vr}"]),
    "unknown value reference (get)": ("SpinUp", lambda i: (_init(i), i.fmu.getReal([999])), FMI_ERROR,
                                      ["unknown value reference 999"]),
    "wrong type": ("SliderCrank", lambda i: (_init(i), i.fmu.setReal([i.vr["model"]], [1.0])), FMI_ERROR,
                   ["model", "String"]),
    "non-finite input": ("SliderCrank", lambda i: (_step_mode(i), i.set(crank_torque=float("nan")), i.step(1e-3)),
                         FMI_DISCARD, ["crank_torque", "not a finite number", "nothing changed"]),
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
    "doStep past stopTime": ("SliderCrank", lambda i: (_init(i, stop_time=2e-3), i.step(1e-3), i.step(1e-3),
                                                       i.step(1e-3)), FMI_ERROR, ["stopTime 0.002", "nothing was done"]),
    "doStep after a discard": ("SliderCrank", lambda i: (_after_discard(i), i.fmu.doStep(i.t, 1e-4)), FMI_ERROR,
                               ["step failed", "restore an earlier FMU state"]),
    "derivative of order 2": ("SliderCrank", lambda i: (_init(i), i.fmu.setRealInputDerivatives(
        [i.vr["crank_torque"]], [2], [1.0])), FMI_ERROR, ["order 2", "crank_torque"]),
    "derivative of a parameter": ("SliderCrank", lambda i: (_init(i), i.fmu.setRealInputDerivatives(
        [i.vr["E_rod"]], [1], [1.0])), FMI_ERROR, ["E_rod", "Real input"]),
    "output derivatives": ("SliderCrank", lambda i: (_step_mode(i), i.fmu.getRealOutputDerivatives(
        [i.vr["crank_angle"]], [1])), FMI_ERROR, ["maxOutputDerivativeOrder = 0"]),
    "Newton divergence": ("SliderCrank", lambda i: (_step_mode(i), i.set(crank_torque=3000.0), i.step(1e-3)),
                          FMI_DISCARD, ["discarded", "last good one", "terminated"]),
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
    """A call that returns fmi2Error (or a discard for an input that is not finite) leaves the values, and the
    simulation, as they were."""
    _, paths = fmus
    inst = Instance(paths["SliderCrank"], logging_on=False)
    ref = Instance(paths["SliderCrank"], logging_on=False)
    try:
        for i in (inst, ref):
            i.set(crank_torque=0.01)
            i.step(1e-3)
        inst.set(crank_torque=float("inf"))
        for action in (lambda: inst.set(E_rod=1e8), lambda: inst.fmu.doStep(inst.t, 1e-3),
                       lambda: inst.fmu.setReal([inst.vr["crank_torque"], 999], [5.0, 1.0]),
                       lambda: inst.fmu.doStep(0.3, 1e-3)):
            with pytest.raises(FMICallException):
                action()
        assert inst.get(["E_rod"]) == [5e7] and inst.get(SC_OUT) == ref.get(SC_OUT)
        assert inst.fmu.getBooleanStatus(fmi2Terminated) is False
        inst.set(crank_torque=0.01)
        for i in (inst, ref):
            i.step(1e-3)
        assert inst.get(SC_OUT) == ref.get(SC_OUT)
    finally:
        inst.close()
        ref.close()


def test_a_discard_terminates_until_an_earlier_state_is_restored(fmus):
    """A step the integrator cannot take: fmi2Discard, the outputs and the last successful time those of the
    last good state, fmi2Terminated true, fmi2DoStep refused; restoring a state taken before clears it, and a
    smaller torque then steps on as a fresh run does."""
    _, paths = fmus
    inst = Instance(paths["SliderCrank"], logging_on=False)
    ref = Instance(paths["SliderCrank"], logging_on=False)
    try:
        for i in (inst, ref):
            i.set(crank_torque=0.01)
            i.step(1e-3)
        state = inst.fmu.getFMUstate()
        before = inst.get(SC_OUT)
        inst.set(crank_torque=3000.0)          # 3 10^5 times the paper's torque
        with pytest.raises(FMICallException) as exc:
            inst.fmu.doStep(currentCommunicationPoint=inst.t, communicationStepSize=1e-3)
        assert exc.value.status == FMI_DISCARD
        t_ok = inst.fmu.getRealStatus(fmi2LastSuccessfulTime)
        assert inst.t <= t_ok < inst.t + 1e-3
        assert inst.fmu.getBooleanStatus(fmi2Terminated) is True
        if t_ok == inst.t:
            assert inst.get(SC_OUT) == before                      # the last good state is the step's start
        assert len([m for s, _, m in inst.messages if s == FMI_DISCARD]) == 1      # the reason, logged once
        with pytest.raises(FMICallException):
            inst.fmu.doStep(currentCommunicationPoint=t_ok, communicationStepSize=1e-4)
        inst.fmu.setFMUstate(state)
        assert inst.fmu.getBooleanStatus(fmi2Terminated) is False
        assert inst.fmu.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(inst.t, abs=0)
        for i in (inst, ref):
            i.set(crank_torque=0.02)
            i.step(1e-3)
        assert inst.get(SC_OUT) == ref.get(SC_OUT)
        inst.fmu.freeFMUstate(state)
    finally:
        inst.close()
        ref.close()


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
