"""The native ABI's constants, defined once: version, families, the slots of ``I`` every family shares, the
``sizes`` and ``info`` slots, the statuses, and the message templates.

Entries (the same signature for every family; in C ``int64_t ancf_<family>_<entry>(...)`` with pointers):

    <family>_sizes(F, I, sizes)                                  sizes[SZ_*]
    <family>_init(F, I, S, SI, W, WI, t0, u, du, y, info)        the consistent state at t0, outputs y
    <family>_step(F, I, S, SI, W, WI, t, h, u, du, y, info)      one communication step t -> t + h

Return value: ``OK``; > 0 the step failed (S and SI are as before the call, the reason is in info); < 0 a
bad argument (nothing changed). ``info`` (float64, ``N_INFO`` slots, fixed meaning ``INFO_*``) carries
the details; ``info[INFO_MESSAGE]`` names the template (``TEMPLATES``: a printf format with only double
conversions, and the info slots of its arguments), so that a C caller formats the message with
``snprintf(buf, n, text, info[a0], info[a1], ...)`` and Python with ``format_message(info)``: the same text.
"""

ABI_VERSION = 7
FAMILY_MECHANISM, FAMILY_CONTROLLER = 1, 2
FAMILIES = {"mechanism": FAMILY_MECHANISM, "controller": FAMILY_CONTROLLER}

# the first slots of I, the same for every family: the ABI version, the family, len(F), len(I)
I_ABI, I_FAMILY, I_NF, I_NI = range(4)
N_ABI_SLOTS = 4

# sizes[]: the lengths of S, SI, W, WI, u (= du), y, info, and the ABI version
SZ_NS, SZ_NSI, SZ_NW, SZ_NWI, SZ_NIN, SZ_NOUT, SZ_NINFO, SZ_ABI = range(8)
N_SIZES = 8

# statuses: 0 ok; > 0 the step failed (the generalized-alpha statuses); < 0 a bad argument
OK, DIVERGED, MAX_ITERATIONS, NON_FINITE, SINGULAR, H_MIN, EVALUATION, IMPLAUSIBLE = range(8)
BAD_BUFFERS, BAD_TIME, BAD_STEP, BAD_INPUT = -1, -2, -3, -4

# info[]
(INFO_STATUS,          # the status returned
 INFO_DETAIL,          # H_MIN: the failure that drove the step below h_min (0: the error estimate);
                       # BAD_INPUT: the index of the input
 INFO_MESSAGE,         # the template of the message (index into TEMPLATES)
 INFO_T,               # the time of the state in S on return
 INFO_T_REACHED,       # how far the integrator got (the last accepted sub-step)
 INFO_FAIL_T,          # the end time of the step that failed
 INFO_FAIL_H,          # its size
 INFO_STEPS,           # steps attempted in this call
 INFO_REJECTED,        # steps rejected (shortened) in this call
 INFO_NEWTON,          # Newton iterations in this call
 INFO_FACTORIZATIONS,  # iteration matrices factored in this call
 INFO_ERROR,           # the local error estimate of the last step (adaptive stepping; 0 otherwise)
 INFO_UNKNOWN,         # the unknown whose Newton iteration did not converge (UNKNOWNS); -1 none
 INFO_INCREMENT,       # its last increment (or residual), the largest of its components
 INFO_TOLERANCE,       # the tolerance it was tested against
 INFO_MAX_ITERATIONS,  # the integrator's max_iterations
 INFO_H_MIN,           # the integrator's h_min
 INFO_ARG,             # a bad argument's value (t, h, an input)
 INFO_EXPECTED,        # what it should have been (the state's time)
 INFO_STRAIN,          # IMPLAUSIBLE: the largest axial strain of the step's result
 INFO_STRAIN_ELEMENT,  # its element (system order, from 0)
 INFO_HALVINGS,        # how often a fixed step may be halved after a failure (the floor is h_max / 2^this)
 INFO_WARNING,         # a successful step: the template of a warning to log once (0: none; MSG_ESTIMATE_PASSED,
                       # MSG_HELD_PASSED: an error-estimate output, or its held input's cost, passed its accuracy)
 INFO_WARNING_VALUE,   # the estimate (or the held input's cost) that passed
 INFO_WARNING_LIMIT,   # the accuracy it passed
 ) = range(25)
N_INFO = 28                # the slots after INFO_WARNING_LIMIT are reserved

#: the unknowns of the Newton iteration's convergence test, by INFO_UNKNOWN (the generalized-alpha U_*)
UNKNOWNS = ("the coordinates' increment", "the velocities' increment", "the multipliers' increment",
            "the residual (in displacement or force units)")
_AT = " at t=%.6g (h=%.3g)"
_HMIN = "step size %.3g below h_min=%.3g at t=%.6g: "
_FAILED = (INFO_FAIL_T, INFO_FAIL_H)
_FAILED_HMIN = (INFO_FAIL_H, INFO_H_MIN, INFO_T_REACHED)

#: the reasons of the failure statuses (their texts alone; the templates add where)
REASONS = {DIVERGED: ("Newton iteration diverged", ()),
           MAX_ITERATIONS: ("Newton iteration did not converge in %.0f iterations", (INFO_MAX_ITERATIONS,)),
           NON_FINITE: ("non-finite state", ()),
           SINGULAR: ("singular or non-finite iteration matrix", ()),
           EVALUATION: ("the model could not be evaluated", ())}


def _templates():
    out = [("ok", ())] + [None] * 6
    for status, (text, args) in REASONS.items():
        out[status] = (text + _AT, args + _FAILED)
    out[H_MIN] = (_HMIN + "error estimate %.3g > 1 at t=%.6g", _FAILED_HMIN + (INFO_ERROR, INFO_FAIL_T))
    for status in (DIVERGED, MAX_ITERATIONS, NON_FINITE, SINGULAR, H_MIN, EVALUATION):   # H_MIN after a failure
        text, args = REASONS.get(status, ("error estimate %.3g > 1", (INFO_ERROR,)))
        out.append((_HMIN + text + " at t=%.6g", _FAILED_HMIN + args + (INFO_FAIL_T,)))
    out += [("the buffers are not a model of this family at ABI version %.0f", (INFO_ARG,)),
            ("t=%.17g is not the time of the state, %.17g", (INFO_ARG, INFO_EXPECTED)),
            ("the step h=%.17g is not a finite number >= 0", (INFO_ARG,)),
            ("input %.0f is not finite: %.17g", (INFO_DETAIL, INFO_ARG)),
            ("no consistent accelerations at t=%.6g: the mass matrix, augmented with the constraint Jacobian, "
             "is singular (a body without mass and without a drive?)", (INFO_T,))]
    out.append(("the model tears apart: an axial strain of %.3g in element %.0f" + _AT,
                (INFO_STRAIN, INFO_STRAIN_ELEMENT) + _FAILED))
    for after in (False, True):                     # a Newton failure, with its unknown (MSG_NEWTON)
        for status in (DIVERGED, MAX_ITERATIONS):
            text, args = REASONS[status]
            text, args = ((_HMIN + text + " at t=%.6g", _FAILED_HMIN + args + (INFO_FAIL_T,)) if after else
                          (text + _AT, args + _FAILED))
            for unknown in UNKNOWNS:
                out.append((text + ": " + unknown + " %.3g (tolerance %.3g)", args + (INFO_INCREMENT, INFO_TOLERANCE)))
    out += [("the estimated error %.3g of the output passed the stated accuracy %.3g at t=%.6g: the results are "
             "less accurate than asked for (a finer model, mesh or step, or a larger accuracy)",
             (INFO_WARNING_VALUE, INFO_WARNING_LIMIT, INFO_T)),
            ("holding the inputs over the communication step costs an estimated %.3g of the output, more than "
             "the stated accuracy %.3g (at t=%.6g): give the inputs' derivatives or take shorter communication "
             "steps", (INFO_WARNING_VALUE, INFO_WARNING_LIMIT, INFO_T))]
    out.append(("the state's header (SI) is not this model's layout: the state of another model, or a corrupted "
                "one", ()))
    return tuple(out)


#: (printf format, info slots of its arguments) by message number
TEMPLATES = _templates()
#: message numbers: a failure status k <= EVALUATION is its own; H_MIN after a failure status k is
#: MSG_H_MIN_AFTER + k; IMPLAUSIBLE (a step whose result has an axial strain beyond ``PLAUSIBLE_STRAIN``)
#: is MSG_IMPLAUSIBLE
MSG_H_MIN_AFTER = 6
MSG_BAD_BUFFERS, MSG_BAD_TIME, MSG_BAD_STEP, MSG_BAD_INPUT, MSG_INCONSISTENT, MSG_IMPLAUSIBLE = range(13, 19)
#: a Newton failure (DIVERGED, MAX_ITERATIONS) that names its unknown u (INFO_UNKNOWN): MSG_NEWTON + 4 (status -
#: DIVERGED) + u, and after h_min was reached because of it, 2 len(UNKNOWNS) further
MSG_NEWTON = 19
#: warnings of a successful step (INFO_WARNING), after the Newton failures' templates
MSG_ESTIMATE_PASSED, MSG_HELD_PASSED = 35, 36
#: a state whose header does not match its model's layout
MSG_BAD_HEADER = 37
#: an axial strain beyond which no beam model here holds (a step that reaches it fails: the model tears)
PLAUSIBLE_STRAIN = 1.0
assert TEMPLATES[MSG_H_MIN_AFTER + DIVERGED][0].endswith("diverged at t=%.6g") and len(TEMPLATES) == 38


def format_message(info) -> str:
    """The message of ``info`` (what a C caller gets from ``snprintf`` with the same template)."""
    text, args = TEMPLATES[int(info[INFO_MESSAGE])]
    return text % tuple(float(info[slot]) for slot in args)
