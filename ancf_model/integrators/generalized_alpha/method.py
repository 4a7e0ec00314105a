"""The generalised-alpha method's parameters (Chung & Hulbert) and the slots of its packed state: the
statuses of a step, the verdicts of a Newton iteration, the option, scalar and counter slots that the
compiled pieces (``newton``, ``step``, ``drivers``) and the integrator class share, and the messages of
the failure statuses."""


# statuses of a step or an advance
OK, DIVERGED, MAX_ITERATIONS, NON_FINITE, SINGULAR, H_MIN, EVALUATION = range(7)
# verdicts of one Newton iteration
CONTINUE, CONVERGED, GROWING, REJECT = range(4)
# option slots
(O_AM, O_AF, O_GAMMA, O_BETA, O_HMAX, O_HMIN, O_TOL, O_NTOL, O_MAXIT, O_NEWTON, O_REFRESH, O_ADAPTIVE,
 O_SCALE, O_HFIXED) = range(14)
N_OPTIONS = 14
# scalar state slots
S_T, S_HPREV, S_HASPREV, S_LUH, S_LUVALID, S_HNEXT, S_ERR, S_FAILT, S_FAILH, S_LATE = range(10)
N_SCALARS = 10
#: steps that start with a fresh matrix after one whose old matrix had to be refreshed within the step
FRESH_STARTS = 4.0
# counters
C_STEPS, C_REJECTED, C_NEWTON, C_FACTOR, C_FORCE = range(5)

MESSAGES = {DIVERGED: "Newton iteration diverged", MAX_ITERATIONS: "Newton iteration did not converge in {it} iterations",
            NON_FINITE: "non-finite state", SINGULAR: "singular or non-finite iteration matrix",
            EVALUATION: "the model could not be evaluated"}


def ga_parameters(rho_inf):
    """(alpha_m, alpha_f, gamma, beta) of the generalised-alpha method for the spectral radius rho_inf at
    infinite frequency (Chung & Hulbert): second order, the high frequencies damped to rho_inf."""
    r = float(rho_inf)
    am = (2 * r - 1) / (r + 1)
    af = r / (r + 1)
    gamma = 0.5 - am + af
    beta = 0.25 * (gamma + 0.5) ** 2
    return am, af, gamma, beta
