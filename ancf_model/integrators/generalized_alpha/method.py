"""The generalised-alpha method's parameters (Chung & Hulbert) and the slots of its packed state: the
statuses of a step, the verdicts of a Newton iteration, the option, scalar and counter slots that the
compiled pieces (``newton``, ``step``, ``drivers``) and the integrator class share. The statuses and the
texts of their messages are the native ABI's (``native.abi``), defined once."""
from ...native.abi import (DIVERGED, EVALUATION, H_MIN, MAX_ITERATIONS, NON_FINITE, OK, REASONS,  # noqa: F401
                           SINGULAR)

# statuses of a step or an advance: OK, DIVERGED, MAX_ITERATIONS, NON_FINITE, SINGULAR, H_MIN, EVALUATION;
# an advance that reached h_min because of a failure status k returns -k
# verdicts of one Newton iteration
CONTINUE, CONVERGED, GROWING, REJECT = range(4)
# option slots
(O_AM, O_AF, O_GAMMA, O_BETA, O_HMAX, O_HMIN, O_TOL, O_NTOL, O_MAXIT, O_NEWTON, O_REFRESH, O_ADAPTIVE,
 O_SCALE, O_HFIXED) = range(14)
N_OPTIONS = 14
# scalar state slots (S_INC, S_TOL: the last Newton increment of a step that failed to converge, and its
# tolerance)
S_T, S_HPREV, S_HASPREV, S_LUH, S_LUVALID, S_HNEXT, S_ERR, S_FAILT, S_FAILH, S_LATE, S_INC, S_TOL = range(12)
N_SCALARS = 12
#: steps that start with a fresh matrix after one whose old matrix had to be refreshed within the step
FRESH_STARTS = 4.0
# counters
C_STEPS, C_REJECTED, C_NEWTON, C_FACTOR, C_FORCE = range(5)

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
