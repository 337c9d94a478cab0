"""Table 1 parameters, derived figures, particle numbers and validation."""

import math

import numpy as np
import pytest

from rotdisp.dem.params import DEMParams, collision_time, min_collision_time, particle_number, restitution


def test_table1_defaults_and_mixing_rules():
    p = DEMParams()
    assert (p.d, p.rho, p.k_n, p.k_t, p.eta_n, p.eta_t, p.mu) == (3e-3, 2500.0, 2000.0, 1000.0, 0.22, 0.2, 0.7)
    assert (p.g, p.beta, p.radius, p.length, p.dt, p.n_rougheners) == (9.81, 7.5, 0.05, 0.21, 1e-5, 52)
    assert p.rps == pytest.approx(1 / 12)
    assert p.k_n_pair == 1000.0 and p.k_t_pair == 500.0  # 1/k_ij = 1/k_i + 1/k_j
    gx, gy, gz = p.gravity
    assert gx == 0 and gy == pytest.approx(-9.81 * math.cos(math.radians(7.5))) and gz > 0
    # t_col of two 3 mm spheres: m_ij = m/2 = 1.767e-5 kg, k = 1000 N/m, eta 0.22 (hand value)
    assert collision_time(p) == pytest.approx(3.677e-4, rel=1e-3)
    assert restitution(p) == pytest.approx(0.5442, abs=1e-4)
    assert p.dt <= min_collision_time(p) / 30


def test_particle_numbers_of_the_paper():
    """The paper's N_p at L = 0.21 m, scaled with L (L = 0.042 m: 3072), interpolated between."""
    assert particle_number(0.26, 0.05, 0.21, 3e-3) == 15360
    assert particle_number(0.5, 0.05, 0.21, 3e-3) == 31460
    assert particle_number(0.26, 0.05, 0.042, 3e-3) == 3072
    assert particle_number(0.26, 0.05, 0.105, 3e-3) == 7680
    assert 15360 < particle_number(0.38, 0.05, 0.21, 3e-3) < 31460
    assert DEMParams(fill=0.5, length=0.105).particle_number() == 15730
    assert DEMParams(n_particles=100).particle_number() == 100


@pytest.mark.parametrize(
    "field,value,words",
    [
        ("dt", 1.5e-5, "t_col/30"),
        ("length", 0.1, "multiple of roughener_diameter"),
        ("fill", 1.2, "(0, 1) [1]"),
        ("mu", -0.1, "[0, inf) [1]"),
        ("eta_n", 0.8, "[0, 1/sqrt(2)) [1]"),
        ("warmup", 0.05, "multiple of dt_out"),
        ("n_particles", 0, "an integer in [1, 2^31 - 1]"),
        ("size_spread", 0.6, "[0, 0.5) [1]"),
        ("seed", 2**63, "[0, 2^63 - 1]"),
        ("beta", float("nan"), "(-90, 90) [degree]"),
        ("rho", "2500", "not a number"),
        ("n_rougheners", 2.5, "not an integer"),
        ("radius", 1e300, "more than the allowed 2147483647"),
        ("d", 1e-300, "no finite collision time"),
        ("duration", 1e300, "more than the allowed 2^53"),
    ],
)
def test_bad_parameters_raise_with_name_and_range(field, value, words):
    with pytest.raises(ValueError) as err:
        DEMParams(**{field: value})
    assert str(err.value).startswith(f"{field} = {value!r}") and words in str(err.value)


def test_derived_quantities_of_table1_are_the_hand_values_and_in_range():
    """The quantities the kernels get beyond the fields, by hand for Table 1: k_n,ij = 1000 N/m,
    smallest mass rho pi (2.85 mm)^3 / 6 = 3.030e-5 kg, force at d_max = 3.15 mm: 3.15 N."""
    from rotdisp.dem.params import REPRESENTABLE, derived_quantities

    q = derived_quantities(DEMParams())
    assert q["k_n_pair"][0] == 1000.0 and q["k_t_pair"][0] == 500.0
    assert q["smallest particle mass"][0] == pytest.approx(2500 * math.pi * 2.85e-3**3 / 6, rel=1e-12)
    assert q["k_n force at the largest overlap d_max"][0] == pytest.approx(3.15, rel=1e-12)
    assert q["collision time t_col of the smallest pair"][0] == min_collision_time(DEMParams())
    assert all(1 / REPRESENTABLE <= v <= REPRESENTABLE for v, _, _ in q.values())


@pytest.mark.parametrize(
    "kw, named",
    [
        ({"k_t": 1e300}, "k_t = 1e+300"),
        ({"k_t": 1e-300}, "k_t = 1e-300"),
        ({"mu": 1e300}, "mu = 1e+300"),
        ({"g": 1e300}, "g = 1e+300"),
        ({"rps": 1e200}, "rps = 1e+200"),
        # pair 5e148 N/m and force 1.6e146 N are usable, but not the acceleration 5.2e150 m/s^2 it gives
        ({"k_t": 1e149}, "k_t acceleration of the smallest particle"),
    ],
)
def test_a_derived_quantity_outside_the_float_range_is_refused_naming_its_inputs(kw, named):
    with pytest.raises(ValueError) as err:
        DEMParams(**kw)
    assert named in str(err.value) and "outside the range the kernels compute with" in str(err.value)


def _capacity_by_building_the_lattice(p):
    """insert_bed's own site count, lattice built, at every spacing it tries (an independent count)."""
    from rotdisp.dem.insert import _spacings, _wall

    best = 0
    for s in _spacings(p):
        r = _wall(p) - s / math.sqrt(2.0)
        m = int(r / s) + 1
        g = np.arange(-m, m + 1) * s
        gx, gy = np.meshgrid(g, g, indexing="ij")
        best = max(best, int((gx**2 + gy**2 <= r**2).sum()) * int(p.length / s))
    return best


@pytest.mark.parametrize("seed", range(6))
def test_insertion_capacity_is_the_count_of_the_built_lattice_and_insertion_refuses_one_more(seed):
    from rotdisp.dem.insert import insert_bed, insertion_capacity

    rng = np.random.default_rng(seed)
    radius = float(rng.uniform(0.016, 0.06))
    p = DEMParams(
        radius=radius,
        length=0.015,
        n_particles=1,
        size_spread=float(rng.uniform(0, 0.2)),
        dt=1e-6,
        n_rougheners=int(rng.choice([0, 52])),
    )
    cap = insertion_capacity(p)
    assert cap == _capacity_by_building_the_lattice(p) > 0
    full = DEMParams(**{**p.__dict__, "n_particles": cap})
    pos, _ = insert_bed(full, np.random.default_rng(1))
    assert pos.shape == (cap, 3)
    with pytest.raises(ValueError, match=f"n_particles = {cap + 1} is out of range: at most {cap} spheres"):
        insert_bed(DEMParams(**{**p.__dict__, "n_particles": cap + 1}), np.random.default_rng(1))
