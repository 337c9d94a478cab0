"""Tangential law (Eq. 17): stick and slide on a plane; spring history across list rebuilds."""

import math

import numpy as np
import pytest

from rotdisp.dem.drum import drum_of
from rotdisp.dem.engine import advance, rebuild_now
from rotdisp.dem.insert import insert_bed
from rotdisp.dem.neighbour import transfer_history
from rotdisp.dem.params import DEMParams, sphere_mass
from rotdisp.dem.state import make_state

pytestmark = pytest.mark.usefixtures("one_thread")


D = 3.0e-3


def incline(beta: float, mu: float) -> tuple[float, float]:
    """A sphere on the bottom line of a resting 1 m cylinder: locally a plane inclined at beta.

    Gravity's axial component g sin(beta) drives it along z. Returns (acceleration along z
    fitted over 0.01..0.05 s [m/s^2], final slip speed of the contact point [m/s]).
    """
    p = DEMParams(radius=1.0, length=0.012, n_rougheners=0, rps=0.0, beta=beta, mu=mu, warmup=0.0, duration=0.0)
    m = sphere_mass(D, p.rho)
    overlap = m * p.g * math.cos(math.radians(beta)) / p.k_n_pair  # static normal overlap
    st = make_state([[0.0, -(p.radius - D / 2) - overlap, 0.006]], [D], p.rho)
    drum = drum_of(p)
    advance(st, drum, 1000)
    t, v = [], []
    for _ in range(40):
        advance(st, drum, 100)
        t.append(st.step * p.dt)
        v.append(st.vel[0, 2])
    slope = np.polyfit(t, v, 1)[0]
    # contact point velocity v + omega x (a n) with n = (0, -1, 0): its z part is v_z - a omega_x
    slip = st.vel[0, 2] - D / 2 * st.omg[0, 0]
    return slope, slip


def test_sticks_below_and_slides_above_the_coulomb_limit():
    """Rolling sphere on an incline, mu = 0.1: the contact sticks (rolls without slipping) for
    tan(beta) < 7 mu / 2 = 0.35 with a = 5/7 g sin(beta), and slides above it with
    a = g (sin(beta) - mu cos(beta)) (cap mu k_n delta_n = mu N at rest in the normal direction).
    Tolerance 1 % (the tangential spring's start-up oscillation is damped by eta_t)."""
    g = 9.81
    a_stick, slip_stick = incline(10.0, 0.1)
    assert a_stick == pytest.approx(5 / 7 * g * math.sin(math.radians(10.0)), rel=1e-2)
    assert abs(slip_stick) < 1e-4
    a_slide, slip_slide = incline(30.0, 0.1)
    b = math.radians(30.0)
    assert a_slide == pytest.approx(g * (math.sin(b) - 0.1 * math.cos(b)), rel=1e-2)
    assert slip_slide > 1e-2  # the contact point slips


def test_transfer_history_maps_pairs_not_slots():
    """The history of pair (i, j) follows j to its new slot, also from row j (negated); new
    pairs start at zero."""
    old_nbr = np.array([[1, 2, 3], [2, 0, 0], [0, 0, 0], [1, 0, 0]], np.int32)
    old_nn = np.array([3, 1, 0, 1], np.int32)
    old_hist = np.zeros((4, 3, 3))
    old_hist[0, 0] = (1, 2, 3)  # pair (0, 1)
    old_hist[0, 1] = (4, 5, 6)  # pair (0, 2)
    old_hist[0, 2] = (7, 8, 9)  # pair (0, 3)
    old_hist[1, 0] = (-1, -2, -3)  # pair (1, 2)
    old_hist[3, 0] = (5, 6, 7)  # pair (3, 1): held by the other particle's row (after renumbering)
    new_nbr = np.array([[3, 1, 0], [3, 2, 0], [3, 0, 0], [0, 0, 0]], np.int32)
    new_nn = np.array([2, 2, 1, 0], np.int32)
    new_hist = np.full((4, 3, 3), np.nan)
    transfer_history(old_nbr, old_nn, old_hist, new_nbr, new_nn, new_hist)
    assert new_hist[0, 0].tolist() == [7, 8, 9]
    assert new_hist[0, 1].tolist() == [1, 2, 3]
    assert new_hist[1, 0].tolist() == [-5, -6, -7]  # (1, 3) was (3, 1): spring of 1 relative to 3
    assert new_hist[1, 1].tolist() == [-1, -2, -3]
    assert new_hist[2, 0].tolist() == [0, 0, 0]


def _pile(steps: int, mode: str) -> np.ndarray:
    """A settled pile of ~140 spheres in a resting drum, then ``steps`` more steps.

    mode 'normal': list rebuilt only when the skin requires it; 'rebuild': rebuilt after
    every step; 'reset': rebuilt every step and the pair springs zeroed (history lost).
    """
    p = DEMParams(
        radius=0.02, length=0.012, n_rougheners=24, rps=0.0, beta=20.0, settle=0.1, warmup=0.0, duration=0.0, seed=4
    )
    pos, diam = insert_bed(p, np.random.default_rng(p.seed))
    st = make_state(pos, diam, p.rho)
    drum = drum_of(p)
    advance(st, drum, 10000)
    builds0 = st.n_builds
    for _ in range(steps):
        advance(st, drum, 1)
        if mode != "normal":
            rebuild_now(st, drum)
        if mode == "reset":
            st.phist[:] = 0.0
    return st.by_id(st.pos), st.n_builds - builds0


def test_spring_history_survives_neighbour_list_rebuilds():
    """Rebuilding the list every step changes nothing but the summation order (< 1e-9 m
    after 3000 steps), while dropping the springs at each rebuild moves the pile by > 1e-7 m (it collapses by ~1 cm)
    (the test can fail): the pile on a 20 degree slope is held by tangential springs."""
    ref, builds_ref = _pile(3000, "normal")
    reb, builds_reb = _pile(3000, "rebuild")
    lost, _ = _pile(3000, "reset")
    assert builds_reb >= 3000 and builds_ref < 300
    assert np.abs(reb - ref).max() < 1e-9
    assert np.abs(lost - ref).max() > 1e-7
