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

_GAMMA = np.uint64(0x9E3779B97F4A7C15)  # 2^64 / golden ratio, SplitMix64 increment
_M1 = np.uint64(0xBF58476D1CE4E5B9)    # SplitMix64 finaliser constants (Stafford's Mix13)
_M2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)
_KEY = np.uint64(0xD1B54A32D192ED03)   # separates the seed hash from the particle hash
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


@njit(cache=True, inline="always")
def normal_pair(state):
    """Next (state, g1, g2): two independent standard normal variates (Box-Muller)."""
    state, u1 = uniform(state)
    state, u2 = uniform(state)
    rho = math.sqrt(-2.0 * math.log(1.0 - u1))  # 1 - u1 in (0, 1]
    return state, rho * math.cos(2.0 * math.pi * u2), rho * math.sin(2.0 * math.pi * u2)


@njit(cache=True)
def uniforms(seed, i, n):
    """``n`` consecutive uniforms of one stream (for tests and diagnostics)."""
    out = np.empty(n)
    s = stream(seed, i)
    for k in range(n):
        s, out[k] = uniform(s)
    return out


@njit(cache=True)
def normals(seed, i, n):
    """``2 * (n // 2)`` consecutive standard normals of one stream (for tests and diagnostics)."""
    out = np.empty(2 * (n // 2))
    s = stream(seed, i)
    for k in range(n // 2):
        s, out[2 * k], out[2 * k + 1] = normal_pair(s)
    return out
