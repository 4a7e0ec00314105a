"""The report of an advance: its status and the integrator's scalars into the native ABI's ``info`` slots
(``native.abi``), from which ``abi.format_message`` makes the message; a Newton failure names the unknown
that did not converge (``newton.ga_sizes``), its increment and its tolerance. The integrator (from Python) and
the native entries (compiled) both use it, so that a failure reads the same on either path."""
from ...compiled.jit import njit
from ...native.abi import (H_MIN, INFO_DETAIL, INFO_ERROR, INFO_FAIL_H, INFO_FAIL_T, INFO_H_MIN, INFO_HALVINGS,
                           INFO_INCREMENT, INFO_MAX_ITERATIONS, INFO_MESSAGE, INFO_STATUS, INFO_STRAIN,
                           INFO_STRAIN_ELEMENT, INFO_T, INFO_T_REACHED, INFO_TOLERANCE, INFO_UNKNOWN, MAX_ITERATIONS,
                           DIVERGED, IMPLAUSIBLE, MSG_H_MIN_AFTER, MSG_IMPLAUSIBLE, MSG_NEWTON, OK, UNKNOWNS)
from .method import (O_HALVINGS, O_HMIN, O_MAXIT, S_ERR, S_FAILH, S_FAILT, S_INC, S_STRAIN, S_STRAIN_EL, S_T, S_TOL,
                     S_UNK)

N_UNKNOWNS = len(UNKNOWNS)


@njit
def ga_report(status, scal, opts, info):
    """Fill ``info`` from an advance's ``status`` (a negative one: h_min reached because of the failure
    -status) and the scalars ``scal`` it left; returns the ABI status (> 0 for every failure)."""
    code = status
    detail = 0
    message = status
    if status < 0:
        code = H_MIN
        detail = -status
        message = MSG_H_MIN_AFTER - status
    info[INFO_STATUS] = code
    info[INFO_DETAIL] = detail
    info[INFO_T] = scal[S_T]
    info[INFO_T_REACHED] = scal[S_T]
    info[INFO_ERROR] = scal[S_ERR]
    info[INFO_MAX_ITERATIONS] = opts[O_MAXIT]
    info[INFO_H_MIN] = opts[O_HMIN]
    info[INFO_HALVINGS] = opts[O_HALVINGS]
    if status != OK:
        info[INFO_FAIL_T] = scal[S_FAILT]
        info[INFO_FAIL_H] = scal[S_FAILH]
        info[INFO_STRAIN] = scal[S_STRAIN]
        info[INFO_STRAIN_ELEMENT] = scal[S_STRAIN_EL]
    if status == IMPLAUSIBLE:
        message = MSG_IMPLAUSIBLE
    info[INFO_MESSAGE] = message
    newton = status == DIVERGED or status == MAX_ITERATIONS or status == -DIVERGED or status == -MAX_ITERATIONS
    info[INFO_UNKNOWN] = scal[S_UNK] if newton else -1.0
    info[INFO_INCREMENT] = scal[S_INC] if newton else 0.0
    info[INFO_TOLERANCE] = scal[S_TOL] if newton else 0.0
    if newton:          # the message that names the unknown which did not converge, and by how much
        info[INFO_MESSAGE] = (MSG_NEWTON + 2 * N_UNKNOWNS * (status < 0) + N_UNKNOWNS * (abs(status) - DIVERGED)
                              + int(scal[S_UNK]))
    return code
