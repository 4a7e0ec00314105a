"""Time integrators behind the contract of ``integrators.base``."""
from .base import Integrator, IntegratorState, StepResult
from .generalized_alpha import GeneralizedAlpha
from .scipy_ivp import SOLVERS, ScipyIVP, cholesky_transform

METHODS = ("generalized_alpha",) + tuple(SOLVERS)


def make_integrator(system, method="generalized_alpha", **options):
    """An integrator for ``system``: "generalized_alpha" or one of scipy's RK45, DOP853, Radau, BDF, LSODA.

    Options: h_max, h_min, tol for all; rho_inf, adaptive, newton_tol, max_iterations, jacobian for
    generalized_alpha; baumgarte for the scipy methods."""
    if method == "generalized_alpha":
        return GeneralizedAlpha(system, **options)
    if method in SOLVERS:
        for key in ("rho_inf", "adaptive", "newton_tol", "max_iterations", "jacobian"):
            options.pop(key, None)
        return ScipyIVP(system, method=method, **options)
    raise ValueError(f"method must be one of {list(METHODS)}, got {method!r}")


__all__ = ["Integrator", "IntegratorState", "StepResult", "GeneralizedAlpha", "ScipyIVP", "METHODS",
           "make_integrator", "cholesky_transform"]
