"""Counter-based random streams for numba kernels: one independent stream per particle.

Each particle ``i`` of a run with seed ``seed`` owns a SplitMix64 stream (Steele,
Lea & Flood 2014, "Fast splittable pseudorandom number generators") whose start
is a hash of (seed, i). A particle's draws therefore do not depend on how
particles are spread over threads, which keeps parallel runs bit-reproducible
for any thread count. State is a uint64 passed in and returned.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rotdisp import kernelcache  # noqa: F401  (cache invalidation across kernel files; before @njit)

_GAMMA = np.uint64(0x9E3779B97F4A7C15)  # 2^64 / golden ratio, SplitMix64 increment
_M1 = np.uint64(0xBF58476D1CE4E5B9)  # SplitMix64 finaliser constants (Stafford's Mix13)
_M2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)
_KEY = np.uint64(0xD1B54A32D192ED03)  # separates the seed hash from the particle hash
_TWO_M53 = 2.0**-53


@njit(cache=True, inline="always")
def mix64(z):
    """SplitMix64 finaliser: a bijective avalanche hash of a uint64."""
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@njit(cache=True, inline="always")
def stream(seed, i):
    """Initial state of the stream of particle ``i`` for run ``seed`` (both non-negative integers)."""
    return mix64(mix64(np.uint64(seed) ^ _KEY) + np.uint64(i) * _GAMMA)


@njit(cache=True, inline="always")
def uniform(state):
    """Next (state, u) with u uniform on [0, 1) at 53-bit resolution."""
    state = state + _GAMMA
    return state, float(mix64(state) >> _S11) * _TWO_M53


def _ziggurat_tables(r: float, v: float, layers: int) -> tuple[np.ndarray, np.ndarray]:
    """Layer edges x_i and ratios x_{i+1}/x_i of the ziggurat for f(x) = exp(-x^2/2).

    x_0 = v / f(r) (the base layer with the tail folded in), x_1 = r, and each further layer has
    the same area v: x_i = f^-1(v / x_{i-1} + f(x_{i-1})); x_layers = 0.
    """
    x = np.zeros(layers + 1)
    f = math.exp(-0.5 * r * r)
    x[0], x[1] = v / f, r
    for i in range(2, layers):
        x[i] = math.sqrt(-2.0 * math.log(v / x[i - 1] + f))
        f = math.exp(-0.5 * x[i] ** 2)
    return x, x[1:] / x[:-1]


#: 128-layer ziggurat of Doornik (2005), "An improved ziggurat method to generate normal random
#: samples" (ZIGNOR): tail start r and common layer area v
ZIG_LAYERS, ZIG_R, ZIG_V = 128, 3.442619855899, 9.91256303526217e-3
_ZX, _ZRATIO = _ziggurat_tables(ZIG_R, ZIG_V, ZIG_LAYERS)
_LOW7 = np.uint64(ZIG_LAYERS - 1)


@njit(cache=True, inline="always")
def normal(state):
    """Next (state, g): a standard normal variate (ziggurat, Doornik 2005).

    One 64-bit draw gives the layer (low 7 bits) and a uniform u in [-1, 1) (top 53 bits); the
    point u x_i is accepted at once when it lies inside the layer's rectangle under the curve
    (about 99 % of draws), otherwise by the exact wedge test or, in the base layer, Marsaglia's
    tail algorithm beyond r.
    """
    while True:
        state = state + _GAMMA
        bits = mix64(state)
        i = int(bits & _LOW7)
        u = 2.0 * (float(bits >> _S11) * _TWO_M53) - 1.0
        if abs(u) < _ZRATIO[i]:
            return state, u * _ZX[i]
        if i == 0:  # tail |x| > r
            while True:
                state, a = uniform(state)
                state, b = uniform(state)
                x = math.log(1.0 - a) / ZIG_R
                y = math.log(1.0 - b)
                if -2.0 * y >= x * x:
                    return state, (x - ZIG_R) if u < 0.0 else (ZIG_R - x)
        x = u * _ZX[i]
        f0 = math.exp(-0.5 * (_ZX[i] * _ZX[i] - x * x))
        f1 = math.exp(-0.5 * (_ZX[i + 1] * _ZX[i + 1] - x * x))
        state, c = uniform(state)
        if f1 + c * (f0 - f1) < 1.0:
            return state, x


@njit(cache=True)
def draws(seed, i, n, gaussian):
    """``n`` consecutive draws of one stream: standard normals if ``gaussian``, else uniforms
    (for tests and diagnostics)."""
    out = np.empty(n)
    s = stream(seed, i)
    for k in range(n):
        if gaussian:
            s, out[k] = normal(s)
        else:
            s, out[k] = uniform(s)
    return out


def uniforms(seed, i, n):
    """``n`` consecutive uniforms of one stream (:func:`draws`)."""
    return draws(seed, i, n, False)


def normals(seed, i, n):
    """``n`` consecutive standard normals of one stream (:func:`draws`)."""
    return draws(seed, i, n, True)
