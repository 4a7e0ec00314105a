"""The plan: the buffers and the mapping an FMU's C core gets, consistent with the entries; and a model
construction that gives the same bytes on every CPU (no BLAS, LAPACK or CPU-dispatched kernel behind any
number in F): built with other BLAS kernels, without numpy's AVX2/AVX-512 loops and without glibc's FMA
variants, F, I, S0 and SI0 are byte for byte the default build's."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from native_support import slider_crank_default, spin_up_default

from ancf_model import Simulation
from ancf_model.mechanisms import slider_crank
from ancf_model.native.abi import N_SIZES, OK
from ancf_model.native.mechanism import mechanism_sizes
from ancf_model.native.plan import SIZE_NAMES, build_plan

ROOT = Path(__file__).resolve().parents[3]

_BUILD = """
import hashlib, json, sys
from native_support import slider_crank_default, spin_up_default
from ancf_model import Simulation
from ancf_model.mechanisms import slider_crank
from ancf_model.mechanisms.cantilever import cantilever
from ancf_model.native.plan import build_plan
from numpy._core._multiarray_umath import __cpu_features__
sims = [slider_crank_default(), spin_up_default("speed"), Simulation(slider_crank("A", rod_modes=3), h_max=1e-3),
        Simulation(cantilever("B"), h_max=1e-2)]
out = {}
for k, sim in enumerate(sims):
    p = build_plan(sim)
    out[str(k)] = hashlib.sha256(b"".join(a.tobytes() for a in (p.F, p.I, p.S0, p.SI0))).hexdigest()
out["features"] = sorted(f for f, on in __cpu_features__.items() if on)
print(json.dumps(out))
"""
#: the variations: other BLAS kernels; numpy's dispatch without AVX2/AVX-512 (its x86-64-v3/v4 groups);
#: glibc's libm without its FMA/AVX2 variants
VARIANTS = {"openblas": {"OPENBLAS_CORETYPE": "Prescott"},
            "numpy": {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"},
            "libm": {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX512F"}}


def _build(env):
    tests = str(ROOT / "tests")
    full = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), tests]), **env)
    proc = subprocess.run([sys.executable, "-c", _BUILD], capture_output=True, text=True, env=full, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_model_arrays_are_the_same_bytes_whatever_the_cpu_kernels():
    default = _build({})
    for name, env in VARIANTS.items():
        other = _build(env)
        if name == "numpy" and other["features"] == default["features"]:
            pytest.fail("numpy did not honour NPY_DISABLE_CPU_FEATURES: the test would not test anything")
        for key in ("0", "1", "2", "3"):
            assert other[key] == default[key], (name, key)


@pytest.mark.parametrize("make", [slider_crank_default, lambda: spin_up_default("speed")])
def test_plan_matches_the_entries_and_the_system(make):
    sim = make()
    plan = build_plan(sim)
    sizes = np.zeros(N_SIZES, dtype=np.int64)
    assert mechanism_sizes(plan.F, plan.I, sizes) == OK
    assert dict(zip(SIZE_NAMES, sizes.tolist())) == plan.sizes
    assert plan.inputs == sim.system.input_names and plan.outputs == sim.system.output_names
    assert plan.sizes["n_inputs"] == len(plan.inputs) and plan.sizes["n_outputs"] == len(plan.outputs)
    assert len(plan.S0) == plan.sizes["n_S"] and len(plan.SI0) == plan.sizes["n_SI"]
    z0, v0 = sim.system.initial_state()
    assert np.array_equal(sim.state.z, z0) and np.all(v0 == 0.0)


def test_a_python_law_runs_natively_in_process_but_has_no_fmu_plan():
    """A torque given as a Python function runs on the native entries of this process (the compiled step
    calls it back), or, with evaluation "step", on the Python driver: both give the compiled law's results
    to round-off. An FMU's plan, whose binary cannot call into this process, says why it cannot be built."""
    from ancf_model.drives import PythonLaw, crank_torque_law
    law = crank_torque_law()
    torques = (law, lambda t: law(t), PythonLaw(lambda t: law(t), evaluation="step"))
    sims = [Simulation(slider_crank("B", crank_torque=torque), h_max=1e-3) for torque in torques]
    assert sims[0].native and sims[1].native and not sims[2].native
    for sim in sims[1:]:
        with pytest.raises(ValueError, match="a time law is a Python function"):
            build_plan(sim)
    for sim in sims:
        assert sim.advance_to(0.1).success
    a, b, c = (np.array(list(sim.outputs().values())) for sim in sims)
    assert np.allclose(a, b, rtol=1e-10, atol=1e-14) and np.allclose(a, c, rtol=1e-10, atol=1e-14)
