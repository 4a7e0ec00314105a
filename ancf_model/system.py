"""The multibody system: bodies, joints and loads, reduced to  M z'' + G^T lambda = Q(z, z', t),  C(z, t) = 0.

``System`` describes a mechanism; ``finalize()`` freezes its topology and hands the evaluation to one
``compiled.CompiledModel`` (flat arrays plus compiled kernels), which the integrators, the statics and the
outputs use.

Absolute coordinates q (Eq. 53) are the bodies' coordinates one after another. Linear joints are
eliminated once: every absolute coordinate is either fixed or equal to one reduced coordinate,
q = T z + q_fixed with a constant 0/1 matrix T (never formed: ``z_index`` maps each absolute coordinate to
its reduced one), so the reduced mass M_z = T^T M T is constant and symmetric (kept as CSR rows,
``mass_csr``). The remaining joints are constraints with Lagrange multipliers (Eq. 54). Elastic forces are
assembled over elements straight into the reduced vector and band matrices: nothing on the way from the
build to a step's output is an n x n array. The dense matrices of ``mass``, ``forces`` and the constraint
methods are for analysis (eigenvalues, statics, checks) and are formed only when asked for.
"""
import numpy as np

from .body import FlexibleBeam
from .compiled import assembly
from .compiled.linalg import distinct
from .compiled.model import CompiledModel
from .native.restart import augmented_entry, mass_times
from .outputs import Output
from .signals import HeldInputs, Signal


class System:
    """Collects bodies, joints, loads, inputs and outputs. ``finalize()`` (called on first use) builds
    the elimination map; after that the topology is frozen."""

    def __init__(self, name="system"):
        self.name = name
        self.bodies, self.joints, self.loads = [], [], []
        self.held_inputs = HeldInputs()
        self.input_signals, self.output_signals = {}, {}
        self._outputs = {}
        self.drives = []
        self._final = False
        self._model = None

    # ---------------------------------------------------------------- building
    def add_body(self, body):
        self._check_open()
        if any(b.name == body.name for b in self.bodies):
            raise ValueError(f"a body called {body.name!r} exists already")
        self.bodies.append(body)
        return body

    def add_joint(self, joint):
        self._check_open()
        self.joints.append(joint)
        drive = getattr(joint, "drive", None)
        if drive is not None and hasattr(drive, "begin_interval"):
            self.drives.append(drive)
        return joint

    def add_load(self, load):
        self._check_open()
        self.loads.append(load)
        return load

    def add_input(self, name, unit="", description="", default=0.0):
        self._check_open()
        self.held_inputs.add(name, default)
        self.input_signals[name] = Signal(name, unit, description)

    def add_output(self, name, function, unit="", description="", unwrap=False):
        """``function`` is an ``outputs.Output`` (compiled) or a Python ``f(system, q, qdot, t, lam) -> float``;
        ``unwrap`` marks an angle to be made continuous."""
        if not isinstance(function, Output) and not callable(function):
            raise ValueError(f"output {name!r}: expected an outputs.Output or a function, got {function!r}")
        self._outputs[name] = (function, unwrap)
        self.output_signals[name] = Signal(name, unit, description)
        self._output_tables = None
        if self._model is not None and isinstance(function, Output) and function.law is not None:
            self._model = None  # a new time law: rebuild the arrays on next use

    @property
    def inputs(self):
        """Input name -> current value (``held_inputs.values``)."""
        return self.held_inputs.values

    @property
    def input_slopes(self):
        """Input name -> du/dt: the input is u + du/dt (t - t_set)."""
        return self.held_inputs.slopes

    @property
    def input_times(self):
        """Input name -> t_set."""
        return self.held_inputs.times

    @property
    def input_names(self):
        return tuple(self.inputs)

    @property
    def output_names(self):
        return tuple(self._outputs)

    def output_specs(self):
        return [f for f, _ in self._outputs.values() if isinstance(f, Output)]

    def _check_open(self):
        if self._final:
            raise RuntimeError("the system is finalized; build a new one to change its topology")

    # ---------------------------------------------------------------- indexing
    def index(self, body, local):
        """Absolute index (or indices) of body-local coordinate(s) ``local``."""
        return self._offsets[id(body)] + np.asarray(local)

    def body(self, name):
        for b in self.bodies:
            if b.name == name:
                return b
        raise ValueError(f"no body called {name!r}; bodies are {[b.name for b in self.bodies]}")

    def finalize(self):
        if self._final:
            return self
        if not self.bodies:
            raise ValueError("the system has no bodies")
        self._offsets, off = {}, 0
        for b in self.bodies:
            self._offsets[id(b)] = off
            off += b.n_coordinates
        nq = self.n_coordinates = off
        self.reference_q = np.concatenate([b.reference_coordinates() for b in self.bodies])
        for load in self.loads:
            for name in load.inputs_used():
                if name not in self.inputs:
                    raise ValueError(f"load uses input {name!r}, which was not declared with add_input")
        # union-find over shared coordinates; fixed values per class
        parent = list(range(nq))

        def root(i):
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        fixed = {}
        relations = [r for j in self.joints for r in j.linear_relations(self)]
        for kind, i, x in relations:
            if kind == "share":
                ri, rx = root(int(i)), root(int(x))
                if ri != rx:
                    parent[rx] = ri
        for kind, i, x in relations:
            if kind == "fix":
                r = root(int(i))
                if r in fixed and abs(fixed[r] - x) > 1e-12 * max(1.0, abs(x)):
                    raise ValueError(f"coordinate {i} is fixed to {fixed[r]} and {x}: mismatched joint nodes")
                fixed[r] = float(x)
        z_index = -np.ones(nq, dtype=np.int64)
        q_fixed = np.zeros(nq)
        roots_to_z, nz = {}, 0
        for i in range(nq):
            r = root(i)
            if r in fixed:
                q_fixed[i] = fixed[r]
            else:
                if r not in roots_to_z:
                    roots_to_z[r] = nz
                    nz += 1
                z_index[i] = roots_to_z[r]
        self.n_reduced = nz
        self.z_index, self.q_fixed = z_index, q_fixed
        self._free = np.flatnonzero(z_index >= 0)
        self._zfree = z_index[self._free]
        self.mass_csr = self._reduced_mass()
        self._dense_mass = None
        self.constraint_joints = [j for j in self.joints if j.n_constraints > 0]
        self.n_constraints = sum(j.n_constraints for j in self.constraint_joints)
        self._lam_slices, k = {}, 0
        for j in self.constraint_joints:
            self._lam_slices[id(j)] = slice(k, k + j.n_constraints)
            k += j.n_constraints
        for load in self.loads:
            load.bind(self)
        self.length_scale = max([b.length for b in self.bodies if isinstance(b, FlexibleBeam)] or [1.0])
        self._final = True
        return self

    def _reduced_mass(self):
        """M_z = T^T M T as CSR rows (ptr, col, val; columns ascending, exact zeros left out), accumulated
        block by block (each body's ``mass_blocks``, in order) through the elimination map: no dense T, no
        matrix product, no n x n array (the same sums in the same order on every CPU)."""
        nz = self.n_reduced
        rows, cols, vals = [np.zeros(0, dtype=np.int64)], [np.zeros(0, dtype=np.int64)], [np.zeros(0)]
        for b in self.bodies:
            for local, block in b.mass_blocks():
                z = self.z_index[self.index(b, np.asarray(local))]
                keep = np.flatnonzero(z >= 0)
                r = z[keep]
                rows.append(np.repeat(r, r.size))
                cols.append(np.tile(r, r.size))
                vals.append(np.asarray(block, dtype=float)[np.ix_(keep, keep)].ravel())
        rows, cols, vals = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
        keys, where = distinct(rows * max(1, nz) + cols)
        total = np.zeros(keys.size)
        np.add.at(total, where, vals)            # in block order, as a dense sum would
        nonzero = total != 0.0
        keys, total = keys[nonzero], total[nonzero]
        r = keys // max(1, nz)
        return (np.searchsorted(r, np.arange(nz + 1)).astype(np.int64), (keys % max(1, nz)).astype(np.int64),
                total)

    @property
    def mass(self):
        """The reduced mass M_z, dense (nz x nz; for analysis: formed on first use, O(nz^2) memory)."""
        self.finalize()
        if self._dense_mass is None:
            ptr, col, val = self.mass_csr
            M = np.zeros((self.n_reduced, self.n_reduced))
            M[np.repeat(np.arange(self.n_reduced), np.diff(ptr)), col] = val
            self._dense_mass = M
        return self._dense_mass

    def mass_times(self, v):
        """M_z v, summed over the CSR rows in order."""
        ptr, col, val = self.mass_csr
        out = np.zeros(self.n_reduced)
        np.add.at(out, np.repeat(np.arange(self.n_reduced), np.diff(ptr)), val * np.asarray(v)[col])
        return out

    @property
    def compiled(self) -> CompiledModel:
        """The flat arrays and kernels of the finalized system (built on first use)."""
        if self._model is None:
            self.finalize()
            self._model = CompiledModel(self)
        return self._model

    # ---------------------------------------------------------------- state maps
    def full(self, z):
        """Absolute coordinates q = T z + q_fixed."""
        q = self.q_fixed.copy()
        q[self._free] = z[self._zfree]
        return q

    def full_velocity(self, v):
        qd = np.zeros(self.n_coordinates)
        qd[self._free] = v[self._zfree]
        return qd

    def reduce_vector(self, Q):
        """T^T Q for a vector on the absolute coordinates."""
        return np.bincount(self._zfree, weights=Q[self._free], minlength=self.n_reduced)

    def initial_state(self):
        """(z0, v0): the bodies' reference configuration at rest."""
        self.finalize()
        z = np.zeros(self.n_reduced)
        z[self._zfree] = self.reference_q[self._free]
        return z, np.zeros(self.n_reduced)

    # ---------------------------------------------------------------- forces
    def forces(self, z, v, t, tangent=True):
        """Q_z = T^T (Q_applied - Q_elastic - Q_damping) and, if ``tangent``, K_z = -dQ_z/dz (reduced, dense)."""
        Q, K, _ = self.compiled.forces(z, v, t, tangent)
        return Q, K

    def forces_and_damping(self, z, v, t):
        """(Q_z, K_z, D_z) with D_z = -dQ_z/dz' (the Rayleigh damping matrix; zero without damping)."""
        return self.compiled.forces(z, v, t, True)

    @property
    def damped(self):
        return any(getattr(b, "damping", 0.0) > 0 for b in self.bodies)

    def strain_energy(self, z):
        return self.compiled.strain_energy(z)

    def mechanical_energy(self, z, v):
        """Kinetic plus strain energy (exact potential for conservative formulations)."""
        return 0.5 * v @ self.mass_times(v) + self.strain_energy(z)

    # ---------------------------------------------------------------- constraints (reduced)
    def constraints(self, z, t):
        self.finalize()
        if not self.n_constraints:
            return np.zeros(0)
        return self.compiled.constraint_parts(z, np.zeros_like(z), t)[0]

    def constraint_jacobian(self, z, t):
        self.finalize()
        if not self.n_constraints:
            return np.zeros((0, self.n_reduced))
        return self.compiled.constraint_parts(z, np.zeros_like(z), t)[1]

    def constraint_hessian(self, z, lam, t):
        """d(G^T lam)/dz, reduced."""
        self.finalize()
        if not self.n_constraints:
            return np.zeros((self.n_reduced, self.n_reduced))
        return self.compiled.constraint_parts(z, np.zeros_like(z), t, lam, hessian=True)[2]

    def constraint_time_derivative(self, z, t):
        self.finalize()
        if not self.n_constraints:
            return np.zeros(0)
        return self.compiled.constraint_parts(z, np.zeros_like(z), t)[3]

    def constraint_gamma(self, z, v, t):
        self.finalize()
        if not self.n_constraints:
            return np.zeros(0)
        return self.compiled.constraint_parts(z, v, t, gamma=True)[4]

    def multiplier_index(self, joint):
        self.finalize()
        if id(joint) not in self._lam_slices:
            raise ValueError("the joint has no constraint rows (it is eliminated, or not in this system)")
        return self._lam_slices[id(joint)].start

    def multipliers(self, joint, lam):
        return lam[self._lam_slices[id(joint)]]

    def _augmented_solve(self, z, v, t, top, bottom):
        """Solve [M G^T; G 0] [x; y] = [top; bottom] (ValueError if singular): the compiled band solve the
        native initialisation uses (``native.restart``)."""
        m, nz = self.n_constraints, self.n_reduced
        model = self.compiled
        model.sync(t)
        x = np.empty(nz + m)
        if not augmented_entry(model.F, model.I, model.dyn, np.ascontiguousarray(z, dtype=float), float(t),
                               np.ascontiguousarray(top, dtype=float), np.ascontiguousarray(bottom, dtype=float), x):
            raise ValueError("the mass matrix, augmented with the constraint Jacobian, is singular "
                             "(a body without mass and without a drive?)")
        return x[:nz], x[nz:]

    def accelerations(self, z, v, t, Q=None):
        """Consistent (a, lambda) from [M G^T; G 0] [a; lambda] = [Q; gamma]."""
        if Q is None:
            Q = self.forces(z, v, t, tangent=False)[0]
        return self._augmented_solve(z, v, t, Q, self.constraint_gamma(z, v, t))

    # ---------------------------------------------------------------- drives, outputs
    def input_value(self, name, t):
        """The value of input ``name`` at time t: u + du/dt (t - t_set)."""
        return self.held_inputs.value(name, t)

    def begin_interval(self, t):
        """Start an interval at t (drives take their inputs). True if a prescribed velocity jumps."""
        jumps = [d.begin_interval(t, self) for d in self.drives]
        return any(jumps)

    def project_velocity(self, z, v, t):
        """The velocity after an impulsive change of the velocity constraints at t: the impulse-momentum
        balance [M G^T; G 0] [v+; p] = [M v; -dC/dt] (what a prescribed speed step does to the system)."""
        model = self.compiled
        momentum = np.empty(self.n_reduced)
        mass_times(model.F, model.I, np.ascontiguousarray(v, dtype=float), momentum)
        return self._augmented_solve(z, v, t, momentum, -self.constraint_time_derivative(z, t))[0]

    def _stateful(self):
        """Drives and sampled controllers: the parts of the model with a state of their own."""
        controllers = self._model.controllers if self._model is not None else []
        return list(self.drives) + list(controllers)

    def aux_state(self):
        return tuple(d.get_state() for d in self._stateful())

    def set_aux_state(self, state):
        for d, s in zip(self._stateful(), state):
            d.set_state(s)

    def sample_controllers(self, z, v, lam, t):
        """Sample every control.SpeedControl at (z, v, lam, t) (Python; the compiled step does the same)."""
        from .control import pi_sample
        from .drives import InputSignal
        q, qd = self.full(z), self.full_velocity(v)
        for control in self.compiled.controllers:
            sp = control.setpoint
            r = self.input_value(sp.name, t) if isinstance(sp, InputSignal) else sp(t)
            pi_sample(control.p, float(r), float(control.measured.evaluate(self, q, qd, t, lam)), float(t))

    def _tables(self):
        """The compiled outputs' table (OI, OF) and, for Python outputs, (position, function)."""
        if getattr(self, "_output_tables", None) is None:
            model = self.compiled
            rows, python = [], []
            ni, nf = 0, 0
            for k, (f, _) in enumerate(self._outputs.values()):
                if isinstance(f, Output):
                    code, idx, data = f.compiled(self)
                    law = model.law_number(f.law) if f.law is not None else -1
                    rows.append((code, law, np.asarray(idx, dtype=np.int64), np.asarray(data, dtype=float)))
                else:
                    rows.append((-1, -1, np.zeros(0, dtype=np.int64), np.zeros(0)))
                    python.append((k, f))
            n = len(rows)
            OI = np.zeros(6 * n + sum(r[2].size for r in rows), dtype=np.int64)
            OF = np.zeros(max(1, sum(r[3].size for r in rows)))
            ni, nf = 6 * n, 0
            for k, (code, law, idx, data) in enumerate(rows):
                OI[6 * k:6 * k + 6] = (code, law, ni, idx.size, nf, data.size)
                OI[ni:ni + idx.size] = idx
                OF[nf:nf + data.size] = data
                ni += idx.size
                nf += data.size
            self._output_tables = (OI, OF, python)
        return self._output_tables

    def output_values(self, z, v, t, lam):
        """Every output at (z, v, t, lam), in ``output_names`` order (one compiled call, plus Python outputs)."""
        OI, OF, python = self._tables()
        model = self.compiled
        model.sync()
        out = np.empty(len(self._outputs))
        assembly.outputs(model.F, model.I, model.dyn, OI, OF, np.ascontiguousarray(z, dtype=float),
                         np.ascontiguousarray(v, dtype=float), float(t), np.ascontiguousarray(lam, dtype=float), out)
        if python:
            q, qd = self.full(z), self.full_velocity(v)
            for k, f in python:
                out[k] = float(f(self, q, qd, t, lam))
        return out

    def evaluate_outputs(self, z, v, t, lam):
        return dict(zip(self._outputs, self.output_values(z, v, t, lam).tolist()))

    def evaluate_output(self, spec, q, qd, t, lam):
        """One compiled output at absolute coordinates q, velocities qd (used by ``Output.evaluate``)."""
        code, idx, data = spec.compiled(self)
        model = self.compiled
        model.sync()
        mag = 0.0
        if spec.law is not None:
            mag = model.law_value(spec.law, t)
        from .outputs import output_value
        return float(output_value(code, np.asarray(idx, dtype=np.int64), np.asarray(data, dtype=float),
                                  np.asarray(q, dtype=float), np.asarray(qd, dtype=float),
                                  np.asarray(lam, dtype=float), mag))

    def unwrapped_outputs(self):
        return [name for name, (_, unwrap) in self._outputs.items() if unwrap]

    # ---------------------------------------------------------------- statics and linear analysis
    def solve_static(self, t=0.0, z0=None, tol=1e-11, max_iter=50, load_steps=1):
        """Static equilibrium Q_z(z) = 0 (with constraints) by Newton's method on the analytic tangent,
        applying the loads in ``load_steps`` increments. Returns z; raises RuntimeError on failure."""
        self.finalize()
        z = self.initial_state()[0] if z0 is None else np.array(z0, dtype=float)
        v = np.zeros_like(z)
        m, nz = self.n_constraints, self.n_reduced
        lam = np.zeros(m)
        model = self.compiled
        try:
            for step in range(1, load_steps + 1):
                model.set_load_factor(step / load_steps)
                for _ in range(max_iter):
                    Q, K = self.forces(z, v, t)
                    G = self.constraint_jacobian(z, t)
                    r = np.concatenate([Q - G.T @ lam, -self.constraints(z, t)])
                    A = np.block([[K + self.constraint_hessian(z, lam, t), G.T], [G, np.zeros((m, m))]])
                    dx = np.linalg.solve(A, r)
                    z += dx[:nz]
                    lam += dx[nz:]
                    if np.max(np.abs(dx[:nz])) <= tol * (1.0 + np.max(np.abs(z))):
                        break
                else:
                    raise RuntimeError(f"static Newton iteration did not converge in {max_iter} iterations")
        finally:
            model.set_load_factor(1.0)
        return z

    def natural_frequencies(self, n=None, z=None, t=0.0):
        """Angular frequencies [rad/s] of the system linearised at ``z`` (default: reference), ascending."""
        from scipy.linalg import eigh, null_space
        self.finalize()
        z = self.initial_state()[0] if z is None else z
        K = self.forces(z, np.zeros_like(z), t)[1]
        K = 0.5 * (K + K.T)
        M = self.mass
        if self.n_constraints:
            N = null_space(self.constraint_jacobian(z, t))
            K, M = N.T @ K @ N, N.T @ M @ N
        w2 = eigh(K, M, eigvals_only=True)
        w = np.sqrt(np.clip(w2, 0.0, None))
        return w if n is None else w[:n]
