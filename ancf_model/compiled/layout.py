"""The flat arrays of one finalized system: every number a kernel needs, in three arrays.

``F`` (float64) and ``I`` (int64) hold the model, constant after the build: the fixed coordinate values and
the elimination map (q = T z + q_fixed, Eq. 53), the reduced mass, each body's section data and element
matrices, each element's coordinate map, the loads, the constraint rows, the time laws, and (in a native
plan, ``native.plan``) the integrator options and the output table. What changes during a run sits in the
*dynamic block* ``dyn`` (float64, ``I[H_ND]`` floats), a separate array (part of a native state S, or the
``CompiledModel``'s own for calls from Python):

    dyn[I[H_SCALE]]                       the load factor (statics applies loads in steps; 1 otherwise)
    dyn[I[H_INPUTS]:+3 max(1, n_in)]      each input's [value, slope, time set]: u(t) = value + slope (t - t_set)
    dyn[p:p + LAW_PARAMS]                 the parameters of each law that changes during a run (a sampled
                                          speed controller's state, a held-speed drive, a Python function's
                                          value), p from the law's row

A kernel gets the arrays (a handful of arguments is cheap to pass from Python; a tuple of thirty arrays is
not) and finds each table through the header at the start of ``I`` (its first ``N_ABI_SLOTS`` slots are the
native ABI's: version, family, len(F), len(I)). ``Layout`` builds F and I.

Tables (one row each, ``*_W`` ints wide, in ``I``; "F@" marks an offset into ``F``, "I@" into ``I``, "D@" into
``dyn``):
  body        code, n_vectors, n_gauss, F@[EA, EI, l, beta]; its matrices Ka, Kb (n_vectors_max square),
              N1, N2 (n_gauss_max x n_vectors_max) and Gauss weights, zero-padded, are stacked over the
              bodies in F@KA, F@KB, F@N1, F@N2, F@GW
  element     body, I@dofs (absolute coordinates, n_dof of them)
  load        code, law0, law1, I@idx, n_idx, F@data, n_data
  constraint  code, law, I@idx, n_idx, F@data, n_data
  G columns   I@ the reduced coordinates each constraint row touches (H_GNNZ slots per row, -1 padded): the
              constraint Jacobian G is stored as rows of H_GNNZ values on these columns (``assembly``)
  law         code, F@ or D@ params (LAW_PARAMS floats), 1 if D@ (the law changes during a run)
  controller  law, setpoint law, measured output: code, I@idx, n_idx, F@data, n_data (control.SpeedControl,
              sampled at the start of every step)
  drive       law, input: a held-speed drive (drives.HeldSpeedDrive) and the input it integrates
  mass        the reduced mass as CSR rows (I@ptr, I@col, F@val)
  band        I@pos: where each row of the Newton iteration matrix [[M, K], G^T; G, 0] goes in the order
              (reverse Cuthill-McKee) that narrows its band; kl, ku: the band in that order (``linalg``).
              The stiffness, damping and constraint-Hessian matrices and the iteration matrix are stored
              in that order as bands ((nz + m) x ``linalg.band_columns(nz + m, kl, ku)``); nothing is n x n
  breakpoints F@ the times where a law's value or a derivative jumps, ascending (``TimeLaw.breakpoints``)
  options     F@ the integrator options (generalized_alpha.method's O_* slots; a native plan only)
  outputs     I@ the output table (System._tables: rows code, law, @idx, n_idx, @data, n_data, offsets
              relative to the table), F@ its floats, I@ one unwrap flag per output (a native plan only)
"""
import numpy as np

from ..native.abi import ABI_VERSION, FAMILY_MECHANISM, I_ABI, I_FAMILY, I_NF, I_NI, N_ABI_SLOTS

# header slots of I (after the native ABI's)
(H_NQ, H_NZ, H_NM, H_NEL, H_NBODY, H_NLOAD, H_NCON, H_NLAW, H_NIN, H_NDMAX, H_DAMPED,
 H_QFIX, H_ZIDX, H_GNNZ, H_BODY, H_EL, H_LOAD, H_CON, H_LAW, H_INPUTS, H_SCALE,
 H_KL, H_KU, H_MPTR, H_MCOL, H_MVAL, H_NVMAX, H_NGMAX, H_KA, H_KB, H_N1, H_N2, H_GW, H_PERM,
 H_NCTRL, H_CTRL, H_ND, H_NDRIVE, H_DRIVE, H_OPTS, H_NOUT, H_OUT, H_OUTF,
 H_UNWRAP, H_NBRK, H_BRK, H_GCOL) = range(N_ABI_SLOTS, N_ABI_SLOTS + 47)
HEADER = 64
BODY_W, EL_W, LOAD_W, CON_W, LAW_W, CTRL_W, DRIVE_W = 4, 2, 7, 6, 3, 7, 2


class Layout:
    """Appends arrays to F and I and remembers their offsets."""

    def __init__(self):
        self._f, self._i = [], [np.zeros(HEADER, dtype=np.int64)]
        self._nf, self._ni = 0, HEADER

    def floats(self, values) -> int:
        a = np.ascontiguousarray(values, dtype=np.float64).ravel()
        offset = self._nf
        self._f.append(a)
        self._nf += a.size
        return offset

    def ints(self, values) -> int:
        a = np.ascontiguousarray(values, dtype=np.int64).ravel()
        offset = self._ni
        self._i.append(a)
        self._ni += a.size
        return offset

    def finish(self, header: dict):
        """(F, I) with the header written, the native ABI's slots included (family "mechanism")."""
        F = np.concatenate(self._f) if self._f else np.zeros(0)
        if F.size == 0:
            F = np.zeros(1)
        I = np.concatenate(self._i)
        for slot, value in header.items():
            I[slot] = value
        I[I_ABI], I[I_FAMILY], I[I_NF], I[I_NI] = ABI_VERSION, FAMILY_MECHANISM, F.size, I.size
        return F, I


def extended(F, I, floats=(), ints=()):
    """(F, I) with blocks appended: ``floats``/``ints`` are (header slot or None, values); the slot gets the
    block's offset. The lengths in the ABI slots follow."""
    F, I = F.copy(), I.copy()
    for slot, values in floats:
        a = np.ascontiguousarray(values, dtype=np.float64).ravel()
        if slot is not None:
            I[slot] = F.size
        F = np.concatenate([F, a])
    for slot, values in ints:
        a = np.ascontiguousarray(values, dtype=np.int64).ravel()
        if slot is not None:
            I[slot] = I.size
        I = np.concatenate([I, a])
    I[I_NF], I[I_NI] = F.size, I.size
    return F, I
