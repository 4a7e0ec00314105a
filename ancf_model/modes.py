"""Clamped-clamped beam modes of the CMS element (Eq. 12-14).

phi_k(xi) = C_k {(sinh l - sin l)(cosh l xi - cos l xi) - (sinh l xi - sin l xi)(cosh l - cos l)}  (Eq. 12)
with l = lambda_k a root of cos(l) cosh(l) = 1 (Eq. 13) and C_k chosen so that int_0^1 phi_k^2 = 1 (Eq. 14).

Dividing Eq. 12 by C_k (sinh l - sin l) gives the classical form
    phi = cosh(l xi) - cos(l xi) - sigma (sinh(l xi) - sin(l xi)),  sigma = (cosh l - cos l)/(sinh l - sin l),
whose integral of phi^2 over [0, 1] is exactly 1 for every root, so C_k = 1 / (sinh l - sin l).
The printed sinh/cosh form cancels catastrophically for large l (all digits are lost near k = 8), so the
modes are evaluated in exponential form:
    cosh(x) - sigma sinh(x) = (1 - sigma)/2 e^x + (1 + sigma)/2 e^-x,
with (1 - sigma) e^(l xi) = 2 (cos l - sin l - e^-l) e^(l (xi - 1)) / (1 - e^-2l - 2 e^-l sin l), which never
overflows and never cancels. The roots are a table and exp, sin, cos come from ``portable_math``, so that the
modes have the same bits on every CPU.
"""
from functools import lru_cache

import numpy as np

from .portable_math import cos, exp, sin

MAX_MODES = 10


def check_mode_count(n_modes):
    """ValueError unless ``n_modes`` is an integer in 0..MAX_MODES."""
    if not isinstance(n_modes, (int, np.integer)) or not 0 <= n_modes <= MAX_MODES:
        raise ValueError(f"n_modes must be an integer in 0..{MAX_MODES}, got {n_modes!r}")


#: lambda_1..lambda_10, the roots of cos(l) cosh(l) = 1 (Eq. 13), correctly rounded (computed once by Newton's
#: method in 60-digit decimal arithmetic): a table, so that every machine uses the same bits
ROOTS = (4.730040744862704, 7.853204624095838, 10.995607838001671, 14.137165491257464, 17.27875965739948,
         20.42035224562606, 23.561944902040455, 26.703537555508188, 29.845130209103253, 32.98672286269282)


def roots(n_modes: int) -> np.ndarray:
    """lambda_1..lambda_n, roots of cos(l) cosh(l) = 1 (Eq. 13): 4.730041, 7.853205, 10.995608, ..."""
    check_mode_count(n_modes)
    return np.array(ROOTS[:n_modes])


@lru_cache(maxsize=None)
def _coefficients(n_modes: int):
    """(lambda_k, sigma_k, (1 - sigma_k) e^lambda_k) for k = 1..n_modes (``portable_math``: the same bits
    on every CPU)."""
    out = []
    for lam in ROOTS[:n_modes]:
        em = exp(-lam)
        denom = 1.0 - em * em - 2.0 * em * sin(lam)          # (sinh l - sin l) * 2 e^-l
        sigma = (1.0 + em * em - 2.0 * em * cos(lam)) / denom  # (cosh l - cos l)/(sinh l - sin l)
        growth = (cos(lam) - sin(lam) - em) * 2.0 / denom      # (1 - sigma) e^l
        out.append((lam, sigma, growth))
    return tuple(out)


def mode_shapes(xi, n_modes: int, derivative: int = 0) -> np.ndarray:
    """phi_k(xi) or its derivative d^m phi_k / d xi^m (m = 0, 1, 2), shape (len(xi), n_modes).

    Normalised so that int_0^1 phi_k^2 d xi = 1 (Eq. 14) and phi = phi' = 0 at xi = 0 and xi = 1.
    """
    check_mode_count(n_modes)
    if derivative not in (0, 1, 2):
        raise ValueError(f"derivative must be 0, 1 or 2, got {derivative!r}")
    xi = np.atleast_1d(np.asarray(xi, dtype=float))
    out = np.zeros((xi.shape[0], n_modes))
    for k, (lam, sigma, growth) in enumerate(_coefficients(n_modes)):
        scale = 1.0 if derivative == 0 else (lam if derivative == 1 else lam * lam)
        for i, x_i in enumerate(xi.tolist()):
            x = lam * x_i
            up = 0.5 * growth * exp(lam * (x_i - 1.0))   # (1 - sigma)/2 e^(l xi)
            down = 0.5 * (1.0 + sigma) * exp(-x)          # (1 + sigma)/2 e^(-l xi)
            c, s = cos(x), sin(x)
            if derivative == 0:
                out[i, k] = up + down - c + sigma * s
            elif derivative == 1:
                out[i, k] = scale * (up - down + s + sigma * c)
            else:
                out[i, k] = scale * (up + down + c - sigma * s)
    return out
