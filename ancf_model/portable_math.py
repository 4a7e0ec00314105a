"""exp, sin and cos from + - * / alone: the same bits on every CPU.

The numbers of a model (shape functions, element matrices, Gauss rules, reference coordinates) are built in
Python, possibly on another machine than the one that steps the model. numpy's elementwise exp, sin, cos
and power pick SIMD kernels by CPU at run time, and glibc's libm picks FMA or SSE2 variants of exp, sin,
cos by CPU too; both may differ in the last bit between machines. These functions use IEEE double
additions, multiplications and divisions only (which CPython never fuses), so they give identical results
everywhere. They are the classic fdlibm algorithms (as in musl): argument reduction by ln 2 and by pi/2
(Cody-Waite, in three parts), then the minimax polynomials of fdlibm's kernels; errors below one unit in
the last place, which the tests check against the platform's libm.

Arguments: exp any float; sin and cos |x| <= ``TRIG_LIMIT`` (the model never needs more).
"""
import math

LN2_HI, LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10
INV_LN2 = 1.44269504088896338700e+00
EXP_P = (1.66666666666666019037e-01, -2.77777777770155933842e-03, 6.61375632143793436117e-05,
         -1.65339022054652515390e-06, 4.13813679705723846039e-08)
EXP_MAX, EXP_MIN = 709.782712893383973096, -745.13321910194110842

SIN_S = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
         2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
COS_C = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
         -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)
PIO4 = 7.85398163397448278999e-01
INV_PIO2 = 6.36619772367581382433e-01
PIO2 = ((1.57079632673412561417e+00, 6.07710050650619224932e-11),     # pi/2 in three parts, each with its
        (6.07710050630396597660e-11, 2.02226624879595063154e-21),     # tail (the head has trailing zero bits,
        (2.02226624871116645580e-21, 8.47842766036889956997e-32))     # so n * head is exact)
ROUND = 1.5 * 2.0 ** 52           # x + ROUND - ROUND rounds x to an integer (|x| < 2^51)
TRIG_LIMIT = 2.0 ** 19 * math.pi


def exp(x: float) -> float:
    """e^x (fdlibm's e_exp: x = k ln 2 + r, |r| <= ln 2 / 2, e^r from a rational form)."""
    x = float(x)
    if x != x:
        return x
    if x > EXP_MAX:
        return math.inf
    if x < EXP_MIN:
        return 0.0
    ax = abs(x)
    if ax > 0.5 * LN2_HI:
        k = int(INV_LN2 * x + (0.5 if x >= 0 else -0.5)) if ax >= 1.5 * LN2_HI else (1 if x > 0 else -1)
        hi = x - k * LN2_HI
        lo = k * LN2_LO
        r = hi - lo
    elif ax > 2.0 ** -28:
        k, hi, lo, r = 0, x, 0.0, x
    else:
        return 1.0 + x
    p1, p2, p3, p4, p5 = EXP_P
    rr = r * r
    c = r - rr * (p1 + rr * (p2 + rr * (p3 + rr * (p4 + rr * p5))))
    y = 1.0 + (r * c / (2.0 - c) - lo + hi)
    return y if k == 0 else math.ldexp(y, k)


def _sin_kernel(x, y, tail):
    """sin(x + y) for |x + y| <= pi/4, y the tail of the reduced argument (``tail``: y is nonzero)."""
    s1, s2, s3, s4, s5, s6 = SIN_S
    z = x * x
    w = z * z
    r = s2 + z * (s3 + z * s4) + z * w * (s5 + z * s6)
    v = z * x
    if not tail:
        return x + v * (s1 + z * r)
    return x - ((z * (0.5 * y - v * r) - y) - v * s1)


def _cos_kernel(x, y):
    c1, c2, c3, c4, c5, c6 = COS_C
    z = x * x
    w = z * z
    r = z * (c1 + z * (c2 + z * c3)) + w * w * (c4 + z * (c5 + z * c6))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + (z * r - x * y))


def _reduce(x):
    """(n, y0, y1) with x = n pi/2 + y0 + y1, |y0 + y1| <= pi/4 (fdlibm's medium case: one to three
    rounds of the three-part pi/2, as many as the cancellation needs)."""
    if not abs(x) <= TRIG_LIMIT:
        raise ValueError(f"portable sin/cos take |x| <= {TRIG_LIMIT:.6g}, got {x!r}")
    fn = x * INV_PIO2 + ROUND - ROUND
    n = int(fn)
    ex = math.frexp(x)[1]
    head, tail = PIO2[0]
    r = x - fn * head
    w = fn * tail
    y0 = r - w
    for (head, tail), cancelled in zip(PIO2[1:], (16, 49)):     # more bits where the first rounds cancel
        if ex - math.frexp(y0)[1] <= cancelled:
            break
        t = r
        w = fn * head
        r = t - w
        w = fn * tail - ((t - r) - w)
        y0 = r - w
    return n, y0, (r - y0) - w


def _turned(quadrant, y0, y1):
    """sin(quadrant pi/2 + y0 + y1)."""
    quadrant &= 3
    if quadrant == 0:
        return _sin_kernel(y0, y1, True)
    if quadrant == 1:
        return _cos_kernel(y0, y1)
    if quadrant == 2:
        return -_sin_kernel(y0, y1, True)
    return -_cos_kernel(y0, y1)


def sin(x: float) -> float:
    x = float(x)
    if abs(x) <= PIO4:
        return x if abs(x) < 2.0 ** -26 else _sin_kernel(x, 0.0, False)
    return _turned(*_reduce(x))


def cos(x: float) -> float:
    x = float(x)
    if abs(x) <= PIO4:
        return 1.0 if abs(x) < 2.0 ** -27 else _cos_kernel(x, 0.0)
    n, y0, y1 = _reduce(x)
    return _turned(n + 1, y0, y1)
