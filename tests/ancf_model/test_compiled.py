"""The compiled hot path: its cache, its plain-Python mode, and its two drivers of one method."""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ancf_model.compiled.linalg import band_columns, band_from_dense, lu_factor, lu_solve
from ancf_model.drives import CrankTorqueLaw
from ancf_model.mechanisms import slider_crank, spin_up
from ancf_model.simulation import Simulation

ROOT = Path(__file__).resolve().parents[2]


def _run_python(code, env):
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_kernel_cache_is_found_from_another_directory(tmp_path):
    """Two copies of the library in different directories (as an FMU unzipped to a fresh temporary
    directory each run) share one cache: the second process loads the kernel instead of compiling it."""
    cache = tmp_path / "cache"
    env = dict(os.environ, ANCF_MODEL_CACHE_DIR=str(cache))
    env.pop("NUMBA_DISABLE_JIT", None)
    code = ("import json, ancf_model.drives as d; v = d.CrankTorqueLaw()(0.3); "
            "s = d.law_eval.stats; print(json.dumps([v, sum(s.cache_hits.values()), "
            "sum(s.cache_misses.values())]))")
    results = []
    for name in ("first", "second"):
        copy = tmp_path / name
        copy.mkdir()
        shutil.copytree(ROOT / "ancf_model", copy / "ancf_model",
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        results.append(_run_python(code, dict(env, PYTHONPATH=str(copy))))
    (v1, hits1, misses1), (v2, hits2, misses2) = results
    assert v1 == v2 == CrankTorqueLaw()(0.3)
    assert misses1 == 1 and hits1 == 0          # compiled once, in the first copy
    assert hits2 == 1 and misses2 == 0          # loaded from the cache by the second
    assert any(cache.rglob("*.nbi"))


@pytest.mark.parametrize("build", ["slider-crank", "spin-up"])
def test_plain_python_mode_gives_the_compiled_numbers(build):
    """NUMBA_DISABLE_JIT=1 runs every kernel as plain Python (to step through it in a debugger) and gives the
    same outputs as the compiled code (to 1e-12 of each output's scale)."""
    make = {"slider-crank": "slider_crank('B')", "spin-up": "spin_up('simo', 'C')"}[build]
    code = (f"import json; from ancf_model.mechanisms import slider_crank, spin_up; "
            f"from ancf_model.simulation import Simulation; sim = Simulation({make}, h_max=5e-3); "
            f"ok = sim.advance_to(0.05).success; print(json.dumps([ok, sim.outputs()]))")
    env = dict(os.environ, NUMBA_DISABLE_JIT="1", PYTHONPATH=str(ROOT))
    ok, plain = _run_python(code, env)
    sim = Simulation(slider_crank("B") if build == "slider-crank" else spin_up("simo", "C"), h_max=5e-3)
    assert ok and sim.advance_to(0.05).success
    compiled = sim.outputs()
    for name, value in compiled.items():
        assert abs(plain[name] - value) <= 1e-12 * max(1e-9, abs(value)) + 1e-18, name


def test_python_driver_and_compiled_driver_agree():
    """The same generalised-alpha pieces driven from Python (a load with a Python time function) and from
    compiled code (the same law compiled) give the same trajectory, to round-off."""
    law = CrankTorqueLaw()
    runs = []
    for torque in (law, lambda t: law(t)):
        sim = Simulation(slider_crank("B", crank_torque=torque), h_max=1e-3)
        assert sim.system.compiled.fully_compiled == (torque is law)
        assert sim.advance_to(0.3).success
        runs.append((sim.state.z.copy(), sim.integrator.counters["newton_iterations"]))
    (z1, it1), (z2, it2) = runs
    assert it1 == it2
    assert np.abs(z1 - z2).max() < 1e-12 * np.abs(z1).max()


@pytest.mark.parametrize("n,kl,ku", [(12, 11, 11), (30, 3, 5), (25, 0, 2), (40, 7, 7)])
def test_banded_lu_solves_like_dense(n, kl, ku):
    """The band-limited LU with partial pivoting solves a banded system (weak diagonal, so that pivoting
    happens) to round-off, the dense case included."""
    rng = np.random.default_rng(n + kl)
    A = rng.normal(size=(n, n)) * 0.1
    i, j = np.indices((n, n))
    A[(i - j > kl) | (j - i > ku)] = 0.0
    b = rng.normal(size=n)
    natural = np.arange(n, dtype=np.int64)
    LU, piv, x = np.empty((n, band_columns(n, kl, ku))), np.zeros(n, dtype=np.int64), np.empty(n)
    band_from_dense(A, natural, kl, ku, LU)
    assert lu_factor(LU, piv, kl, ku)
    lu_solve(LU, piv, b, x, kl, ku)
    assert np.abs(A @ x - b).max() < 1e-10 * np.abs(b).max() * np.linalg.cond(A) ** 0.5
    assert np.allclose(x, np.linalg.solve(A, b), rtol=1e-9, atol=1e-12)
    assert not lu_factor(np.zeros((n, band_columns(n, kl, ku))), piv, kl, ku)      # singular: a status, not an exception


def test_the_band_storage_of_a_leading_block_round_trips():
    """The Python driver stores the system's nz x nz matrices (K, D, H) in the storage of the iteration
    matrix, whose n = nz + m rows also hold the constraints: on the spin-up (Model D: 23 coordinates, 2
    multiplier rows, band narrower than the matrix) with its own ordering, every entry of a random block in
    the band comes back where it was, and nothing outside the band appears."""
    from ancf_model.compiled.linalg import band_to_dense
    model = spin_up("simo", "D").compiled
    nz, n, (kl, ku) = model.nz, model.nz + model.m, model.band
    pos = np.asarray(model.positions, dtype=np.int64)
    assert model.m > 0 and band_columns(n, kl, ku) < n
    A = np.random.default_rng(3).normal(size=(nz, nz))
    d = pos[:nz, None] - pos[None, :nz]
    A[(d > kl) | (-d > ku)] = 0.0
    AB = np.full((n, band_columns(n, kl, ku)), np.nan)
    band_from_dense(A, pos, kl, ku, AB)
    assert np.array_equal(band_to_dense(AB, pos, kl, ku, nz), A)
    assert np.count_nonzero(AB) == np.count_nonzero(A)


def test_iteration_matrix_band_of_the_mechanisms():
    """A chain of beam elements couples only neighbouring coordinates; ordered by reverse Cuthill-McKee, the
    Newton iteration matrix of the slider-crank (Model C: 31 coordinates) has 9 sub- and super-diagonals,
    the four-bar's (Model A: 104) 11, and the spin-up's (Model D: 23 coordinates + 2 multiplier rows) 7."""
    from ancf_model.mechanisms import four_bar
    for system, size, band in ((slider_crank("C"), 31, 9), (four_bar("A"), 104, 11), (spin_up("simo", "D"), 25, 7)):
        model = system.compiled
        assert model.nz + model.m == size and max(model.band) <= band, (system.name, model.band)
        assert sorted(model.positions) == list(range(size))


def test_shaped_views_are_the_reshaped_slices_and_share_the_buffer():
    """``views.shaped`` in compiled code (its own array structure, not numba's reshape) gives the slice's
    reshape, C-contiguous, of floats and ints, and writes through to the buffer it views."""
    from numba import njit
    from ancf_model.compiled.views import shaped

    @njit(cache=False)
    def views(a, k, o):
        v2 = shaped(a, o, (3, 4))
        v3 = shaped(a, o + 1, (2, 3, 2))
        v2[1, 2] = -1.0
        return v2.copy(), v3.copy(), shaped(k, 2, (2, 5))

    a, k = np.arange(40.0), np.arange(20, dtype=np.int64)
    expected2 = a[5:17].reshape(3, 4).copy()
    expected2[1, 2] = -1.0
    v2, v3, vk = views(a, k, 5)
    assert np.array_equal(v2, expected2) and a[5 + 4 + 2] == -1.0
    assert np.array_equal(v3, a[6:18].reshape(2, 3, 2))
    assert np.array_equal(vk, k[2:12].reshape(2, 5)) and vk.flags.c_contiguous
    vk[0, 0] = 99
    assert k[2] == 99
