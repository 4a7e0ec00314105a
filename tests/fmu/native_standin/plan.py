"""The stand-in's buffers of a built ``Simulation`` (numpy only, no numba), and their raw dump for the C
test host.

Layout (the stand-in's own; the library's native ABI will define its own):
  I   [header (N_HEADER) | the model's I | the output table OI | one unwrap flag per output]
      header: STANDIN_ABI, len(F), len(I), len(model F), len(model I), len(OF), len(OI), outputs
  F   [the model's F (its input slots: value, slope, time set) | the output table OF | integrator options]
  S   [X = z, v, a, lambda, abar, a_prev | scalars | LU factors (n x n) | last outputs]
  SI  [pivots (n) | counters (5)]
The initial S, SI hold z0, v0 (the rest zero): ``init`` computes the consistent state at t0.
"""
import os

import numpy as np

from ancf_model.compiled.layout import H_INPUTS, H_NIN, H_NM, H_NZ
from ancf_model.integrators.generalized_alpha.method import N_SCALARS

N_HEADER = 8
STANDIN_ABI = 1
N_INFO = 8
(INFO_STATUS, INFO_T, INFO_FAIL_T, INFO_FAIL_H, INFO_STEPS, INFO_REJECTED, INFO_NEWTON,
 INFO_FACTORIZATIONS) = range(N_INFO)


def state_sizes(I_model, n_outputs):
    """(nS, nSI) of the model whose int array is ``I_model`` (the scratch sizes come from the entries)."""
    nz, m = int(I_model[H_NZ]), int(I_model[H_NM])
    n = nz + m
    return 5 * nz + m + N_SCALARS + n * n + n_outputs, n + 5


def buffers(sim):
    """The stand-in's buffers of a freshly built ``Simulation`` (generalized-alpha, fully compiled, no
    drives): dict of F, I, S0, SI0 and the input and output names."""
    system = sim.system
    model = system.compiled
    if not model.fully_compiled or system.drives:
        raise ValueError("the stand-in covers fully compiled systems without drives")
    OI, OF, python = system._tables()
    if python:
        raise ValueError("the stand-in evaluates compiled outputs only")
    names = list(system.output_names)
    unwrap = set(system.unwrapped_outputs())
    flags = np.array([1 if nm in unwrap else 0 for nm in names], dtype=np.int64)
    F_model, I_model = model.F.copy(), model.I.copy()
    OF = np.ascontiguousarray(OF, dtype=float)
    F = np.concatenate([F_model, OF, sim.integrator._opts])
    header = np.array([STANDIN_ABI, 0, 0, F_model.size, I_model.size, OF.size, OI.size, len(names)],
                      dtype=np.int64)
    I = np.concatenate([header, I_model, np.asarray(OI, dtype=np.int64), flags])
    I[1], I[2] = F.size, I.size
    nS, nSI = state_sizes(I_model, len(names))
    nz = system.n_reduced
    S0, SI0 = np.zeros(nS), np.zeros(nSI, dtype=np.int64)
    S0[:nz], S0[nz:2 * nz] = sim.state.z, sim.state.v
    assert int(I_model[H_NIN]) == len(system.input_names) and F_model.size > int(I_model[H_INPUTS])
    return dict(F=F, I=I, S0=S0, SI0=SI0, inputs=list(system.input_names), outputs=names)


def dump(plan, directory):
    """F.bin, I.bin, S0.bin, SI0.bin (raw little-endian float64 / int64) into ``directory``."""
    os.makedirs(directory, exist_ok=True)
    for key in ("F", "I", "S0", "SI0"):
        np.ascontiguousarray(plan[key]).tofile(os.path.join(directory, key + ".bin"))
