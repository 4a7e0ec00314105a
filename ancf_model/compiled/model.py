"""``CompiledModel``: the flat arrays of one finalized ``System`` (see ``layout``), built once by
``System.finalize``, and the Python entry points to the kernels of ``assembly``.

``F`` and ``I`` are constant. What changes during a run sits in a dynamic block (``layout``): ``dyn0`` is
its initial content, ``dyn`` the model's own copy for calls from Python, for which the model's Python
objects stay the source of truth (the inputs, a held speed drive, Python time functions): ``sync`` copies
them into ``dyn`` before a kernel runs. A native state (``native``) carries its own copy instead.
"""
import numpy as np

from ..body import FlexibleBeam
from ..drives import CONTROLLED, LAW_PARAMS, HeldSpeedDrive, InputSignal, PythonLaw
from . import assembly
from .layout import (BODY_W, CON_W, CTRL_W, DRIVE_W, EL_W, H_BODY, H_CTRL, H_NCTRL, H_CON, H_DAMPED, H_DRIVE,
                     H_EL, H_GW, H_INPUTS, H_KA, H_KB, H_KL, H_KU, H_LAW, H_LOAD, H_GCOL, H_GNNZ, H_MCOL, H_MPTR, H_MVAL,
                     H_N1, H_N2, H_NBODY, H_NCON, H_ND, H_NDMAX, H_NDRIVE, H_NEL, H_NGMAX, H_NIN, H_NLAW,
                     H_NLOAD, H_NM, H_NQ, H_NVMAX, H_NZ, H_OPTS, H_OUT, H_OUTF, H_PERM, H_QFIX, H_SCALE,
                     H_UNWRAP, H_ZIDX, H_NBRK, H_BRK, LAW_W, LOAD_W, Layout)
from .linalg import adjacency, band_columns, band_to_dense, factor_columns, bandwidths, reverse_cuthill_mckee


class CompiledModel:
    def __init__(self, system):
        L = Layout()
        nq, nz, m = system.n_coordinates, system.n_reduced, system.n_constraints
        header = {H_NQ: nq, H_NZ: nz, H_NM: m}
        header[H_QFIX] = L.floats(system.q_fixed)
        header[H_ZIDX] = L.ints(system.z_index)
        header[H_SCALE] = 0                          # dyn: the load factor (statics applies loads in steps)
        nin = len(system.input_names)
        header[H_INPUTS] = 1                         # dyn: the inputs
        self._dyn_size = 1 + 3 * max(1, nin)
        # time laws: every magnitude of a load, every constraint drive, every Magnitude output
        self.laws, self._law_index = [], {}
        self.input_names = list(system.input_names)
        for load in system.loads:
            for law in load.laws():
                self._law(law)
        for joint in system.constraint_joints:
            for _, _, _, law in joint.compiled_rows(system):
                if law is not None:
                    self._law(law)
        for spec in system.output_specs():
            if spec.law is not None:
                self._law(spec.law)
        self.controllers = [law for law in self.laws if law.code == CONTROLLED]
        for control in self.controllers:
            self._law(control.setpoint)
        # bodies (their matrices zero-padded and stacked) and elements
        beams = [b for b in system.bodies if isinstance(b, FlexibleBeam)]
        nvmax = max([b.force_model.nv for b in beams] or [1])
        ngmax = max([b.force_model.w.size for b in beams] or [1])
        nb = max(1, len(beams))
        KA, KB = np.zeros((nb, nvmax, nvmax)), np.zeros((nb, nvmax, nvmax))
        N1, N2, GW = np.zeros((nb, ngmax, nvmax)), np.zeros((nb, ngmax, nvmax)), np.zeros((nb, ngmax))
        body_rows, el_rows, ndmax, damped = [], [], 8, False
        for bi, b in enumerate(beams):
            f = b.force_model
            nv, ng = f.nv, f.w.size
            KA[bi, :nv, :nv], KB[bi, :nv, :nv] = f.Ka, f.Kb
            N1[bi, :ng, :nv], N2[bi, :ng, :nv], GW[bi, :ng] = f.N1, f.N2, f.w
            body_rows.append([f.code, nv, ng, L.floats([f.EA, f.EI, f.l, b.damping])])
            ndmax = max(ndmax, f.ndof)
            damped = damped or b.damping > 0
            for dofs in b.element_dofs:
                el_rows.append([bi, L.ints(system.index(b, dofs))])
        header.update({H_NBODY: len(beams), H_NEL: len(el_rows), H_NDMAX: ndmax, H_DAMPED: int(damped),
                       H_NVMAX: nvmax, H_NGMAX: ngmax, H_KA: L.floats(KA), H_KB: L.floats(KB), H_N1: L.floats(N1),
                       H_N2: L.floats(N2), H_GW: L.floats(GW)})
        header[H_BODY] = L.ints(np.array(body_rows, dtype=np.int64).reshape(-1, BODY_W)) if body_rows else 0
        header[H_EL] = L.ints(np.array(el_rows, dtype=np.int64).reshape(-1, EL_W)) if el_rows else 0
        # loads
        load_rows = []
        for load in system.loads:
            idx, data = load.compiled_data(system)
            laws = [self._law_index[id(law)] for law in load.laws()] + [-1, -1]
            load_rows.append([load.code, laws[0], laws[1], L.ints(idx), len(idx), L.floats(data), len(data)])
            ndmax = max(ndmax, len(idx))
        header[H_NDMAX] = ndmax
        header[H_NLOAD] = len(load_rows)
        header[H_LOAD] = L.ints(np.array(load_rows, dtype=np.int64).reshape(-1, LOAD_W)) if load_rows else 0
        # constraint rows
        con_rows, g_columns = [], []
        for joint in system.constraint_joints:
            for code, idx, data, law in joint.compiled_rows(system):
                con_rows.append([code, -1 if law is None else self._law_index[id(law)], L.ints(idx), len(idx),
                                 L.floats(data), len(data)])
                reduced = system.z_index[np.asarray(idx, dtype=np.int64)]
                g_columns.append(list(dict.fromkeys(int(a) for a in reduced if a >= 0)))
        assert len(con_rows) == m
        gw = max([1] + [len(c) for c in g_columns])
        gcol = -np.ones((max(1, m), gw), dtype=np.int64)
        for r, cols in enumerate(g_columns):
            gcol[r, :len(cols)] = cols
        header[H_GNNZ], header[H_GCOL] = gw, L.ints(gcol)
        self.g_columns = gcol[:m]
        header[H_NCON] = m
        header[H_CON] = L.ints(np.array(con_rows, dtype=np.int64).reshape(-1, CON_W)) if con_rows else 0
        # laws (those that change during a run in dyn) and inputs
        law_rows, self._mutable = [], []
        for law in self.laws:
            p = np.zeros(LAW_PARAMS)
            values = law.params()
            p[:len(values)] = values
            if law.mutable:
                off = self._dyn_size
                self._dyn_size += LAW_PARAMS
                self._mutable.append((law, off))
            else:
                off = L.floats(p)
            law_rows.append([law.code, off, int(law.mutable)])
        header[H_NLAW] = len(law_rows)
        breaks = sorted({float(t) for law in self.laws for t in law.breakpoints() if t > 0.0})
        header[H_NBRK], header[H_BRK] = len(breaks), L.floats(breaks or [0.0])
        header[H_LAW] = L.ints(np.array(law_rows, dtype=np.int64).reshape(-1, LAW_W)) if law_rows else 0
        ctrl_rows = []
        for control in self.controllers:
            code, idx, data = control.measured.compiled(system)
            ctrl_rows.append([self._law_index[id(control)], self._law_index[id(control.setpoint)], code,
                              L.ints(idx), len(idx), L.floats(data), len(data)])
        header[H_NCTRL] = len(ctrl_rows)
        header[H_CTRL] = L.ints(np.array(ctrl_rows, dtype=np.int64).reshape(-1, CTRL_W)) if ctrl_rows else 0
        self._controller_offsets = [off for law, off in self._mutable if law.code == CONTROLLED]
        header[H_NIN] = nin
        # held-speed drives: the law and the input it integrates (begin_interval, compiled in native)
        self.drives = [d for d in system.drives if isinstance(d, HeldSpeedDrive) and id(d) in self._law_index]
        drive_rows = [[self._law_index[id(d)], self.input_names.index(d.input_name)] for d in self.drives
                      if d.input_name in self.input_names]
        self.native_drives = len(drive_rows) == len(system.drives)   # every drive of the system has a row
        header[H_NDRIVE] = len(drive_rows)
        header[H_DRIVE] = L.ints(np.array(drive_rows, dtype=np.int64).reshape(-1, DRIVE_W)) if drive_rows else 0
        header[H_ND] = self._dyn_size
        header[H_OPTS] = header[H_OUT] = header[H_OUTF] = header[H_UNWRAP] = -1
        # the mass as CSR rows, and the band of the Newton iteration matrix [[M, K], G^T; G, 0]
        mptr, mcol, mval = system.mass_csr
        header[H_MPTR], header[H_MCOL], header[H_MVAL] = L.ints(mptr), L.ints(mcol), L.floats(mval)
        rows, cols = self._pattern(system)
        n = nz + m
        order = reverse_cuthill_mckee(*adjacency(n, rows, cols))
        positions = np.empty_like(order)
        positions[order] = np.arange(order.size)
        kl, ku = bandwidths(positions[rows], positions[cols])
        if max(kl, ku) >= max(bandwidths(rows, cols)):          # the natural order is no worse: keep it
            positions = np.arange(order.size, dtype=np.int64)
            kl, ku = bandwidths(rows, cols)
        header[H_KL], header[H_KU], header[H_PERM] = kl, ku, L.ints(positions)
        self.band, self.positions = (kl, ku), positions
        self.band_shape = (n, band_columns(n, kl, ku))
        self.factor_shape = (n, factor_columns(n, kl, ku))      # the iteration matrix's, its diagonal included
        self.F, self.I = L.finish(header)
        self.system = system
        self.nz, self.m, self.nq = nz, m, nq
        self._inputs_offset = header[H_INPUTS]
        self._scale_offset = header[H_SCALE]
        self.dyn = np.zeros(self._dyn_size)
        self.dyn[self._scale_offset] = 1.0
        self.sync()
        self.dyn0 = self.dyn.copy()
        self._python = [law for law in self.laws if isinstance(law, PythonLaw)]
        self.fully_compiled = not self._python

    @staticmethod
    def _pattern(system):
        """Where the iteration matrix can be nonzero, as (rows, cols) of its nonzeros (duplicates allowed):
        mass, element and load couplings, constraint rows, the diagonal."""
        nz = system.n_reduced
        zi = system.z_index
        mptr, mcol, _ = system.mass_csr
        rows = [np.repeat(np.arange(nz, dtype=np.int64), np.diff(mptr)), np.arange(nz + system.n_constraints)]
        cols = [np.asarray(mcol, dtype=np.int64), rows[1]]

        def couple(absolute):
            r = zi[np.asarray(absolute, dtype=np.int64)]
            r = r[r >= 0]
            rows.append(np.repeat(r, r.size))
            cols.append(np.tile(r, r.size))
            return r

        for b in system.bodies:
            if isinstance(b, FlexibleBeam):
                for dofs in b.element_dofs:
                    couple(system.index(b, dofs))
        for load in system.loads:
            couple(load.compiled_data(system)[0])
        k = nz
        for joint in system.constraint_joints:
            for _, idx, _, _ in joint.compiled_rows(system):
                r = couple(idx)
                rows += [np.full(r.size, k), r]
                cols += [r, np.full(r.size, k)]
                k += 1
        return np.concatenate(rows), np.concatenate(cols)

    def _law(self, law):
        if id(law) in self._law_index:
            return
        if isinstance(law, InputSignal):
            if law.name not in self.input_names:
                raise ValueError(f"input {law.name!r} is used but was not declared with add_input; "
                                 f"inputs are {self.input_names}")
            law.index = self.input_names.index(law.name)
        self._law_index[id(law)] = len(self.laws)
        self.laws.append(law)

    def law_number(self, law):
        return self._law_index[id(law)]

    # ------------------------------------------------------------------ sync
    def sync(self, t=None, dyn=None):
        """Copy the inputs and the changing law parameters into ``dyn`` (default: the model's own); with
        ``t``, also evaluate the Python time functions at t (they are then constant over the evaluation)."""
        system, o = self.system, self._inputs_offset
        dyn = self.dyn if dyn is None else dyn
        values, slopes, times = system.inputs, system.input_slopes, system.input_times
        for k, name in enumerate(self.input_names):
            dyn[o + 3 * k] = values[name]
            dyn[o + 3 * k + 1] = slopes[name]
            dyn[o + 3 * k + 2] = times[name]
        for law, off in self._mutable:
            if t is not None and isinstance(law, PythonLaw):
                law.update(t)
            p = law.params()
            dyn[off:off + len(p)] = p

    def input_array(self, dyn=None):
        """A copy of the inputs as the kernels see them: [value, slope, time set] per input."""
        o = self._inputs_offset
        return (self.dyn if dyn is None else dyn)[o:o + 3 * len(self.input_names)].copy()

    def readback(self, dyn=None):
        """Copy the state of the controllers and the held-speed drives, which compiled code advances in
        ``dyn`` (default: the model's own), back to their objects."""
        dyn = self.dyn if dyn is None else dyn
        for control, off in zip(self.controllers, self._controller_offsets):
            control.p[:] = dyn[off:off + LAW_PARAMS]
        for law, off in self._mutable:
            if isinstance(law, HeldSpeedDrive):
                law.set_state(tuple(float(x) for x in dyn[off:off + 4]))

    def set_load_factor(self, factor):
        self.dyn[self._scale_offset] = float(factor)

    # --------------------------------------------------------- entry points
    def zero_band(self):
        """A zeroed array in the band storage of the iteration matrix (``linalg``)."""
        return np.zeros(self.band_shape)

    def dense(self, AB):
        """The nz x nz matrix whose band storage is AB, dense in the natural order (for analysis only)."""
        return band_to_dense(AB, self.positions, self.band[0], self.band[1], self.nz)

    def forces(self, z, v, t, tangent=True, dense=True):
        """(Q, K, D) at (z, v, t); K and D dense (``dense``) or in band storage, None without ``tangent``."""
        self.sync(t)
        nz = self.nz
        Q = np.empty(nz)
        K = self.zero_band() if tangent else np.empty((1, 1))
        D = self.zero_band() if tangent else np.empty((1, 1))
        assembly.forces_entry(self.F, self.I, self.dyn, np.ascontiguousarray(z, dtype=float),
                              np.ascontiguousarray(v, dtype=float), float(t), Q, K, D, bool(tangent))
        if not tangent:
            return Q, None, None
        return (Q, self.dense(K), self.dense(D)) if dense else (Q, K, D)

    def constraint_parts(self, z, v, t, lam=None, hessian=False, gamma=False):
        """(C, G, H, dC/dt, gamma): G dense (m, nz), H = d(G^T lambda)/dz dense (with ``hessian``)."""
        self.sync(t)
        nz, m = self.nz, self.m
        gw = self.g_columns.shape[1] if m else 1
        C, Gv, Ct, gam = np.empty(m), np.zeros((max(1, m), gw)), np.empty(m), np.empty(m)
        H = self.zero_band() if hessian else np.zeros((1, 1))
        lam = np.zeros(m) if lam is None else np.ascontiguousarray(lam, dtype=float)
        assembly.constraints_entry(self.F, self.I, self.dyn, np.ascontiguousarray(z, dtype=float),
                                   np.ascontiguousarray(v, dtype=float), float(t), lam, C, Gv, H, Ct, gam,
                                   bool(hessian), bool(gamma))
        G = np.zeros((m, nz))
        for r in range(m):
            cols = self.g_columns[r]
            G[r, cols[cols >= 0]] += Gv[r, cols >= 0]
        return C, G, (self.dense(H) if hessian else None), Ct, gam

    def strain_energy(self, z):
        return float(assembly.energy(self.F, self.I, np.ascontiguousarray(z, dtype=float)))

    def law_value(self, law, t, deriv=0):
        """Value (or time derivative) of one of the model's laws at t, with the model's dyn."""
        return float(assembly.law_entry(self.F, self.I, self.dyn, self.law_number(law), float(t), deriv))
