"""The paper's mechanisms as ready models: coordinate counts, physics checks and agreement with a
converged conventional reference (tolerances measured, see README.md, "Tests and their measured tolerances")."""
import numpy as np
import pytest

from ancf_studies.errors import relative_error
from ancf_studies.runs import run
from ancf_model.drives import crank_torque_law
from ancf_model.mechanisms import (MECHANISMS, cantilever, closure, four_bar, grashof_crank_rocker,
                                   rigid_slider_crank, slider_crank, spin_up)
from ancf_model.simulation import Simulation


# ------------------------------------------------------------------ coordinate counts (the paper's)
@pytest.mark.parametrize("build,model,count", [
    (cantilever, "C", 34), (cantilever, "E", 124),
    (slider_crank, "A", 36), (slider_crank, "B", 32), (slider_crank, "C", 36), (slider_crank, "E", 52),
    (four_bar, "A", 112), (four_bar, "E", 128),
])
def test_paper_coordinate_counts(build, model, count):
    assert build(model).n_coordinates == count


def test_cantilever_model_meshes():
    for model, (n_el, n_modes) in {"A": (10, 1), "B": (5, 2), "C": (5, 1), "E": (30, 0)}.items():
        b = cantilever(model).body("beam")
        assert (b.n_elements, b.n_modes) == (n_el, n_modes)


def test_slider_crank_crank_mesh():
    for model in "ABC":
        assert slider_crank(model).body("crank").n_elements == 1
    assert slider_crank("E").body("crank").n_elements == 3


def test_four_bar_crank_and_follower_meshes():
    for model in "ABCDE":
        s = four_bar(model)
        assert s.body("crank").n_elements == 1 and s.body("follower").n_elements == 4


@pytest.mark.parametrize("case,model,n_el,n_modes", [("wu", "B", 1, 1), ("wu", "D", 2, 0),
                                                     ("simo", "B", 2, 2), ("simo", "D", 5, 0)])
def test_spin_up_figure_meshes(case, model, n_el, n_modes):
    b = spin_up(case, model).body("beam")
    assert (b.n_elements, b.n_modes) == (n_el, n_modes)
    assert b.n_coordinates == 4 * (n_el + 1) + 2 * n_modes * n_el


def test_registry_defaults():
    assert set(MECHANISMS) == {"spin-up-simo", "spin-up-wu", "cantilever", "slider-crank", "four-bar"}
    assert [MECHANISMS[k].t_end for k in ("spin-up-simo", "spin-up-wu", "cantilever", "slider-crank", "four-bar")] \
        == [30.0, 30.0, 14.0, 1.6, 1.6]
    assert MECHANISMS["slider-crank"](model="B").n_coordinates == 32
    assert MECHANISMS["four-bar"](model="A").body("coupler").n_modes == 2


# ------------------------------------------------------------------ spin-up: steady extension 5.14e-4 m
@pytest.mark.parametrize("model", ["B", "D"])
def test_spin_up_steady_extension(model):
    """After the Eq. 56 ramp (T_s = 15 s) the hub turns at 6 rad/s; the mean tip extension over
    20..30 s must be rho A w^2 L^3 / (3 EA) = 5.14e-4 m within 1 % (CMS Model B and conventional D)."""
    s = spin_up("simo", model)
    sim = Simulation(s, h_max=5e-3, rho_inf=0.9)
    r = sim.run(30.0, dt_out=0.05)
    p = s.model_description  # the case data the system was built with
    analytic = p["density"] * p["area"] * p["omega_s"] ** 2 * p["length"] ** 3 / (3 * p["E"] * p["area"])
    assert abs(analytic - 5.14e-4) < 0.005 * 5.14e-4  # the paper's value from our Simo & Vu-Quoc data
    late = r["t"] >= 20.0
    mean = np.mean(r["tip_longitudinal_deflection"][late])
    assert abs(mean - analytic) < 0.01 * analytic, mean


# ------------------------------------------------------------------ rigid slider-crank
def _rigid_inertia(phi, r=0.1524, L=0.304, rho=2770.0, A=7.854e-5):
    """Generalised inertia of the rigid slider-crank, from the geometry independently of the module:
    the rod turns about its instantaneous centre; here from finite differences of the positions."""
    m1, m2 = rho * A * r, rho * A * L
    h = 1e-6

    def centre(p):
        yb = r * np.sin(p)
        xb = r * np.cos(p)
        xs = xb + np.sqrt(L * L - yb * yb)           # slider on the x axis
        return np.array([(xb + xs) / 2, yb / 2]), np.arctan2(-yb, xs - xb)

    (c1, a1), (c0, a0) = centre(phi + h), centre(phi - h)
    dc, da = (c1 - c0) / (2 * h), (a1 - a0) / (2 * h)
    return m1 * r * r / 3 + m2 * dc @ dc + m2 * L * L / 12 * da * da


def test_rigid_slider_crank_energy_balance():
    """Work of the torque = kinetic energy (t <= 0.7 s), and the kinetic energy stays constant after the
    torque is off: checks rigid_slider_crank against an independent inertia."""
    t, phi, w = rigid_slider_crank(t_end=1.6, n_out=3201)
    M = np.array([crank_torque_law()(x) for x in t])
    ke = np.array([0.5 * _rigid_inertia(p) * v * v for p, v in zip(phi, w)])
    on = t <= 0.7
    work = np.concatenate([[0.0], np.cumsum(0.5 * (M[on][1:] * w[on][1:] + M[on][:-1] * w[on][:-1]) * np.diff(t[on]))])
    assert np.max(np.abs(work - ke[on])) < 1e-5 * ke[on].max()
    off = t > 0.7 + 1e-9
    assert np.ptp(ke[off]) < 1e-6 * ke.max()
    assert phi[-1] > 2 * np.pi * 0.8          # the crank turns most of a revolution in 1.6 s


def test_stiff_slider_crank_follows_rigid():
    """E x 1e4 for the rod and the crank: the crank angle follows the rigid slider-crank within 0.1 %
    of its range (measured: 0.044 % with Model B at h = 1e-3)."""
    s = slider_crank("B", E_crank=1e13, E_rod=5e11)
    sim = Simulation(s, h_max=1e-3, rho_inf=0.5)
    r = sim.run(1.6, dt_out=0.01)
    t, phi, _ = rigid_slider_crank(t_end=1.6, n_out=1601)
    ref = np.interp(r["t"], t, phi)
    assert np.max(np.abs(r["crank_angle"] - ref)) < 0.001 * np.max(np.abs(phi))


def test_flexible_slider_crank_differs_from_rigid():
    """Sanity of the comparison above: with the paper's flexible links the crank slope angle departs
    from the rigid one by more than the 0.5 % tolerance (the crank bends under the torque)."""
    s = slider_crank("B")
    r = Simulation(s, h_max=1e-3).run(0.3, dt_out=0.01)
    t, phi, _ = rigid_slider_crank(t_end=0.3, n_out=31)
    assert np.max(np.abs(r["crank_angle"] - phi)) > 0.005 * np.max(np.abs(phi))


# ------------------------------------------------------------------ cantilever statics and sign
@pytest.mark.parametrize("model", ["A", "B", "C", "E"])
def test_cantilever_small_load_matches_euler_bernoulli(model):
    """With F0 small (deflection 1.6 % of L) the static tip deflection is F L^3 / (3 E I) within 1 %,
    downward."""
    F0 = 1e-4
    s = cantilever(model, F0=F0)
    z = s.solve_static(t=2.0)
    q = s.full(z)
    b = s.body("beam")
    tip = b.position(q[b.system_slice], b.length)
    expected = F0 * 2.4**3 / (3 * 1e6 * 1.215e-8)
    assert tip[1] < 0
    assert abs(-tip[1] - expected) < 0.01 * expected


# ------------------------------------------------------------------ four-bar assembly
def test_four_bar_assembled_and_grashof():
    a, b, c, d = 0.1524, 0.304, 0.30, 0.40
    assert grashof_crank_rocker(a, b, c, d)
    for phi in np.linspace(0, 2 * np.pi, 13):      # the rigid linkage closes at every crank angle
        B, C = closure(a, b, c, d, phi)
        assert abs(np.linalg.norm(C - B) - b) < 1e-12 and abs(np.linalg.norm(C - [d, 0]) - c) < 1e-12
    s = four_bar("A", crank_torque=0.0)
    assert s.n_constraints == 0                # all joints eliminated linearly
    with pytest.raises(ValueError):
        four_bar("A", ground_length=0.6)         # s + l = 0.75 > p + q = 0.60: not a crank-rocker


@pytest.mark.parametrize("model", ["A", "E"])
def test_four_bar_work_of_the_torque_is_its_energy(model):
    """Joints, masses, elastic forces and the torque load together: under a constant crank torque the
    torque's work int T w dt equals the kinetic plus strain energy gained (rho_inf = 1, conservative
    pinned-frame models, h = 1e-4 over 0.3 s; measured 2.2e-7 of the work for E)."""
    T, h = 0.01, 1e-4
    s = four_bar(model, crank_torque=T)
    sim = Simulation(s, h_max=h, rho_inf=1.0, newton_tol=1e-10)
    e0 = s.mechanical_energy(sim.state.z, sim.state.v)
    work, w_prev, worst = 0.0, sim.outputs()["crank_speed"], 0.0
    for k in range(1, 3001):
        assert sim.advance_to(k * h).success
        w = sim.outputs()["crank_speed"]
        work += 0.5 * (w + w_prev) * h * T
        w_prev = w
        worst = max(worst, abs(s.mechanical_energy(sim.state.z, sim.state.v) - e0 - work))
    assert work > 1e-3                             # the linkage has moved: 0.002 J of work
    assert worst < 3e-6 * work


# ------------------------------------------------------------------ agreement with a converged reference
#: (mechanism, CMS model, t_end, model step, reference elements, reference step, output interval, tolerance)
#: tolerance = the error measured on this horizon (relative max, studies.relative_error) times about 1.5
#: MEASURED (this machine): see the comments; the reference's own self-convergence is far below each.
AGREEMENT = [
    ("spin-up-wu", "B", 10.0, 5e-3, 8, 2e-3, 0.05, 0.10),       # measured 6.5 % (1 element, 1 mode)
    ("spin-up-simo", "B", 10.0, 5e-3, 8, 2e-3, 0.05, 0.055),    # measured 3.8 %
    ("spin-up-simo", "C", 10.0, 5e-3, 8, 2e-3, 0.05, 0.001),    # measured 0.044 %
    ("cantilever", "C", 3.0, 1e-2, 40, 1e-2, 0.05, 0.012),      # measured 0.82 %
    ("cantilever", "B", 3.0, 1e-2, 40, 1e-2, 0.05, 0.013),      # measured 0.87 %
    ("slider-crank", "B", 0.5, 1.25e-4, 16, 1.25e-4, 0.005, 0.0035),   # measured 0.21 %
    ("four-bar", "A", 0.5, 2.5e-4, 24, 2.5e-4, 0.005, 3e-4),    # measured 0.005 % (0.013 % vs 2x finer ref)
]


@pytest.mark.parametrize("name,model,t_end,h,ref_el,ref_h,dt,tol", AGREEMENT)
def test_cms_agrees_with_reference(name, model, t_end, h, ref_el, ref_h, dt, tol):
    mech = MECHANISMS[name]
    extra = dict(crank_elements=3) if name == "slider-crank" else {}
    ref, _, rr = run(name, mech.reference_model, t_end=t_end, h_max=ref_h, dt_out=dt, elements=ref_el,
                             modes=0, **extra)
    res, _, rec = run(name, model, t_end=t_end, h_max=h, dt_out=dt)
    assert rr["status"] == "ok" and rec["status"] == "ok"
    err = relative_error(res, ref, mech.plot[0])
    assert err < tol, f"{name} Model {model}: error {err:.3g} >= measured tolerance {tol}"


@pytest.mark.parametrize("build,kwargs,name", [
    ("slider-crank", dict(E_rod=0.0), "E_rod"), ("slider-crank", dict(rod_length=-0.3), "rod_length"),
    ("slider-crank", dict(rod_elements=0), "n_elements"), ("slider-crank", dict(rod_modes=11), "n_modes"),
    ("spin-up-simo", dict(E=float("nan")), "E"), ("spin-up-simo", dict(T_s=0.0), "T_s"),
    ("cantilever", dict(density=-1.0), "density"), ("four-bar", dict(E_coupler=-5e7), "E_coupler")])
def test_bad_mechanism_parameters_name_the_parameter(build, kwargs, name):
    with pytest.raises(ValueError, match=name):
        MECHANISMS[build](**kwargs)
