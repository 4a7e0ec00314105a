"""Generalised-alpha method (Chung & Hulbert 1993) in the form of Arnold & Bruls (2007) for
constrained mechanical systems, with Newton iterations on the analytic Jacobian.

Parameters from the spectral radius at infinity rho_inf in [0, 1]:
    alpha_m = (2 rho - 1)/(rho + 1),  alpha_f = rho/(rho + 1),
    gamma = 1/2 - alpha_m + alpha_f,  beta = (gamma + 1/2)^2 / 4.
Recurrences with the pseudo-acceleration abar:
    z1 = z0 + h v0 + h^2 (1/2 - beta) abar0 + h^2 beta abar1,   v1 = v0 + h (1 - gamma) abar0 + h gamma abar1,
    (1 - alpha_m) abar1 + alpha_m abar0 = (1 - alpha_f) a1 + alpha_f a0,
and the equations of motion and constraints hold at t1 (index-3 form). Newton stops when every unknown has
converged (``newton.ga_sizes``): the increment of the coordinates (or its extrapolation for a contracting
modified Newton) is below ``newton_tol`` times the step's displacement |z1 - z0| (an absolute tolerance
would let velocity errors of 2/h times that amount into small-amplitude motions; the tolerance's floor is
1e-15 of the coordinates' size; an iteration that stagnates below 1e-13 of it has reached round-off), those
of the velocities and the multipliers are below ``newton_tol`` relative to their size, and the
mass-weighted residual is below the coordinates' tolerance; a step that does not converge names the
unknown that did not, its size and its tolerance. Newton works on (dz, beta h^2 dlambda) with the iteration matrix
[[M (1-alpha_m)/(1-alpha_f) + beta h^2 (K + H_lambda) + gamma h D, G^T], [G, 0]] (D: damping).

The LU factors of the iteration matrix are reused across iterations and steps (modified Newton) while
the iteration contracts fast enough. When the contraction rate exceeds ``refresh_rate``, or predicts more
than 5 further iterations (or more than are left), the matrix is refreshed at the current iterate, every iteration if need be
(then it is Newton's method); a correction that grew with an old matrix is taken back and redone with a
matrix at the iterate it started from (or, if no matrix of this step was fresh yet, the step starts
again from the predictor with a fresh one), and the rest of that step uses Newton's method; corrections
taken back do not count against ``max_iterations``. A step that began with an old matrix and had to
refresh it makes the next ``FRESH_STARTS`` (4) steps begin with a fresh one: on a fast-spinning beam
the matrix ages within a step, and starting fresh saves iterations and factorizations (benchmarks/core.py
prints them per step). A step fails only when the iteration still grows with fresh matrices (twice by
more than 2x), does not converge in ``max_iterations``, or meets a singular matrix or a non-finite value.
``jacobian="newton"`` refreshes every iteration. The factors belong to the state (``extra["lu"]``), so a
restored state continues bit-identically.

Fixed step: ``advance`` uses equal steps of at most h_max that land on the target. Adaptive
(``adaptive=True``): the local error estimate err = h^2 |beta - 1/6| |a1 - a0| (Zienkiewicz & Xie),
weighted by atol + rtol |z|, controls the step; a failed Newton iteration cuts the step by 4.

Step control (``drivers.ga_advance_with``): a step that fails from the linear predictor is tried again
from a1 = a0; a fixed step that still fails is halved (down to h_max / 2^max_halvings) and grows back
after 4 successes; a converged step with an axial strain beyond 100 % fails (the model tears apart); a
step lands on each breakpoint of the laws, holds their left limit there and restarts from the right one
(``ga_load_jump``).

The method is written once, as compiled pieces (``newton``: predictor, iteration matrix, Newton correction,
the convergence verdict, the step-size control; ``step``: one step of them). ``drivers.ga_advance`` strings
them together in compiled code for a system whose every law is compiled: a whole ``advance`` interval is one
call. Any other system (one with a Python time function, or a test double with only ``forces``) runs the
same pieces from a Python loop (``python_driver``). ``method`` holds the parameters and the slots of the
packed state; ``integrator`` the ``GeneralizedAlpha`` class.
"""
from .integrator import GeneralizedAlpha
from .method import ga_parameters

__all__ = ["GeneralizedAlpha", "ga_parameters"]
