"""The sampled speed loop around the linearised plant: the theory the co-simulation is compared with.

The plant (a ``System`` with a torque input and a speed output) is linearised at a configuration z: the
constraint null space N, the modes of N^T K N against N^T M N (``System.natural_frequencies`` solves the same
problem), the modal input b_i = phi_i^T N^T dQ/du and output c_i = dy/dv N phi_i. The torque acts where the
speed is measured (collocated), so b_i = c_i and the residue r_i = b_i c_i >= 0: the speed's transfer function
is sum_i r_i s / (s^2 + 2 zeta_i w_i s + w_i^2), the rigid mode (w_0 = 0) giving 1 / (J_eff s) with
J_eff = 1 / r_0. Rayleigh damping beta gives zeta_i = beta w_i / 2.

The loop over one communication step H is a linear map of [modal states, held torque, integral, filter
stages(, delayed command)], built exactly as the co-simulation runs: the PI law's sample (``control.pi_sample``
without its limit) at the step start, the command held over the step and integrated by generalised-alpha
(``rho_inf``, sub-steps <= h_max, the acceleration jump of a new held torque; ``integrator="ga"``) or
exactly (zero-order hold of the continuous plant, ``integrator="exact"``). Schemes: "gauss_seidel" (the
sample drives the plant over the same step: the monolithic loop when H = h_max) and "jacobi" (over the next
step). Its eigenvalues lambda give the growth rate ln|lambda| / H of every mode of the loop; the largest,
over the configurations of a revolution, says whether the loop is stable (< 0).
"""
import math

import numpy as np

from ancf_model.control import speed_controller
from ancf_model.integrators.generalized_alpha import ga_parameters


def plant_modes(system, z, input_name, output_name, damping=0.0):
    """(w, b, c, zeta) of the plant linearised at z (at rest), ascending w. ``damping``: Rayleigh beta [s]."""
    from scipy.linalg import eigh, null_space
    s = system.finalize()
    nz = s.n_reduced
    v0 = np.zeros(nz)
    K = s.forces(z, v0, 0.0)[1]
    K = 0.5 * (K + K.T)
    saved = s.inputs[input_name]
    s.inputs[input_name] = 0.0
    Q0 = s.forces(z, v0, 0.0, tangent=False)[0]
    s.inputs[input_name] = 1.0
    Q1 = s.forces(z, v0, 0.0, tangent=False)[0]
    s.inputs[input_name] = saved
    k = s.output_names.index(output_name)
    lam = np.zeros(s.n_constraints)
    c = np.array([s.output_values(z, np.eye(nz)[j], 0.0, lam)[k] for j in range(nz)])
    N = null_space(s.constraint_jacobian(z, 0.0)) if s.n_constraints else np.eye(nz)
    w2, phi = eigh(N.T @ K @ N, N.T @ s.mass @ N)
    w = np.sqrt(np.clip(w2, 0.0, None))
    w[0] = 0.0 if w2[0] < 1e-9 * max(1.0, w2[-1]) else w[0]
    return w, phi.T @ (N.T @ (Q1 - Q0)), (c @ N) @ phi, 0.5 * damping * w


def _ga_mode(w, zeta, b, h, rho):
    """One generalised-alpha step of q'' + 2 zeta w q' + w^2 q = b u (u held): x1 = P x + p u, x = [q, v, a, abar]."""
    am, af, gam, bet = ga_parameters(rho)
    L = np.array([[1, 0, 0, -h * h * bet], [0, 1, 0, -h * gam], [0, 0, -(1 - af), 1 - am], [w * w, 2 * zeta * w, 1, 0]])
    R = np.array([[1, h, 0, h * h * (0.5 - bet)], [0, 1, 0, h * (1 - gam)], [0, 0, af, -am], [0, 0, 0, 0]])
    Li = np.linalg.inv(L)
    return Li @ R, Li @ np.array([0.0, 0.0, 0.0, b])


def _exact_mode(w, zeta, b, H):
    """Exact zero-order-hold step of the same mode: x = [q, v]."""
    from scipy.linalg import expm
    A = np.array([[0.0, 1.0, 0.0], [-w * w, -2 * zeta * w, b], [0.0, 0.0, 0.0]])
    E = expm(A * H)
    return E[:2, :2], E[:2, 2]


def loop_map(modes, kp, ki, t_filter, H, scheme="gauss_seidel", h_max=1e-3, rho_inf=0.9, integrator="ga",
             load_jump=True, filter_order=1, hf_fraction=0.0, t_hf=0.0, kd=0.0, t_d=0.0):
    """The matrix of the closed loop over one communication step (see the module docstring).
    ``load_jump=False``: generalised-alpha without the acceleration shift of a new held torque (the
    integrator before that fix: the step starts from accelerations that balance the old torque).
    ``filter_order``: the number of first-order stages of t_filter in series (``control.pi_sample``).
    Laws the controller does not have, for the comparisons of benchmarks/cosim_laws.py: ``hf_fraction``,
    ``t_hf``: the PI acts on (1 - hf_fraction) y + hf_fraction z, z the speed through a t_hf filter (0: the
    speed itself; a lead-lag (1 + hf T_f s) / (1 + T_f s) for one stage); ``kd``, ``t_d``: the command
    minus kd (m - z_d), z_d the speed m through a t_d filter (a filtered derivative)."""
    w, b, c, zeta = modes
    n = len(w)
    m = 4 if integrator == "ga" else 2                    # states per mode
    nx = m * n
    delayed = scheme == "jacobi"
    if scheme not in ("gauss_seidel", "jacobi"):
        raise ValueError(f"scheme must be 'gauss_seidel' or 'jacobi', got {scheme!r}")
    nf = int(filter_order)
    N = nx + 4 + nf + delayed
    iu, ii, iz, iw = nx, nx + 1, nx + 2, nx + 3
    iys = list(range(nx + 4, nx + 4 + nf))
    ip = nx + 4 + nf
    E = np.eye(N)
    alpha = 1.0 - math.exp(-H / t_filter) if t_filter > 0 else 1.0
    C = np.zeros(N)
    C[1:nx:m] = c                                          # the speed: sum c_i v_i
    J = np.eye(N)
    Y = C
    for k in iys:                                          # the sample: filter, integral, command (setpoint 0)
        Y = (1 - alpha) * E[k] + alpha * Y
        J[k] = Y
    alpha_hf = 1.0 - math.exp(-H / t_hf) if t_hf > 0 else 1.0
    Z = (1 - alpha_hf) * E[iz] + alpha_hf * C              # the fast filter of the high-frequency path
    M = hf_fraction * Z + (1 - hf_fraction) * Y            # the measurement the PI acts on
    I = E[ii] - H * M
    alpha_d = 1.0 - math.exp(-H / t_d) if t_d > 0 else 1.0
    D = (1 - alpha_d) * E[iw] + alpha_d * C                # the low-pass of the high-pass (derivative) path
    U = -kp * M + ki * I - kd * (C - D)
    applied = E[ip] if delayed else U
    if integrator == "ga" and load_jump:                   # the new held torque shifts a and abar
        for i in range(n):
            J[m * i + 2] += b[i] * (applied - E[iu])
            J[m * i + 3] += b[i] * (applied - E[iu])
    J[iu], J[ii], J[iz], J[iw] = applied, I, Z, D
    if delayed:
        J[ip] = U
    S = np.eye(N)
    for i in range(n):
        if integrator == "ga":
            sub = max(1, int(math.ceil(H / h_max - 1e-9)))
            P, p = _ga_mode(w[i], zeta[i], b[i], H / sub, rho_inf)
            Pn, pn = np.eye(4), np.zeros(4)
            for _ in range(sub):
                Pn, pn = P @ Pn, P @ pn + p
        else:
            Pn, pn = _exact_mode(w[i], zeta[i], b[i], H)
        S[m * i:m * i + m, m * i:m * i + m] = Pn
        S[m * i:m * i + m, iu] = pn
    return S @ J


def growth_rate(modes, kp, ki, t_filter, H, scheme="gauss_seidel", **kw):
    """(largest ln|lambda| / H of the loop [1/s], frequency of that eigenvalue [Hz]): the rigid mode's
    angle (lambda = 1: the loop does not feed the angle back) left out."""
    return map_growth_rate(loop_map(modes, kp, ki, t_filter, H, scheme, **kw), H)


def map_growth_rate(M, H):
    """``growth_rate`` of a loop's matrix M over one communication step H."""
    lam = np.linalg.eigvals(M)
    lam = np.delete(lam, np.argmin(np.abs(lam - 1.0)))
    k = int(np.argmax(np.abs(lam)))
    return float(np.log(abs(lam[k])) / H), float(abs(np.angle(lam[k])) / (2 * math.pi * H))


def rigid(modes):
    """Only the rigid mode of ``modes`` (the classical estimate: a rigid crank of inertia J_eff)."""
    w, b, c, zeta = modes
    return w[:1], b[:1], c[:1], zeta[:1]


def _plant(plant):
    from ancf_model.cosim.loops import _split_plant
    mech, integ = _split_plant("SliderCrank", plant)
    return mech, integ


def slider_crank_configurations(n=8, plant=None):
    """States z at the first 5 ms communication points past n crank angles over a revolution (0, 2 pi / n,
    ...), from a slow turn (1 rad/s, the default controller), so the links are nearly unstressed. ``plant``:
    SliderCrank's FMU parameters (default: its start values, as ``loops.speed_loop``). Returns (angles, zs)."""
    from ancf_model.mechanisms import slider_crank
    from ancf_model.simulation import Simulation
    mech, integ = _plant(plant)
    c = speed_controller(setpoint="profile", level_1=1.0, ramp_time=1.0, level_2=1.0, step_time=1.0)
    sim = Simulation(slider_crank(speed_control=dict(setpoint=c.setpoint, **c.gains), **mech), **integ)
    targets = list(np.linspace(0.0, 2 * math.pi, n, endpoint=False))
    angles, zs = [], []
    while targets:
        angle = sim.outputs()["crank_angle"]
        if angle >= targets[0]:
            angles.append(angle)
            zs.append(sim.state.z.copy())
            targets.pop(0)
            continue
        if not sim.advance_to(sim.t + 5e-3).success or sim.t > 60.0:
            raise RuntimeError("the slow turn of the slider-crank did not complete a revolution")
    return angles, zs


def slider_crank_modes(n=8, plant=None):
    """``plant_modes`` of the slider-crank (torque input, crank speed output) at n angles of a revolution.
    ``plant``: SliderCrank's FMU parameters (default: its start values); crank_damping and rod_damping
    must be equal (one Rayleigh beta for the modes)."""
    from ancf_model.mechanisms import slider_crank
    mech, _ = _plant(plant)
    beta = mech.get("rod_damping", 0.0)
    if mech.get("crank_damping", 0.0) != beta:
        raise ValueError("slider_crank_modes needs crank_damping == rod_damping (one Rayleigh beta)")
    angles, zs = slider_crank_configurations(n, plant)
    system = slider_crank(crank_torque="input", **mech).finalize()
    return angles, [plant_modes(system, z, "crank_torque", "crank_speed", beta) for z in zs]


def worst_growth(modes_list, kp, ki, t_filter, H, scheme="gauss_seidel", **kw):
    """The largest ``growth_rate`` over the configurations: (rate [1/s], frequency [Hz], index)."""
    rates = [growth_rate(m, kp, ki, t_filter, H, scheme, **kw) for m in modes_list]
    k = int(np.argmax([r for r, _ in rates]))
    return rates[k][0], rates[k][1], k
