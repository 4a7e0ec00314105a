"""A registry of three tiny controller-family entries (the native ABI's signatures) for the tests of the
native build's wrapper: the state S[0] integrates the input, ``step`` returns -1 for h <= 0 (its own
status, passed through) and raises for a NaN input (numba's exception: the entry then returns
ANCF_NATIVE_RAISED instead of calling Python)."""
import math

from numba import carray, types

f8p, i8p = types.CPointer(types.float64), types.CPointer(types.int64)


def toy_sizes(F_, I_, sizes_):
    sizes = carray(sizes_, 8)
    for k in range(8):
        sizes[k] = 1
    return 0


def toy_init(F_, I_, S_, SI_, W_, WI_, t0, u_, du_, y_, info_):
    S, y = carray(S_, 1), carray(y_, 1)
    S[0] = 0.0
    y[0] = 0.0
    return 0


def toy_step(F_, I_, S_, SI_, W_, WI_, t, h, u_, du_, y_, info_):
    S, u, y = carray(S_, 1), carray(u_, 1), carray(y_, 1)
    if not h > 0.0:
        return -1
    if math.isnan(u[0]):
        raise ValueError("toy: a NaN input")
    S[0] += u[0] * h
    y[0] = S[0]
    return 0


CFUNCS = {
    "ancf_controller_sizes": (toy_sizes, types.int64(f8p, i8p, i8p)),
    "ancf_controller_init": (toy_init, types.int64(f8p, i8p, f8p, i8p, f8p, i8p, types.float64, f8p, f8p, f8p, f8p)),
    "ancf_controller_step": (toy_step, types.int64(f8p, i8p, f8p, i8p, f8p, i8p, types.float64, types.float64,
                                                   f8p, f8p, f8p, f8p)),
}
