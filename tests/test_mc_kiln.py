"""The Kramers-Croockewit bed depth along a kiln (rotdisp.montecarlo.kiln) and ``rotdisp kiln``."""

import math

import numpy as np
import pytest
import xarray as xr

from rotdisp import geometry
from rotdisp.cli import main
from rotdisp.montecarlo import kiln, theory


def kiln_at(fill=0.26, beta=7.5, gamma=28.0, **kw):
    """A kiln whose feed rate is what a bed of ``fill`` carries at uniform depth (theory's v A)."""
    q = theory.bulk_velocity(fill, beta, gamma) * fill * math.pi * 0.05**2
    return kiln.KilnParams(**{"feed_rate": q, "length": 5.0, "beta": beta, "gamma": gamma} | kw)


@pytest.mark.parametrize("fill, beta, gamma", [(0.26, 7.5, 28.0), (0.5, 2.5, 32.0), (0.05, 10.0, 24.0)])
def test_uniform_depth_moves_at_the_bulk_velocity_of_theory(fill, beta, gamma):
    p = kiln_at(fill, beta, gamma, discharge_depth=geometry.depth_from_fill(fill, 0.05))
    assert kiln.uniform_depth(p) == pytest.approx(geometry.depth_from_fill(fill, 0.05), rel=1e-9)
    prof = kiln.bed_profile(p)
    np.testing.assert_allclose(prof["fill"], fill, rtol=1e-9)
    np.testing.assert_allclose(prof["velocity"], theory.bulk_velocity(fill, beta, gamma), rtol=1e-9)
    assert prof["mean_residence"] == pytest.approx(5.0 / theory.bulk_velocity(fill, beta, gamma), rel=1e-9)


@pytest.mark.parametrize("h_end", [0.002, 0.03])
def test_profile_satisfies_the_equation_and_tends_to_the_uniform_depth_upstream(h_end):
    p = kiln_at(discharge_depth=h_end, points=100001, length=5.0)
    prof = kiln.bed_profile(p)
    z, h = prof["z"], prof["depth"]
    assert h[-1] == pytest.approx(h_end, rel=1e-12)
    # (KC) itself, from the computed profile: Q = (4/3) pi n W^3 (tan alpha - cot gamma dh/dz) by central
    # differences (dz = 5e-5 m), outside the last 5 cm, where the depth bends within millimetres
    W3 = (2.0 * 0.05 * h - h * h) ** 1.5
    dh = np.gradient(h, z)
    q = 4.0 / 3.0 * math.pi * p.rps * W3 * (p.drive_slope - dh / math.tan(math.radians(p.gamma)))
    np.testing.assert_allclose(q[1:][z[1:] < 4.95], p.feed_rate, rtol=1e-5)
    # monotonic towards h_u, which it reaches upstream within 1e-6 (the approach length is about 0.1 m)
    h_u = kiln.uniform_depth(p)
    assert np.all(np.diff(h) * np.sign(h_u - h_end) <= 1e-15)
    assert h[0] == pytest.approx(h_u, rel=1e-6)


def test_kramers_drive_is_the_small_inclination_form_of_eq_6():
    a, b = (kiln_at(drive=d, discharge_depth=0.01) for d in kiln.DRIVES)
    assert b.drive_slope == pytest.approx(math.tan(math.radians(7.5)) / math.sin(math.radians(28.0)))
    assert b.drive_slope / a.drive_slope == pytest.approx(0.969, abs=1e-3)  # 3 % below Eq. 6 at 7.5 / 28
    assert kiln.uniform_depth(b) > kiln.uniform_depth(a)  # a weaker drive needs a deeper bed


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(feed_rate=1.0), "feed_rate = 1.0 m3/s is out of range"),
        (dict(discharge_depth=0.06), "discharge_depth = 0.06 m is out of range"),
        (dict(gamma=5.0), "gamma"),
        (dict(drive="saeman"), "drive = 'saeman'"),
    ],
)
def test_bad_input_is_refused_naming_the_parameter(change, message):
    with pytest.raises(ValueError, match=message):
        kiln_at(**({"discharge_depth": 0.01} | change))


def test_rotdisp_kiln_prints_the_profile_and_writes_it(tmp_path, capsys):
    out = tmp_path / "kiln.nc"
    q = repr(kiln_at(discharge_depth=0.01).feed_rate)
    args = ["kiln", "--feed-rate", q, "--length", "5", "--beta", "7.5", "--gamma", "28", "--discharge-depth", "0.01"]
    assert main([*args, "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "uniform depth h_u = " in text and len(text.strip().splitlines()) == 3 + 11
    with xr.open_dataset(out) as ds:
        assert ds.sizes["z"] == 201 and ds.depth.attrs["units"] == "m" and ds.attrs["model"] == "kiln"
        assert ds.fill.values[0] == pytest.approx(0.26, rel=1e-6)
    assert main([*args[:-1], "0.2"]) == 2
    assert "discharge_depth = 0.2 m is out of range" in capsys.readouterr().err
