"""Applied loads Q_a (Eq. 52): point forces, nodal torques, gravity and hub torques.

A magnitude is a number, a function of time, a ``TimeLaw`` or a string naming a system input
(``drives.as_law``). Each load is data (the absolute coordinates it acts on, constant vectors, its
laws) and one compiled kernel, ``load_force``, shared by the system assembly, the compiled time step and
``Load.force`` below: it writes the generalised force on those coordinates and, for loads that depend on
them, dQ/dq.
"""
import numpy as np

from .body import FlexibleBeam, Hub
from .compiled.jit import njit
from .drives import as_law

POINT_FORCE, NODAL_TORQUE, CONSTANT_VECTOR, HUB_TORQUE = range(4)


@njit(refcounts=False)
def load_force(code, idx, data, m0, m1, q, f, k, tangent):
    """Generalised force ``f`` on the coordinates ``idx`` (and dQ/dq on them in ``k`` if ``tangent``)
    of a load of kind ``code`` with constant ``data`` and magnitudes m0, m1 at the current time."""
    n = idx.shape[0]
    if tangent:
        for i in range(n):
            for j in range(n):
                k[i, j] = 0.0
    if code == POINT_FORCE:
        # Q = S(xi)^T F (Eq. 1), data = n(xi), the scalar shape row
        for a in range(n // 2):
            f[2 * a] = data[a] * m0
            f[2 * a + 1] = data[a] * m1
    elif code == NODAL_TORQUE:
        # T about Z through the slope angle theta = atan2(y', x'): Q = T (-y', x') / (x'^2 + y'^2)
        xp, yp = q[idx[0]], q[idx[1]]
        s2 = xp * xp + yp * yp
        f[0] = -m0 * yp / s2
        f[1] = m0 * xp / s2
        if tangent:
            s4 = s2 * s2
            k[0, 0] = m0 * 2.0 * xp * yp / s4
            k[0, 1] = m0 * (-1.0 / s2 + 2.0 * yp * yp / s4)
            k[1, 0] = m0 * (1.0 / s2 - 2.0 * xp * xp / s4)
            k[1, 1] = -m0 * 2.0 * xp * yp / s4
    elif code == CONSTANT_VECTOR:
        for i in range(n):
            f[i] = data[i]
    else:  # HUB_TORQUE
        f[0] = m0


class Load:
    """Base: ``bind(system)`` resolves indices; ``force(q, t, inputs)`` -> (indices, Q on them)."""
    state_dependent = False
    code = -1

    def laws(self):
        """The magnitudes' ``TimeLaw`` objects (at most two)."""
        return []

    def inputs_used(self):
        return [law.name for law in self.laws() if hasattr(law, "name")]

    def bind(self, system):
        self._idx, self._data = self.compiled_data(system)

    def compiled_data(self, system):
        """(absolute indices, constant float data) for the kernel."""
        raise NotImplementedError

    def force(self, q, t, inputs):
        """(indices, Q) at time t with ``inputs`` (a dict of input values, held)."""
        values = [self._magnitude(law, t, inputs) for law in self.laws()] + [0.0, 0.0]
        idx = np.asarray(self._idx, dtype=np.int64)
        f = np.zeros(idx.size)
        qq = np.zeros(int(idx.max()) + 1 if idx.size else 0) if q is None else np.asarray(q, dtype=float)
        load_force(self.code, idx, np.asarray(self._data, dtype=float), values[0], values[1], qq, f,
                   np.zeros((1, 1)), False)
        return idx, f

    def stiffness(self, q, t, inputs):
        """(indices, dQ/dq on them), or None for loads that do not depend on q."""
        if not self.state_dependent:
            return None
        values = [self._magnitude(law, t, inputs) for law in self.laws()] + [0.0, 0.0]
        idx = np.asarray(self._idx, dtype=np.int64)
        f, k = np.zeros(idx.size), np.zeros((idx.size, idx.size))
        load_force(self.code, idx, np.asarray(self._data, dtype=float), values[0], values[1],
                   np.asarray(q, dtype=float), f, k, True)
        return idx, k

    @staticmethod
    def _magnitude(law, t, inputs):
        if hasattr(law, "name"):
            return float(inputs[law.name])
        return law(t)


class PointForce(Load):
    """Force (fx, fy) in global axes at arc length ``x`` of ``body``: Q = S(xi)^T F (Eq. 1).

    ``fx``, ``fy`` are magnitudes (number, function of t, TimeLaw, or input name)."""
    code = POINT_FORCE

    def __init__(self, body, x, fx=0.0, fy=0.0):
        if not isinstance(body, FlexibleBeam):
            raise ValueError(f"body must be a FlexibleBeam, got {type(body).__name__}")
        self.body, self.x = body, float(x)
        self.fx, self.fy = as_law(fx), as_law(fy)
        j, xi = body.locate(self.x)
        self._row = body.element.scalar_shape([xi])[0]
        self._local = body.element_dofs[j]

    def laws(self):
        return [self.fx, self.fy]

    def compiled_data(self, system):
        return system.index(self.body, self._local), self._row


class NodalTorque(Load):
    """Torque T about Z at ``node``, applied through the slope angle theta = atan2(y', x'):
    Q = T d theta / d e = T (-y', x') / (x'^2 + y'^2) on the slope coordinates."""
    state_dependent = True
    code = NODAL_TORQUE

    def __init__(self, body, node, torque):
        if not isinstance(body, FlexibleBeam):
            raise ValueError(f"body must be a FlexibleBeam, got {type(body).__name__}")
        body.node(node)
        self.body, self.node, self.torque = body, node, as_law(torque)

    def laws(self):
        return [self.torque]

    def compiled_data(self, system):
        i = int(system.index(self.body, self.body.node(self.node))) + 2
        return np.array([i, i + 1]), np.zeros(0)


class Gravity(Load):
    """Uniform gravity g = (gx, gy) [m/s^2] on every flexible beam: Q = rho A int S^T g dx."""
    code = CONSTANT_VECTOR

    def __init__(self, g=(0.0, -9.81)):
        self.g = np.asarray(g, dtype=float)

    def compiled_data(self, system):
        Q = np.zeros(system.n_coordinates)
        for body in system.bodies:
            if isinstance(body, FlexibleBeam):
                i = system.index(body, np.arange(body.n_coordinates))
                Q[i] += body.distributed_load_vector(body.density * body.area * self.g)
        idx = np.flatnonzero(Q)
        return idx, Q[idx]


class HubTorque(Load):
    """Torque on a ``Hub``'s angle coordinate."""
    code = HUB_TORQUE

    def __init__(self, hub, torque):
        if not isinstance(hub, Hub):
            raise ValueError(f"hub must be a Hub, got {type(hub).__name__}")
        self.hub, self.torque = hub, as_law(torque)

    def laws(self):
        return [self.torque]

    def compiled_data(self, system):
        return np.array([int(system.index(self.hub, 0))]), np.zeros(0)
