"""Logging: errors, discards and warnings always reach the logger; debug messages (status OK, category
logEvents) only when logging is on and their category is; fmi2SetDebugLogging takes the declared categories
(none given: all of them), and refuses an unknown one."""
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402

from fmu_support import FMI_ERROR, FMI_OK, FMI_WARNING, Instance  # noqa: E402


def _debug(inst):
    return [m for s, _, m in inst.messages if s == FMI_OK]


def _cycle(inst, **params):
    """reset, initialize with ``params``, one step, and a call that is refused (fmi2Error)"""
    inst.fmu.reset()
    inst.t = 0.0
    inst.initialize(params)
    inst.step(1e-3)
    with pytest.raises(FMICallException):
        inst.fmu.setReal([999], [0.0])


def test_debug_messages_follow_the_settings_errors_always_come(fmus):
    _, paths = fmus
    quiet = Instance(paths["SpinUp"], logging_on=False)
    loud = Instance(paths["SpinUp"], logging_on=True)
    try:
        assert not _debug(quiet)
        assert any("built" in m for m in _debug(loud)) and all(c == "logEvents" for s, c, _ in loud.messages
                                                               if s == FMI_OK)
        for on, categories, debug in ((True, ["logEvents"], True), (True, ["logStatusError"], False),
                                      (True, [], True), (True, ["logAll"], True), (False, [], False)):
            quiet.messages.clear()
            quiet.fmu.setDebugLogging(on, categories)
            _cycle(quiet)
            assert bool(_debug(quiet)) == debug, (on, categories, quiet.messages)
            errors = [(s, c) for s, c, _ in quiet.messages if s == FMI_ERROR]
            assert errors == [(FMI_ERROR, "logStatusError")], (on, categories)
        with pytest.raises(FMICallException) as exc:
            quiet.fmu.setDebugLogging(True, ["logEvents", "verbose"])
        assert exc.value.status == FMI_ERROR and "unknown log category 'verbose'" in quiet.errors()[-1]
    finally:
        quiet.close()
        loud.close()


def test_a_warning_is_logged_with_logging_off_and_once(fmus):
    """A crank longer than the rod (the slider-crank cannot turn a full revolution): one warning at the end
    of initialization, whatever the logging setting; the model still runs."""
    _, paths = fmus
    inst = Instance(paths["SliderCrank"], params={"crank_length": 0.35}, logging_on=False)
    try:
        warnings = [m for s, c, m in inst.messages if s == FMI_WARNING]
        assert len(warnings) == 1 and "cannot turn a full crank revolution" in warnings[0], inst.messages
        assert "crank_length = 0.35 m" in warnings[0] and "rod_length = 0.304 m" in warnings[0]
        assert all(c == "logStatusWarning" for s, c, _ in inst.messages if s == FMI_WARNING)
        inst.set(crank_torque=0.001)
        inst.step(1e-3)
        assert len([m for s, _, m in inst.messages if s == FMI_WARNING]) == 1
    finally:
        inst.close()
