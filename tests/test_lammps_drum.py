"""benchmarks/lammps_drum.py without LAMMPS: the Table 1 -> pair granular mapping and the
drum's geometry (the LAMMPS run itself is a benchmark, run by hand)."""

import math
import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from benchmarks import lammps_drum as ld


def test_pair_stiffness_is_the_series_value_of_table_1():
    # 2000 N/m per particle in series: 1000 N/m for the pair; 1000 -> 500 tangential
    assert ld.pair_stiffness(2000.0, 2000.0) == 1000.0
    assert ld.pair_stiffness(1000.0, 1000.0) == 500.0


@pytest.mark.parametrize("eta", [0.05, 0.2, 0.22, 0.5])
def test_tsuji_coefficient_inverts_lammps_polynomial(eta):
    # LAMMPS's damping prefactor alpha(e) must equal 2 eta (Eq. 16) to rounding
    e = ld.tsuji_coefficient(eta)
    assert 0.0 < e < 1.0
    assert ld.tsuji_alpha(e) == pytest.approx(2.0 * eta, rel=1e-12)


def test_tsuji_coefficient_refuses_unmappable_damping():
    with pytest.raises(ValueError, match=re.escape("eta = 0.7")):
        ld.tsuji_coefficient(0.7)  # 2 eta = 1.4 > alpha(0) = 1.2728


@pytest.mark.parametrize("eta", [0.1, 0.22, 0.4])
def test_restitution_closed_form_matches_ode(eta):
    """Closed form of Eq. 16's restitution (with max(0, ...)) against a direct integration
    of m x'' = -(k x + c x') that stops where the force vanishes; tolerance 1e-7 is far
    above the integrator's rtol = 1e-11 and far below the e differences between etas."""
    m, k = 1.0, 1.0
    c = 2.0 * eta * math.sqrt(m * k)

    def rhs(t, s):
        return [s[1], -(k * s[0] + c * s[1]) / m]

    def force_zero(t, s):
        return k * s[0] + c * s[1]

    force_zero.terminal, force_zero.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 10.0), [0.0, 1.0], events=force_zero, rtol=1e-11, atol=1e-13, first_step=1e-6)
    # the force starts at c v0 > 0; the event must be its first zero crossing
    assert sol.t_events[0].size == 1
    e_ode = -sol.y_events[0][0][1]
    assert ld.restitution_eq16(eta) == pytest.approx(e_ode, abs=1e-7)
    # the clamp makes e larger than the unclamped exp(-eta pi / sqrt(1 - eta^2))
    assert ld.restitution_eq16(eta) > math.exp(-eta * math.pi / math.sqrt(1 - eta**2))


def test_grain_numbers_scale_table_1_with_length():
    assert ld.n_grains(0.26, 0.21) == 15360 and ld.n_grains(0.5, 0.21) == 31460
    assert ld.n_grains(0.26, 0.042) == 3072 and ld.n_grains(0.26, 0.021) == 1536
    assert ld.n_grains(0.5, 0.042) == 6292


def test_rougheners_are_52_lines_on_the_wall_with_3mm_pitch():
    pos = np.array(ld.roughener_positions(0.042))
    assert pos.shape == (52 * 14, 3)
    np.testing.assert_allclose(np.hypot(pos[:, 0], pos[:, 1]), 0.05, rtol=1e-14)
    assert np.unique(pos[:, 2].round(12)).size == 14
    np.testing.assert_allclose(np.diff(np.unique(pos[:, 2].round(12))), 0.003)
    angles = np.unique(np.arctan2(pos[:, 1], pos[:, 0]).round(12))
    assert angles.size == 52
    np.testing.assert_allclose(np.diff(np.sort(angles)), 2 * np.pi / 52, rtol=1e-9)


@pytest.mark.parametrize("fill", [0.26, 0.5])
@pytest.mark.parametrize("length", [0.021, 0.042, 0.21])
def test_insertion_lattice_holds_the_bed_without_overlaps(fill, length):
    ax, az, rins, sites = ld.insertion_lattice(length)
    d_max = ld.D_NOMINAL * (1 + ld.SIZE_SPREAD)
    assert sites >= ld.n_grains(fill, length)
    # neighbouring sites (also across the periodic boundary: az divides L) clear d_max
    assert ax > d_max and az > d_max
    assert abs(length / az - round(length / az)) < 1e-9
    # a grain on the insertion cylinder does not touch a roughener sphere (centre on R)
    assert ld.RADIUS - rins > 0.5 * d_max + 0.5 * ld.D_ROUGHENER
