"""C function pointers and tables read by compiled code: how a time law given as a Python function runs
inside the compiled drivers (``drives.PythonLaw``).

A ``PythonLaw`` puts three things into its parameter slots (``drives.LAW_PARAMS`` floats in the model's
dynamic block), which ``drives.law_eval`` reads for every evaluation at a time t:

    P_MODE      0: the value held in slot 0 (set by ``PythonLaw.update(t)``; the per-step Python driver);
                1: evaluate at t, as below
    P_MEMO_*    the last time evaluated and its value (a Newton iteration asks for the same time again)
    P_TABLE, P_VALUES, P_COUNT
                the address of a sorted array of times, of their values, and its length: the law sampled
                ahead on the predicted step grid (``PythonLaw.sample``), looked up by exact time
    P_FUNCTION  the address of a C function double(double): a numba ``cfunc`` of the law (compiled), or a
                ctypes callback into the Python function (called, with the GIL, for a time the table lacks)

So the Python function is evaluated at exactly the times the step asks for, whichever of the three answers:
sampling ahead only saves the calls. Addresses are stored as float64 (exact below 2^53) and rewritten before
every compiled call (``PythonLaw.params``), so a copied or restored state never carries a stale one.

``call_address(address, t)`` and ``load_double(address, k)`` are numba intrinsics (plain ctypes in Python
when the kernels are not compiled).
"""
import ctypes

from .compiled.jit import HAVE_NUMBA, numba

P_VALUE, P_MODE, P_FUNCTION, P_TABLE, P_COUNT, P_MEMO_VALUE, P_MEMO_T, P_MEMO_SET, P_VALUES = range(9)

CALLBACK = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_double)

if HAVE_NUMBA and not numba.config.DISABLE_JIT:
    from llvmlite import ir
    from numba.core import types
    from numba.extending import intrinsic

    @intrinsic
    def call_address(typingctx, address, t):
        """The C function double(double) at ``address`` (an int64), called with t."""
        def codegen(context, builder, signature, args):
            fnty = ir.FunctionType(ir.DoubleType(), [ir.DoubleType()])
            return builder.call(builder.inttoptr(args[0], fnty.as_pointer()), [args[1]])
        return types.float64(types.int64, types.float64), codegen

    @intrinsic
    def load_double(typingctx, address, k):
        """The k-th float64 of the array at ``address`` (int64s)."""
        def codegen(context, builder, signature, args):
            ptr = builder.inttoptr(args[0], ir.DoubleType().as_pointer())
            return builder.load(builder.gep(ptr, [args[1]]))
        return types.float64(types.int64, types.int64), codegen
else:
    def call_address(address, t):
        return CALLBACK(int(address))(float(t))

    def load_double(address, k):
        return ctypes.c_double.from_address(int(address) + 8 * int(k)).value


def is_numba_function(function):
    """Whether ``function`` is a numba-compiled (``njit``) function."""
    if not HAVE_NUMBA:
        return False
    from numba.core.registry import CPUDispatcher
    return isinstance(function, CPUDispatcher)


def compile_law(function):
    """A numba ``cfunc`` double(double) of ``function`` (a plain function or a numba dispatcher of one
    argument) that returns NaN where the function raises, or None if numba cannot compile it."""
    if not HAVE_NUMBA or numba.config.DISABLE_JIT:
        return None
    import math
    try:
        inner = function if is_numba_function(function) else numba.njit(function)

        def guarded(t):
            try:
                return float(inner(t))
            except Exception:       # noqa: BLE001 (numba: the only form it compiles)
                return math.nan

        return numba.cfunc("float64(float64)")(guarded)
    except Exception:               # noqa: BLE001 (any failure to type or lower: not compilable)
        return None
