"""The argument checks every native entry shares: a refusal fills ``info`` (``abi``) and returns the status."""
import math

from ..compiled.jit import njit
from .abi import (BAD_BUFFERS, BAD_INPUT, BAD_STEP, BAD_TIME, INFO_ARG, INFO_DETAIL, INFO_EXPECTED, INFO_MESSAGE,
                  INFO_STATUS, MSG_BAD_BUFFERS, MSG_BAD_INPUT, MSG_BAD_STEP, MSG_BAD_TIME, ABI_VERSION, N_INFO, OK)

#: how far the t of a call may be from the state's time (relative, at least 1 s): the FMU's tolerance
TIME_TOLERANCE = 1e-9


@njit
def refuse(info, status, message, arg, expected, detail):
    info[INFO_STATUS] = status
    info[INFO_MESSAGE] = message
    info[INFO_ARG] = arg
    info[INFO_EXPECTED] = expected
    info[INFO_DETAIL] = detail
    return status


@njit
def refuse_buffers(info):
    return refuse(info, BAD_BUFFERS, MSG_BAD_BUFFERS, ABI_VERSION, 0.0, 0.0)


@njit
def clear(info):
    """False if info is too short to report in (the caller returns BAD_BUFFERS); else zeroes it."""
    if info.shape[0] < N_INFO:
        return False
    for k in range(N_INFO):
        info[k] = 0.0
    return True


@njit
def check_inputs(u, du, n, info):
    """OK, or BAD_INPUT (the index in INFO_DETAIL) for the first input value or slope that is not finite."""
    for k in range(n):
        if not (abs(u[k]) < math.inf and abs(du[k]) < math.inf):
            return refuse(info, BAD_INPUT, MSG_BAD_INPUT, u[k] if not abs(u[k]) < math.inf else du[k], 0.0, k)
    return OK


@njit
def check_step(t, t0, h, info):
    """OK, or BAD_TIME (t is not the state's time t0) or BAD_STEP (h is not a finite number >= 0)."""
    if not abs(t - t0) <= TIME_TOLERANCE * max(1.0, abs(t0)):
        return refuse(info, BAD_TIME, MSG_BAD_TIME, t, t0, 0.0)
    if not (h >= 0.0 and h < math.inf):
        return refuse(info, BAD_STEP, MSG_BAD_STEP, h, 0.0, 0.0)
    return OK
