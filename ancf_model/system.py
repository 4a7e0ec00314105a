"""The multibody system: bodies, joints and loads, reduced to  M z'' + G^T lambda = Q(z, t),  C(z, t) = 0.

Absolute coordinates q (Eq. 53) are the bodies' coordinates one after another. Linear joints are
eliminated once: every absolute coordinate is either fixed or equal to one reduced coordinate,
q = T z + q_fixed with a constant 0/1 matrix T, so the reduced mass M_z = T^T M T is constant and
symmetric. The remaining joints are constraints with Lagrange multipliers (Eq. 54). Elastic forces are
assembled over elements straight into the reduced vector and matrix (no dense matrix of the whole
mechanism is formed in the hot loop).
"""
from dataclasses import dataclass

import numpy as np

from .body import FlexibleBeam


@dataclass(frozen=True)
class Signal:
    name: str
    unit: str
    description: str


class System:
    """Collects bodies, joints, loads, inputs and outputs. ``finalize()`` (called on first use) builds
    the elimination map; after that the topology is frozen."""

    def __init__(self, name="system"):
        self.name = name
        self.bodies, self.joints, self.loads = [], [], []
        self.inputs = {}            # input name -> current value
        self.input_signals, self.output_signals = {}, {}
        self._outputs = {}
        self.drives = []
        self._final = False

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
        self.inputs[name] = float(default)
        self.input_signals[name] = Signal(name, unit, description)

    def add_output(self, name, function, unit="", description="", unwrap=False):
        """``function(system, q, qdot, t, lam) -> float``; ``unwrap`` marks an angle to be made continuous."""
        self._outputs[name] = (function, unwrap)
        self.output_signals[name] = Signal(name, unit, description)

    @property
    def input_names(self):
        return tuple(self.inputs)

    @property
    def output_names(self):
        return tuple(self._outputs)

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
        z_index = -np.ones(nq, dtype=int)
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
        T = np.zeros((nq, nz))
        T[self._free, self._zfree] = 1.0
        self.T = T
        M = np.zeros((nq, nq))
        for b in self.bodies:
            i = self.index(b, np.arange(b.n_coordinates))
            M[np.ix_(i, i)] = b.mass_matrix()
        self.mass_full = M
        self.mass = T.T @ M @ T
        self.constraint_joints = [j for j in self.joints if j.n_constraints > 0]
        self.n_constraints = sum(j.n_constraints for j in self.constraint_joints)
        self._lam_slices, k = {}, 0
        for j in self.constraint_joints:
            self._lam_slices[id(j)] = slice(k, k + j.n_constraints)
            k += j.n_constraints
        # element -> reduced maps for assembly by bincount; eliminated coordinates go to a dummy last bin
        self._beams = []
        qi, ki = [], []
        for b in self.bodies:
            if not isinstance(b, FlexibleBeam):
                continue
            zmap = z_index[self.index(b, b.element_dofs)]           # (n_el, ndof)
            valid = zmap >= 0
            pair = valid[:, :, None] & valid[:, None, :]
            self._beams.append((b, self.index(b, b.element_dofs)))
            qi.append(np.where(valid, zmap, nz).ravel())
            ki.append(np.where(pair, zmap[:, :, None] * nz + zmap[:, None, :], nz * nz).ravel())
        self._q_assembly = np.concatenate(qi) if qi else np.zeros(0, int)
        self._k_assembly = np.concatenate(ki) if ki else np.zeros(0, int)
        self._bind_loads()
        self.length_scale = max([b.length for b in self.bodies if isinstance(b, FlexibleBeam)] or [1.0])
        self._final = True
        return self

    def _bind_loads(self):
        self._load_maps = []
        for load in self.loads:
            load.bind(self)
            idx = np.asarray(load._idx)
            zi = self.z_index[idx]
            ok = zi >= 0
            self._load_maps.append((load, zi[ok], ok, len(set(zi[ok])) == int(ok.sum())))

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
        """Q_z = T^T (Q_applied - Q_elastic) and, if ``tangent``, K_z = -dQ_z/dz (reduced, dense)."""
        q = self.full(z)
        nz = self.n_reduced
        parts = [b.force_model.force_and_tangent(q[idx], tangent) for b, idx in self._beams]
        if len(parts) == 1:
            Qw = parts[0][0].ravel()
            Kw = parts[0][1].ravel() if tangent else None
        else:
            Qw = np.concatenate([p[0].ravel() for p in parts])
            Kw = np.concatenate([p[1].ravel() for p in parts]) if tangent else None
        Q = -np.bincount(self._q_assembly, weights=Qw, minlength=nz + 1)[:nz]
        K = np.bincount(self._k_assembly, weights=Kw, minlength=nz * nz + 1)[:nz * nz].reshape(nz, nz) if tangent else None
        for load, zi, ok, unique in self._load_maps:
            f = load.force(q, t, self.inputs)[1]
            if unique:
                Q[zi] += f[ok]
            else:
                Q += np.bincount(zi, weights=f[ok], minlength=nz)
            if tangent and load.state_dependent:
                stiffness = load.stiffness(q, t, self.inputs)
                if stiffness is not None:
                    np.add.at(K, np.ix_(zi, zi), -stiffness[1][np.ix_(ok, ok)])  # zi may repeat
        return Q, K

    def strain_energy(self, z):
        q = self.full(z)
        return sum(b.strain_energy(q[self.index(b, np.arange(b.n_coordinates))])
                   for b in self.bodies if isinstance(b, FlexibleBeam))

    def mechanical_energy(self, z, v):
        """Kinetic plus strain energy (exact potential for conservative formulations)."""
        return 0.5 * v @ self.mass @ v + self.strain_energy(z)

    # ---------------------------------------------------------------- constraints (reduced)
    def constraints(self, z, t):
        q = self.full(z)
        if not self.n_constraints:
            return np.zeros(0)
        return np.concatenate([j.residual(q, t) for j in self.constraint_joints])

    def constraint_jacobian(self, z, t):
        q = self.full(z)
        if not self.n_constraints:
            return np.zeros((0, self.n_reduced))
        return np.vstack([j.jacobian(q, t) for j in self.constraint_joints]) @ self.T

    def constraint_hessian(self, z, lam, t):
        """d(G^T lam)/dz, reduced."""
        q = self.full(z)
        H = np.zeros((self.n_coordinates, self.n_coordinates))
        for j in self.constraint_joints:
            H += j.multiplier_hessian(q, lam[self._lam_slices[id(j)]], t)
        return self.T.T @ H @ self.T

    def constraint_time_derivative(self, z, t):
        q = self.full(z)
        if not self.n_constraints:
            return np.zeros(0)
        return np.concatenate([j.time_derivative(q, t) for j in self.constraint_joints])

    def constraint_gamma(self, z, v, t):
        q, qd = self.full(z), self.full_velocity(v)
        if not self.n_constraints:
            return np.zeros(0)
        return np.concatenate([j.gamma(q, qd, t) for j in self.constraint_joints])

    def multipliers(self, joint, lam):
        return lam[self._lam_slices[id(joint)]]

    def accelerations(self, z, v, t, Q=None):
        """Consistent (a, lambda) from [M G^T; G 0] [a; lambda] = [Q; gamma]."""
        if Q is None:
            Q = self.forces(z, v, t, tangent=False)[0]
        m = self.n_constraints
        if not m:
            return np.linalg.solve(self.mass, Q), np.zeros(0)
        G = self.constraint_jacobian(z, t)
        A = np.block([[self.mass, G.T], [G, np.zeros((m, m))]])
        x = np.linalg.solve(A, np.concatenate([Q, self.constraint_gamma(z, v, t)]))
        return x[:self.n_reduced], x[self.n_reduced:]

    # ---------------------------------------------------------------- drives, outputs
    def begin_interval(self, t):
        """Start an interval at t (drives take their held inputs). True if a prescribed velocity jumps."""
        jumps = [d.begin_interval(t, self.inputs) for d in self.drives]
        return any(jumps)

    def project_velocity(self, z, v, t):
        """The velocity after an impulsive change of the velocity constraints at t: the impulse-momentum
        balance [M G^T; G 0] [v+; p] = [M v; -dC/dt] (what a prescribed speed step does to the system)."""
        m, nz = self.n_constraints, self.n_reduced
        G = self.constraint_jacobian(z, t)
        A = np.block([[self.mass, G.T], [G, np.zeros((m, m))]])
        rhs = np.concatenate([self.mass @ v, -self.constraint_time_derivative(z, t)])
        return np.linalg.solve(A, rhs)[:nz]

    def aux_state(self):
        return tuple(d.get_state() for d in self.drives)

    def set_aux_state(self, state):
        for d, s in zip(self.drives, state):
            d.set_state(s)

    def evaluate_outputs(self, z, v, t, lam):
        q, qd = self.full(z), self.full_velocity(v)
        return {name: float(f(self, q, qd, t, lam)) for name, (f, _) in self._outputs.items()}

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
        saved = dict(self.inputs)
        maps = self._load_maps
        try:
            for step in range(1, load_steps + 1):
                factor = step / load_steps
                self._load_maps = [(_Scaled(l, factor), zi, ok, u) for l, zi, ok, u in maps]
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
            self._load_maps = maps
            self.inputs.update(saved)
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


class _Scaled:
    """A load with its generalised force scaled (for load stepping in statics)."""

    def __init__(self, load, factor):
        self.load, self.factor = load, factor
        self.state_dependent = load.state_dependent

    def force(self, q, t, inputs):
        i, f = self.load.force(q, t, inputs)
        return i, self.factor * f

    def stiffness(self, q, t, inputs):
        s = self.load.stiffness(q, t, inputs)
        return None if s is None else (s[0], self.factor * s[1])
