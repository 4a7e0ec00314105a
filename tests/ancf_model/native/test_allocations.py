"""No entry allocates: numba's runtime counts every array it allocates (NUMBA_NRT_STATS=1, in a subprocess);
a compiled loop of 1 or of 300 communication steps (inputs that jump at every step, sampled controllers
inside, a held-speed drive that restarts at every step), init included, allocates the same: only the
arrays handed in from Python are counted, once; and each of those is released when the call returns
(no reference is taken and not given back, which a kernel compiled without reference counting could do)."""
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]

_COUNT = """
import json
import numpy as np
from numba import njit
from numba.core.runtime import rtsys
from ancf_model import Simulation
from ancf_model.control import SampledController, speed_controller
from ancf_model.mechanisms import slider_crank, spin_up
from ancf_model.native.abi import N_INFO
from ancf_model.native.controller import controller_init, controller_step
from ancf_model.native.mechanism import mechanism_init, mechanism_step
from ancf_model.native.plan import build_controller_plan, build_plan


def driver(init, step):
    @njit
    def run(F, I, S, SI, W, WI, u, du, y, info, n, h):
        status = init(F, I, S, SI, W, WI, 0.0, u, du, y, info)
        for k in range(n):
            for j in range(u.shape[0]):
                u[j] = 0.01 * (k % 7) + j
            status += abs(step(F, I, S, SI, W, WI, S[0], h, u, du, y, info))
        return status
    return run


mechanism = driver(mechanism_init, mechanism_step)
controller = driver(controller_init, controller_step)
control = dict(kp=2e-3, ki=1e-3, t_filter=0.5, limit=0.05, setpoint="input")
cases = {"slider-crank": (build_plan(Simulation(slider_crank("B", crank_torque="input"), h_max=5e-4)), 1e-3),
         "speed control": (build_plan(Simulation(slider_crank("B", speed_control=control), h_max=5e-4)), 1e-3),
         "speed drive": (build_plan(Simulation(spin_up("simo", "B", "speed"), h_max=5e-3)), 1e-2),
         "controller": (build_controller_plan(SampledController(speed_controller())), 1e-3)}
out = {}
for name, (p, h) in cases.items():
    run = controller if p.family == "controller" else mechanism
    counts = []
    for n in (1, 300):
        S, SI = p.S0.copy(), p.SI0.copy()
        W, WI = np.zeros(p.sizes["n_W"]), np.zeros(p.sizes["n_WI"], dtype=np.int64)
        u, du = np.zeros(p.sizes["n_inputs"]), np.zeros(p.sizes["n_inputs"])
        y, info = np.zeros(p.sizes["n_outputs"]), np.zeros(N_INFO)
        before = rtsys.get_allocation_stats()
        status = run(p.F, p.I, S, SI, W, WI, u, du, y, info, n, h)
        after = rtsys.get_allocation_stats()
        counts.append([after.alloc - before.alloc, int(status), (after.mi_alloc - before.mi_alloc)
                       - (after.mi_free - before.mi_free)])
    out[name] = counts
print(json.dumps(out))
"""


def test_no_entry_allocates():
    env = dict(os.environ, NUMBA_NRT_STATS="1", PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-c", _COUNT], capture_output=True, text=True, env=env, timeout=900)
    assert proc.returncode == 0, proc.stderr
    for name, ((once, status_once, held_once), (many, status_many, held_many)) in json.loads(
            proc.stdout.strip().splitlines()[-1]).items():
        assert status_once == status_many == 0, name
        assert 0 < once == many <= 10, (name, once, many)          # the ten arrays passed in, nothing else
        # every reference the entries took is given back (kernels compiled without reference counting
        # included): each array's runtime record is freed when the call returns
        assert held_once == held_many == 0, (name, held_once, held_many)
