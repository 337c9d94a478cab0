"""Wall and rougheners: geometry against brute force, velocities equal rigid rotation."""

import math

import numpy as np
import pytest

from rotdisp.dem.contact import contact_law
from rotdisp.dem.drum import drum_of
from rotdisp.dem.engine import advance
from rotdisp.dem.insert import insert_bed
from rotdisp.dem.params import DEMParams
from rotdisp.dem.state import make_state
from rotdisp.dem.walls import ROUGH_SLOTS, Cylinder, line_angles, roughener_centre, wall_forces, wall_velocity

pytestmark = pytest.mark.usefixtures("one_thread")


R, L, NR, DR = 0.05, 0.021, 52, 3e-3
M = int(round(L / DR))
K = 1000.0


def forces_on(x, v, w, a, omega, phase, mu=0.7):
    ccos, csin = line_angles(NR, phase)
    cyl = Cylinder(radius=R, length=L, omega=omega, phase0=0.0, step_rot=0, n_r=NR, n_line=M, d_r=DR)
    out = wall_forces(
        x[0],
        x[1],
        x[2],
        v[0],
        v[1],
        v[2],
        w[0],
        w[1],
        w[2],
        a,
        3.5e-5,
        0,
        np.zeros((1, 3)),
        np.full((1, ROUGH_SLOTS), -1, np.int64),
        np.zeros((1, ROUGH_SLOTS, 3)),
        cyl,
        omega,
        phase,
        ccos,
        csin,
        contact_law(K, 500.0, 0.22, 0.2, mu, 1e-5),
        np.empty(2 * ROUGH_SLOTS),
    )
    return np.array(out)


def brute_normal_force(x, a, phase):
    """Sum of k delta n over every roughener sphere (all NR x M and their z images) and the wall."""
    f = np.zeros(3)
    for k in range(NR):
        for m in range(-1, M + 1):
            c = np.array(roughener_centre(k, m, NR, DR, R, phase))
            d = c - x
            r = np.linalg.norm(d)
            if r < a + DR / 2:
                f -= K * (a + DR / 2 - r) * d / r
    r = math.hypot(x[0], x[1])
    if r + a > R:
        f -= K * (r + a - R) * np.array([x[0], x[1], 0.0]) / r
    return f


def test_contacts_match_brute_force_geometry():
    """A particle at rest near the resting wall: force = sum of k delta n over the overlapping
    rougheners (two nearest lines, three nearest spheres, periodic in z) and the wall."""
    rng = np.random.default_rng(5)
    phase = 0.3
    hits = 0
    for _ in range(400):
        a = rng.uniform(1.425e-3, 1.575e-3)
        r = rng.uniform(R - a - DR / 2 - 2e-4, R - a + 1e-5)
        th = rng.uniform(0, 2 * np.pi)
        x = np.array([r * np.cos(th), r * np.sin(th), rng.choice([rng.uniform(0, 3e-4), rng.uniform(0, L)])])
        got = forces_on(x, np.zeros(3), np.zeros(3), a, 0.0, phase)
        ref = brute_normal_force(x, a, phase)
        hits += np.any(ref != 0)
        assert got[:3] == pytest.approx(ref, abs=1e-12)
        assert np.abs(got[3:]).max() < 1e-15  # no tangential force at rest: no torque
    assert hits > 100


def test_wall_and_roughener_velocities_are_rigid_rotation():
    """Roughener centres moved by the wall phase omega dt move with Omega x r, and a particle
    co-rotating with the wall (v = Omega x r, omega_p = Omega) feels no tangential force from
    either the wall or a roughener, while one at rest does."""
    omega = 2 * math.pi / 12
    for k, m in ((0, 0), (17, 3), (51, M - 1)):
        c0 = np.array(roughener_centre(k, m, NR, DR, R, 0.2))
        c1 = np.array(roughener_centre(k, m, NR, DR, R, 0.2 + omega * 1e-6))
        assert (c1 - c0) / 1e-6 == pytest.approx(np.array(wall_velocity(omega, *c0[:2])), rel=1e-5)
    a = 1.5e-3
    phase = 0.0
    # touching roughener line 0, sphere 2, from inside, and the wall beside it
    for x in (
        np.array([R - a - DR / 2 + 1e-5, 0.0, 2.5 * DR]),
        np.array([(R - a + 1e-5) * math.cos(0.06), (R - a + 1e-5) * math.sin(0.06), 0.01]),
    ):
        v = np.array(wall_velocity(omega, x[0], x[1]))
        f_co = forces_on(x, v, np.array([0, 0, omega]), a, omega, phase)
        n = -np.array([x[0], x[1], 0.0]) / math.hypot(x[0], x[1])  # radial: both contacts are
        ft = f_co[:3] - np.dot(f_co[:3], n) * n
        assert np.linalg.norm(ft) < 1e-12 * np.linalg.norm(f_co[:3])
        f_rest = forces_on(x, np.zeros(3), np.zeros(3), a, omega, phase)
        assert np.linalg.norm(f_rest[:3] - np.dot(f_rest[:3], n) * n) > 1e-3 * np.linalg.norm(f_rest[:3])


def test_rougheners_need_length_multiple_of_their_diameter():
    with pytest.raises(ValueError, match="length"):
        DEMParams(length=0.0425)
    with pytest.raises(ValueError, match="n_rougheners"):
        DEMParams(radius=0.02)
    assert DEMParams(radius=0.02, n_rougheners=0).n_rougheners == 0


def test_rotating_drum_drags_bed_to_plus_x():
    """Rotation about +z (x towards y) lifts the bed on the +x side: after 0.3 s of rotation of
    a small settled bed, the bed centroid has x > 0 and its particles move with the wall."""
    p = DEMParams(radius=0.03, length=0.012, rps=0.5, settle=0.1, warmup=0.0, duration=0.0, seed=1)
    pos, diam = insert_bed(p, np.random.default_rng(p.seed))
    st = make_state(pos, diam, p.rho)
    drum = drum_of(p, step_rot=10000)
    advance(st, drum, 10000)
    x0 = st.pos[:, 0].mean()
    advance(st, drum, 30000)
    assert st.pos[:, 0].mean() > x0 + 1e-3
    r = np.hypot(st.pos[:, 0], st.pos[:, 1])
    assert r.max() < p.radius - 1.4e-3  # nobody leaves through the wall


def test_fast_atan2_error_is_inside_the_roughener_scan_margin():
    """The approximate angle only picks candidate roughener lines; the scan is widened by ATAN_TOL,
    so the approximation's error must stay below it everywhere (all quadrants, octant edges)."""
    from numba import njit

    from rotdisp.dem.walls import ATAN_TOL, fast_atan2

    @njit
    def many(y, x):
        out = np.empty(y.size)
        for i in range(y.size):
            out[i] = fast_atan2(y[i], x[i])
        return out

    theta = np.concatenate([np.linspace(-np.pi, np.pi, 400_001), np.arange(-8, 9) * np.pi / 4])
    r = np.random.default_rng(5).uniform(1e-3, 0.05, theta.size)
    y, x = r * np.sin(theta), r * np.cos(theta)
    err = np.abs(np.angle(np.exp(1j * (many(y, x) - np.arctan2(y, x)))))  # wrap the +-pi seam
    assert err.max() < 2.5e-4 < ATAN_TOL
