"""Sums of sinusoids, shared by :mod:`references` and :mod:`disturbances`.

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
        raise ValueError(f"{owner}.evaluate: theta must have shape (..., {n_params}), got shape {theta.shape}")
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


def uniforms(rngs, n: int) -> np.ndarray:
    """``g.random(n)`` for each generator ``g`` of ``rngs``, as the rows of one ``(len(rngs), n)`` array.

    The raw draws of a batch of episodes, one generator per copy. A sampler that is a pure
    function of standard uniforms then transforms them all in one vectorized pass, with the
    same elementwise arithmetic as for one row (the vector env resets thousands of copies).
    """
    out = np.empty((len(rngs), n))
    for row, g in zip(out, rngs, strict=True):
        g.random(out=row)
    return out


def sample_each(sampler, rngs) -> np.ndarray:
    """``sampler.sample(g)`` for each generator, stacked ``(len(rngs), n)``: the generic ``sample_many``."""
    return np.stack([np.asarray(sampler.sample(g), dtype=float) for g in rngs])


def uniform_between(rng, low: np.ndarray, span: np.ndarray) -> np.ndarray:
    """``rng.uniform(low, low + span)``, bit for bit, without its per-call argument conversion.

    numpy's ``Generator.uniform`` draws ``low + (high − low) · U`` with U from ``random()``; with
    ``low`` and ``span = high − low`` converted once, this is the same draw at a tenth of the cost.
    ``rng`` may also be a sequence of generators: the result then has one row per generator,
    ``(len(rng), low.size)``, each row the draw of its generator.
    """
    if isinstance(rng, np.random.Generator):
        return low + span * rng.random(low.shape)
    return low + span * uniforms(rng, low.size)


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
    """:func:`derivatives` for a single sine (``n = 1``, ``theta = (A, f, φ)``), order 4, written out for speed."""
    return sine_rows(sine_prepared(theta), t)


def sine_prepared(theta: np.ndarray) -> np.ndarray:
    """A single sine's ``theta = (A, f, φ)`` in the form :func:`sine_rows` evaluates: ``batch + (7,)``.

    ``(ω, φ, s_0 .. s_4)``, with ω = 2π f [rad/s] and the signed scales s_k = ±A ω^k of
    d^k/dt^k A sin(ω t + φ) = s_k · (sin or cos)(ω t + φ). Evaluating one theta at many
    times (the vector env, every step) then costs one product per derivative.
    """
    out = np.empty(theta.shape[:-1] + (7,))
    omega = TWO_PI * theta[..., 1]
    out[..., 0] = omega
    out[..., 1] = theta[..., 2]
    scale = theta[..., 0] * 1.0
    for k in range(5):
        out[..., 2 + k] = -scale if k % 4 in (2, 3) else scale
        scale = scale * omega
    return out


def sine_rows(prepared: np.ndarray, t) -> np.ndarray:
    """The 5 derivatives of a single sine from :func:`sine_prepared`, as a ``batch + (5,)`` view.

    Built derivative-major (contiguous rows). A negated scale times sin rounds exactly as the
    negated product, so this is the sine differentiated term by term, bit for bit.
    """
    arg = prepared[..., 0] * np.asarray(t, dtype=float) + prepared[..., 1]
    sin, cos = np.sin(arg), np.cos(arg)
    out = np.empty((5,) + arg.shape)
    for k in range(5):
        np.multiply(prepared[..., 2 + k], cos if k % 2 else sin, out=out[k, ...])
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
