"""The exudyn peer (``ancf_studies.peers.exudyn_cable``): beam statics against Euler-Bernoulli theory, and
agreement with our library on short horizons (tolerances about 10x what was measured, stated at each
test). The tests that run exudyn skip with a message when it is not installed (``pip install -e
".[peers]"``); the one that checks the library without exudyn always runs.
"""
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from ancf_model.drives import SpinUpProfile
from ancf_model.mechanisms import slider_crank, spin_up
from ancf_studies.peers import exudyn_available
from ancf_model.simulation import Simulation

needs_exudyn = pytest.mark.skipif(not exudyn_available(),
                                  reason="exudyn is not installed (pip install -e \".[peers]\"): peer not tested")


def rel_max(a, b):
    """max |a - b| / max |b|"""
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_library_and_peers_import_without_exudyn():
    """With exudyn unimportable, the library and the peers package import; the peer says why it cannot run."""
    code = textwrap.dedent("""
        import sys
        sys.modules["exudyn"] = None          # import exudyn now raises ImportError
        import ancf_model
        from ancf_studies import peers
        assert not peers.exudyn_available()
        try:
            peers.slider_crank(1, 2, h=1e-3, t_end=1e-3)
        except peers.ExudynUnavailable as exc:
            assert ".[peers]" in str(exc)
            print("unavailable")
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         cwd=str(Path(__file__).resolve().parents[2]))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "unavailable"


@needs_exudyn
def test_exudyn_cantilever_static_tip_deflection_matches_beam_theory():
    """Tip force P = 1e-5 N on the paper's cantilever (L = 2.4 m, EI = 0.01215 N m^2): deflection P L^3/3EI
    (3.79 mm, 0.16 % of L, so geometric nonlinearity is O(1e-6)) and tip slope P L^2/2EI. Measured with 8
    elements: 2.4e-6 and 1.9e-6 relative; tolerance 1e-4. The axial shortening stays second order."""
    from ancf_studies.peers import cantilever_static
    L, E, I, P = 2.4, 1.0e6, 1.215e-8, -1e-5
    r = cantilever_static(8, P)
    assert r["status"] == "ok"
    assert r["tip_y"] == pytest.approx(P * L**3 / (3 * E * I), rel=1e-4)
    assert r["tip_slope_angle"] == pytest.approx(P * L**2 / (2 * E * I), rel=1e-4)
    assert abs(r["tip_x"] - L) < 1e-2 * abs(r["tip_y"])


@needs_exudyn
def test_exudyn_slider_crank_agrees_with_library_short_horizon():
    """Same mesh (crank 3 + rod 8 conventional elements) and step (0.5 ms) over 0.3 s of the torque
    ramp: exudyn's cable against our Model E. Measured: rod midpoint deflection 1.1e-4, crank angle 1.7e-6,
    slider position 1.0e-7 (max over the run relative to the peak); tolerances 1e-3, 2e-5, 1e-6."""
    from ancf_studies.peers import slider_crank as peer
    h, t_end, dt = 5e-4, 0.3, 0.005
    theirs, info = peer(3, 8, h=h, t_end=t_end, dt_out=dt)
    assert info["status"] == "ok" and info["steps"] == round(t_end / h)
    ours = Simulation(slider_crank("E", crank_elements=3, rod_elements=8), h_max=h).run(t_end, dt)
    np.testing.assert_allclose(theirs["t"], ours["t"], atol=1e-12)
    assert rel_max(theirs["rod_midpoint_deflection"], ours["rod_midpoint_deflection"]) < 1e-3
    assert rel_max(theirs["crank_angle"], ours["crank_angle"]) < 2e-5
    assert rel_max(theirs["slider_position"], ours["slider_position"]) < 1e-6


@needs_exudyn
def test_exudyn_spin_up_follows_profile_and_agrees_with_library():
    """Simo & Vu-Quoc, 4 conventional elements, h = 5 ms, 3 s: the hub angle is the Eq. 56 profile (to
    round-off), and the hub-frame tip deflections agree with our Model D on the same mesh. Measured:
    transverse 7e-7, longitudinal 2.6e-5, drive torque 1.1e-6; tolerances 1e-5, 3e-4, 1e-5."""
    from ancf_studies.peers import spin_up as peer
    h, t_end, dt = 5e-3, 3.0, 0.05
    theirs, info = peer("simo", 4, h=h, t_end=t_end, dt_out=dt)
    assert info["status"] == "ok"
    profile = SpinUpProfile(6.0, 15.0)
    assert np.max(np.abs(theirs["hub_angle"] - [profile.angle(t) for t in theirs["t"]])) < 1e-12
    ours = Simulation(spin_up("simo", "D", elements=4), h_max=h).run(t_end, dt)
    assert rel_max(theirs["tip_transverse_deflection"], ours["tip_transverse_deflection"]) < 1e-5
    assert rel_max(theirs["tip_longitudinal_deflection"], ours["tip_longitudinal_deflection"]) < 3e-4
    assert rel_max(theirs["hub_drive_torque"], ours["hub_drive_torque"]) < 1e-5


@needs_exudyn
@pytest.mark.parametrize("name,kwargs", [
    ("slider_crank", dict(crank_elements=1, rod_elements=2, h=2.5e-3, t_end=0.8)),  # across the torque cut at 0.7 s
    ("spin_up", dict(elements=2, h=1e-2, t_end=16.0)),                              # across T_s = 15 s
    ("cantilever", dict(elements=3, h=1e-2, t_end=1.2)),                            # across the end of the ramp at 1 s
])
def test_symbolic_user_functions_reproduce_the_library_time_laws(name, kwargs):
    """The symbolic user functions (a second copy of each time law, in exudyn.symbolic) against the Python
    ones (the library's drives.py laws), past the law's switch point. Measured (max over the outputs of the
    max difference relative to the peak): 8e-12, 1.2e-10, 0; tolerance 1e-9. A switch moved by one step
    would show as about 1e-3."""
    from ancf_studies import peers
    a, ia = getattr(peers, name)(symbolic=True, **kwargs)
    b, ib = getattr(peers, name)(symbolic=False, **kwargs)
    assert ia["status"] == ib["status"] == "ok"
    assert (ia["user_functions"], ib["user_functions"]) == ("symbolic", "python")
    for field in a.dtype.names[1:]:
        scale = max(np.max(np.abs(b[field])), 1e-300)
        assert np.max(np.abs(a[field] - b[field])) / scale < 1e-9, field
