"""A stand-in for the library's native registry (``ancf_model.native.cfuncs``), for the tests of the
ahead-of-time build until the library's own entries exist.

It has the registry's shape (``cfuncs.CFUNCS``: entry name -> (Python function, numba signature), and
``compile_cfuncs()``) and the entries' C signatures of the native ABI, built from the feasibility
prototype's native step over the library's compiled generalized-alpha kernels:

    kernels.py   the mechanism family's sizes, init and step over flat buffers (njit)
    cfuncs.py    their ``numba.cfunc`` wrappers (pointer arguments, ``carray``): the registry
    plan.py      numpy only: the buffers of a ``Simulation`` (F, I, S0, SI0, sizes) and their raw dump
    no_alloc.py  the constraint rows without the allocation the library's Newton loop still makes

Where it departs from the contract: the inputs live in F (the library's kernels read them there), so the
step writes F; the buffers' layout is its own (``plan`` documents it).
"""
