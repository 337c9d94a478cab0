"""Closed forms of rotdisp.montecarlo.theory checked against each other and against direct computation."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from rotdisp import geometry
from rotdisp.montecarlo import theory

PAPER = dict(beta=7.5, gamma=28.0)
R, N_RPS = 0.05, 1 / 12
TAU = 1 / (2 * N_RPS)


def test_crude_model_eqs_13_14():
    """Eq. 14 vanishes at integer t/tau, peaks at delta^2/4 half-way, and matches a direct sample
    of the crude model (uniform move times), within 5 standard errors of that sample's variance."""
    delta = 0.01
    assert theory.crude_rmsd(np.array([0.0, TAU, 3 * TAU]), TAU, delta) == pytest.approx(0.0, abs=1e-20)
    assert theory.crude_rmsd(2.5 * TAU, TAU, delta) == pytest.approx(delta**2 / 4)
    rng = np.random.default_rng(0)
    n = 200_000
    moved = rng.random(n) * TAU
    for f in (0.1, 0.3, 0.7):
        z = np.where(moved <= f * TAU, delta, 0.0)
        se = delta**2 * math.sqrt(f * (1 - f) * (1 - 4 * f * (1 - f)) / n + 1e-30)
        assert abs(z.var() - theory.crude_rmsd(f * TAU, TAU, delta)) <= 5 * se
        assert theory.crude_mean(f * TAU, TAU, delta) == pytest.approx(f * delta)


def test_bulk_velocity_half_fill_and_no_mixing_average():
    """v = 8 n a R / 3 at fill 0.5, and at fill 0.26 v equals the particle average of the
    no-mixing speeds 2 a w / T(w) with the areal density w T(w) (an independent quadrature)."""
    a = geometry.tan_alpha(**PAPER)
    assert theory.bulk_velocity(0.5, **PAPER) == pytest.approx(8 * N_RPS * a * R / 3, rel=1e-14)
    h = geometry.depth_from_fill(0.26, R)
    W = geometry.half_chord(h, R)

    def T(w):
        return geometry.residence_time(w, h, R, N_RPS)

    num = quad(lambda w: 2 * a * w / T(w) * w * T(w), 0, W)[0]
    den = quad(lambda w: w * T(w), 0, W)[0]
    assert theory.bulk_velocity(0.26, **PAPER) == pytest.approx(num / den, rel=1e-10)
    # the denominator is the bed area over 2 pi n: a check of T(w) against Eq. 4
    assert 2 * math.pi * N_RPS * den == pytest.approx(0.26 * math.pi * R * R, rel=1e-10)


@pytest.mark.parametrize("sigma", [0.0, 0.055])
def test_half_fill_slope_two_derivations(sigma):
    """The renewal-reward rate D (quadrature) equals the per-period growth of the fill-0.5 closed
    form, R^2 (2 a^2 + 17 sigma^2) / (9 tau) (algebra)."""
    a = geometry.tan_alpha(**PAPER)
    D = theory.perfect_mixing_slope(0.5, **PAPER, sigma=sigma)
    assert D == pytest.approx(R * R * (2 * a * a + 17 * sigma**2) / (9 * TAU), rel=1e-9)
    t = np.array([40.0, 100.0]) * TAU  # integer multiples of tau: exactly linear there
    r = theory.half_fill_rmsd(t, **PAPER, mixing="perfect", sigma=sigma)
    assert (r[1] - r[0]) / (t[1] - t[0]) == pytest.approx(D, rel=1e-12)


def test_no_mixing_curvature_half_fill():
    a = geometry.tan_alpha(**PAPER)
    c2 = theory.no_mixing_curvature(0.5, **PAPER)
    assert c2 == pytest.approx(2 * a * a * R * R / (9 * TAU**2), rel=1e-9)
    t = 100 * TAU
    assert theory.half_fill_rmsd(t, **PAPER, mixing="none") / t**2 == pytest.approx(c2, rel=1e-12)


@pytest.mark.parametrize("mixing", ["perfect", "none"])
def test_half_fill_closed_form_properties(mixing):
    """Continuous in t, zero at t = 0, additive in the geometric and collisional parts, and scaled by
    tan^2 alpha R^2 a function of t n only (Eq. 12)."""
    t = np.linspace(0, 10 * TAU, 2001)
    r = theory.half_fill_rmsd(t, **PAPER, mixing=mixing, sigma=0.055)
    assert r[0] == 0.0
    edges = np.arange(1, 10) * TAU  # where the number of avalanches changes: no jump
    left, right = (theory.half_fill_rmsd(edges + e, **PAPER, mixing=mixing, sigma=0.055) for e in (-1e-9, 1e-9))
    np.testing.assert_allclose(left, right, rtol=1e-8)
    geo = theory.half_fill_rmsd(t, **PAPER, mixing=mixing)
    col = theory.half_fill_rmsd(t, beta=0.0, gamma=28.0, mixing=mixing, sigma=0.055)
    np.testing.assert_allclose(r, geo + col, rtol=1e-12, atol=1e-20)
    a1, a2 = geometry.tan_alpha(**PAPER), geometry.tan_alpha(3.0, 33.0)
    other = theory.half_fill_rmsd(t / 3, beta=3.0, gamma=33.0, mixing=mixing, radius=0.2, rps=3 * N_RPS)
    np.testing.assert_allclose(other / (a2 * 0.2) ** 2, geo / (a1 * R) ** 2, rtol=1e-10, atol=1e-20)


def test_theory_bad_input():
    with pytest.raises(ValueError, match=r"^mixing"):
        theory.half_fill_rmsd(1.0, **PAPER, mixing="some")
    with pytest.raises(ValueError, match=r"^sigma"):
        theory.perfect_mixing_slope(0.26, **PAPER, sigma=-1.0)
    with pytest.raises(ValueError, match=r"^tau"):
        theory.crude_rmsd(1.0, 0.0, 0.01)
    with pytest.raises(ValueError, match=r"^fill"):
        theory.bulk_velocity(0.7, **PAPER)


@pytest.mark.parametrize("q", [0.0, 0.3, 0.85, 1.0])
def test_partial_mixing_variance_is_the_covariance_sum(q):
    """Var S_m at fill 0.5 with partial mixing against a direct sum: S_m / a = sum_i c_i w_i
    (c = 1, 2, ..., 2, 1), Cov(w_i, w_j) = (R^2 / 18) q^|i - j|, and the collisional part
    sigma^2 sum_k E[(w_{k-1} + w_k)^2]."""
    a, sigma = 0.3, 0.05
    v, mu = R * R / 18, 2 * R / 3
    got = theory.partial_mixing_variance(np.arange(12), a, sigma, q, R)
    assert got[0] == 0.0
    for m in range(1, 12):
        c = np.full(m + 1, 2.0)
        c[0] = c[-1] = 1.0
        i = np.arange(m + 1)
        cov = v * q ** np.abs(i[:, None] - i[None, :])
        want = a * a * c @ cov @ c + sigma * sigma * m * (2 * v * (1 + q) + 4 * mu * mu)
        assert got[m] == pytest.approx(want, rel=1e-12)


def test_layer_time_and_partial_bad_input():
    with pytest.raises(ValueError, match=r"^transit_slope = 1.0 s/m: a closed form at fill 0.5 exists only without"):
        theory.half_fill_rmsd(1.0, **PAPER, mixing="perfect", transit_slope=1.0)
    # with a slope the closed form needs t_s >= 0 over the chords w1 + w2 <= 2 R (= 2 W at fill 0.5)
    with pytest.raises(
        ValueError, match=r"^transit_t0 = 0.1 s, transit_slope = -2.0 s/m: .* allowed transit_t0 >= 0.2 s"
    ):
        theory.half_fill_rmsd(1.0, **PAPER, mixing="none", transit_t0=0.1, transit_slope=-2.0)
    # a constant t_s may be negative; the kernel floors it at -min(T(w1), T(w2)) / 2 = -tau / 2 = -3 s here
    t = np.linspace(0.0, 30.0, 61)
    for f in (theory.half_fill_mean, lambda t, **kw: theory.half_fill_rmsd(t, mixing="none", **kw)):
        np.testing.assert_array_equal(f(t, **PAPER, transit_t0=-5.0), f(t, **PAPER, transit_t0=-3.0))
        assert not np.array_equal(f(t, **PAPER, transit_t0=-2.0), f(t, **PAPER, transit_t0=-3.0))
    with pytest.raises(ValueError, match=r"^mixing_p = None: needed by, and only by, mixing partial"):
        theory.half_fill_rmsd(1.0, **PAPER, mixing="partial")
    with pytest.raises(ValueError, match=r"^mixing_p = 0.5: needed by"):
        theory.half_fill_rmsd(1.0, **PAPER, mixing="perfect", mixing_p=0.5)
    with pytest.raises(ValueError, match=r"^transit_t0"):
        theory.half_fill_mean(1.0, **PAPER, transit_t0=math.nan)
    with pytest.raises(ValueError, match=r"^mixing_p"):
        theory.half_fill_partial_slope(**PAPER, mixing_p=0.0)
