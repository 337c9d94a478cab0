"""Periodic axial boundary (wrap, image counts, unwrapped z) and momentum conservation."""

import numpy as np
import pytest

from rotdisp.dem.drum import drum_of
from rotdisp.dem.engine import advance
from rotdisp.dem.insert import insert_bed
from rotdisp.dem.observables import kinetic_energy
from rotdisp.dem.params import DEMParams
from rotdisp.dem.state import make_state

pytestmark = pytest.mark.usefixtures("one_thread")


def box(**kw) -> DEMParams:
    """No gravity, wall far away (R = 1 m) at rest, no rougheners: a periodic box in z."""
    base = dict(radius=1.0, length=0.012, n_rougheners=0, rps=0.0, g=0.0, warmup=0.0, duration=0.0)
    return DEMParams(**(base | kw))


def test_wrap_and_unwrap():
    """Free flight across the boundary in both directions: z stays in [0, L), the image count
    is floor(z_true / L), and z + image L is the true position (to round-off)."""
    p = box()
    vz = np.array([0.37, -0.52, 0.0])
    z0 = np.array([0.011, 0.0005, 0.006])
    st = make_state(np.c_[[-0.1, 0.0, 0.1], [0, 0, 0], z0], [3e-3] * 3, p.rho, vel=np.c_[[0, 0, 0], [0, 0, 0], vz])
    drum = drum_of(p)
    for _ in range(10):
        advance(st, drum, 1000)
        t = st.step * p.dt
        true = z0 + vz * t
        assert np.all((st.pos[:, 2] >= 0) & (st.pos[:, 2] < p.length))
        assert st.by_id(st.z_unwrapped(p.length)) == pytest.approx(true, abs=1e-12)
        assert st.by_id(st.image).tolist() == np.floor(true / p.length).astype(int).tolist()
    assert st.by_id(st.image)[0] >= 3 and st.by_id(st.image)[1] <= -4


def test_a_particle_creeping_below_z_0_by_less_than_rounding_keeps_its_image():
    """z = -1e-19 m (|z| < ulp(L)/2, so z + L rounds to L): the wrapped position is 0.0 and the
    image count stays 0. The old wrap counted an image at every such step: in a default-scale
    horizontal drum a resting particle at z = 0 moved 330 cell lengths (-3.96 m) in 0.12 s."""
    p = box()
    st = make_state(np.array([[0.0, 0.0, -1e-19]]), [3e-3], p.rho, vel=np.array([[0.0, 0.0, -1e-16]]))
    advance(st, drum_of(p), 500)  # 500 steps of -1e-21 m each: all below ulp(L)/2
    assert st.pos[0, 2] == 0.0 and st.image[0] == 0
    assert abs(st.z_unwrapped(p.length)[0]) < 1e-17


def test_momentum_conserved_in_periodic_box():
    """A dense random gas (500 spheres, sizes +-5 %, random v and omega) colliding for 3000 steps
    with friction and damping, across the periodic boundary: total linear momentum changes by
    less than 1e-12 of its scale sum m |v| (round-off), while the kinetic energy drops."""
    p = box(length=0.024)
    rng = np.random.default_rng(7)
    n = 500
    g = np.arange(10) * 3.3e-3
    sites = np.stack(np.meshgrid(g, g, np.arange(7) * p.length / 7, indexing="ij"), -1).reshape(-1, 3)
    pos = sites[rng.permutation(len(sites))[:n]] + rng.uniform(-1e-4, 1e-4, (n, 3))
    pos[:, 2] %= p.length
    diam = 3e-3 * (1 + 0.05 * rng.uniform(-1, 1, n))
    st = make_state(pos, diam, p.rho, vel=rng.normal(0, 0.3, (n, 3)), omg=rng.normal(0, 100, (n, 3)))
    drum = drum_of(p)
    p0 = (st.mass[:, None] * st.vel).sum(0)
    scale = (st.mass * np.linalg.norm(st.vel, axis=1)).sum()
    ke0 = kinetic_energy(st)
    advance(st, drum, 3000)
    p1 = (st.mass[:, None] * st.vel).sum(0)
    assert np.abs(p1 - p0).max() < 1e-12 * scale
    assert kinetic_energy(st) < 0.5 * ke0
    assert np.abs(st.image).max() >= 1


def test_neighbour_row_overflow_grows_capacity_without_changing_results():
    """Rows of capacity 2 overflow in a settling bed; the engine enlarges them and the state is
    bitwise the one of a run with ample rows (capacity only changes storage)."""
    p = DEMParams(radius=0.03, length=0.012, settle=0.01, warmup=0.0, duration=0.0, seed=5)
    out = []
    for capacity in (2, 32):
        pos, diam = insert_bed(p, np.random.default_rng(p.seed))
        st = make_state(pos, diam, p.rho, capacity=capacity)
        advance(st, drum_of(p), 10000)
        assert st.nn.max() > 2
        out.append((st.pos.copy(), st.vel.copy(), st.nbr.shape[1]))
    assert out[0][2] > 2
    assert np.array_equal(out[0][0], out[1][0]) and np.array_equal(out[0][1], out[1][1])


def test_insertion_refuses_a_bed_that_does_not_fit():
    """Insertion raises (naming n_particles) rather than overlapping spheres."""
    p = DEMParams(radius=0.03, length=0.012, n_particles=5000)
    with pytest.raises(ValueError, match="n_particles = 5000"):
        insert_bed(p, np.random.default_rng(0))
    pos, diam = insert_bed(DEMParams(radius=0.03, length=0.012), np.random.default_rng(0))
    d = pos[None] - pos[:, None]
    d[..., 2] -= 0.012 * np.round(d[..., 2] / 0.012)
    gap = np.sqrt((d**2).sum(-1)) - 0.5 * (diam[None] + diam[:, None])
    np.fill_diagonal(gap, 1.0)
    assert gap.min() > 0  # no overlaps, periodic images included
    assert np.hypot(pos[:, 0], pos[:, 1]).max() + diam.max() / 2 < 0.03 - 1.5e-3  # clear of the rougheners
