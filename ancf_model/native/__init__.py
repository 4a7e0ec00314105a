"""The native ABI: a library model as flat buffers and three compiled entries per family, callable from C.

    abi         the ABI version, statuses, the info slots and the message templates (one source)
    mechanism   the family "mechanism": a System under generalized-alpha (sizes, init, step)
    controller  the family "controller": control.py's sampled PI law (sizes, init, step)
    plan        the buffers and the variable mapping of one model instance, built in Python
    cfuncs      the C-ABI wrappers of the entries (numba cfuncs, compiled on request)

Nothing here compiles at import; the entries are njit functions (cached like every kernel of the
package) and ``cfuncs.compile_cfuncs()`` builds their C wrappers.
"""
