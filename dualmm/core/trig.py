"""sin and cos of one angle in one compiled pass, for the kernels whose cost they dominate (the
compiled kinematics' joint placements)."""

from __future__ import annotations

import math

from .compile import compiled

__all__ = ["sin_cos"]

_TWO_OVER_PI = 6.36619772367581382433e-01
_HALF_PI_HIGH, _HALF_PI_LOW = 1.57079632673412561417e00, 6.07710050650619224932e-11  # π/2: 33 bits + rest
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
"""fdlibm's (``k_sin.c``, ``k_cos.c``, ``e_rem_pio2.c``) constants of :func:`sin_cos`."""


@compiled
def sin_cos(x: float) -> tuple[float, float]:
    """(sin x, cos x) in one pass: x reduced by the nearest multiple n π/2 (Cody–Waite, π/2 in two
    parts), then fdlibm's minimax polynomials of sin and cos on [−π/4, π/4] and the quadrant n mod 4
    (within 1.2e-16 of libm's on |x| < 10⁵; libm's sin and cos beyond, NaN and ±inf included).
    About twice as fast as ``math.sin`` and ``math.cos``, the largest cost of the placements."""
    if not abs(x) < 1.0e5:
        return math.sin(x), math.cos(x)
    fn = math.floor(x * _TWO_OVER_PI + 0.5)  # n = round(x · 2/π)
    r = (x - fn * _HALF_PI_HIGH) - fn * _HALF_PI_LOW  # x − n π/2, r ∈ [−π/4, π/4]
    z = r * r
    s = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    half = 0.5 * z
    w = 1.0 - half
    c = w + (((1.0 - w) - half) + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6))))))
    n = int(fn)
    if n & 1:
        s, c = c, s
    return (1.0 - 2.0 * ((n >> 1) & 1)) * s, (1.0 - 2.0 * (((n + 1) >> 1) & 1)) * c
