"""The family "controller": control.py's sampled PI law (what the SpeedController FMU maps onto) as the
three native entries (``native.abi``).

    F  = the setpoint law's parameters (LAW_PARAMS floats; unused for the input setpoint)
    I  = the ABI's slots, then I[C_SETPOINT]: the setpoint law's code (drives.law_eval), -1 for the input
         speed_setpoint
    S  = [t, the PI array of control.pi_sample (its state and its gains)];  SI = [ABI version]
    u  = (speed_setpoint, measured_speed);  y = (torque,);  W, WI unused (one slot each)

``controller_step(t, h)`` is ``control.SampledController.advance_to(t + h)``: the sample at the state's time
t from the inputs there (the setpoint law at t, or the input), the command held until t + h, the output
that command; h = 0 changes nothing. ``controller_init`` sets the time and outputs the command (0 before
the first sample).
"""
from ..compiled.jit import njit
from ..control import U, pi_sample
from ..drives import LAW_PARAMS, law_eval
from .abi import (ABI_VERSION, BAD_BUFFERS, FAMILY_CONTROLLER, I_ABI, I_FAMILY, I_NF, I_NI, INFO_T, INFO_T_REACHED,
                  N_INFO, N_SIZES, OK, SZ_ABI, SZ_NIN, SZ_NINFO, SZ_NOUT, SZ_NS, SZ_NSI, SZ_NW, SZ_NWI)
from .checks import check_inputs, check_step, clear, refuse_buffers

C_SETPOINT = 4                      # I slot: the setpoint law's code, -1: the input
C_HEADER = 8
CS_T, CS_P = 0, 1                   # S: the time, the PI array
N_S, N_SI, N_IN, N_OUT = 1 + LAW_PARAMS, 1, 2, 1


@njit
def _is_controller(F, I):
    return (I.shape[0] >= C_HEADER and I[I_ABI] == ABI_VERSION and I[I_FAMILY] == FAMILY_CONTROLLER
            and I[I_NI] == I.shape[0] and I[I_NF] == F.shape[0] and F.shape[0] >= LAW_PARAMS)


@njit
def controller_sizes(F, I, sizes):
    if sizes.shape[0] < N_SIZES or not _is_controller(F, I):
        return BAD_BUFFERS
    sizes[SZ_NS], sizes[SZ_NSI], sizes[SZ_NW], sizes[SZ_NWI] = N_S, N_SI, 1, 1
    sizes[SZ_NIN], sizes[SZ_NOUT], sizes[SZ_NINFO], sizes[SZ_ABI] = N_IN, N_OUT, N_INFO, ABI_VERSION
    return OK


@njit
def _check(F, I, S, SI, u, du, y, info):
    if not clear(info):
        return BAD_BUFFERS
    if not _is_controller(F, I) or S.shape[0] != N_S or SI.shape[0] != N_SI or u.shape[0] < N_IN \
            or du.shape[0] < N_IN or y.shape[0] < N_OUT:
        return refuse_buffers(info)
    return check_inputs(u, du, N_IN, info)


@njit
def controller_init(F, I, S, SI, W, WI, t0, u, du, y, info):
    status = _check(F, I, S, SI, u, du, y, info)
    if status != OK:
        return status
    SI[0] = ABI_VERSION
    S[CS_T] = t0
    y[0] = S[CS_P + U]
    info[INFO_T] = info[INFO_T_REACHED] = t0
    return OK


@njit
def controller_step(F, I, S, SI, W, WI, t, h, u, du, y, info):
    status = _check(F, I, S, SI, u, du, y, info)
    if status != OK:
        return status
    t0 = S[CS_T]
    status = check_step(t, t0, h, info)
    if status != OK:
        return status
    p = S[CS_P:CS_P + LAW_PARAMS]
    if h > 0.0:
        code = I[C_SETPOINT]
        setpoint = u[0] if code < 0 else law_eval(code, F[0:LAW_PARAMS], t0, 0, F[0:0])
        pi_sample(p, setpoint, u[1], t0)
        S[CS_T] = t + h
    y[0] = p[U]
    info[INFO_T] = info[INFO_T_REACHED] = S[CS_T]
    return OK
