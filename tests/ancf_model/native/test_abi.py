"""The message templates: one source for the native entries, the integrator and a C caller. Every template
formats the same through C's snprintf as through ``format_message``, and a failure reads the same whether
the integrator ran from Python or through the native entries."""
import ctypes

import numpy as np

from ancf_model import Simulation
from ancf_model.drives import PythonLaw
from ancf_model.mechanisms import slider_crank
from ancf_model.native.abi import (DIVERGED, EVALUATION, H_MIN, INFO_MESSAGE, MAX_ITERATIONS, MSG_H_MIN_AFTER,
                                   N_INFO, NON_FINITE, SINGULAR, TEMPLATES, format_message)


def _snprintf(text, args):
    libc = ctypes.CDLL(None)
    buf = ctypes.create_string_buffer(1024)
    libc.snprintf(buf, 1024, text.encode(), *[ctypes.c_double(a) for a in args])
    return buf.value.decode()


def test_every_template_formats_the_same_in_c_and_python():
    rng = np.random.default_rng(3)
    for number, (text, args) in enumerate(TEMPLATES):
        assert text.count("%") == len(args), text           # one info slot per conversion, doubles only
        info = rng.uniform(-2.0, 2.0, N_INFO) * 10.0 ** rng.integers(-8, 8, N_INFO)
        info[INFO_MESSAGE] = number
        assert _snprintf(text, [info[a] for a in args]) == format_message(info)
    for status in (DIVERGED, MAX_ITERATIONS, NON_FINITE, SINGULAR, EVALUATION):
        assert TEMPLATES[status][0].endswith(" at t=%.6g (h=%.3g)")
        assert TEMPLATES[MSG_H_MIN_AFTER + status][0].startswith("step size %.3g below h_min")
    assert "error estimate" in TEMPLATES[H_MIN][0]


def test_a_failure_reads_the_same_on_the_python_and_the_native_path():
    """The same torque beyond what the rod takes, as a compiled law (native entries) and as a Python
    function (the integrator from Python): the same message, from the same template. Halving the step does
    not help: the rod tears (an axial strain beyond the plausible), and the message says so."""
    sims = [Simulation(slider_crank("B", crank_torque=torque), h_max=1e-3) for torque in (1e4, PythonLaw(lambda t: 1e4, evaluation="step"))]
    assert sims[0].native and not sims[1].native
    results = [sim.advance_to(0.01) for sim in sims]
    assert not results[0].success and not results[1].success
    assert results[0].message == results[1].message, [r.message for r in results]
    assert results[0].message.startswith("the model tears apart: an axial strain of")
    assert all(np.all(np.isfinite(r.state.z)) for r in results)
