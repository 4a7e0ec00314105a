"""Bodies: a flexible beam (a chain of equal CMS-ANCF elements sharing nodes) and a rigid hub.

Body coordinate layout (library order): the 4 coordinates [x, y, x', y'] of each of the
``n_elements + 1`` nodes, then the 2k mode coordinates of each element. Element j uses nodes j, j + 1
and its own modes; ``element_dofs`` maps element coordinates to body coordinates. Assembly of the
element matrices over shared nodes is the finite-element assembly of Eq. 53.
"""
import numpy as np

from .element import BeamElement, _check_positive
from .forces import formulation as formulation_class
from .mass import element_matrices
from .portable_math import cos, sin


class Body:
    """Anything with coordinates and a constant mass matrix."""
    name: str
    n_coordinates: int

    def mass_matrix(self) -> np.ndarray:  # pragma: no cover - contract
        raise NotImplementedError

    def reference_coordinates(self) -> np.ndarray:  # pragma: no cover - contract
        raise NotImplementedError

    def mass_blocks(self):
        """The mass matrix as blocks [(body coordinates, square matrix on them), ...] whose sum (in this
        order) is ``mass_matrix()``: what a system assembles its reduced mass from."""
        return [(np.arange(self.n_coordinates), self.mass_matrix())]


class FlexibleBeam(Body):
    """A straight beam of ``length`` divided into ``n_elements`` elements with ``n_modes`` modes each.

    Material and section: ``youngs_modulus`` E, ``area`` A, ``second_moment`` I, ``density`` rho.
    ``formulation`` names the elastic-force model (see ``ancf_model.forces.FORMULATIONS``). The beam
    starts unstrained at ``origin`` along ``angle``. ``damping`` is the stiffness-proportional (Rayleigh)
    coefficient beta [s] of structural damping: element force -beta K_e(e) e', so that a mode of
    angular frequency w has the damping ratio beta w / 2 (0: undamped, the paper's model).
    """

    def __init__(self, name, length, n_elements, n_modes, youngs_modulus, area, second_moment, density,
                 formulation="cma_average_strain", origin=(0.0, 0.0), angle=0.0, damping=0.0):
        try:
            if isinstance(damping, bool) or not isinstance(damping, (int, float, np.integer, np.floating)) \
                    or not np.isfinite(damping) or damping < 0:
                raise ValueError(f"damping must be a finite number >= 0 [s], got {damping!r}")
            for pname, value in (("length", length), ("youngs_modulus", youngs_modulus), ("area", area),
                                 ("second_moment", second_moment), ("density", density)):
                _check_positive(pname, value)
            if not isinstance(n_elements, (int, np.integer)) or n_elements < 1:
                raise ValueError(f"n_elements must be an integer >= 1, got {n_elements!r}")
            self.element = BeamElement(float(length) / int(n_elements), n_modes)
        except ValueError as exc:
            raise ValueError(f"body {name!r}: {exc}") from None
        self.name = name
        self.damping = float(damping)
        self.length = float(length)
        self.n_elements = int(n_elements)
        self.n_modes = self.element.n_modes
        self.youngs_modulus, self.area, self.second_moment, self.density = youngs_modulus, area, second_moment, density
        self.origin = np.asarray(origin, dtype=float)
        self.angle = float(angle)
        self.force_model = formulation_class(formulation)(self.element, youngs_modulus, area, second_moment)
        self.formulation = self.force_model.name
        self.n_nodes = self.n_elements + 1
        k2 = 2 * self.n_modes
        self.n_coordinates = 4 * self.n_nodes + k2 * self.n_elements
        j = np.arange(self.n_elements)[:, None]
        nodal = 4 * j + np.arange(8)[None, :]
        modal = 4 * self.n_nodes + k2 * j + np.arange(k2)[None, :]
        self.element_dofs = np.hstack([nodal, modal]).astype(int)

    def node(self, node: int) -> int:
        """Offset of node ``node`` (negative counts from the end) in the body coordinates."""
        if not -self.n_nodes <= node < self.n_nodes:
            raise ValueError(f"node must be in {-self.n_nodes}..{self.n_nodes - 1} for body {self.name!r}, got {node}")
        return 4 * (node % self.n_nodes)

    def element_coordinates(self, q_body) -> np.ndarray:
        return np.asarray(q_body)[self.element_dofs]

    def reference_coordinates(self) -> np.ndarray:
        t = np.array([cos(self.angle), sin(self.angle)])
        q = np.zeros(self.n_coordinates)
        for n in range(self.n_nodes):
            q[4 * n:4 * n + 2] = self.origin + n * self.element.length * t
            q[4 * n + 2:4 * n + 4] = t
        return q

    def mass_matrix(self) -> np.ndarray:
        M = np.zeros((self.n_coordinates, self.n_coordinates))
        for dofs, Me in self.mass_blocks():
            M[np.ix_(dofs, dofs)] += Me
        return M

    def mass_blocks(self):
        """The element mass matrices (Eq. 7), one block per element on its coordinates."""
        Me = element_matrices(self.element.length, self.n_modes).mass_matrix(self.density * self.area)
        return [(dofs, Me) for dofs in self.element_dofs]

    def locate(self, x: float):
        """(element, xi) of the material point at arc length ``x`` (0 <= x <= length) of the undeformed beam."""
        if not 0.0 <= x <= self.length:
            raise ValueError(f"x must be in 0..{self.length} for body {self.name!r}, got {x}")
        j = min(int(x / self.element.length), self.n_elements - 1)
        return j, x / self.element.length - j

    def position(self, q_body, x: float) -> np.ndarray:
        """r at arc length x of the undeformed beam (Eq. 1)."""
        j, xi = self.locate(x)
        return self.element.position(np.asarray(q_body)[self.element_dofs[j]], [xi])[0]

    def gradient(self, q_body, x) -> np.ndarray:
        """dr/dx along the beam at the arc lengths ``x`` (array), shape (len(x), 2)."""
        out = []
        for xx in np.atleast_1d(x):
            j, xi = self.locate(float(xx))
            out.append(self.element.gradient(np.asarray(q_body)[self.element_dofs[j]], [xi])[0])
        return np.array(out)

    def distributed_load_vector(self, force_per_length) -> np.ndarray:
        """Generalised force of a constant force per unit length f: sum_j l_j int S^T f d xi (gravity)."""
        s = element_matrices(self.element.length, self.n_modes).shape_integral
        Qe = self.element.length * np.kron(s, np.asarray(force_per_length, dtype=float))
        Q = np.zeros(self.n_coordinates)
        for dofs in self.element_dofs:
            Q[dofs] += Qe
        return Q

    def strain_energy(self, q_body) -> float:
        return float(np.sum(self.force_model.strain_energy(self.element_coordinates(q_body))))


class Hub(Body):
    """A rigid hub turning about the global Z axis: one coordinate, its angle, with ``inertia`` [kg m^2].

    ``inertia`` may be 0 when the hub angle is prescribed by a joint.
    """

    def __init__(self, name="hub", inertia=0.0, angle=0.0):
        if not np.isfinite(inertia) or inertia < 0:
            raise ValueError(f"inertia must be a finite number >= 0, got {inertia!r}")
        self.name, self.inertia, self.angle = name, float(inertia), float(angle)
        self.n_coordinates = 1

    def mass_matrix(self):
        return np.array([[self.inertia]])

    def reference_coordinates(self):
        return np.array([self.angle])
