"""Geometry of the rolling bed (paper Eqs. 3-11) and the Froude number."""

import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st
from scipy.integrate import quad

from rotdisp import geometry as g

fills = st.floats(1e-9, 0.5)
radii = st.floats(1e-3, 10.0)
betas = st.floats(0.0, 60.0)


@st.composite
def beta_gamma(draw):
    beta = draw(betas)
    gamma = draw(st.floats(beta + 0.01, 89.0))
    return beta, gamma


@settings(max_examples=300, deadline=None)
@given(fills, radii)
def test_depth_from_fill_round_trip(fill, radius):
    """Eqs. 4-5 inverted: fill(depth(fill)) = fill to 1e-12 (relative), and 0 < h <= R."""
    h = g.depth_from_fill(fill, radius)
    assert 0.0 < h <= radius
    assert g.fill_from_depth(h, radius) == pytest.approx(fill, rel=1e-12, abs=0)


@settings(max_examples=200, deadline=None)
@given(st.floats(1e-6, 1.0), radii)
def test_fill_from_depth_round_trip(frac, radius):
    h = frac * radius
    assert g.depth_from_fill(g.fill_from_depth(h, radius), radius) == pytest.approx(h, rel=1e-10)


def test_fill_limits_and_segment_area():
    """Half full at h = R; the segment area R^2 (phi - sin phi cos phi) equals a direct quadrature."""
    R = 0.05
    assert g.fill_from_depth(R, R) == pytest.approx(0.5, abs=1e-15)
    assert g.fill_from_depth(2 * R, R) == pytest.approx(1.0, abs=1e-15)
    for h in (0.001, 0.0123, 0.03, 0.05):
        area = quad(lambda y: 2.0 * math.sqrt(R * R - y * y), R - h, R, epsabs=1e-15)[0]
        assert g.fill_from_depth(h, R) * math.pi * R * R == pytest.approx(area, rel=1e-10)


@settings(max_examples=200, deadline=None)
@given(beta_gamma())
@example(bg=(0.004, 0.014))  # failed once with acos near 1 (psi and the slope lost digits)
def test_eq3_eq6_against_vector_geometry(bg):
    """Eqs. 3 and 6 from first principles: build the bed-surface plane in 3-D from beta and psi,
    measure its steepest slope (must be gamma) and the angle of its line of steepest descent to the
    transverse direction (must be alpha)."""
    beta, gamma = bg
    b, p = math.radians(beta), math.radians(g.psi(beta, gamma))
    axis = np.array([math.cos(b), 0.0, -math.sin(b)])  # downhill along the axis, z_world up
    normal_xs = np.array([math.sin(b), 0.0, math.cos(b)])  # "up" within the cross-section plane
    horiz = np.array([0.0, 1.0, 0.0])  # horizontal in the cross-section
    transverse = math.cos(p) * horiz - math.sin(p) * normal_xs  # surface line in the cross-section
    nrm = np.cross(axis, transverse)
    slope = math.degrees(math.atan2(math.hypot(nrm[0], nrm[1]), abs(nrm[2])))  # not acos: digits near 1
    assert slope == pytest.approx(gamma, abs=1e-9)
    down = np.array([0.0, 0.0, -1.0])
    steepest = down - nrm * (down @ nrm) / (nrm @ nrm)  # gravity projected on the plane
    tan_a = abs(steepest @ axis) / abs(steepest @ transverse)
    assert tan_a == pytest.approx(g.tan_alpha(beta, gamma), rel=1e-9, abs=1e-12)


@given(beta_gamma())
def test_psi_round_trip(bg):
    beta, gamma = bg
    assert g.gamma_from_psi(beta, g.psi(beta, gamma)) == pytest.approx(gamma, abs=1e-7)


def test_horizontal_cylinder():
    assert g.tan_alpha(0.0, 28.0) == 0.0
    assert g.psi(0.0, 28.0) == pytest.approx(28.0, abs=1e-12)


def test_axial_step_eq7():
    a = g.tan_alpha(7.5, 28.0)
    np.testing.assert_allclose(g.axial_step([0.01, 0.02], [0.03, 0.0], 7.5, 28.0), a * np.array([0.04, 0.02]))


@pytest.mark.parametrize("fill", [0.05, 0.26, 0.5])
def test_landing_densities_eq9_eq11(fill):
    """Eq. 9 and Eq. 11 are normalised on their supports and are one density under Eq. 10."""
    R = 0.05
    h = g.depth_from_fill(fill, R)
    W = g.half_chord(h, R)
    assert W == pytest.approx(math.sqrt(R * R - (R - h) ** 2), rel=1e-14)
    assert quad(lambda w: g.landing_pdf(w, W), 0, W)[0] == pytest.approx(1.0, rel=1e-12)
    assert quad(lambda r: g.landing_radius_pdf(r, h, R), R - h, R)[0] == pytest.approx(1.0, rel=1e-12)
    w = np.linspace(0.1 * W, W, 7)
    r = g.landing_radius(w, h, R)
    # p(r) dr = p(w) dw with dr/dw = w / r
    np.testing.assert_allclose(g.landing_radius_pdf(r, h, R) * w / r, g.landing_pdf(w, W), rtol=1e-12)
    assert g.landing_pdf(1.01 * W, W) == 0.0


def test_residence_time():
    """Half a revolution at every radius when half full; the full arc at the wall otherwise."""
    R, n = 0.05, 1 / 12
    np.testing.assert_allclose(g.residence_time([1e-4, 0.02, R], R, R, n), 6.0, rtol=1e-14)
    h = g.depth_from_fill(0.26, R)
    phi = g.phi_from_depth(h, R)
    assert g.residence_time(g.half_chord(h, R), h, R, n) == pytest.approx(2 * phi / (2 * math.pi * n), rel=1e-14)


def test_froude_and_warning(recwarn):
    fr = g.froude(1 / 12, 0.05)
    assert fr == pytest.approx((2 * math.pi / 12) ** 2 * 0.05 / 9.81, rel=1e-14)
    assert not recwarn.list  # paper's conditions are in the rolling range
    with pytest.warns(RuntimeWarning, match="Froude"):
        g.froude(2.0, 0.05)
    with pytest.warns(RuntimeWarning, match="Froude"):
        g.froude(1e-3, 0.05)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: g.depth_from_fill(0.0, 0.05), "fill"),
        (lambda: g.depth_from_fill(-0.1, 0.05), "fill"),
        (lambda: g.depth_from_fill(0.51, 0.05), "fill"),
        (lambda: g.depth_from_fill(float("nan"), 0.05), "fill"),
        (lambda: g.depth_from_fill(0.26, 0.0), "radius"),
        (lambda: g.depth_from_fill(0.26, -1.0), "radius"),
        (lambda: g.tan_alpha(28.0, 28.0), "gamma"),
        (lambda: g.tan_alpha(30.0, 28.0), "gamma"),
        (lambda: g.tan_alpha(-1.0, 28.0), "beta"),
        (lambda: g.psi(7.5, 90.0), "gamma"),
        (lambda: g.froude(0.0, 0.05), "rps"),
        (lambda: g.froude(-1.0, 0.05), "rps"),
    ],
)
def test_bad_input_names_the_parameter(call, name):
    with pytest.raises(ValueError, match=rf"^{name}\b"):
        call()


def test_brent_root_returns_scipys_brentq_float_bit_for_bit():
    """depth_from_fill used scipy.optimize.brentq; brent_root takes the same steps, so every bed
    depth (and with it every Monte Carlo result) is unchanged: the same float for 5000 random fills
    and for a cubic with random coefficients (scipy itself is the reference)."""
    from scipy.optimize import brentq

    rng = np.random.default_rng(20261217)
    for fill in [*rng.uniform(1e-9, 0.5, 5000), 0.26, 1e-6, 0.5 - 1e-12]:
        fn = lambda p, fill=fill: g.fill_from_phi(p) - fill  # noqa: E731  (a one-line oracle)
        kw = dict(xtol=1e-15, rtol=1e-15, maxiter=200)
        assert g.brent_root(fn, 0.0, 0.5 * math.pi, **kw) == brentq(fn, 0.0, 0.5 * math.pi, **kw), fill
    for c, e in rng.uniform((-3, 1), (3, 5), (500, 2)):
        fn = lambda x, c=c, e=e: x**3 - c * x - e  # noqa: E731  (a one-line oracle)
        kw = dict(xtol=1e-12, rtol=1e-15, maxiter=100)
        assert g.brent_root(fn, -10, 10, **kw) == brentq(fn, -10, 10, **kw)


def test_brent_root_refuses_an_unbracketed_root_and_reports_no_convergence():
    with pytest.raises(ValueError, match="same sign"):
        g.brent_root(lambda x: x * x + 1.0, -1.0, 1.0, xtol=1e-12, rtol=1e-15, maxiter=100)
    with pytest.raises(RuntimeError, match="maxiter = 3"):
        g.brent_root(lambda x: x**9 - 0.3, 0.0, 1.0, xtol=1e-15, rtol=1e-15, maxiter=3)
    assert g.brent_root(lambda x: x, 0.0, 1.0, xtol=1e-12, rtol=1e-15, maxiter=5) == 0.0  # a root at an end


def test_a_monte_carlo_job_and_the_workflows_planning_load_no_more_than_they_use():
    """What a Monte Carlo job, the cube job and the workflow's parse import: not scipy.optimize or
    scipy.integrate (~0.4 s each) and not matplotlib (the figures job's alone)."""
    code = (
        "import sys; from rotdisp.montecarlo.batch import run_points; from rotdisp.geometry import depth_from_fill;"
        "depth_from_fill(0.26, 0.05); from rotdisp.sweep import dem, mc; "
        "from rotdisp.cube import registry, write_cube; "
        "print(sorted(m for m in ('scipy.optimize', 'scipy.integrate', 'matplotlib') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
