"""Joints. Linear ones are eliminated once by a constant map (``linear_relations``); the others are
constraints C(q, t) = 0 with Lagrange multipliers (Eq. 54).

A ``Joint`` offers either or both of:
  linear_relations(system) -> list of ("fix", i, value) and ("share", i, j) on absolute coordinates;
  constraint rows (``n_constraints``, each described by ``compiled_rows(system)`` as a kernel code, the
  absolute coordinates it acts on, constant data and a drive law), evaluated by one compiled kernel,
  ``constraint_row``: C, its gradient C_q, its Hessian d2C/dq2 (for d(C_q^T lambda)/dq), dC/dt, and the
  acceleration right-hand side gamma with C_q q'' = gamma.
Indices are absolute system coordinates; ``system.index(body, local)`` gives them.
"""
import math

import numpy as np

from .body import FlexibleBeam, Hub
from .compiled.jit import njit
from .drives import TimeLaw

_TOL = 1e-9

SLOPE_DIRECTION, HUB_CLAMP, PRESCRIBED = range(3)


def _axis_aligned(angle):
    """0 if the slope direction is along +-x, 1 if along +-y, None otherwise."""
    c, s = abs(np.cos(angle)), abs(np.sin(angle))
    if s < 1e-12:
        return 0
    if c < 1e-12:
        return 1
    return None


@njit(refcounts=False)
def constraint_row(code, idx, data, drive, q, qd, g, H):
    """One constraint row of kind ``code`` on the coordinates ``idx``: returns (C, dC/dt, gamma) and
    writes the gradient dC/dq (on idx) into ``g`` and the Hessian d2C/dq2 into ``H``.
    ``drive`` = [theta_p, theta_p', theta_p''] of a rheonomic drive (unused otherwise)."""
    n = idx.shape[0]
    for i in range(n):
        g[i] = 0.0
        for j in range(n):
            H[i, j] = 0.0
    if code == SLOPE_DIRECTION:
        # -sin(a) x' + cos(a) y' = 0: the slope keeps the direction a
        s, c = math.sin(data[0]), math.cos(data[0])
        g[0], g[1] = -s, c
        return -s * q[idx[0]] + c * q[idx[1]], 0.0, 0.0
    if code == HUB_CLAMP:
        # -sin(theta) x' + cos(theta) y' = 0 with the hub angle theta = q[idx[2]]
        xp, yp, th = q[idx[0]], q[idx[1]], q[idx[2]]
        c, s = math.cos(th), math.sin(th)
        g[0], g[1], g[2] = -s, c, -(c * xp + s * yp)
        H[0, 2] = H[2, 0] = -c
        H[1, 2] = H[2, 1] = -s
        H[2, 2] = s * xp - c * yp
        quad = 0.0
        for i in range(3):
            for j in range(3):
                quad += qd[idx[i]] * H[i, j] * qd[idx[j]]
        return -s * xp + c * yp, 0.0, -quad
    # PRESCRIBED: theta - theta_p(t) = 0
    g[0] = 1.0
    return q[idx[0]] - drive[0], -drive[1], drive[2]


class Joint:
    n_constraints = 0

    def linear_relations(self, system):
        return []

    def compiled_rows(self, system):
        """[(code, absolute indices, float data, drive law or None)] for each constraint row."""
        return []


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
        self._i = int(system.index(self.body, self.body.node(self.node))) + 2
        if self._axis is not None:
            rel.append(("fix", self._i + 1 - self._axis, 0.0))  # along x -> y' = 0; along y -> x' = 0
        return rel

    def compiled_rows(self, system):
        if self._axis is not None:
            return []
        return [(SLOPE_DIRECTION, np.array([self._i, self._i + 1]), np.array([self.angle]), None)]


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
        self._i, self._h = int(i) + 2, int(system.index(self.hub, 0))
        q0 = system.reference_q
        return [("fix", i, q0[i]), ("fix", i + 1, q0[i + 1])]

    def compiled_rows(self, system):
        return [(HUB_CLAMP, np.array([self._i, self._i + 1, self._h]), np.zeros(0), None)]


class PrescribedRotation(Joint):
    """Rheonomic drive of a hub: C = theta - theta_p(t) = 0, with theta_p from ``drive`` (e.g. Eq. 56).

    Together with ``HubClamp`` this prescribes the rotation of a clamped root. Its multiplier is minus the
    torque the drive applies to the hub (``System.multipliers``).
    """

    n_constraints = 1

    def __init__(self, hub, drive):
        if not isinstance(hub, Hub):
            raise ValueError(f"hub must be a Hub, got {type(hub).__name__}")
        if not isinstance(drive, TimeLaw):
            raise ValueError(f"drive must be a TimeLaw (e.g. SpinUpProfile, HeldSpeedDrive), got {type(drive).__name__}")
        self.hub, self.drive = hub, drive

    def linear_relations(self, system):
        self._h = int(system.index(self.hub, 0))
        return []

    def compiled_rows(self, system):
        return [(PRESCRIBED, np.array([self._h]), np.zeros(0), self.drive)]
