"""Co-simulation studies of the speed loops: fmpy's SSP runner and libcosim against our master (the same
loop, the same numbers), and the linearised sampled loop (its plant, its growth rates) against the
co-simulations."""
import math

import numpy as np
import pytest

from fmu_support import COARSE_PLANT, built_fmus

from ancf_model.control import SPEED_CONTROL_DEFAULTS
from ancf_model.cosim import CoSimulationError, monolithic, speed_loop, vibration


@pytest.fixture(scope="module")
def dist(tmp_path_factory):
    return built_fmus(tmp_path_factory)[0]


def test_three_masters_agree(dist):
    """Our Jacobi master, libcosim (connect_real_variables) and fmpy's SSP runner on the same loop, 2 s
    at 1 ms. libcosim steps on the same communication points: identical to round-off. fmpy's runner adds the
    step to its time (its points drift by ~1e-13 s): within 1e-4 of each signal's largest value (the
    undamped plant amplifies the last-bit differences of the step sizes to ~1e-5)."""
    from ancf_studies.cosim.others import run_libcosim, run_ssp
    t_end, h = 2.0, 1e-3
    cosim = speed_loop(backend="fmu", fmu_dir=dist)
    try:
        ours = cosim.run(t_end, h, scheme="jacobi")
    finally:
        cosim.close()
    other = {"libcosim": run_libcosim(dist, t_end, h), "ssp": run_ssp(dist / "SliderCrankSpeedControl.ssp", t_end, h)}
    for name, tol in (("libcosim", 1e-12), ("ssp", 1e-4)):
        got = other[name]
        assert np.allclose(got["time"], ours["time"], rtol=0, atol=1e-12)
        for column in ("SliderCrank.crank_speed", "SliderCrank.crank_angle", "SpeedController.torque",
                       "SliderCrank.rod_midpoint_deflection"):
            scale = np.abs(ours[column]).max()
            assert scale > 0
            assert np.abs(got[column] - ours[column]).max() <= tol * scale, (name, column)


def test_every_master_drives_the_spin_up_hub_by_the_torque(dist):
    """The spin-up loop needs SpinUp's drive = "torque" (its default, "profile", prescribes Eq. 56 and
    ignores the torque input): libcosim and our Jacobi master on the FMUs run the same loop (identical to
    round-off), the hub then lags Eq. 56 measurably, and a conflicting drive is refused."""
    from ancf_model.cosim.loops import SPIN_UP_LOOP, loop_plant
    from ancf_studies.cosim.others import run_libcosim
    from ancf_model.drives import SpinUpSpeed
    t_end, h = 1.0, 1e-2
    cosim = speed_loop("SpinUp", SPIN_UP_LOOP["plant"], SPIN_UP_LOOP["controller"], backend="fmu", fmu_dir=dist)
    try:
        ours = cosim.run(t_end, h, scheme="jacobi")
    finally:
        cosim.close()
    other = run_libcosim(dist, t_end, h, "SpinUp", SPIN_UP_LOOP["plant"], SPIN_UP_LOOP["controller"])
    for column in ("SpinUp.hub_speed", "SpeedController.torque", "SpinUp.tip_transverse_deflection"):
        scale = np.abs(ours[column]).max()
        assert scale > 0
        assert np.abs(other[column] - ours[column]).max() <= 1e-12 * scale, column
    eq56 = SpinUpSpeed(SPIN_UP_LOOP["controller"]["omega_s"], SPIN_UP_LOOP["controller"]["T_s"])
    lag = eq56(t_end) - ours["SpinUp.hub_speed"][-1]
    assert lag > 1e-3 * eq56(t_end), lag
    with pytest.raises(ValueError, match="drive must be 'torque'"):
        loop_plant("SpinUp", dict(drive="profile"))


def test_the_default_law_does_not_feed_the_flexible_modes_in_the_linear_loop():
    """The linearised sampled loop around the slider-crank at its defaults (undamped), at 4 configurations of
    a revolution: with the SpeedController's defaults (5 filter stages) no mode grows, Gauss-Seidel and
    Jacobi at 1, 1.6 and 10 ms; the previous default (kp 2e-3, ki 1e-3, one stage of 0.5 s) grows with
    Jacobi at 1.6 ms (what the 200 s co-simulation showed)."""
    from ancf_studies.cosim.linear import slider_crank_modes, worst_growth
    D = SPEED_CONTROL_DEFAULTS
    _, modes = slider_crank_modes(4)
    for scheme in ("gauss_seidel", "jacobi"):
        for h in (1e-3, 1.6e-3, 1e-2):
            rate = worst_growth(modes, D["kp"], D["ki"], D["t_filter"], h, scheme, filter_order=D["filter_order"])
            assert rate[0] < 0, (scheme, h, rate)
    assert worst_growth(modes, 2e-3, 1e-3, 0.5, 1.6e-3, "jacobi", filter_order=1)[0] > 0.01


def test_the_linearised_plant_has_the_rigid_slider_crank_inertia():
    """At the dead centre (links along x) the rigid mode's residue is 1 / J with J = rho A (r^3 + L r^2) / 3:
    the crank about its pin and the rod turning about the slider (which does not move there)."""
    from ancf_studies.cosim.linear import plant_modes
    from ancf_model.mechanisms import slider_crank
    s = slider_crank("B", crank_torque="input").finalize()
    w, b, c, _ = plant_modes(s, s.initial_state()[0], "crank_torque", "crank_speed")
    r, L, rho_a = 0.1524, 0.304, 2770.0 * 7.854e-5
    assert w[0] == 0.0 and np.allclose(b, c, rtol=1e-9, atol=1e-9)          # collocated
    assert abs(1.0 / (b[0] * c[0]) - rho_a * (r ** 3 + L * r * r) / 3) < 1e-6 * rho_a * r ** 3
    assert 2 * math.pi * 5 < w[1] < 2 * math.pi * 9                             # the rod's first mode, 7.4 Hz


def test_the_linear_loop_predicts_where_gauss_seidel_breaks():
    """The user's gains (kp 0.01, ki 0.1, 20 ms filter) around the slider-crank (``COARSE_PLANT``): the
    linearised loop (at the dead centre, generalised-alpha with the plant's rho_inf and h_max) predicts the
    co-simulation with Gauss-Seidel at 1 and 2 ms: where it grows, the crank speed's vibration passes 0.1 rad/s
    (2.5 % of the 4 rad/s setpoint) within 5 s or the master reports divergence; where it decays, it stays
    below. Integrated as the FMU used to (rho_inf 0.9, 1 ms steps) the loop is stable at 1 ms and grows at
    2 ms; at rho_inf 0.7 and 2 ms steps it is stable at both."""
    from ancf_studies.cosim.linear import growth_rate, plant_modes
    from ancf_model.cosim.loops import _split_plant
    from ancf_model.mechanisms import slider_crank
    user = dict(kp=0.01, ki=0.1, t_filter=0.02, filter_order=1)
    predicted = {}
    for label, plant in (("previous", dict(COARSE_PLANT, rho_inf=0.9, h_max=1e-3)), ("default", COARSE_PLANT)):
        mech, integ = _split_plant("SliderCrank", plant)
        s = slider_crank(crank_torque="input", **mech).finalize()
        modes = plant_modes(s, s.initial_state()[0], "crank_torque", "crank_speed")
        for h in (1e-3, 2e-3):
            rate = growth_rate(modes, user["kp"], user["ki"], user["t_filter"], h, "gauss_seidel",
                               h_max=integ["h_max"], rho_inf=integ["rho_inf"])[0]
            grows = predicted[label, h] = rate > 0
            cosim = speed_loop(plant=plant, controller=dict(user, torque_limit=1.0))
            try:
                result = cosim.run(5.0, h, scheme="gauss_seidel")
            except CoSimulationError as exc:
                assert grows, (label, h, exc)
                continue
            vib = vibration(result["time"], result["SliderCrank.crank_speed"], window=0.02)
            assert (vib.max() > 0.1) == grows, (label, h, vib.max())
    assert predicted == {("previous", 1e-3): False, ("previous", 2e-3): True,
                         ("default", 1e-3): False, ("default", 2e-3): False}


def test_the_rho_09_growth_came_from_the_step_start_after_an_input_change():
    """The issue's loop (kp 0.01, ki 0.1, 20 ms filter, Gauss-Seidel at 1 ms) around the slider-crank at the
    FMU's defaults, linearised at the dead centre: generalised-alpha started from accelerations that balance
    the old torque (no shift at the new held torque: the integrator before ga_load_jump) makes the loop grow
    at rho_inf = 0.9 and not at 0.5 or 0 (what the user saw: the growth at 0.9 only); with the shift (now)
    it is stable at all three."""
    from ancf_studies.cosim.linear import growth_rate, plant_modes
    from ancf_model.cosim.loops import _split_plant
    from ancf_model.mechanisms import slider_crank
    s = slider_crank(crank_torque="input", **_split_plant("SliderCrank", None)[0]).finalize()
    modes = plant_modes(s, s.initial_state()[0], "crank_torque", "crank_speed")

    def rate(rho, jump):
        return growth_rate(modes, 0.01, 0.1, 0.02, 1e-3, "gauss_seidel", rho_inf=rho, load_jump=jump)[0]

    assert rate(0.9, False) > 1.0                       # e-fold in less than a second
    for rho in (0.5, 0.0):
        assert rate(rho, False) < 0
    for rho in (0.9, 0.5, 0.0):
        assert rate(rho, True) < 0


def test_below_the_boundary_the_cosimulation_matches_the_monolithic_loop_and_above_it_diverges():
    """The user's gains (kp 0.01, ki 0.1, 20 ms filter; 1 N m limit) with a 2.5e-3 kg m^2 motor, Gauss-Seidel,
    10 s of the default profile. The rigid-crank estimate of a sampled PI loop (the linearised plant's rigid
    mode alone) puts the boundary between 0.2 s and 0.5 s. Below it, at 10, 50 and 100 ms, the crank speed
    is within 5 % rms of the monolithic loop (the PI law sampled at every 0.1 ms step) and the error grows
    with the step; at 0.5 s the master reports divergence (CoSimulationError, rows finite) before 10 s."""
    from ancf_model.cosim import finite_rows
    from ancf_studies.cosim.linear import growth_rate, plant_modes, rigid
    from ancf_model.cosim.loops import _split_plant
    from ancf_studies.cosim.study import _error
    from ancf_model.mechanisms import slider_crank
    plant = dict(COARSE_PLANT, motor_inertia=2.5e-3)
    ctrl = dict(kp=0.01, ki=0.1, t_filter=0.02, filter_order=1, torque_limit=1.0)
    s = slider_crank(crank_torque="input", **_split_plant("SliderCrank", plant)[0]).finalize()
    modes = rigid(plant_modes(s, s.initial_state()[0], "crank_torque", "crank_speed"))
    assert growth_rate(modes, 0.01, 0.1, 0.02, 0.2)[0] < 0 < growth_rate(modes, 0.01, 0.1, 0.02, 0.5)[0]
    ref = monolithic("SliderCrank", 10.0, plant, ctrl, dt_out=1e-4, h_max=1e-4)
    errors = []
    for h in (1e-2, 5e-2, 1e-1):
        errors.append(_error(speed_loop(plant=plant, controller=ctrl).run(10.0, h), ref))
    assert max(errors) < 0.05 and errors == sorted(errors), errors
    with pytest.raises(CoSimulationError) as exc:
        speed_loop(plant=plant, controller=ctrl).run(10.0, 0.5)
    assert "diverged" in str(exc.value) and exc.value.t < 10.0
    assert len(finite_rows(exc.value.result)) == len(exc.value.result)
