"""The family "controller" through its C entries against ``control.SampledController`` (what the
SpeedController FMU maps onto): the same commands to the last bit, a restored state that continues
exactly, and the sampled-and-held behaviour of the law."""
import math

import numpy as np
import pytest

from native_support import CCaller

from ancf_model.control import SampledController, speed_controller
from ancf_model.native.abi import BAD_TIME, OK
from ancf_model.native.plan import build_controller_plan


def _measured(t):
    return 5.0 * (1 - math.exp(-t / 3.0)) + 0.3 * math.sin(40.0 * t)


@pytest.mark.parametrize("setpoint", ["profile", "spin_up", "input"])
def test_controller_is_bit_identical_through_the_c_entries(cfuncs, setpoint):
    """4 s at 1 ms with a measured speed that exercises the filter, the integral and the torque limit."""
    library = SampledController(speed_controller(setpoint=setpoint, limit=1e-3))
    caller = CCaller(cfuncs, build_controller_plan(library))
    assert caller.init(0.0, [0.0, 0.0]) == OK and caller.outputs[0] == library.outputs()["torque"] == 0.0
    a, b = [], []
    for k in range(4000):
        t = library.t
        u = [4.0 + math.sin(0.5 * t), _measured(t)]
        library.set_input("speed_setpoint", u[0])
        library.set_input("measured_speed", u[1])
        assert library.advance_to(t + 1e-3).success
        assert caller.step(t, 1e-3, u) == OK
        a.append(library.outputs()["torque"])
        b.append(caller.outputs[0])
    assert np.array_equal(a, b)
    limit = library.system.gains["limit"]
    assert max(abs(x) for x in a) == limit                 # the limit was reached, and held


def test_the_command_is_sampled_at_the_step_start_and_held(cfuncs):
    """The torque after a step is the command of the sample at its start: a step of the measured speed shows
    only after the next step; a step of h = 0 changes nothing; a restored state continues exactly."""
    caller = CCaller(cfuncs, build_controller_plan(SampledController(speed_controller(setpoint="input",
                                                                                      t_filter=0.0))))
    assert caller.init(0.0, [0.0, 0.0]) == OK
    assert caller.step(0.0, 1e-3, [1.0, 0.0]) == OK
    first = caller.outputs[0]
    assert first > 0.0                                     # error 1 rad/s: a positive command
    assert caller.step(1e-3, 0.0, [1.0, 5.0]) == OK and caller.outputs[0] == first
    S = caller.S.copy()
    assert caller.step(1e-3, 1e-3, [1.0, 5.0]) == OK and caller.outputs[0] < 0.0      # now it sees 5 rad/s
    after = caller.outputs[0]
    caller.S[:] = S
    assert caller.step(1e-3, 1e-3, [1.0, 5.0]) == OK and caller.outputs[0] == after
    assert caller.step(0.5, 1e-3, [1.0, 5.0]) == BAD_TIME
