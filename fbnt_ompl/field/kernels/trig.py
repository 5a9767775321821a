"""Sine and cosine of a row of values in one vectorisable loop, for the compiled SIREN layers.

numba's ``math.sin`` and ``math.cos`` are calls into the C library, one value at a time, which keeps LLVM from using
the vector units over a layer's row; a SIREN step of the descent spends about 40 % of its time in them. Here the
argument is reduced to ``r`` in [-pi/4, pi/4] around the nearest multiple ``k`` of pi/2 (pi/2 in three parts, the
first two exact in ``k`` times them for ``|k| < 2^23``, Cody and Waite's reduction), ``sin r`` and ``cos r`` are
their Taylor series (the first omitted terms, ``r^17 / 17!`` and ``r^18 / 18!``, are below 5e-17 there) and the
quadrant ``k mod 4`` picks and signs them with arithmetic, not branches, so that the loop vectorises. Within 2.3e-16
of the C library's values for ``|x|`` up to 1e6 (``tests/field/test_trig.py``); 20 sines and cosines take about
65 ns here, against about 520 ns through ``math``.
"""

from __future__ import annotations

import math

from numba import njit

PIO2_HI = 1.570796325802803
"""pi/2 to 30 bits: ``k * PIO2_HI`` is exact for ``|k| < 2^23``."""
PIO2_MID = 9.920935791635221e-10
"""The next 30 bits of pi/2."""
PIO2_LO = 5.170182981794105e-19
"""What is left of pi/2 (to double precision)."""
TWO_OVER_PI = 0.6366197723675814


@njit(cache=True, inline="always")
def sincos1(x: float) -> tuple:
    """``(sin x, cos x)`` of one value, written so that a loop of it vectorises (see the module docstring)."""
    k = math.floor(x * TWO_OVER_PI + 0.5)
    r = ((x - k * PIO2_HI) - k * PIO2_MID) - k * PIO2_LO
    r2 = r * r
    s = r * (1.0 + r2 * (-1.0 / 6 + r2 * (1.0 / 120 + r2 * (-1.0 / 5040 + r2 * (1.0 / 362880 + r2 * (
        -1.0 / 39916800 + r2 * (1.0 / 6227020800 + r2 * (-1.0 / 1307674368000))))))))
    c = 1.0 + r2 * (-0.5 + r2 * (1.0 / 24 + r2 * (-1.0 / 720 + r2 * (1.0 / 40320 + r2 * (-1.0 / 3628800 + r2 * (
        1.0 / 479001600 + r2 * (-1.0 / 87178291200 + r2 * (1.0 / 20922789888000))))))))
    q = k - 4.0 * math.floor(k * 0.25)  # the quadrant 0-3, as a float
    odd = q - 2.0 * math.floor(q * 0.5)  # 1 in quadrants 1 and 3: sine and cosine swap
    sign_s = 1.0 - 2.0 * math.floor(q * 0.5)  # -1 in quadrants 2 and 3
    q1 = q + 1.0 - 4.0 * math.floor((q + 1.0) * 0.25)
    sign_c = 1.0 - 2.0 * math.floor(q1 * 0.5)  # -1 in quadrants 1 and 2
    return sign_s * ((1.0 - odd) * s + odd * c), sign_c * ((1.0 - odd) * c + odd * s)


@njit(cache=True)
def sincos(x, n, s, c):
    """``s[j], c[j] = sin x[j], cos x[j]`` for ``j < n`` (arrays ``[>= n]``)."""
    for j in range(n):
        s[j], c[j] = sincos1(x[j])
