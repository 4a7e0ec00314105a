"""Output signals of a system: what the command line, the studies and the FMUs read after each step.

An output is data (``compiled(system)``: a kernel code, absolute coordinates, constant floats) and one
compiled kernel, ``output_value``, evaluated after every ``Simulation.advance_to`` for all outputs at once.
A plain Python function ``f(system, q, qdot, t, lam)`` is accepted by ``System.add_output`` too
(evaluated in Python, slower).

    Coordinate(body, local, offset)   q of a body coordinate, plus offset (positions, the hub angle)
    Velocity(body, local)             its time derivative
    SlopeAngle(beam, node)            direction of the slope dr/dx at a node, atan2(y', x')
    SlopeRate(beam, node)             its rate (x' y'' - y' x'')/(x'^2 + y'^2) (dots: time derivatives)
    ChordDeflection(beam, x)          deflection of the point at arc length x from the chord through the
                                      beam's end nodes (Fig. 8, 9)
    ChordAngle(a, node_a, b, node_b)  direction from one node's position to another's
    HubFrame(hub, beam, x, axis)      position of a beam point in the frame turning with the hub (Fig. 4, 5)
    PointPosition(beam, x, axis)      global x or y of a beam point (Eq. 1)
    Multiplier(joint, scale)          scale * lambda of a joint's constraint (e.g. minus a drive torque)
    Magnitude(law or input name)      the value of a time law or of an input
    ErrorEstimate(source, data)       the run-time error estimate of another output (``error_estimate``):
                                      0 here, set by the native step from its estimate block
"""
import math

import numpy as np

from .body import FlexibleBeam, Hub
from .compiled.jit import njit
from .drives import as_law

COORDINATE, VELOCITY, SLOPE_ANGLE, SLOPE_RATE, CHORD_DEFLECTION, CHORD_ANGLE, HUB_FRAME, POINT, MULTIPLIER, \
    MAGNITUDE, ERROR_ESTIMATE = range(11)


@njit
def _point(idx, start, row, q):
    """r = S(xi) e (Eq. 1) for the element coordinates q[idx[start:]] and shape row ``row``."""
    rx = 0.0
    ry = 0.0
    for a in range(row.shape[0]):
        rx += row[a] * q[idx[start + 2 * a]]
        ry += row[a] * q[idx[start + 2 * a + 1]]
    return rx, ry


@njit
def output_value(code, idx, data, q, qd, lam, magnitude):
    """The value of one output of kind ``code`` (``magnitude``: the law value, for MAGNITUDE)."""
    if code == COORDINATE:
        return q[idx[0]] + data[0]
    if code == VELOCITY:
        return qd[idx[0]]
    if code == SLOPE_ANGLE:
        return math.atan2(q[idx[0] + 1], q[idx[0]])
    if code == SLOPE_RATE:
        xp, yp = q[idx[0]], q[idx[0] + 1]
        return (xp * qd[idx[0] + 1] - yp * qd[idx[0]]) / (xp * xp + yp * yp)
    if code == CHORD_DEFLECTION:
        ax, ay = q[idx[0]], q[idx[0] + 1]
        dx, dy = q[idx[1]] - ax, q[idx[1] + 1] - ay
        rx, ry = _point(idx, 2, data, q)
        return ((rx - ax) * -dy + (ry - ay) * dx) / math.sqrt(dx * dx + dy * dy)
    if code == CHORD_ANGLE:
        return math.atan2(q[idx[1] + 1] - q[idx[0] + 1], q[idx[1]] - q[idx[0]])
    if code == HUB_FRAME:
        th = q[idx[0]]
        c, s = math.cos(th), math.sin(th)
        rx, ry = _point(idx, 1, data[2:], q)
        if data[0] == 0.0:
            return rx * c + ry * s + data[1]
        return -rx * s + ry * c + data[1]
    if code == POINT:
        rx, ry = _point(idx, 0, data[1:], q)
        return rx if data[0] == 0.0 else ry
    if code == MULTIPLIER:
        return data[0] * lam[idx[0]]
    return magnitude


def _axis(axis):
    if axis in ("x", 0, "longitudinal"):
        return 0.0
    if axis in ("y", 1, "transverse"):
        return 1.0
    raise ValueError(f"axis must be 'x'/'longitudinal' or 'y'/'transverse', got {axis!r}")


class Output:
    """Base: ``compiled(system) -> (code, absolute indices, float data)``; ``law`` for MAGNITUDE."""
    law = None

    def compiled(self, system):
        raise NotImplementedError

    def evaluate(self, system, q, qd, t, lam):
        return system.evaluate_output(self, q, qd, t, lam)


def _beam_point(system, beam, x):
    if not isinstance(beam, FlexibleBeam):
        raise ValueError(f"body must be a FlexibleBeam, got {type(beam).__name__}")
    j, xi = beam.locate(float(x))
    return system.index(beam, beam.element_dofs[j]), beam.element.scalar_shape([xi])[0]


class Coordinate(Output):
    def __init__(self, body, local, offset=0.0):
        self.body, self.local, self.offset = body, int(local), float(offset)

    def compiled(self, system):
        return COORDINATE, np.array([int(system.index(self.body, self.local))]), np.array([self.offset])


class Velocity(Output):
    def __init__(self, body, local):
        self.body, self.local = body, int(local)

    def compiled(self, system):
        return VELOCITY, np.array([int(system.index(self.body, self.local))]), np.zeros(0)


class SlopeAngle(Output):
    code = SLOPE_ANGLE

    def __init__(self, beam, node):
        beam.node(node)
        self.beam, self.node = beam, node

    def compiled(self, system):
        return self.code, np.array([int(system.index(self.beam, self.beam.node(self.node))) + 2]), np.zeros(0)


class SlopeRate(SlopeAngle):
    code = SLOPE_RATE


class ChordDeflection(Output):
    def __init__(self, beam, x):
        beam.locate(float(x))
        self.beam, self.x = beam, float(x)

    def compiled(self, system):
        b = self.beam
        dofs, row = _beam_point(system, b, self.x)
        ends = [int(system.index(b, b.node(0))), int(system.index(b, b.node(-1)))]
        return CHORD_DEFLECTION, np.concatenate([ends, dofs]).astype(np.int64), row


class ChordAngle(Output):
    def __init__(self, body_a, node_a, body_b, node_b):
        body_a.node(node_a)
        body_b.node(node_b)
        self.a, self.na, self.b, self.nb = body_a, node_a, body_b, node_b

    def compiled(self, system):
        return CHORD_ANGLE, np.array([int(system.index(self.a, self.a.node(self.na))),
                                      int(system.index(self.b, self.b.node(self.nb)))]), np.zeros(0)


class HubFrame(Output):
    def __init__(self, hub, beam, x, axis, offset=0.0):
        if not isinstance(hub, Hub):
            raise ValueError(f"hub must be a Hub, got {type(hub).__name__}")
        beam.locate(float(x))
        self.hub, self.beam, self.x, self.axis, self.offset = hub, beam, float(x), _axis(axis), float(offset)

    def compiled(self, system):
        dofs, row = _beam_point(system, self.beam, self.x)
        return (HUB_FRAME, np.concatenate([[int(system.index(self.hub, 0))], dofs]).astype(np.int64),
                np.concatenate([[self.axis, self.offset], row]))


class PointPosition(Output):
    def __init__(self, beam, x, axis):
        beam.locate(float(x))
        self.beam, self.x, self.axis = beam, float(x), _axis(axis)

    def compiled(self, system):
        dofs, row = _beam_point(system, self.beam, self.x)
        return POINT, dofs.astype(np.int64), np.concatenate([[self.axis], row])


class Multiplier(Output):
    def __init__(self, joint, scale=1.0, row=0):
        self.joint, self.scale, self.row = joint, float(scale), int(row)

    def compiled(self, system):
        k = system.multiplier_index(self.joint) + self.row
        return MULTIPLIER, np.array([k]), np.array([self.scale])


class Magnitude(Output):
    def __init__(self, source):
        self.law = as_law(source)

    def compiled(self, system):
        return MAGNITUDE, np.zeros(0, dtype=np.int64), np.zeros(0)


class ErrorEstimate(Output):
    """The estimate of output ``source``'s relative error (``error_estimate.add_estimate_output``): its row
    holds the index of ``source`` among the outputs and the estimate's constants ``data``
    (``error_estimate.D_*``); the native step computes it after the other outputs."""

    def __init__(self, source, data):
        self.source, self.data = source, np.asarray(data, dtype=float)

    def compiled(self, system):
        names = system.output_names
        if self.source not in names or names.index(self.source) > names.index(self._name(system)):
            raise ValueError(f"an error estimate's source must be an output declared before it, got {self.source!r}")
        return ERROR_ESTIMATE, np.array([names.index(self.source)]), self.data.copy()

    def _name(self, system):
        return next(n for n, (f, _) in system._outputs.items() if f is self)


def shape_points(length, n):
    """The arc lengths of ``n`` >= 2 material points equally spaced along an undeformed beam of ``length``,
    both ends included: length * (k / (n - 1)), so that the middle point of an odd n is exactly 0.5 * length
    (the midpoint outputs') and the last is exactly ``length``."""
    if not (isinstance(n, (int, np.integer)) and n >= 2):
        raise ValueError(f"shape_points must be an integer >= 2, got {n!r}")
    return [length * (k / (n - 1)) for k in range(n)]
