"""Sums of sinusoids and field validation, shared by :mod:`references` and :mod:`disturbances`.

A multi-sine of ``n`` components is stored as a flat parameter vector

    theta = (a_1 .. a_n, f_1 .. f_n, phi_1 .. phi_n)

of amplitudes (in the signal's unit), frequencies [Hz] and phases [rad], and stands for

    y(t) = sum_i a_i sin(2π f_i t + phi_i).

A single sine ``A sin(2π f t + phi)`` is the case ``n = 1``, with ``theta = (A, f, phi)``.
Every function is pure and vectorized: ``theta`` has shape ``(..., 3 n)`` and ``t`` any
shape; batch shapes broadcast as ``np.broadcast_shapes(np.shape(t), theta.shape[:-1])``.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

#: Lowest random frequency, as a fraction of the bandwidth: the band is [LOW_EDGE·B, B].
LOW_EDGE = 0.05
#: Random amplitude weights are drawn uniformly from this range, then normalized.
WEIGHT_RANGE = (0.5, 1.0)

TWO_PI = 2.0 * math.pi


def as_theta(theta, n_params: int, owner: str) -> np.ndarray:
    """``theta`` as a float array whose last axis has length ``n_params``, else ValueError."""
    theta = np.asarray(theta, dtype=float)
    if theta.ndim == 0 or theta.shape[-1] != n_params:
        raise ValueError(f"{owner}: theta must have shape (..., {n_params}), got shape {theta.shape}")
    return theta


def sample(rng: np.random.Generator, total: float, bandwidth: float, n: int) -> np.ndarray:
    """One random multi-sine: ``theta`` of length ``3 n``.

    Weights are uniform in :data:`WEIGHT_RANGE`, rescaled so that they sum to ``total``
    (hence ``|y| <= total``); frequencies are uniform in ``[LOW_EDGE·bandwidth, bandwidth]``
    [Hz]; phases are uniform in ``[0, 2π)`` [rad]. Drawn in that order.
    """
    weights = rng.uniform(*WEIGHT_RANGE, size=n)
    weights *= total / weights.sum()
    frequencies = rng.uniform(LOW_EDGE * bandwidth, bandwidth, size=n)
    phases = rng.uniform(0.0, TWO_PI, size=n)
    return np.concatenate([weights, frequencies, phases])


def _arguments(theta: np.ndarray, t, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Amplitudes and angular frequencies [rad/s] (``theta``'s batch + ``(n,)``), and ``ω t + φ`` (batch + ``(n,)``)."""
    amp = theta[..., :n]
    omega = TWO_PI * theta[..., n : 2 * n]
    arg = np.multiply(omega, np.asarray(t, dtype=float)[..., None])  # a fresh array: safe to update in place
    arg += theta[..., 2 * n : 3 * n]
    return amp, omega, arg


def uniform_between(rng: np.random.Generator, low: np.ndarray, span: np.ndarray) -> np.ndarray:
    """``rng.uniform(low, low + span)``, bit for bit, without its per-call argument conversion.

    numpy's ``Generator.uniform`` draws ``low + (high − low) · U`` with U from ``random()``; with
    ``low`` and ``span = high − low`` converted once, this is the same draw at a tenth of the cost
    (it matters in the vector env, which resets thousands of copies one by one).
    """
    return low + span * rng.random(low.shape)


def _weighted_sum(weights: np.ndarray, terms: np.ndarray) -> np.ndarray:
    """``sum_i weights[..., i] * terms[..., i]`` with broadcasting (einsum: no temporary, fast on a short axis)."""
    return np.einsum("...i,...i->...", weights, terms)


def value(theta: np.ndarray, t, n: int) -> np.ndarray:
    """``y(t)``, of the broadcast batch shape. ``theta`` must already be a float array."""
    amp, _, arg = _arguments(theta, t, n)
    return _weighted_sum(amp, np.sin(arg, out=arg))


def derivatives(theta: np.ndarray, t, n: int, order: int = 4) -> np.ndarray:
    """``(y, y', ..., y^(order))`` stacked on a last axis: shape ``batch + (order + 1,)``.

    Uses d^k/dt^k sin(ω t + φ) = ω^k sin(ω t + φ + k π/2): one ``sin`` and one ``cos``
    serve every order.
    """
    amp, omega, arg = _arguments(theta, t, n)
    sin = np.sin(arg)
    cos = np.cos(arg, out=arg)
    out = np.empty(arg.shape[:-1] + (order + 1,))
    scale = amp
    for k in range(order + 1):
        term = _weighted_sum(scale, sin if k % 2 == 0 else cos)
        out[..., k] = term if k % 4 in (0, 1) else -term
        scale = scale * omega
    return out


def sine_derivatives(theta: np.ndarray, t) -> np.ndarray:
    """:func:`derivatives` for a single sine (``n = 1``, ``theta = (A, f, φ)``), order 4, written out for speed.

    Built derivative-major (contiguous rows) and returned as a ``batch + (5,)`` view.
    """
    amp, omega = theta[..., 0], TWO_PI * theta[..., 1]
    arg = omega * np.asarray(t, dtype=float) + theta[..., 2]
    sin, cos = np.sin(arg), np.cos(arg)
    out = np.empty((5,) + arg.shape)
    scale = amp * 1.0
    for k in range(5):
        row = out[k, ...]  # a view, also when the batch is 0-d
        np.multiply(scale, cos if k % 2 else sin, out=row)
        if k % 4 in (2, 3):
            np.negative(row, out=row)
        scale = scale * omega
    return np.moveaxis(out, 0, -1)


def derivative_bounds(total: float, max_frequency: float, order: int = 4) -> np.ndarray:
    """``total · (2π f_max)^k`` for ``k = 0..order``: bounds of ``|y^(k)|`` when ``sum |a_i| <= total``."""
    omega = TWO_PI * max_frequency
    out = np.empty(order + 1)
    scale = abs(float(total))
    for k in range(order + 1):
        out[k] = scale
        scale *= omega
    return out


# -- validation of spec fields ---------------------------------------------------------------
def check_real(
    owner: str, name: str, value, *, low: float | None = None, strict: bool = False, high: float | None = None
) -> float:
    """``value`` as a float, or ValueError naming ``owner.name``, the value and the valid range.

    The value must be finite, ``> low`` (``strict``) or ``>= low`` when ``low`` is given, and
    ``< high`` when ``high`` is given.
    """
    bounds = ([f"{'>' if strict else '>='} {low}"] if low is not None else []) + (
        [f"< {high}"] if high is not None else []
    )
    valid = " and ".join(bounds + ["finite"])
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name} must be a real number ({valid}), got {value!r}") from None
    below = low is not None and (x <= low if strict else x < low)
    if isinstance(value, bool) or not math.isfinite(x) or below or (high is not None and x >= high):
        raise ValueError(f"{owner}.{name} must be {valid}, got {value!r}")
    return x


def check_count(owner: str, name: str, value) -> int:
    """``value`` as an int ``>= 1``, or ValueError naming ``owner.name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ValueError(f"{owner}.{name} must be an integer >= 1, got {value!r}")
    return int(value)


def check_range(owner: str, name: str, value, *, low: float | None = None) -> tuple[float, float]:
    """A ``(low, high)`` pair of finite floats with ``low <= high`` (and both ``>= low``)."""
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name} must be a (low, high) pair, got {value!r}") from None
    lo = check_real(owner, f"{name}[0]", lo, low=low)
    hi = check_real(owner, f"{name}[1]", hi, low=low)
    if lo > hi:
        raise ValueError(f"{owner}.{name} must have low <= high, got {value!r}")
    return lo, hi
