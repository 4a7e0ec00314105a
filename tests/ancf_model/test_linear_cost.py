"""Linear cost in the mesh: the banded iteration matrix is the matrix of the equations (against finite
differences) and solves as numpy's dense solve does; a step of the banded path is a generalised-alpha step
solved densely; every buffer of a model grows linearly with the elements, and so does the memory a build
and a few steps take (numpy's allocations, traced)."""
import json
import subprocess
import sys
import tracemalloc

import numpy as np
import pytest

from ancf_model.compiled.linalg import lu_solve
from ancf_model.integrators.generalized_alpha import GeneralizedAlpha, ga_parameters
from ancf_model.integrators.generalized_alpha.drivers import ga_work
from ancf_model.integrators.generalized_alpha.newton import ga_iteration_matrix
from ancf_model.mechanisms import slider_crank, spin_up
from ancf_model.simulation import Simulation

CASES = {
    "slider-crank D, 4 rod elements, damped": lambda: slider_crank("D", rod_elements=4, crank_torque=0.01,
                                                                   rod_damping=1e-4),
    "slider-crank D, 48 rod elements": lambda: slider_crank("D", rod_elements=48, crank_torque=0.01),
    "spin-up D (prescribed hub)": lambda: spin_up("simo", "D"),
}


def _state(system, seed):
    """A deformed, moving state and multipliers (a generic point, not an equilibrium)."""
    rng = np.random.default_rng(seed)
    z0, _ = system.initial_state()
    z = z0 + 1e-4 * rng.standard_normal(z0.size)
    return z, 1e-2 * rng.standard_normal(z0.size), rng.standard_normal(system.n_constraints)


def _jacobian(f, x, eps):
    cols = []
    for i in range(x.size):
        d = np.zeros_like(x)
        d[i] = eps
        cols.append((f(x + d) - f(x - d)) / (2 * eps))
    return np.array(cols).T


def _dense_iteration_matrix(system, z, v, lam, t, c_abar, s, gh):
    """[M c_abar + s (K + H) + gh D, G^T; G, 0] from central differences of Q, C and G^T lambda alone."""
    nz, m = system.n_reduced, system.n_constraints
    eps = 1e-7 * max(1.0, np.abs(z).max())
    K = -_jacobian(lambda x: system.forces(x, v, t, tangent=False)[0], z, eps)
    D = -_jacobian(lambda x: system.forces(z, x, t, tangent=False)[0], v, 1e-6)
    A = system.mass * c_abar + s * K + gh * D
    S = np.zeros((nz + m, nz + m))
    if m:
        G = _jacobian(lambda x: system.constraints(x, t), z, eps)
        A += s * _jacobian(lambda x: system.constraint_jacobian(x, t).T @ lam, z, eps)
        S[:nz, nz:], S[nz:, :nz] = G.T, G
    S[:nz, :nz] = A
    return S


@pytest.mark.parametrize("case", list(CASES))
def test_banded_iteration_matrix_is_the_dense_one(case):
    """The iteration matrix assembled and factored in band storage: (1) its solve x = S^-1 b satisfies the
    matrix built densely from finite differences of the forces and constraints (residual at the level of
    the differences); (2) it agrees with numpy's dense solve of the same matrix to round-off; (3) the
    diagonal column of its storage (``factor_columns``) is the matrix's diagonal after factoring."""
    system = CASES[case]()
    model = system.compiled
    nz, m = system.n_reduced, system.n_constraints
    n = nz + m
    am, af, gm, bt = ga_parameters(0.7)
    h, t = 1e-3, 0.3
    c_abar, s, gh = (1 - am) / (1 - af), bt * h * h, gm * h
    z, v, lam = _state(system, n)
    _, K, D = model.forces(z, v, t, dense=False)
    work = ga_work(model.F, model.I, model.dyn)
    G, H = work[14], work[13]
    G[:] = 0.0
    H[:] = 0.0
    if m:
        from ancf_model.compiled import assembly
        C, Ct, gam = np.empty(m), np.empty(m), np.empty(m)
        assembly.constraints(model.F, model.I, work[21], work[22], z, v, t, lam, C, G, H, Ct, gam, True, False)
    I = model.I
    from ancf_model.compiled.layout import H_GCOL, H_GNNZ
    gcol = I[I[H_GCOL]:I[H_GCOL] + max(1, m) * I[H_GNNZ]].reshape(max(1, m), I[H_GNNZ])
    mptr, mcol, mval = system.mass_csr
    kl, ku = model.band
    pos = model.positions
    LU, piv = np.zeros(model.factor_shape), np.zeros(n, dtype=np.int64)   # the diagonal column too
    assert ga_iteration_matrix(mptr, mcol, mval, K, D, H, G, gcol, c_abar, s, gh, LU, piv, pos, system.damped, m > 0,
                               kl, ku)
    b = np.random.default_rng(1).standard_normal(n)
    xp = np.empty(n)
    bp = np.empty(n)
    bp[pos] = b
    lu_solve(LU, piv, bp, xp, kl, ku)
    x = xp[pos]
    S_fd = _dense_iteration_matrix(system, z, v, lam, t, c_abar, s, gh)
    assert np.abs(S_fd @ x - b).max() <= 1e-6 * np.abs(S_fd).max() * np.abs(x).max()
    S = np.zeros((n, n))
    S[:nz, :nz] = system.mass * c_abar + s * model.dense(K) + gh * model.dense(D)
    if m:
        Gd = system.constraint_jacobian(z, t)
        S[:nz, :nz] += s * system.constraint_hessian(z, lam, t)
        S[:nz, nz:], S[nz:, :nz] = Gd.T, Gd
    x_dense = np.linalg.solve(S, b)
    assert np.abs(x - x_dense).max() <= 1e-12 * np.linalg.cond(S) * np.abs(x_dense).max()
    # (3) the storage's last column keeps the matrix's diagonal through the pivoted factorisation
    assert np.allclose(LU[pos, -1], np.diag(S), rtol=1e-12, atol=1e-12 * np.abs(S).max())


def _dense_step(system, state, h, rho_inf, tol=1e-13):
    """One generalised-alpha step (Arnold and Bruls' recurrences, the library's a_const / c_abar form),
    Newton's method with numpy's dense solve on the dense matrices of the system's analysis API."""
    am, af, gm, bt = ga_parameters(rho_inf)
    nz, m = system.n_reduced, system.n_constraints
    z, v, a, lam, abar = state.z, state.v, state.a, state.lam.copy(), state.extra["abar"]
    t1 = state.t + h
    a_const = (am * abar - af * a) / (1 - af)
    c_abar = (1 - am) / (1 - af)
    ab1 = abar.copy()
    for _ in range(50):
        z1 = z + h * v + h * h * (0.5 - bt) * abar + bt * h * h * ab1
        v1 = v + h * (1 - gm) * abar + h * gm * ab1
        a1 = c_abar * ab1 + a_const
        Q, K, D = system.forces_and_damping(z1, v1, t1)
        r = system.mass @ a1 - Q
        J = c_abar * system.mass + bt * h * h * K + gm * h * D
        S = np.zeros((nz + m, nz + m))
        rhs = np.zeros(nz + m)
        if m:
            G = system.constraint_jacobian(z1, t1)
            r = r + G.T @ lam
            J = J + bt * h * h * system.constraint_hessian(z1, lam, t1)
            S[:nz, nz:], S[nz:, :nz] = G.T, bt * h * h * G
            rhs[nz:] = -system.constraints(z1, t1)
        S[:nz, :nz] = J
        rhs[:nz] = -r
        dx = np.linalg.solve(S, rhs)
        ab1 = ab1 + dx[:nz]
        lam = lam + dx[nz:]
        if np.abs(dx[:nz]).max() * bt * h * h <= tol * (1.0 + np.abs(z1).max()):
            break
    return z + h * v + h * h * (0.5 - bt) * abar + bt * h * h * ab1, lam


@pytest.mark.parametrize("case", list(CASES))
def test_a_banded_step_is_the_dense_step(case):
    """Three steps of 1 ms of the compiled (banded) path, each against a step from the same state solved
    with numpy's dense solve: the same coordinates and multipliers to the Newton tolerance."""
    system = CASES[case]()
    integ = GeneralizedAlpha(system, rho_inf=0.7, h_max=1e-3, jacobian="newton", newton_tol=1e-12)
    state = integ.initial_state(0.0)
    for _ in range(3):
        z_ref, lam_ref = _dense_step(system, state, 1e-3, 0.7)
        result = integ.step(state, 1e-3)
        assert result.success, result.message
        new = result.state
        dz = np.abs(z_ref - state.z).max()
        assert np.abs(new.z - z_ref).max() <= 1e-8 * dz + 1e-14 * np.abs(z_ref).max()
        if system.n_constraints:
            assert np.abs(new.lam - lam_ref).max() <= 1e-7 * np.abs(lam_ref).max()
        state = new


def _buffer_bytes(elements):
    """Bytes of every array the compiled model, the native state and its scratch, the integrator's blank
    factors and the step's scratch (``ga_work``) hold, for the slider-crank (model D) with that many rod
    elements."""
    sim = Simulation(slider_crank("D", rod_elements=elements, crank_torque=0.01), h_max=1e-3)
    assert sim.native
    model = sim.system.compiled
    native = sim._native
    arrays = [model.F, model.I, native.F, native.I, native.S, native.SI, native.W, native.WI,
              *sim.integrator._blank_lu, *sim.system.mass_csr]

    def flat(x):
        if isinstance(x, tuple):
            for y in x:
                yield from flat(y)
        else:
            yield x
    arrays += list(flat(ga_work(model.F, model.I, model.dyn)))
    return sum(a.nbytes for a in arrays), max(a.size for a in arrays), model.nz + model.m


def _traced_peak(elements):
    """The peak of numpy's allocations while the slider-crank (model D) with that many rod elements is
    built, started and advanced by two steps (tracemalloc)."""
    tracemalloc.start()
    try:
        sim = Simulation(slider_crank("D", rod_elements=elements, crank_torque=0.01), h_max=1e-3)
        assert sim.advance_to(2e-3).success
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_memory_is_linear_in_the_elements():
    """At 64, 128 and 256 rod elements: the buffers grow by about 2x per doubling of the mesh (not 4x), and
    so does the traced peak of a build and two steps; no buffer holds n^2 numbers."""
    sizes = [_buffer_bytes(n) for n in (64, 128, 256)]
    for (small, _, _), (large, _, _) in zip(sizes, sizes[1:]):
        assert 1.7 < large / small < 2.2, sizes
    _, largest, n = sizes[-1]
    assert largest < n * n / 4, (largest, n)   # no buffer holds a dense n x n matrix (or a quarter of one)
    _traced_peak(16)                           # compiled already: the peaks below are the model's
    peaks = [_traced_peak(n) for n in (64, 128, 256)]
    for small, large in zip(peaks, peaks[1:]):
        assert large / small < 2.3, peaks


_SIZE_RUN = r"""
import json, sys, time, tracemalloc
from ancf_model.mechanisms import slider_crank
from ancf_model.simulation import Simulation
elements, steps = int(sys.argv[1]), int(sys.argv[2])
Simulation(slider_crank("D", rod_elements=1, crank_torque=0.01), h_max=1e-3).run(2e-3, 1e-3)   # the kernels
tracemalloc.start()
sim = Simulation(slider_crank("D", rod_elements=elements, crank_torque=0.01), h_max=1e-3)
assert sim.advance_to(1e-3).success
traced = tracemalloc.get_traced_memory()[1]
tracemalloc.stop()
saved = sim.get_state()
best = float("inf")
for k in range(5):                          # the same steps again: the same iterations
    sim.set_state(saved)
    c0 = sim.integrator.counters["newton_iterations"]
    t0 = time.thread_time()
    assert sim.advance_to(sim.t + steps * 1e-3).success
    cpu = time.thread_time() - t0
    iterations = sim.integrator.counters["newton_iterations"] - c0
    best = min(best, cpu)
print(json.dumps({"traced": traced, "band": list(sim.system.compiled.band),
                  "per_step": best / steps, "per_iteration": best / iterations, "newton": iterations / steps}))
"""


def _size_run(elements, steps):
    """(traced peak of the build and the first step, best CPU time per step over ``steps`` steps, Newton
    iterations per step) of the slider-crank (model D) with that many rod elements, in a fresh process."""
    out = subprocess.run([sys.executable, "-c", _SIZE_RUN, str(elements), str(steps)], capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_2048_rod_elements_scale_linearly_from_256():
    """The slider-crank (model D) with 2048 rod elements against 256 (8x the mesh). Deterministic: the
    iteration matrix keeps its band half-widths (so the factorisation's and the solves' work per
    coordinate is the same) and numpy's traced peak of the build and a first step is within 1.3 times
    linear (at most 10.4x). Timed, as a guard only: the CPU time of a Newton iteration (each size in its own
    process, the same 10 steps five times from a saved state, the best) within 2.5 times linear (20x), which
    an n^1.5 (22.6x) or n^2 (64x) cost fails. The 1.3 is not asserted on time: at 2048 elements the factors
    alone outgrow a core's L2 cache, and on a shared machine the time of that run has varied by more than
    the 1.3 allows at the same work (benchmarks/scaling.py measures the time per step against the mesh). The process's peak memory at this mesh is the FMU's test
    (tests/fmu/test_memory.py): a process here may be numba compiling the kernels."""
    small, large = _size_run(256, 10), _size_run(2048, 10)
    assert small["band"] == large["band"], (small, large)
    assert large["traced"] / small["traced"] <= 1.3 * 8, (small, large)
    assert large["per_iteration"] / small["per_iteration"] <= 2.5 * 8, (small, large)
