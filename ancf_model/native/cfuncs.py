"""The C-ABI wrappers of the native entries: a registry of plain Python functions over pointers (numba
``carray`` inside, the lengths from I and from the family's sizes) with their numba signatures, and
``compile_cfuncs()``, which turns them into ``numba.cfunc`` objects (``.address``: the C function pointer;
``.ctypes``: a ctypes callable). Nothing compiles at import (compiling the cfuncs takes long). The FMU
build compiles the registry ahead of time (with NUMBA_CPU_NAME=generic); the tests once per session.

    CFUNCS = {"ancf_mechanism_sizes": (function, signature), "ancf_mechanism_init": ..., ...}

C prototypes (the ``abi`` module documents the semantics):

    int64_t ancf_<family>_sizes(const double *F, const int64_t *I, int64_t *sizes);
    int64_t ancf_<family>_init(const double *F, const int64_t *I, double *S, int64_t *SI, double *W,
                               int64_t *WI, double t0, const double *u, const double *du, double *y,
                               double *info);
    int64_t ancf_<family>_step(const double *F, const int64_t *I, double *S, int64_t *SI, double *W,
                               int64_t *WI, double t, double h, const double *u, const double *du, double *y,
                               double *info);
"""
from numba import carray, cfunc, types

from ..compiled.jit import njit
from .abi import (ABI_VERSION, BAD_BUFFERS, FAMILY_CONTROLLER, FAMILY_MECHANISM, I_ABI, I_FAMILY, I_NF, I_NI,
                  N_ABI_SLOTS, N_INFO, N_SIZES)
from .checks import refuse_buffers
from .controller import N_IN as _C_IN, N_OUT as _C_OUT, N_S as _C_S, N_SI as _C_SI
from .controller import controller_init, controller_sizes, controller_step
from .mechanism import mechanism_init, mechanism_lengths, mechanism_sizes, mechanism_step

_F, _I = types.CPointer(types.float64), types.CPointer(types.int64)
SIZES_SIGNATURE = types.int64(_F, _I, _I)
INIT_SIGNATURE = types.int64(_F, _I, _F, _I, _F, _I, types.float64, _F, _F, _F, _F)
STEP_SIGNATURE = types.int64(_F, _I, _F, _I, _F, _I, types.float64, types.float64, _F, _F, _F, _F)


@njit
def _lengths(head, family):
    """(len(F), len(I)) from the ABI slots of I (``head``), or (0, 0) unless they are this ABI's and
    ``family``'s."""
    if head[I_ABI] != ABI_VERSION or head[I_FAMILY] != family or head[I_NF] < 1 or head[I_NI] < N_ABI_SLOTS:
        return 0, 0
    return head[I_NF], head[I_NI]


@njit(cache=False)
def _mechanism(F_, I_, S_, SI_, W_, WI_, u_, du_, y_):
    """(is a mechanism, F, I, S, SI, W, WI, u, du, y): arrays over the pointers, of the lengths I gives."""
    nF, nI = _lengths(carray(I_, N_ABI_SLOTS), FAMILY_MECHANISM)
    F, I = carray(F_, nF), carray(I_, nI)
    n = (-1, -1, -1, -1, -1, -1)
    if nI > 0:
        n = mechanism_lengths(F, I)
    nS, nSI, nW, nWI, nin, nout = max(0, n[0]), max(0, n[1]), max(0, n[2]), max(0, n[3]), max(0, n[4]), max(0, n[5])
    return (n[0] >= 0, F, I, carray(S_, nS), carray(SI_, nSI), carray(W_, nW), carray(WI_, nWI), carray(u_, nin),
            carray(du_, nin), carray(y_, nout))


@njit(cache=False)
def _controller(F_, I_, S_, SI_, W_, WI_, u_, du_, y_):
    """The same for a controller (its lengths are fixed)."""
    nF, nI = _lengths(carray(I_, N_ABI_SLOTS), FAMILY_CONTROLLER)
    return (nI > 0, carray(F_, nF), carray(I_, nI), carray(S_, _C_S), carray(SI_, _C_SI), carray(W_, 1),
            carray(WI_, 1), carray(u_, _C_IN), carray(du_, _C_IN), carray(y_, _C_OUT))


def mechanism_sizes_c(F_, I_, sizes_):
    nF, nI = _lengths(carray(I_, N_ABI_SLOTS), FAMILY_MECHANISM)
    if nI == 0:
        return BAD_BUFFERS
    return mechanism_sizes(carray(F_, nF), carray(I_, nI), carray(sizes_, N_SIZES))


def mechanism_init_c(F_, I_, S_, SI_, W_, WI_, t0, u_, du_, y_, info_):
    ok, F, I, S, SI, W, WI, u, du, y = _mechanism(F_, I_, S_, SI_, W_, WI_, u_, du_, y_)
    info = carray(info_, N_INFO)
    return mechanism_init(F, I, S, SI, W, WI, t0, u, du, y, info) if ok else refuse_buffers(info)


def mechanism_step_c(F_, I_, S_, SI_, W_, WI_, t, h, u_, du_, y_, info_):
    ok, F, I, S, SI, W, WI, u, du, y = _mechanism(F_, I_, S_, SI_, W_, WI_, u_, du_, y_)
    info = carray(info_, N_INFO)
    return mechanism_step(F, I, S, SI, W, WI, t, h, u, du, y, info) if ok else refuse_buffers(info)


def controller_sizes_c(F_, I_, sizes_):
    nF, nI = _lengths(carray(I_, N_ABI_SLOTS), FAMILY_CONTROLLER)
    if nI == 0:
        return BAD_BUFFERS
    return controller_sizes(carray(F_, nF), carray(I_, nI), carray(sizes_, N_SIZES))


def controller_init_c(F_, I_, S_, SI_, W_, WI_, t0, u_, du_, y_, info_):
    ok, F, I, S, SI, W, WI, u, du, y = _controller(F_, I_, S_, SI_, W_, WI_, u_, du_, y_)
    info = carray(info_, N_INFO)
    return controller_init(F, I, S, SI, W, WI, t0, u, du, y, info) if ok else refuse_buffers(info)


def controller_step_c(F_, I_, S_, SI_, W_, WI_, t, h, u_, du_, y_, info_):
    ok, F, I, S, SI, W, WI, u, du, y = _controller(F_, I_, S_, SI_, W_, WI_, u_, du_, y_)
    info = carray(info_, N_INFO)
    return controller_step(F, I, S, SI, W, WI, t, h, u, du, y, info) if ok else refuse_buffers(info)


#: entry name -> (Python function over pointers, numba signature)
CFUNCS = {
    "ancf_mechanism_sizes": (mechanism_sizes_c, SIZES_SIGNATURE),
    "ancf_mechanism_init": (mechanism_init_c, INIT_SIGNATURE),
    "ancf_mechanism_step": (mechanism_step_c, STEP_SIGNATURE),
    "ancf_controller_sizes": (controller_sizes_c, SIZES_SIGNATURE),
    "ancf_controller_init": (controller_init_c, INIT_SIGNATURE),
    "ancf_controller_step": (controller_step_c, STEP_SIGNATURE),
}


def compile_cfuncs(names=None):
    """{entry name: numba.cfunc} for ``names`` (default: every entry of ``CFUNCS``)."""
    return {name: cfunc(signature, nopython=True)(function)
            for name, (function, signature) in CFUNCS.items() if names is None or name in names}
