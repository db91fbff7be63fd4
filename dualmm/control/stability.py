"""The linear theory of the law under measurement delay and noise: roots, stability, steady error.

On the linear plant h(k+1) = h(k) + T0 J v(k) (Eq. (8), J J⁺ = I) the law of Eq. (10) applied to a
measurement taken d periods late and corrupted by white noise, h_seen(k) = h(k − d) + n(k),

    T0 J v(k) = hd(k+1) − h_seen(k) − W (hd(k) − h_seen(k)),

gives, per task row (W diagonal, w its entry), with e = hd − h:

    e(k+1) = e(k) − (1 − w) e(k − d) + (1 − w) n(k) − (1 − w) (hd(k) − hd(k − d)).     (★)

Derivation: h(k+1) = h(k) + hd(k+1) − (1 − w) h_seen(k) − w hd(k), so e(k+1) = −h(k) + w hd(k)
+ (1 − w) h_seen(k); put h = hd − e. Without delay (d = 0) this is the paper's e(k+1) = w e(k) (plus
(1 − w) n(k)). The moving desired value adds the forcing −(1 − w)(hd(k) − hd(k − d)): on a ramp
hd(k) = hd(0) + k T0 ḣd it is constant, −(1 − w) d T0 ḣd, and the error settles at
e* = −d T0 ḣd (:func:`ramp_error`): the tools run d periods *ahead* of hd(t).

The homogeneous part has the characteristic polynomial

    p(z) = z^(d+1) − z^d + (1 − w),

and the loop is stable iff its d + 1 roots lie inside the unit circle (:func:`characteristic_roots`,
:func:`spectral_radius`). For e(k+1) = e(k) − a e(k − d) the classical bound is
0 < a < 2 sin(π / (2(2d + 1))) (the roots cross the unit circle at z = e^{±iπ/(2d+1)}), so here

    stable  ⟺  1 − 2 sin(π / (4d + 2)) < w < 1        (:func:`minimum_stable_gain`)

d = 0: w > −1; d = 1: w > 0; d = 2: w > 0.382; d = 5: w > 0.715. T0 does not enter: the law is
written in periods. On the nonlinear robot T0 enters through the linearisation error (J changes
along a period) and the actuators (their lag and saturation act in seconds).

Under white noise n(k) of standard deviation σ the stationary error of (★) has variance
(1 − w)² σ² Σ_j g_j², g the impulse response of 1/p; :func:`steady_error_std` solves it exactly from
the discrete Lyapunov equation P = A P Aᵀ + b bᵀ of the companion form (for d = 0 it is
σ √((1 − w)/(1 + w))).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ..errors import InvalidParameterError

__all__ = [
    "characteristic_roots",
    "is_stable",
    "minimum_stable_gain",
    "ramp_error",
    "spectral_radius",
    "steady_error_std",
]


def _check(gain: float, delay: int) -> tuple[float, int]:
    if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or delay < 0:
        raise InvalidParameterError(f"delay must be an integer number of periods ≥ 0; got {delay!r}")
    if not math.isfinite(gain):
        raise InvalidParameterError(f"gain must be finite; got {gain!r}")
    return float(gain), int(delay)


def characteristic_roots(gain: float, delay: int) -> npt.NDArray[np.complex128]:
    """The d + 1 roots of p(z) = z^(d+1) − z^d + (1 − w) (the module docstring's (★)), by
    ``numpy.roots``.

    Raises:
        InvalidParameterError: a non-finite gain or a delay not an integer ≥ 0.
    """
    w, d = _check(gain, delay)
    coefficients = np.zeros(d + 2)
    coefficients[0], coefficients[1] = 1.0, -1.0
    coefficients[-1] += 1.0 - w  # d = 0: z − w
    return np.asarray(np.roots(coefficients), dtype=np.complex128)


def spectral_radius(gain: float, delay: int) -> float:
    """max |z| over the roots of p: the error's asymptotic growth factor per period."""
    return float(np.max(np.abs(characteristic_roots(gain, delay))))


def is_stable(gain: float, delay: int) -> bool:
    """Whether every root of p lies strictly inside the unit circle."""
    return spectral_radius(gain, delay) < 1.0


def minimum_stable_gain(delay: int) -> float:
    """The closed-form boundary 1 − 2 sin(π/(4d + 2)): stable iff it is < w < 1."""
    _, d = _check(0.0, delay)
    return 1.0 - 2.0 * math.sin(math.pi / (4 * d + 2))


def steady_error_std(gain: float, delay: int, noise_std: float) -> float:
    """The stationary standard deviation of one row's error e under white measurement noise of
    standard deviation ``noise_std`` (same unit as e), inf when the loop is not stable.

    The state x(k) = [e(k), e(k−1), …, e(k−d)] obeys x(k+1) = A x(k) + b n(k), A the companion
    matrix of p, b = (1 − w) e₁; P = A P Aᵀ + b bᵀ is solved as (I − A ⊗ A) vec P = vec(b bᵀ) and
    the answer is √P₀₀.
    """
    w, d = _check(gain, delay)
    if not math.isfinite(noise_std) or noise_std < 0.0:
        raise InvalidParameterError(f"noise_std must be finite and ≥ 0; got {noise_std!r}")
    if not is_stable(w, d):
        return math.inf
    n = d + 1
    A = np.zeros((n, n))
    A[0, 0] += 1.0
    A[0, d] -= 1.0 - w  # d = 0: A = [w]
    A[1:, :-1] += np.eye(n - 1)
    b = np.zeros(n)
    b[0] = 1.0 - w
    P = np.linalg.solve(np.eye(n * n) - np.kron(A, A), np.outer(b, b).ravel()).reshape(n, n)
    return float(noise_std * math.sqrt(max(P[0, 0], 0.0)))


def ramp_error(delay: int, period: float, rate: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """e* = −d T0 ḣd, the steady error of a stable loop on a ramp of slope ``rate`` (per row, [unit/s])."""
    _, d = _check(0.0, delay)
    return -d * float(period) * np.asarray(rate, dtype=np.float64)
