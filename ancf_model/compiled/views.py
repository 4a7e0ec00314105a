"""Shaped views of a flat buffer: ``shaped(a, offset, (d0, d1, ...))`` is ``a[offset:offset + d0 d1 ...]``
as a C-contiguous array of that shape, sharing a's memory.

In plain Python it is a slice and a reshape. In compiled code it fills the view's array structure directly
(data pointer, shape, strides): numba's ``reshape`` calls into its runtime for every view, and the native
step builds dozens of views of its buffers per call. The compiled view does not check the bounds: the
native step takes views of S, SI, W and WI after checking their lengths and SI's header against the model
(``native.mechanism``); the views of F and I (the bodies' blocks, G's columns) trust the model's own offsets,
as the plan that built them wrote them.
"""
from .jit import HAVE_NUMBA


def shaped(a, offset, shape):
    """``a[offset:offset + prod(shape)]`` as a C-contiguous view of ``shape`` (a tuple of ints)."""
    size = 1
    for d in shape:
        size *= d
    return a[offset:offset + size].reshape(shape)


if HAVE_NUMBA:
    from numba.core import cgutils, types
    from numba.core.imputils import impl_ret_borrowed
    from numba.extending import intrinsic, overload
    from numba.np.arrayobj import make_array, populate_array

    @intrinsic
    def _shaped(typingctx, a, offset, shape):
        ndim = len(shape)
        result = types.Array(a.dtype, ndim, "C", readonly=not a.mutable)

        def codegen(context, builder, sig, args):
            aryty, offty, shapety = sig.args
            src = make_array(aryty)(context, builder, value=args[0])
            out = make_array(result)(context, builder)
            off = context.cast(builder, args[1], offty, types.intp)
            dims = [context.cast(builder, d, t, types.intp)
                    for d, t in zip(cgutils.unpack_tuple(builder, args[2], ndim), shapety)]
            strides, step = [], src.itemsize
            for d in reversed(dims):
                strides.insert(0, step)
                step = builder.mul(step, d)
            populate_array(out, data=builder.gep(src.data, [off]), shape=dims, strides=strides,
                           itemsize=src.itemsize, meminfo=src.meminfo, parent=src.parent)
            return impl_ret_borrowed(context, builder, result, out._getvalue())

        return result(a, offset, shape), codegen

    @overload(shaped, jit_options={"cache": True})
    def _shaped_overload(a, offset, shape):
        if isinstance(a, types.Array) and a.layout == "C" and a.ndim == 1 and isinstance(offset, types.Integer) \
                and isinstance(shape, types.BaseTuple) and all(isinstance(d, types.Integer) for d in shape):
            return lambda a, offset, shape: _shaped(a, offset, shape)
        return None
