"""The FMI 3.0 state machine and statuses (FMI 3.0 sections 2.2.4, 2.3 and 4.2): a call not allowed in the
current state, an unknown value reference, a wrong type or count, a fixed parameter set after initialisation,
a structural parameter set outside configuration mode, a step past stopTime or from the wrong time, a set
of the independent variable, an unknown log category: each returns fmi3Error, is logged whatever loggingOn
says, and moves the instance to Terminated, from where fmi3Reset starts again. Debug messages reach the
logger only with logging on."""
from ctypes import byref

import numpy as np
import pytest
from fmpy.fmi3 import fmi3Boolean, fmi3Float64

from fmi3_support import DISCARD, ERROR, OK, SHAPE, Instance3, status_of


@pytest.fixture
def slider(fmus3):
    made = []

    def make(**kw):
        made.append(Instance3(fmus3[1]["SliderCrank"], **kw))
        return made[-1]
    yield make
    for inst in made:
        inst.close()


def _refused_then_terminated(inst, call, *args, text=None):
    """``call`` returns fmi3Error with a logged message; then the instance is Terminated: an
    fmi3EnterInitializationMode is refused too, and fmi3Reset brings back Instantiated."""
    n = len(inst.errors())
    assert status_of(call, *args) == ERROR
    assert len(inst.errors()) > n and (text is None or text in inst.errors()[n]), inst.errors()[n:]
    assert status_of(inst.fmu.enterInitializationMode) == ERROR
    assert "terminated" in inst.errors()[-1]
    assert status_of(inst.fmu.reset) == OK


def test_calls_not_allowed_in_a_state(slider):
    inst = slider(init=False)
    _refused_then_terminated(inst, inst.step, 1e-3, text="illegal call in the instantiated state")
    _refused_then_terminated(inst, inst.fmu.enterEventMode, text="no Event Mode")
    _refused_then_terminated(inst, inst.fmu.terminate)
    inst.fmu.enterInitializationMode(startTime=0.0)
    inst.fmu.exitInitializationMode()
    _refused_then_terminated(inst, inst.fmu.enterConfigurationMode)


def test_bad_value_references_types_and_counts(slider):
    inst = slider(init=False)
    n_vars = len(inst.md.modelVariables)
    _refused_then_terminated(inst, inst.fmu.getFloat64, [n_vars + 5], text=f"unknown value reference {n_vars + 5}")
    _refused_then_terminated(inst, inst.fmu.getInt32, [inst.vr["crank_length"]], text="Real variable")
    _refused_then_terminated(inst, inst.fmu.getFloat64, [inst.vr[SHAPE["SliderCrank"]]], 1, text="nValues = 1")
    _refused_then_terminated(inst, inst.fmu.setFloat64, [inst.vr["time"]], [1.0], text="independent variable")
    _refused_then_terminated(inst, inst.fmu.setFloat64, [inst.vr["crank_angle"]], [1.0], text="cannot be set")
    _refused_then_terminated(inst, inst.fmu.setDebugLogging, True, ["logNoSuchThing"], text="unknown log category")


def test_parameters_fixed_after_initialisation_structural_only_in_configuration(slider):
    inst = slider(init=False)
    vr_l, vr_n = inst.vr["crank_length"], inst.vr["n_points"]
    _refused_then_terminated(inst, inst.fmu.setUInt64, [vr_n], [5], text="configuration mode")
    inst.fmu.enterConfigurationMode()
    _refused_then_terminated(inst, inst.fmu.getUInt64, [vr_n], text="illegal call in the configuration mode")
    inst.fmu.enterInitializationMode(startTime=0.0)
    assert status_of(inst.fmu.setFloat64, [vr_l], [0.1524]) == OK       # initial = exact: settable here
    _refused_then_terminated(inst, inst.fmu.setUInt64, [vr_n], [5], text="configuration mode")
    inst.fmu.enterInitializationMode(startTime=0.0)
    inst.fmu.exitInitializationMode()
    _refused_then_terminated(inst, inst.fmu.setFloat64, [vr_l], [0.2], text="fixed parameter")
    assert inst.fmu.getUInt64([vr_n]) == [11]                           # readable in instantiated, after reset


def test_steps_past_stop_time_or_from_another_time(slider):
    inst = slider(stop_time=0.01)
    inst.step(5e-3)
    _refused_then_terminated(inst, inst.fmu.doStep, 0.0, 5e-3, text="is not the FMU's time")
    inst = slider(stop_time=0.01)
    _refused_then_terminated(inst, inst.fmu.doStep, 0.0, 0.02, text="past stopTime")
    inst = slider()
    _refused_then_terminated(inst, inst.fmu.doStep, 0.0, 0.0, text="communicationStepSize")


def test_a_step_that_cannot_be_taken_is_an_error_that_keeps_the_last_state(slider):
    """A constant 100 N m (10^4 times the paper's torque) makes a step fail: fmi3Error, with
    terminateSimulation and lastSuccessfulTime filled, the reason logged with logging off, the outputs
    and the FMU state of the last converged state readable in Terminated."""
    inst = slider(logging_on=False)
    inst.set(crank_torque=100.0)
    flags, last = [fmi3Boolean() for _ in range(3)], fmi3Float64()
    status = OK
    for _ in range(400):
        status = status_of(inst.fmu.fmi3DoStep, inst.fmu.component, inst.t, 5e-3, fmi3Boolean(True),
                           *[byref(f) for f in flags], byref(last))
        if status != OK:
            break
        inst.t = inst.t + 5e-3
    assert status == ERROR and flags[1].value and not flags[2].value, inst.errors()
    assert inst.t <= last.value < inst.t + 5e-3
    assert any("The state is the last good one" in m for m in inst.errors()), inst.messages
    y = inst.get(["crank_angle", "rod_midpoint_deflection"])
    assert np.all(np.isfinite(y)) and inst.get(["time"]) == [last.value]
    state = inst.fmu.getFMUState()
    assert len(inst.fmu.serializeFMUState(state)) > 0
    inst.fmu.freeFMUState(state)
    assert status_of(inst.fmu.doStep, last.value, 5e-3) == ERROR      # Terminated: no further step


def test_debug_messages_only_with_logging_on(slider):
    quiet, loud = slider(logging_on=False), slider(logging_on=True)
    assert not [m for m in quiet.messages if m[0] == OK]
    assert [m for m in loud.messages if m[0] == OK and "initialised" in m[2]]


def test_n_points_out_of_range_is_refused_with_its_range(slider):
    """0 is no array size: refused at the set. 1 is one, but not a shape: the builder refuses it at the end of
    initialization, naming the parameter and its range."""
    inst = slider(init=False)
    inst.fmu.enterConfigurationMode()
    _refused_then_terminated(inst, inst.fmu.setUInt64, [inst.vr["n_points"]], [0], text="n_points = 0")
    inst.configure(1)
    inst.fmu.enterInitializationMode(startTime=0.0)
    assert status_of(inst.fmu.exitInitializationMode) == ERROR
    assert "n_points = 1 is invalid: it must be an integer in [2, 1001]" in inst.errors()[-1], inst.errors()[-1]


def test_an_input_that_is_not_finite_is_a_discard_that_changes_nothing(slider):
    inst = slider()
    inst.set(crank_torque=float("nan"))
    assert status_of(inst.fmu.doStep, 0.0, 5e-3) == DISCARD
    assert [s for s, _, m in inst.messages if "crank_torque is nan" in m] == [DISCARD]
    assert inst.get(["time"]) == [0.0]
    inst.set(crank_torque=0.01)                                         # still in Step Mode: it goes on
    inst.step(5e-3)
    assert inst.get(["time"]) == [5e-3]
