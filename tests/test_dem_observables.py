"""The bed's rotation ratio (rotdisp.dem.observables.rotation_ratio) on synthetic frames with a known answer."""

import numpy as np
import pytest

from rotdisp.dem.observables import rotation_ratio

OMEGA = 2 * np.pi / 12  # the paper's drum: 1/12 rev/s [rad/s]
R = 0.05  # [m]


def frames(rng, n, r_lo, r_hi, s):
    """n particle-frames at radii in [r_lo, r_hi) turning at s * OMEGA, with a random radial velocity
    (which does not turn them: the ratio is s to rounding)."""
    r = rng.uniform(r_lo, r_hi, n)
    phi = rng.uniform(0, 2 * np.pi, n)
    x, y = r * np.cos(phi), r * np.sin(phi)
    u = rng.normal(0, 0.05, n)  # radial [m/s]
    return x, y, -s * OMEGA * y + u * x / r, s * OMEGA * x + u * y / r


def test_rigid_rotation_and_a_slipping_shell_are_recovered():
    rng = np.random.default_rng(7)
    inner = frames(rng, 3000, 0.0, 0.04, 1.0)  # turns with the wall
    shell = frames(rng, 1000, 0.045, R, 0.3)  # slips: 30 % of the wall's rate
    x, y, vx, vy = (np.concatenate(a) for a in zip(inner, shell))
    assert rotation_ratio(x, y, vx, vy, OMEGA, 0.045, R) == pytest.approx(0.3, rel=1e-12)
    assert rotation_ratio(x, y, vx, vy, OMEGA, 0.0, 0.04) == pytest.approx(1.0, rel=1e-12)
    # the whole bed: the particle-frames' mean, 3/4 at 1 and 1/4 at 0.3
    assert rotation_ratio(x, y, vx, vy, OMEGA, 0.0, R) == pytest.approx(0.825, rel=1e-12)
    # a bed at rest, the other sense of rotation, an empty range
    assert rotation_ratio(x, y, 0 * vx, 0 * vy, OMEGA, 0.0, R) == 0.0
    assert rotation_ratio(x, y, vx, vy, -OMEGA, 0.045, R) == pytest.approx(-0.3, rel=1e-12)
    assert np.isnan(rotation_ratio(x, y, vx, vy, OMEGA, 0.041, 0.0449))


@pytest.mark.parametrize(("omega", "r_min", "r_max", "name"), [(0.0, 0.0, R, "omega"), (OMEGA, 0.04, 0.04, "r_min")])
def test_bad_input_is_one_line_naming_the_parameter(omega, r_min, r_max, name):
    with pytest.raises(ValueError, match=name):
        rotation_ratio([0.01], [0.0], [0.0], [0.0], omega, r_min, r_max)
