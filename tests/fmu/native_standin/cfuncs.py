"""The stand-in registry: the mechanism family's entries of the native ABI as ``numba.cfunc``s.

    int64_t ancf_mechanism_sizes(const double *F, const int64_t *I, int64_t *sizes);
    int64_t ancf_mechanism_init(F, I, S, SI, W, WI, double t0, u, du, y, info);
    int64_t ancf_mechanism_step(F, I, S, SI, W, WI, double t, double h, u, du, y, info);

``CFUNCS`` maps each entry's name to (Python function, numba signature); ``compile_cfuncs()`` compiles
them (the build subprocess and in-process tests). The lengths of the buffers come from the header of I
(``plan``) and from ``sizes``. Importing this module puts ``no_alloc.constraints`` in place of the
library's (see there).
"""
import numba
from numba import carray, cfunc, types

from . import no_alloc

no_alloc.apply()

from . import kernels  # noqa: E402  (after the constraint rows are replaced)
from .plan import N_HEADER  # noqa: E402

N_SIZES = 8
f8p, i8p = types.CPointer(types.float64), types.CPointer(types.int64)
SIZES_SIG = types.int64(f8p, i8p, i8p)
INIT_SIG = types.int64(f8p, i8p, f8p, i8p, f8p, i8p, types.float64, f8p, f8p, f8p, f8p)
STEP_SIG = types.int64(f8p, i8p, f8p, i8p, f8p, i8p, types.float64, types.float64, f8p, f8p, f8p, f8p)


@numba.njit
def _buffers(F_, I_, S_, SI_, W_, WI_, u_, du_, y_, info_):
    head = carray(I_, N_HEADER)
    F, I = carray(F_, head[1]), carray(I_, head[2])
    nS, nSI, nW, nWI, nin, ny, ninfo, _ = kernels.sizes_of(F, I)
    return (F, I, carray(S_, nS), carray(SI_, nSI), carray(W_, nW), carray(WI_, nWI), carray(u_, nin),
            carray(du_, nin), carray(y_, ny), carray(info_, ninfo))


def mechanism_sizes(F_, I_, sizes_):
    head = carray(I_, N_HEADER)
    out = carray(sizes_, N_SIZES)
    values = kernels.sizes_of(carray(F_, head[1]), carray(I_, head[2]))
    for k in range(N_SIZES):
        out[k] = values[k]
    return 0


def mechanism_init(F_, I_, S_, SI_, W_, WI_, t0, u_, du_, y_, info_):
    F, I, S, SI, W, WI, u, du, y, info = _buffers(F_, I_, S_, SI_, W_, WI_, u_, du_, y_, info_)
    return kernels.init_arrays(F, I, S, SI, W, WI, t0, u, du, y, info)


def mechanism_step(F_, I_, S_, SI_, W_, WI_, t, h, u_, du_, y_, info_):
    F, I, S, SI, W, WI, u, du, y, info = _buffers(F_, I_, S_, SI_, W_, WI_, u_, du_, y_, info_)
    return kernels.step_arrays(F, I, S, SI, W, WI, t, h, u, du, y, info)


CFUNCS = {
    "ancf_mechanism_sizes": (mechanism_sizes, SIZES_SIG),
    "ancf_mechanism_init": (mechanism_init, INIT_SIG),
    "ancf_mechanism_step": (mechanism_step, STEP_SIG),
}


def compile_cfuncs(names=None):
    """{entry name: numba cfunc} for ``names`` (default: every entry)."""
    return {name: cfunc(sig, nopython=True)(fn) for name, (fn, sig) in CFUNCS.items()
            if names is None or name in names}
