"""Where each method fails: explicit stability limits against the estimate from omega_max, the damping of
generalised-alpha at large h omega, the elastica, and why Model B fails on one rod element."""
import math

import pytest

from ancf_studies import stability as st
from ancf_studies.errors import relative_error
from ancf_studies.runs import run
from ancf_model.mechanisms import cantilever


@pytest.fixture(scope="module")
def beam():
    """The paper's cantilever, unloaded, 1 element with 1 mode (pinned frame): omega_max is axial."""
    s = cantilever("A", elements=1, modes=1, F0=0.0)
    return s, st.omega_max(s)


def test_omega_max_is_axial_and_scales_with_the_element_length(beam):
    s, (w1, share) = beam
    assert share > 0.99                                    # the x (axial) coordinates carry that mode
    w2, _ = st.omega_max(cantilever("A", elements=2, modes=1, F0=0.0))
    assert w2 / w1 == pytest.approx(2.0, rel=0.1)          # omega ~ c / l_e
    w0, _ = st.omega_max(cantilever("E", elements=1, modes=0, F0=0.0))
    assert w1 > 1.3 * w0                                   # a mode adds an axial field of higher wavenumber


@pytest.mark.parametrize("method", ["central_difference", "RK45", "DOP853"])
def test_explicit_limit_agrees_with_the_estimate_from_omega_max(beam, method):
    """The measured largest stable fixed step (energy growth > 100 x in 400 steps, bisected to 5 %) against
    the estimate: within a factor 2 of 2/omega_max for the central difference and RK45 (DOP853's stability
    interval is 5.96/omega_max, three times longer), and within 20 % of the method's own constant over
    omega_max for all three."""
    s, (w, _) = beam
    r = st.explicit_limit(s, method, n_steps=400, rel_tol=0.05, w_max=w)
    assert r["h_stable"] is not None and r["h_unstable"] is not None, r["reason"]
    assert "unstable" in r["reason"] and "energy grew" in r["reason"]
    assert r["h_limit"] == pytest.approx(r["estimate_method"], rel=0.2)
    if method != "DOP853":
        assert 0.5 < r["h_limit"] / r["estimate_2"] < 2.0
    else:
        assert r["h_limit"] * w == pytest.approx(5.96, rel=0.05)


def test_imaginary_axis_constants():
    assert st.imaginary_stability_limit("central_difference") == 2.0
    assert st.amplification("DOP853", 5.9) <= 1.0 + 1e-12 < st.amplification("DOP853", 6.0)
    assert st.amplification("RK45", 0.5) <= 1.0 < st.amplification("RK45", 2.0)


@pytest.mark.parametrize("rho", [1.0, 0.9, 0.5, 0.0])
def test_generalized_alpha_damps_unresolved_modes_by_rho_inf(rho):
    """The spectral radius from the method's equations tends to 1 for h omega -> 0 and to rho_inf for
    h omega -> infinity; the library's integrator reproduces it on an oscillator and on the rod's highest
    (axial) mode, to 3 % (or 0.005: with rho_inf = 0 the amplitude is at 1e-6 after five steps)."""
    assert st.ga_spectral_radius(rho, 1e-3) == pytest.approx(1.0, abs=1e-6)
    assert st.ga_spectral_radius(rho, 1e5) == pytest.approx(rho, abs=2e-3)
    bar = st.axial_bar(4)
    for hw in (10.0, 100.0):
        theory = st.ga_spectral_radius(rho, hw)
        assert st.ga_decay(rho, hw) == pytest.approx(theory, rel=0.03, abs=5e-3)
        assert st.ga_decay(rho, hw, system=bar) == pytest.approx(theory, rel=0.03, abs=5e-3)


def test_large_steps_fail_with_rho_one_and_run_with_damping():
    """The slider-crank (Model D, 8 elements) at h = 20 ms: with rho_inf = 1 the Newton iteration fails and
    says so; with rho_inf = 0.5 it runs (and is far from accurate: the error is reported)."""
    ref, _, _ = run("slider-crank", "E", elements=8, modes=0, h_max=1e-3, dt_out=1e-3)
    recs = {r["rho_inf"]: r for r in st.ga_step_study(models=("D",), steps=(2e-2,), rho_infs=(1.0, 0.5), ref=ref)}
    assert recs[1.0]["status"].startswith("failed") and "Newton" in recs[1.0]["reason"]
    assert recs[0.5]["status"] == "ok" and recs[0.5]["error"] > 0.1


def test_elastica_classical_values():
    """Bisshopp & Drucker's large-deflection cantilever: tip deflection 0.3017 L at P L^2/EI = 1, 0.8106 L at 10."""
    assert -st.elastica(1.0)[1] == pytest.approx(0.30172, abs=2e-5)
    assert -st.elastica(10.0)[1] == pytest.approx(0.81061, abs=2e-5)
    assert -st.elastica(1e-3)[1] == pytest.approx(1e-3 / 3, rel=1e-3)           # linear: P L^3 / 3EI


def test_one_pinned_frame_element_fails_under_large_deformation():
    """Converged meshes follow the elastica at a large load; one pinned-frame element (linear strain in the
    frame through its nodes) is right for small loads and passes 10 % error well before P L^2/EI = 5."""
    def error(formulation, n_el, modes, alpha):
        x, y, status = st.static_tip(formulation, n_el, modes, alpha)
        xe, ye, _ = st.elastica(alpha)
        assert status == "ok", status
        return math.hypot(x - xe, y - ye) / math.hypot(xe - 1, ye)
    assert error("cma_takahashi_shimizu", 8, 2, 5.0) < 1e-3
    assert error("pinned_frame", 16, 0, 5.0) < 5e-3
    assert error("pinned_frame", 1, 0, 0.05) < 0.01
    assert error("pinned_frame", 1, 0, 5.0) > 0.1


def test_model_b_on_one_rod_element_has_spurious_slope_stretch_modes():
    """B (1 rod element, 2 modes) has a mode below the rod's true first bending frequency, all in the x
    components of slopes and modes; C on the same element has none; hence B's error on that mesh."""
    true = [w for w, share in st.spectrum("E", 16, 0) if w > 1]
    b = st.spectrum("B", 1, 2)
    c = st.spectrum("C", 1, 2)
    assert any(w > 1 and w < 0.9 * true[0] and share > 0.9 for w, share in b)
    assert not any(w > 1 and w < 0.9 * true[0] for w, share in c)
    ref, _, _ = run("slider-crank", "E", elements=8, modes=0, h_max=5e-4, dt_out=1e-3)
    errs = {}
    for model in ("B", "C"):
        res, _, _ = run("slider-crank", model, elements=1, modes=2, h_max=1e-3, dt_out=1e-3)
        errs[model] = relative_error(res, ref, "rod_midpoint_deflection")
    assert errs["B"] > 0.3 and errs["C"] < 0.05, errs


def test_crossings():
    c = st.crossings([1, 2, 4, 8], [0.001, 0.005, 0.02, float("nan")])
    assert c[0.01][0] == "~" and 2 < c[0.01][1] < 4
    assert c[0.1] == ("~", 8)                                     # a failed run counts as exceeding
    assert st.crossings([1, 2], [0.5, 0.6])[0.1] == ("<=", 1)
    assert st.crossings([1, 2], [0.001, 0.002])[0.01] is None
