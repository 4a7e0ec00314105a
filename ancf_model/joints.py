"""Joints. Linear ones are eliminated once by a constant map (``linear_relations``); the others are
constraints C(q, t) = 0 with Lagrange multipliers (Eq. 54).

A ``Joint`` offers either or both of:
  linear_relations(system) -> list of ("fix", i, value) and ("share", i, j) on absolute coordinates;
  n_constraints rows C(q, t), their Jacobian C_q, d(C_q^T lambda)/dq, dC/dt and the acceleration
  right-hand side gamma with C_q q'' = gamma.
Indices are absolute system coordinates; ``system.index(body, local)`` gives them.
"""
import numpy as np

from .body import FlexibleBeam, Hub

_TOL = 1e-9


def _axis_aligned(angle):
    """0 if the slope direction is along +-x, 1 if along +-y, None otherwise."""
    c, s = abs(np.cos(angle)), abs(np.sin(angle))
    if s < 1e-12:
        return 0
    if c < 1e-12:
        return 1
    return None


class Joint:
    n_constraints = 0

    def linear_relations(self, system):
        return []

    def residual(self, q, t):
        return np.zeros(0)

    def jacobian(self, q, t):
        """C_q, shape (n_constraints, n_q)."""
        raise NotImplementedError

    def multiplier_hessian(self, q, lam, t):
        """d(C_q^T lam)/dq, shape (n_q, n_q)."""
        raise NotImplementedError

    def time_derivative(self, q, t):
        """dC/dt at fixed q."""
        return np.zeros(self.n_constraints)

    def gamma(self, q, v, t):
        """gamma with C_q q'' = gamma (the acceleration-level right-hand side)."""
        raise NotImplementedError


def _check_beam(body, node):
    if not isinstance(body, FlexibleBeam):
        raise ValueError(f"body must be a FlexibleBeam, got {type(body).__name__}")
    body.node(node)


class Pin(Joint):
    """Ground pin: the position of ``node`` is fixed at ``point`` (default: where it starts)."""

    def __init__(self, body, node, point=None):
        _check_beam(body, node)
        self.body, self.node, self.point = body, node, point

    def linear_relations(self, system):
        i = system.index(self.body, self.body.node(self.node))
        q0 = system.reference_q
        point = q0[i:i + 2] if self.point is None else np.asarray(self.point, dtype=float)
        if np.linalg.norm(point - q0[i:i + 2]) > _TOL * max(1.0, np.linalg.norm(point)):
            raise ValueError(f"point {tuple(point)} does not match node {self.node} of body {self.body.name!r} "
                             f"at {tuple(q0[i:i + 2])}: mismatched joint nodes")
        return [("fix", i, point[0]), ("fix", i + 1, point[1])]


class Clamp(Pin):
    """Clamp: position fixed and the slope direction fixed at ``angle`` (default: the initial direction).

    For axis-aligned directions the perpendicular slope component is fixed (linear, eliminated);
    otherwise it is the constraint -sin(angle) x' + cos(angle) y' = 0 with a multiplier.
    """

    def __init__(self, body, node, point=None, angle=None):
        super().__init__(body, node, point)
        self.angle = body.angle if angle is None else float(angle)
        self._axis = _axis_aligned(self.angle)
        self.n_constraints = 0 if self._axis is not None else 1

    def linear_relations(self, system):
        rel = super().linear_relations(system)
        self._i = system.index(self.body, self.body.node(self.node)) + 2
        if self._axis is not None:
            rel.append(("fix", self._i + 1 - self._axis, 0.0))  # along x -> y' = 0; along y -> x' = 0
        return rel

    def residual(self, q, t):
        return np.array([-np.sin(self.angle) * q[self._i] + np.cos(self.angle) * q[self._i + 1]])

    def jacobian(self, q, t):
        G = np.zeros((1, q.size))
        G[0, self._i:self._i + 2] = -np.sin(self.angle), np.cos(self.angle)
        return G

    def multiplier_hessian(self, q, lam, t):
        return np.zeros((q.size, q.size))

    def gamma(self, q, v, t):
        return np.zeros(1)


class Revolute(Joint):
    """Revolute joint: node ``node_a`` of ``body_a`` and ``node_b`` of ``body_b`` share their position."""

    def __init__(self, body_a, node_a, body_b, node_b):
        _check_beam(body_a, node_a)
        _check_beam(body_b, node_b)
        self.a, self.na, self.b, self.nb = body_a, node_a, body_b, node_b

    def linear_relations(self, system):
        ia = system.index(self.a, self.a.node(self.na))
        ib = system.index(self.b, self.b.node(self.nb))
        q0 = system.reference_q
        if np.linalg.norm(q0[ia:ia + 2] - q0[ib:ib + 2]) > _TOL * max(1.0, np.linalg.norm(q0[ia:ia + 2])):
            raise ValueError(f"node {self.na} of {self.a.name!r} at {tuple(q0[ia:ia + 2])} and node {self.nb} of "
                             f"{self.b.name!r} at {tuple(q0[ib:ib + 2])} do not coincide: mismatched joint nodes")
        return [("share", ia, ib), ("share", ia + 1, ib + 1)]


class Slider(Joint):
    """Slider: ``node`` moves along a line parallel to ``axis`` ("x" or "y") through its start point."""

    def __init__(self, body, node, axis="x"):
        _check_beam(body, node)
        if axis not in ("x", "y"):
            raise ValueError(f"axis must be 'x' or 'y', got {axis!r}")
        self.body, self.node, self.axis = body, node, axis

    def linear_relations(self, system):
        i = system.index(self.body, self.body.node(self.node))
        fixed = i + 1 if self.axis == "x" else i
        return [("fix", fixed, system.reference_q[fixed])]


class HubClamp(Joint):
    """Clamps ``node`` of ``body`` to a ``Hub`` at the hub's centre: position fixed (eliminated), and the
    slope direction turned with the hub angle theta: C = -sin(theta) x' + cos(theta) y' = 0."""

    n_constraints = 1

    def __init__(self, hub, body, node):
        if not isinstance(hub, Hub):
            raise ValueError(f"hub must be a Hub, got {type(hub).__name__}")
        _check_beam(body, node)
        self.hub, self.body, self.node = hub, body, node

    def linear_relations(self, system):
        i = system.index(self.body, self.body.node(self.node))
        self._i, self._h = i + 2, system.index(self.hub, 0)
        q0 = system.reference_q
        return [("fix", i, q0[i]), ("fix", i + 1, q0[i + 1])]

    def _parts(self, q):
        th = q[self._h]
        return np.cos(th), np.sin(th), q[self._i], q[self._i + 1]

    def residual(self, q, t):
        c, s, xp, yp = self._parts(q)
        return np.array([-s * xp + c * yp])

    def jacobian(self, q, t):
        c, s, xp, yp = self._parts(q)
        G = np.zeros((1, q.size))
        G[0, self._i:self._i + 2] = -s, c
        G[0, self._h] = -(c * xp + s * yp)
        return G

    def _hessian(self, q):
        c, s, xp, yp = self._parts(q)
        H = np.zeros((q.size, q.size))
        i, h = self._i, self._h
        H[i, h] = H[h, i] = -c
        H[i + 1, h] = H[h, i + 1] = -s
        H[h, h] = s * xp - c * yp
        return H

    def multiplier_hessian(self, q, lam, t):
        return lam[0] * self._hessian(q)

    def gamma(self, q, v, t):
        return np.array([-v @ self._hessian(q) @ v])


class PrescribedRotation(Joint):
    """Rheonomic drive of a hub: C = theta - theta_p(t) = 0, with theta_p from ``drive`` (e.g. Eq. 56).

    Together with ``HubClamp`` this prescribes the rotation of a clamped root. Its multiplier is minus the
    torque the drive applies to the hub (``System.multipliers``).
    """

    n_constraints = 1

    def __init__(self, hub, drive):
        if not isinstance(hub, Hub):
            raise ValueError(f"hub must be a Hub, got {type(hub).__name__}")
        self.hub, self.drive = hub, drive

    def linear_relations(self, system):
        self._h = system.index(self.hub, 0)
        return []

    def residual(self, q, t):
        return np.array([q[self._h] - self.drive.angle(t)])

    def jacobian(self, q, t):
        G = np.zeros((1, q.size))
        G[0, self._h] = 1.0
        return G

    def multiplier_hessian(self, q, lam, t):
        return np.zeros((q.size, q.size))

    def time_derivative(self, q, t):
        return np.array([-self.drive.speed(t)])

    def gamma(self, q, v, t):
        return np.array([self.drive.accel(t)])
