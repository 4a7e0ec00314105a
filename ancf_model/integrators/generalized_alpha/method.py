"""The generalised-alpha method's parameters (Chung & Hulbert) and the slots of its packed state: the
statuses of a step, the verdicts of a Newton iteration, the option, scalar and counter slots that the
compiled pieces (``newton``, ``step``, ``drivers``) and the integrator class share. The statuses and the
texts of their messages are the native ABI's (``native.abi``), defined once."""
from ...native.abi import (DIVERGED, EVALUATION, H_MIN, IMPLAUSIBLE, MAX_ITERATIONS, NON_FINITE, OK,  # noqa: F401
                           PLAUSIBLE_STRAIN, REASONS, SINGULAR)

# statuses of a step or an advance: OK, DIVERGED, MAX_ITERATIONS, NON_FINITE, SINGULAR, H_MIN, EVALUATION,
# IMPLAUSIBLE (a converged step whose result has an axial strain beyond PLAUSIBLE_STRAIN: the model tears);
# an advance that reached h_min because of a failure status k returns -k
# verdicts of one Newton iteration
CONTINUE, CONVERGED, GROWING, REJECT = range(4)
# option slots (O_PRED: the predictor, P_*; O_HALVINGS: how often a fixed step may be halved after a failure;
# O_BREAK: 1 to land on the laws' breakpoints)
(O_AM, O_AF, O_GAMMA, O_BETA, O_HMAX, O_HMIN, O_TOL, O_NTOL, O_MAXIT, O_NEWTON, O_REFRESH, O_ADAPTIVE,
 O_SCALE, O_HFIXED, O_PRED, O_HALVINGS, O_BREAK) = range(17)
N_OPTIONS = 17
# predictors: a1 = a0 (constant), or a1 extrapolated linearly from the last two steps (a step whose Newton
# iteration fails from it is tried again from the constant one)
P_CONSTANT, P_LINEAR = range(2)
PREDICTORS = {"constant": P_CONSTANT, "linear": P_LINEAR}
# scalar state slots (S_INC, S_TOL: the last Newton increment of a step that failed to converge, and its
# tolerance; S_HCUR: the fixed step in use after a failure halved it (0: h_max), S_RUN: the successful steps
# since it last changed; S_STRAIN, S_STRAIN_EL: the largest axial strain of the last step's result and its
# element; S_UNK: which unknown S_INC and S_TOL are of, U_*)
(S_T, S_HPREV, S_HASPREV, S_LUH, S_LUVALID, S_HNEXT, S_ERR, S_FAILT, S_FAILH, S_LATE, S_INC, S_TOL, S_HCUR,
 S_RUN, S_STRAIN, S_STRAIN_EL, S_UNK) = range(17)
N_SCALARS = 17
# the unknowns of the convergence test (``newton.ga_sizes``): the increments of the coordinates, velocities and
# multipliers, and the residual of the equations of motion and constraints (the native ABI's INFO_UNKNOWN)
U_Z, U_V, U_LAMBDA, U_RESIDUAL = range(4)
#: steps that start with a fresh matrix after one whose old matrix had to be refreshed within the step
FRESH_STARTS = 4.0
#: successful steps at a halved fixed step before it doubles again
GROW_AFTER = 4.0
# counters (C_SHORT: steps taken at a halved fixed step; C_BREAK: breakpoints of the laws landed on)
C_STEPS, C_REJECTED, C_NEWTON, C_FACTOR, C_FORCE, C_SHORT, C_BREAK = range(7)
N_COUNTERS = 7
COUNTER_NAMES = ("steps", "rejected", "newton_iterations", "factorizations", "force_evaluations", "shortened",
                 "breakpoints")

#: the reason of each failure status (``native.abi.REASONS``, printf form)
MESSAGES = {status: text for status, (text, _) in REASONS.items()}


def ga_parameters(rho_inf):
    """(alpha_m, alpha_f, gamma, beta) of the generalised-alpha method for the spectral radius rho_inf at
    infinite frequency (Chung & Hulbert): second order, the high frequencies damped to rho_inf."""
    r = float(rho_inf)
    am = (2 * r - 1) / (r + 1)
    af = r / (r + 1)
    gamma = 0.5 - am + af
    beta = 0.25 * (gamma + 0.5) ** 2
    return am, af, gamma, beta
