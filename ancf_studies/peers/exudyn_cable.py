"""The exudyn peer: the library's mechanisms built from exudyn's ``ObjectANCFCable2D``, solved by exudyn's
implicit generalised-alpha solver, with the library's parameters and output definitions.

What the peer is
  ``ObjectANCFCable2D`` is the conventional planar ANCF cable (Gerstmayr & Irschik): two nodes of type
  ``NodePoint2DSlope1`` (position r and slope r' = dr/dx, 4 coordinates each), the same cubic Hermite
  interpolation as the paper's Eq. 1-5 with k = 0 (no mode coordinates, Eq. 12-14), the axial strain
  |r'| - 1 and the material measure of curvature K = e3 . (r' x r'') / |r'|^2 (exudyn's documentation),
  Gauss-integrated with 5 points for the axial part and 3 for bending (``useReducedOrderIntegration = 0``).
  It is frame-free, like our Model C, whose curvature divides by |r'|^3; for the small strains of these
  mechanisms all of them converge to the same solution as our Models D and E.

Solver
  ``exudyn.MainSolverImplicitSecondOrder``: generalised-alpha for the index-3 equations (Arnold-Bruls),
  fixed step h (``adaptiveStep`` off by default, so that a failing step is reported rather than halved),
  spectral radius ``rho_inf`` (exudyn's default 0.9, which is also ours), modified Newton
  (``useModifiedNewton``: the Jacobian is kept while the iteration contracts) with exudyn's relative
  tolerance 1e-8 and an absolute one scaled to the mechanism's loads (``NEWTON_TOLERANCE``), initial
  accelerations computed. Constraints carry Lagrange multipliers (exudyn does not eliminate them);
  exudyn's dense LU (``EXUdense``) by default, Eigen's sparse LU with ``linear_solver="sparse"``.

What counts in the peer's time (``info["wall_time"]``; ``info["cpu_time"]``: the CPU time of the calling
thread over the same call, which the work-precision study uses)
  The wall time of ``solver.SolveSystem(mbs, settings)`` only: solver initialisation (allocation, the
  initial accelerations), every step (predictor, residuals, Jacobians, factorisations, Newton
  iterations), the calls of the time-dependent user functions (the crank torque, the prescribed hub
  angle, the tip force) at every residual evaluation, and the sensor recording every ``dt_out``.
  Not counted: building the model, ``mbs.Assemble()``, reading the sensors and computing the outputs
  from them in numpy afterwards. With ``symbolic=False`` the user functions are Python functions (a
  Python call from C++ per residual); with ``symbolic=True`` (the default) they are exudyn symbolic user
  functions (``exudyn.symbolic``): the same formula recorded once as an expression tree and evaluated in
  C++ without entering Python.

The exudyn module
  exudyn ships two compiled modules: ``exudynCPP`` (range checks) and ``exudynCPPfast`` (no range checks,
  AVX2). Which one is loaded is fixed at the first ``import exudyn`` of the process. ``load_exudyn(fast)``
  chooses it if exudyn is not imported yet; ``info["exudyn_module"]`` says which one ran.

Each model function returns ``(result, info)``: ``result`` a structured array with field ``t`` and the
outputs (the library's names and definitions, ``PEER_OUTPUTS``), ``info`` a dict (status, wall time,
steps, Newton iterations and Jacobians, coordinates, settings). A failed solve returns the outputs up to
the failure and ``info["status"] = "failed: ..."``; it raises nothing.
"""
import inspect
import sys
import time

import numpy as np

from ancf_model.drives import SpinUpProfile, cantilever_tip_force, crank_torque_law
from ancf_model.mechanisms.cantilever import cantilever as _library_cantilever
from ancf_model.mechanisms.slider_crank import slider_crank as _library_slider_crank
from ancf_model.mechanisms.spin_up import SPIN_UP_CASES
from ancf_model.results import structured

#: outputs of each peer model: the library's names and definitions
PEER_OUTPUTS = {
    "slider-crank": ("rod_midpoint_deflection", "crank_angle", "crank_speed", "slider_position", "slider_velocity"),
    "spin-up": ("tip_transverse_deflection", "tip_longitudinal_deflection", "midpoint_transverse_deflection",
                "hub_angle", "hub_speed", "hub_drive_torque"),
    "cantilever": ("tip_x", "tip_y", "tip_deflection", "tip_axial_displacement", "tip_slope_angle", "tip_force"),
}


#: ``newton_tolerance`` (default): exudyn's relative Newton tolerance, and its absolute tolerance as the same
#: fraction of the mechanism's characteristic force (exudyn's residual is in force units): crank torque /
#: crank length, the tip force F0, the spin-up's centrifugal root force rho A ws^2 L^2 / 2. exudyn's default
#: absolute tolerance, 1e-10 N whatever the problem, lies below the round-off floor of the residual of the
#: spin-up (about 2e-7 N at 16 elements) and of the 80-element cantilever (about 2e-10 N), where every Newton
#: iteration then stalls; 1e-8 of the load is above those floors and far below the discretisation errors
#: (``benchmarks/peer.py --agreement`` compares with full Newton; 10x tighter already stalls on the floor for
#: the slider-crank and the 80-element cantilever). ``relative_tolerance`` / ``absolute_tolerance`` set
#: either one explicitly.
NEWTON_TOLERANCE = 1e-8


class ExudynUnavailable(ImportError):
    """exudyn is not installed (``pip install -e ".[peers]"``)."""


def exudyn_available():
    """True if exudyn can be imported."""
    try:
        load_exudyn()
    except ExudynUnavailable:
        return False
    return True


def load_exudyn(fast=None):
    """Import exudyn lazily and return the module.

    ``fast``: True selects the compiled module without range checks (``exudynCPPfast``), False the default
    one, None leaves exudyn's own choice (``sys.exudynFast`` or the ``EXUDYN_MODULE`` variable). It only
    takes effect at the first import in the process; ``info["exudyn_module"]`` reports what ran.
    """
    if sys.modules.get("exudyn") is not None:
        return sys.modules["exudyn"]
    missing = object()
    previous = getattr(sys, "exudynFast", missing)
    if fast is not None:
        sys.exudynFast = bool(fast)
    try:
        import exudyn
    except ImportError as exc:
        raise ExudynUnavailable(f"exudyn is not installed ({exc}); install the extra: pip install -e \".[peers]\"") \
            from exc
    finally:
        if fast is not None:
            if previous is missing:
                del sys.exudynFast
            else:
                sys.exudynFast = previous
    return exudyn


def _library_defaults(function, *names):
    """The library mechanism's default parameter values: one source for the peer and the library."""
    params = inspect.signature(function).parameters
    return {name: params[name].default for name in names}


# exudyn 1.12 renamed several item parameters; the old names are accepted (deprecated) by later versions
_OLD_NAMES = {"length": "physicsLength", "massPerLength": "physicsMassPerLength",
              "bendingStiffness": "physicsBendingStiffness", "axialStiffness": "physicsAxialStiffness",
              "mass": "physicsMass", "inertia": "physicsInertia", "factor1": "factorValue1"}


def _item(cls, **kwargs):
    """An exudyn item with the parameter names of the installed version."""
    accepted = inspect.signature(cls.__init__).parameters
    return cls(**{(_OLD_NAMES[k] if k not in accepted and k in _OLD_NAMES else k): v for k, v in kwargs.items()})


def _set(settings, value, *paths):
    """Set the first existing dotted attribute path of the simulation settings (new names first)."""
    for path in paths:
        *parents, last = path.split(".")
        obj = settings
        try:
            for p in parents:
                obj = getattr(obj, p)
            if hasattr(obj, last):
                setattr(obj, last, value)
                return
        except AttributeError:
            continue
    raise AttributeError(f"none of {paths} exists in this exudyn's SimulationSettings")


class _Model:
    """An exudyn system under construction: ground, cable chains, coordinate constraints, sensors, and the
    time-dependent user functions (Python or symbolic)."""

    def __init__(self, symbolic=True, fast=None):
        self.exu = exu = load_exudyn(fast)
        from exudyn import itemInterface as ii
        self.ii = ii
        self.symbolic = bool(symbolic)
        self.SC = exu.SystemContainer()
        self.mbs = self.SC.AddSystem()
        self.ground = self.mbs.AddObject(ii.ObjectGround(referencePosition=[0.0, 0.0, 0.0]))
        gnode = self.mbs.AddNode(ii.NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
        self.ground_coordinate = self.mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=gnode, coordinate=0))
        self.reference = {}           # node -> reference coordinates
        self.sensors = {}
        self._keep = []               # symbolic functions hold their expression trees: keep them alive

    # ------------------------------------------------------------------------------------------ items
    def cable(self, start, length, n_elements, EA, EI, rhoA):
        """A straight chain of ``n_elements`` equal ANCF cables from ``start`` along +x (Eq. 1-5, k = 0).
        Returns (nodes, elements, element length)."""
        ii, mbs = self.ii, self.mbs
        le = length / n_elements
        nodes = []
        for k in range(n_elements + 1):
            ref = [start[0] + k * le, start[1], 1.0, 0.0]
            node = mbs.AddNode(ii.NodePoint2DSlope1(referenceCoordinates=ref))
            self.reference[int(node)] = np.array(ref)
            nodes.append(node)
        elements = [mbs.AddObject(_item(ii.ObjectANCFCable2D, nodeNumbers=[nodes[k], nodes[k + 1]], length=le,
                                        massPerLength=rhoA, bendingStiffness=EI, axialStiffness=EA,
                                        useReducedOrderIntegration=0))
                    for k in range(n_elements)]
        return nodes, elements, le

    def coordinate(self, node, i):
        return self.mbs.AddMarker(self.ii.MarkerNodeCoordinate(nodeNumber=node, coordinate=i))

    def fix(self, node, i):
        """Coordinate i of the node keeps its reference value (a linear constraint with a multiplier)."""
        return self.mbs.AddObject(self.ii.ObjectConnectorCoordinate(
            markerNumbers=[self.ground_coordinate, self.coordinate(node, i)]))

    def tie(self, node_a, node_b, i):
        """Coordinate i of two nodes with the same reference value move together (a revolute joint for i = 0, 1)."""
        return self.mbs.AddObject(self.ii.ObjectConnectorCoordinate(
            markerNumbers=[self.coordinate(node_a, i), self.coordinate(node_b, i)]))

    def sensor_node(self, name, node, variable):
        self.sensors[name] = self.mbs.AddSensor(self.ii.SensorNode(
            nodeNumber=node, storeInternal=True, writeToFile=False,
            outputVariableType=getattr(self.exu.OutputVariableType, variable)))

    def sensor_point(self, name, nodes, elements, le, x, variable="Position"):
        """Sensor at arc length x of a chain: the node there, or the point inside its element."""
        k = int(round(x / le))
        if abs(x - k * le) <= 1e-12 * max(le, 1.0):
            return self.sensor_node(name, nodes[k], variable)
        e = min(int(x // le), len(elements) - 1)
        self.sensors[name] = self.mbs.AddSensor(self.ii.SensorBody(
            bodyNumber=elements[e], localPosition=[x - e * le, 0.0, 0.0], storeInternal=True, writeToFile=False,
            outputVariableType=getattr(self.exu.OutputVariableType, variable)))

    def sensor_object(self, name, item, variable):
        self.sensors[name] = self.mbs.AddSensor(self.ii.SensorObject(
            objectNumber=item, storeInternal=True, writeToFile=False,
            outputVariableType=getattr(self.exu.OutputVariableType, variable)))

    def user_function(self, item, name, python_function, symbolic_function):
        """Attach a time-dependent user function to an item: the Python function, or (``symbolic``) the
        symbolic one, recorded once by exudyn and evaluated in C++."""
        mbs = self.mbs
        setter = mbs.SetLoadParameter if item.GetTypeString() == "LoadIndex" else mbs.SetObjectParameter
        if self.symbolic:
            from exudyn.advancedUtilities import CreateSymbolicUserFunction
            try:
                function = CreateSymbolicUserFunction(mbs, symbolic_function, name, item)
            except RuntimeError as exc:    # exudyn < 1.13 has no symbolic LoadTorqueVector user function
                raise RuntimeError(f"exudyn {self.exu.__version__} has no symbolic {name} for this item "
                                   f"(the crank torque needs exudyn >= 1.13); use symbolic=False") from exc
            self._keep.append(function)
        else:
            function = python_function
        setter(item, name, function)

    def data(self, name):
        return np.asarray(self.mbs.GetSensorStoredData(self.sensors[name]))

    # ------------------------------------------------------------------------------------------ solve
    def settings(self, h, t_end, rho_inf, dt_out, modified_newton=True, relative_tolerance=None,
                 absolute_tolerance=None, adaptive_step=False, linear_solver="dense"):
        exu = self.exu
        n_steps = int(round(t_end / h))
        if n_steps < 1 or abs(n_steps * h - t_end) > 1e-9 * t_end:
            raise ValueError(f"t_end = {t_end} must be a whole number of steps h = {h}")
        if abs(dt_out / h - round(dt_out / h)) > 1e-9 * dt_out / h:
            # exudyn's sensors record at the first step at or after each multiple of dt_out: off the output grid
            raise ValueError(f"dt_out = {dt_out} must be a whole number of steps h = {h}")
        s = exu.SimulationSettings()
        ti = s.timeIntegration
        ti.numberOfSteps = n_steps
        ti.endTime = t_end
        ti.verboseMode = 0
        ti.adaptiveStep = bool(adaptive_step)
        ti.generalizedAlpha.spectralRadius = rho_inf
        ti.newton.useModifiedNewton = bool(modified_newton)
        if relative_tolerance is not None:
            ti.newton.relativeTolerance = relative_tolerance
        if absolute_tolerance is not None:
            ti.newton.absoluteTolerance = absolute_tolerance
        _set(s, False, "solution.file.write", "solutionSettings.writeSolutionToFile")
        _set(s, dt_out, "solution.sensors.writePeriod", "solutionSettings.sensorsWritePeriod")
        _set(s, False, "show.computationTime", "displayComputationTime")
        _set(s, False, "show.statistics", "displayStatistics")
        _set(s, {"dense": exu.LinearSolverType.EXUdense, "sparse": exu.LinearSolverType.EigenSparse}[linear_solver],
             "linearSolver.solverType", "linearSolverType")
        self._settings = s
        self._solver_options = dict(h=h, t_end=t_end, rho_inf=rho_inf, dt_out=dt_out, steps_planned=n_steps,
                                    modified_newton=bool(modified_newton),
                                    relative_tolerance=ti.newton.relativeTolerance,
                                    absolute_tolerance=ti.newton.absoluteTolerance,
                                    adaptive_step=bool(adaptive_step), linear_solver=linear_solver)
        return s

    def solve(self):
        """Assemble, then time only ``SolveSystem``. Returns info (status, wall time, counters, settings)."""
        exu, mbs = self.exu, self.mbs
        mbs.Assemble()
        solver = exu.MainSolverImplicitSecondOrder()
        status = "ok"
        start, cpu_start = time.perf_counter(), time.thread_time()
        try:
            ok = solver.SolveSystem(mbs, self._settings)
        except Exception as exc:             # exudyn raises on some failures (singular matrix, ...)
            ok, status = False, f"failed: {type(exc).__name__}: {exc}"
        wall, cpu = time.perf_counter() - start, time.thread_time() - cpu_start
        if not ok and status == "ok":
            status = f"failed: {solver.GetErrorString() or 'SolveSystem returned False'}"
        it = solver.it
        return dict(status=status, wall_time=wall, cpu_time=cpu, steps=max(int(it.currentStepIndex) - 1, 0),  # index of the next step
                    newton_iterations=int(it.newtonStepsCount), jacobians=int(it.newtonJacobiCount),
                    t_reached=float(it.currentTime),
                    ode2_coordinates=int(solver.GetODE2size()), algebraic_equations=int(solver.GetAEsize()),
                    user_functions="symbolic" if self.symbolic else "python",
                    exudyn_version=exu.__version__,
                    exudyn_module=getattr(exu, "_compiledModuleName", "unknown"),
                    **self._solver_options)

    def times(self):
        """The recorded output times (every sensor records at the same instants)."""
        return self.data(next(iter(self.sensors)))[:, 0]


def _result(names, t, columns):
    return structured(("t",) + tuple(names), np.column_stack([t] + [columns[n] for n in names]))


def _chord_deflection(ra, rb, rm):
    """Transverse deflection of rm from the chord ra-rb (``models.transverse_deflection``)."""
    d = rb - ra
    n = np.column_stack([-d[:, 1], d[:, 0]]) / np.hypot(d[:, 0], d[:, 1])[:, None]
    return np.einsum("ij,ij->i", rm - ra, n)


# ---------------------------------------------------------------------------------------------- models
_SC = _library_defaults(_library_slider_crank, "crank_length", "rod_length", "area", "second_moment", "density",
                        "E_crank", "E_rod")


def slider_crank(crank_elements=2, rod_elements=16, h=5e-5, t_end=1.6, rho_inf=0.9, dt_out=0.005, symbolic=True,
                 fast=None, torque_amplitude=0.01, torque_tau=0.167, torque_off=0.7, modified_newton=True,
                 newton_tolerance=NEWTON_TOLERANCE, relative_tolerance=None, absolute_tolerance=None,
                 adaptive_step=False, linear_solver="dense", **params):
    """The flexible slider-crank (the paper's Fig. 8; ``mechanisms.slider_crank``) in exudyn.

    Parameters as the library's (``params`` overrides crank_length, rod_length, area, second_moment,
    density, E_crank, E_rod). Built as:
      * crank and rod: straight chains of ``ObjectANCFCable2D`` along +x, at rest;
      * ground pin: the crank's first node position fixed (two ``CoordinateConstraint`` to ground);
      * crank-rod revolute: the x and y coordinates of the crank's last node and the rod's first node tied
        (two ``CoordinateConstraint``; the slopes stay independent);
      * massless slider on the x axis: the y coordinate of the rod's last node fixed;
      * crank torque M(t) = amplitude (1 - exp(-t/tau)) for t <= t_off, 0 after: a ``LoadTorqueVector`` on a
        ``MarkerNodeRigid`` of the crank's first node, with a load-vector user function. exudyn applies a
        torque on a slope node through its angular-velocity Jacobian, (-y', x') / |r'|^2 on the slope
        coordinates (exudyn's documentation of ObjectANCFCable2D), which is the library's ``NodalTorque``.
    Outputs (the library's): rod_midpoint_deflection (transverse deflection of the rod's arc-length
    midpoint from the chord through the rod's end nodes), crank_angle (direction of the crank slope at the
    ground pin, unwrapped), crank_speed, slider_position, slider_velocity.
    """
    p = {**_SC, **params}
    m = _Model(symbolic, fast)
    ii, mbs = m.ii, m.mbs
    A, I, rho = p["area"], p["second_moment"], p["density"]
    cn, _, _ = m.cable((0.0, 0.0), p["crank_length"], crank_elements, p["E_crank"] * A, p["E_crank"] * I, rho * A)
    rn, re, rle = m.cable((p["crank_length"], 0.0), p["rod_length"], rod_elements, p["E_rod"] * A, p["E_rod"] * I,
                          rho * A)
    m.fix(cn[0], 0)
    m.fix(cn[0], 1)
    m.tie(cn[-1], rn[0], 0)
    m.tie(cn[-1], rn[0], 1)
    m.fix(rn[-1], 1)

    law = crank_torque_law(torque_amplitude, torque_tau, torque_off)
    esym = m.exu.symbolic if symbolic else None

    def torque_python(mbs, t, loadVector):
        return [0.0, 0.0, law(t)]

    def torque_symbolic(mbs, t, loadVector):
        return [0.0, 0.0, esym.IfThenElse(t <= torque_off, torque_amplitude * (1.0 - esym.exp(-t / torque_tau)),
                                          esym.Real(0.0))]

    marker = mbs.AddMarker(ii.MarkerNodeRigid(nodeNumber=cn[0]))
    load = mbs.AddLoad(ii.LoadTorqueVector(markerNumber=marker, loadVector=[0.0, 0.0, 1.0]))
    m.user_function(load, "loadVectorUserFunction", torque_python, torque_symbolic)

    m.sensor_node("crank", cn[0], "Coordinates")
    m.sensor_node("crank_t", cn[0], "Coordinates_t")
    m.sensor_node("rod_a", rn[0], "Position")
    m.sensor_node("rod_b", rn[-1], "Position")
    m.sensor_node("rod_b_t", rn[-1], "Velocity")
    m.sensor_point("rod_mid", rn, re, rle, 0.5 * p["rod_length"])
    relative_tolerance = newton_tolerance if relative_tolerance is None else relative_tolerance
    if absolute_tolerance is None:
        absolute_tolerance = newton_tolerance * abs(torque_amplitude) / p["crank_length"]
    m.settings(h, t_end, rho_inf, dt_out, modified_newton, relative_tolerance, absolute_tolerance, adaptive_step,
               linear_solver)
    info = m.solve()
    info.update(mechanism="slider-crank", crank_elements=crank_elements, rod_elements=rod_elements)

    t = m.times()
    slope = m.data("crank")[:, 3:5] + m.reference[int(cn[0])][2:4]
    slope_t = m.data("crank_t")[:, 3:5]
    ra, rb, rm = (m.data(k)[:, 1:3] for k in ("rod_a", "rod_b", "rod_mid"))
    cols = dict(rod_midpoint_deflection=_chord_deflection(ra, rb, rm),
                crank_angle=np.unwrap(np.arctan2(slope[:, 1], slope[:, 0])),
                crank_speed=(slope[:, 0] * slope_t[:, 1] - slope[:, 1] * slope_t[:, 0]) / np.sum(slope**2, axis=1),
                slider_position=rb[:, 0], slider_velocity=m.data("rod_b_t")[:, 1])
    return _result(PEER_OUTPUTS["slider-crank"], t, cols), info


def spin_up(case="simo", elements=8, h=1e-3, t_end=30.0, rho_inf=0.9, dt_out=0.05, symbolic=True, fast=None,
            hub_inertia=1.0, omega_s=None, T_s=None, modified_newton=True, newton_tolerance=NEWTON_TOLERANCE,
            relative_tolerance=None, absolute_tolerance=None, adaptive_step=False, linear_solver="dense"):
    """The spin-up of a beam clamped to a hub with a prescribed angle (the paper's Fig. 4, 5;
    ``mechanisms.spin_up``, drive "profile") in exudyn. ``case``: "simo" (Simo & Vu-Quoc) or "wu" (Wu &
    Haug), with the library's parameters (``SPIN_UP_CASES``).

    Built as (exudyn's own pattern for a cable on a driven rigid body):
      * the hub: a ``NodeRigidBody2D`` + ``ObjectRigidBody2D`` (mass 1, inertia ``hub_inertia``) at the
        origin, its x and y fixed (``CoordinateConstraint``), its angle prescribed by a ``CoordinateConstraint``
        with an offset user function theta_p(t) = Eq. 56:
        ws/Ts (t^2/2 + (Ts/2pi)^2 (cos(2 pi t/Ts) - 1)) for t < Ts, ws (t - Ts/2) after;
      * the beam: a chain of ``ObjectANCFCable2D`` along +x; its root node's position fixed at the hub
        centre (two ``CoordinateConstraint``) and its slope direction clamped to the hub by an
        ``ObjectJointGeneric`` between a ``MarkerNodeRigid`` of the root node and a ``MarkerBodyRigid`` of the
        hub, constraining the rotation about z only. That is the library's ``HubClamp``: the slope direction
        turns with the hub, its magnitude (the axial strain at the root) stays free.
    Outputs (the library's, in the hub frame of the hub's angle coordinate): tip_transverse_deflection,
    tip_longitudinal_deflection (tip x in the hub frame minus L), midpoint_transverse_deflection,
    hub_angle, hub_speed, hub_drive_torque (the torque the drive applies: minus the multiplier of the
    prescribed-angle constraint, as in the library).
    """
    if case not in SPIN_UP_CASES:
        raise ValueError(f"case must be one of {sorted(SPIN_UP_CASES)}, got {case!r}")
    p = dict(SPIN_UP_CASES[case])
    ws = p["omega_s"] if omega_s is None else float(omega_s)
    Ts = p["T_s"] if T_s is None else float(T_s)
    L = p["length"]
    m = _Model(symbolic, fast)
    ii, mbs = m.ii, m.mbs
    hub_node = mbs.AddNode(ii.NodeRigidBody2D(referenceCoordinates=[0.0, 0.0, 0.0]))
    hub = mbs.AddObject(_item(ii.ObjectRigidBody2D, nodeNumber=hub_node, mass=1.0, inertia=hub_inertia))
    m.fix(hub_node, 0)
    m.fix(hub_node, 1)
    drive = m.fix(hub_node, 2)
    profile = SpinUpProfile(ws, Ts)
    esym = m.exu.symbolic if symbolic else None

    def angle_python(mbs, t, itemNumber, lOffset):
        return profile.angle(t)

    def angle_symbolic(mbs, t, itemNumber, lOffset):
        c = (Ts / (2 * np.pi)) ** 2
        return esym.IfThenElse(t < Ts, ws / Ts * (0.5 * t * t + c * (esym.cos(2 * np.pi / Ts * t) - 1.0)),
                               ws * (t - 0.5 * Ts))

    m.user_function(drive, "offsetUserFunction", angle_python, angle_symbolic)

    E, A, I, rho = p["E"], p["area"], p["second_moment"], p["density"]
    nodes, els, le = m.cable((0.0, 0.0), L, elements, E * A, E * I, rho * A)
    m.fix(nodes[0], 0)
    m.fix(nodes[0], 1)
    mroot = mbs.AddMarker(ii.MarkerNodeRigid(nodeNumber=nodes[0]))
    mhub = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=hub, localPosition=[0.0, 0.0, 0.0]))
    mbs.AddObject(ii.ObjectJointGeneric(markerNumbers=[mroot, mhub], constrainedAxes=[0, 0, 0, 0, 0, 1]))

    m.sensor_node("hub", hub_node, "Coordinates")
    m.sensor_node("hub_t", hub_node, "Coordinates_t")
    m.sensor_node("tip", nodes[-1], "Position")
    m.sensor_point("mid", nodes, els, le, 0.5 * L)
    m.sensor_object("drive", drive, "Force")
    relative_tolerance = newton_tolerance if relative_tolerance is None else relative_tolerance
    if absolute_tolerance is None:         # the centrifugal force at the root at full speed
        absolute_tolerance = newton_tolerance * 0.5 * rho * A * ws * ws * L * L
    m.settings(h, t_end, rho_inf, dt_out, modified_newton, relative_tolerance, absolute_tolerance, adaptive_step,
               linear_solver)
    info = m.solve()
    info.update(mechanism=f"spin-up-{case}", elements=elements)

    t = m.times()
    th = m.data("hub")[:, 3]
    c, s = np.cos(th), np.sin(th)
    tip, mid = m.data("tip")[:, 1:3], m.data("mid")[:, 1:3]
    cols = dict(tip_transverse_deflection=-tip[:, 0] * s + tip[:, 1] * c,
                tip_longitudinal_deflection=tip[:, 0] * c + tip[:, 1] * s - L,
                midpoint_transverse_deflection=-mid[:, 0] * s + mid[:, 1] * c,
                hub_angle=th, hub_speed=m.data("hub_t")[:, 3], hub_drive_torque=-m.data("drive")[:, 1])
    return _result(PEER_OUTPUTS["spin-up"], t, cols), info


_CANT = _library_defaults(_library_cantilever, "length", "area", "second_moment", "density", "E", "F0", "direction")


def _cantilever_model(elements, symbolic, fast, force_python, force_symbolic, p):
    m = _Model(symbolic, fast)
    ii, mbs = m.ii, m.mbs
    L, A, I, E, rho = p["length"], p["area"], p["second_moment"], p["E"], p["density"]
    nodes, els, le = m.cable((0.0, 0.0), L, elements, E * A, E * I, rho * A)
    for i in (0, 1, 3):               # root position and the slope's y component: the library's Clamp
        m.fix(nodes[0], i)
    marker = mbs.AddMarker(ii.MarkerNodePosition(nodeNumber=nodes[-1]))
    load = mbs.AddLoad(ii.LoadForceVector(markerNumber=marker, loadVector=[0.0, 1.0, 0.0]))
    if force_python is not None:
        m.user_function(load, "loadVectorUserFunction", force_python, force_symbolic)
    m.sensor_node("tip", nodes[-1], "Coordinates")
    return m, nodes, load


def cantilever(elements=30, h=5e-3, t_end=14.0, rho_inf=0.9, dt_out=0.05, symbolic=True, fast=None,
               modified_newton=True, newton_tolerance=NEWTON_TOLERANCE, relative_tolerance=None,
               absolute_tolerance=None, adaptive_step=False, linear_solver="dense", **params):
    """The flexible cantilever under the Eq. 57 tip force (the paper's Fig. 6, 7; ``mechanisms.cantilever``)
    in exudyn, with the library's parameters (``params`` overrides length, area, second_moment, density, E,
    F0, direction).

    Built as: a chain of ``ObjectANCFCable2D`` along +x; the root clamped by fixing its x, y and the y
    component of its slope (``CoordinateConstraint``; the library's ``Clamp``); a dead tip force
    F(t) = direction F0/2 (1 - cos(pi t)) for t < 1 s, direction F0 after (Eq. 57; down by default), a
    ``LoadForceVector`` on the tip node with a load-vector user function; no gravity.
    Outputs (the library's): tip_x, tip_y, tip_deflection (= tip_y), tip_axial_displacement,
    tip_slope_angle (unwrapped), tip_force.
    """
    p = {**_CANT, **params}
    F0, direction = p["F0"], p["direction"]
    law = cantilever_tip_force(F0)
    m_ = {}

    def force_python(mbs, t, loadVector):
        return [0.0, direction * law(t), 0.0]

    def force_symbolic(mbs, t, loadVector):
        esym = m_["esym"]
        f = esym.IfThenElse(t < 1.0, 0.5 * F0 * (1.0 - esym.cos(np.pi * t)), esym.Real(F0))
        return [0.0, direction * f, 0.0]

    if symbolic:
        m_["esym"] = load_exudyn(fast).symbolic
    m, nodes, _ = _cantilever_model(elements, symbolic, fast, force_python, force_symbolic, p)
    relative_tolerance = newton_tolerance if relative_tolerance is None else relative_tolerance
    if absolute_tolerance is None:
        absolute_tolerance = newton_tolerance * abs(F0)
    m.settings(h, t_end, rho_inf, dt_out, modified_newton, relative_tolerance, absolute_tolerance, adaptive_step,
               linear_solver)
    info = m.solve()
    info.update(mechanism="cantilever", elements=elements)
    t = m.times()
    q = m.data("tip")[:, 1:5] + m.reference[int(nodes[-1])]
    cols = dict(tip_x=q[:, 0], tip_y=q[:, 1], tip_deflection=q[:, 1], tip_axial_displacement=q[:, 0] - p["length"],
                tip_slope_angle=np.unwrap(np.arctan2(q[:, 3], q[:, 2])),
                tip_force=np.array([direction * law(tk) for tk in t]))
    return _result(PEER_OUTPUTS["cantilever"], t, cols), info


def cantilever_static(elements=8, force=-1e-4, fast=None, **params):
    """Static tip position of the exudyn cantilever under a constant dead tip force ``force`` [N] (global
    y; negative = down), by exudyn's static Newton solver (``MainSolverStatic``, one load step).
    Returns dict(tip_x, tip_y, tip_slope_angle, status)."""
    p = {**_CANT, **params}
    m, nodes, load = _cantilever_model(elements, False, fast, None, None, p)
    m.mbs.SetLoadParameter(load, "loadVector", [0.0, float(force), 0.0])
    m.mbs.Assemble()
    s = m.exu.SimulationSettings()
    _set(s, False, "solution.file.write", "solutionSettings.writeSolutionToFile")
    s.staticSolver.verboseMode = 0
    _set(s, False, "show.statistics", "displayStatistics")
    solver = m.exu.MainSolverStatic()
    try:
        ok = solver.SolveSystem(m.mbs, s)
        status = "ok" if ok else f"failed: {solver.GetErrorString()}"
    except Exception as exc:
        status = f"failed: {type(exc).__name__}: {exc}"
    q = np.asarray(m.mbs.GetNodeOutput(nodes[-1], m.exu.OutputVariableType.Coordinates)) + m.reference[int(nodes[-1])]
    return dict(tip_x=float(q[0]), tip_y=float(q[1]), tip_slope_angle=float(np.arctan2(q[3], q[2])), status=status)
