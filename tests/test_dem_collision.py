"""Binary collisions and the integrator: restitution, contact duration, energy, AB3 order.

Golden values are the closed forms of rotdisp.dem.params (linear spring-dashpot with the
force clipped at zero, Schwager & Poeschel 2007), checked there against an independent
scipy integration of the same ODE.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rotdisp.dem.drum import drum_of
from rotdisp.dem.engine import advance
from rotdisp.dem.observables import kinetic_energy
from rotdisp.dem.params import DEMParams, collision_time_of, mix, restitution_of, sphere_mass
from rotdisp.dem.state import make_state

pytestmark = pytest.mark.usefixtures("one_thread")


D = 3.0e-3


def free_params(**kw) -> DEMParams:
    """A drum whose wall is far away (R = 1 m) and at rest, no rougheners, no gravity."""
    base = dict(
        radius=1.0, length=0.012, n_rougheners=0, g=0.0, rps=0.0, dt_out=kw.get("dt", 1e-5), warmup=0.0, duration=0.0
    )
    base.update(kw)
    return DEMParams(**base)


def head_on(p: DEMParams, gap: float, v0: float = 0.1, skip_startup: bool = True):
    """Two equal spheres approaching along z; returns (restitution, contact steps, KE ratio)."""
    pos = np.array([[0.0, 0.0, 0.006 - D / 2 - gap / 2], [0.0, 0.0, 0.006 + D / 2 + gap / 2]])
    st = make_state(pos, [D, D], p.rho, vel=[[0, 0, v0 / 2], [0, 0, -v0 / 2]])
    if skip_startup:
        st.step = 3  # constant velocities: the zero AB history is exact, so AB3 from the first step
    drum = drum_of(p)
    ke0 = kinetic_energy(st)
    touched, steps, v_prev = False, 0, -v0
    while True:
        advance(st, drum, 1)
        vel, pos = st.by_id(st.vel), st.by_id(st.pos)  # the engine may renumber particles
        v = vel[1, 2] - vel[0, 2]
        steps += v != v_prev
        v_prev = v
        gap_now = pos[1, 2] - pos[0, 2] - D
        touched |= gap_now < 0
        if touched and gap_now > 0:
            return v / v0, steps, kinetic_energy(st) / ke0


def test_closed_forms_match_independent_integration():
    """t_col and e of the clipped law (Eq. 16) against scipy's RK45 on m x'' = -max(0, k x + c x')."""
    m, k, eta = 1.7e-5, 1000.0, 0.22
    c = 2 * eta * math.sqrt(m * k)

    def rhs(t, y):
        return [y[1], -max(0.0, k * y[0] + c * y[1]) / m]

    def ended(t, y):
        return k * y[0] + c * y[1]

    ended.terminal, ended.direction = True, -1
    sol = solve_ivp(rhs, (0, 1e-2), [0.0, 1.0], events=ended, rtol=1e-11, atol=1e-14, max_step=1e-6)
    t_end = sol.t_events[0][0]
    v_end = sol.y_events[0][0][1]
    assert collision_time_of(m, k, eta) == pytest.approx(t_end, rel=1e-6)
    assert restitution_of(eta) == pytest.approx(-v_end, rel=1e-6)
    assert restitution_of(0.0) == pytest.approx(1.0, abs=1e-12)
    assert collision_time_of(m, k, 0.0) == pytest.approx(math.pi * math.sqrt(m / k), rel=1e-12)


def test_restitution_and_duration_head_on():
    """Two nominal spheres, Table 1 law: e and t_col within the step resolution.

    At dt = 1e-6 s (370 steps per contact) the contact lasts t_col to +-1 step plus the
    AB3 error; e within 0.5 %. At the paper's dt = 1e-5 s (37 steps) e within 3 %.
    """
    m = sphere_mass(D, 2500.0)
    t_col = collision_time_of(mix(m, m), 1000.0, 0.22)
    e_ref = restitution_of(0.22)
    p = free_params(dt=1e-6)
    e, steps, _ = head_on(p, gap=2e-6)
    assert e == pytest.approx(e_ref, rel=5e-3)
    assert abs(steps * p.dt - t_col) <= 2 * p.dt + 2e-3 * t_col
    e, steps, _ = head_on(free_params(dt=1e-5), gap=2e-6)
    assert e == pytest.approx(e_ref, rel=3e-2)


def test_undamped_collision_conserves_energy_to_third_order():
    """Undamped head-on collisions: |Delta KE / KE| averaged over 10 contact phases shrinks ~dt^3.

    The onset and end of contact are kinks that the AB3 polynomial straddles at a random
    phase; averaging over initial gaps gives a smooth error. Halving dt must divide it by
    more than 5 (2^3 = 8; 2^2 = 4 would fail), and at dt = 1e-5 s it stays below 1.5 %.
    """
    rng = np.random.default_rng(3)
    gaps = rng.uniform(1e-6, 3e-6, 10)
    errs = []
    for dt in (1e-5, 5e-6):
        p = free_params(dt=dt, eta_n=0.0, eta_t=0.0)
        err = [abs(head_on(p, g)[2] - 1.0) for g in gaps]
        errs.append(np.mean(err))
        if dt == 1e-5:
            assert max(err) < 1.5e-2
    assert errs[0] / errs[1] > 5.0


def _oscillator_error(dt: float, periods: float = 5.0) -> float:
    """A sphere pressed on the bottom of the wall by gravity, oscillating in permanent contact.

    Undamped, so y(t) = y_eq + (v0/w) sin(w t) with w = sqrt(k_pair / m): a smooth linear
    problem through the full engine (wall contact, gravity, AB3). The AB history is set to
    the exact solution at t = -dt, -2 dt, so every step is AB3. Returns the phase-space error
    sqrt(dy^2 + (dv/w)^2) at T (a single coordinate can pass through zero error).
    """
    p = free_params(dt=dt, g=9.81, beta=0.0, eta_n=0.0, eta_t=0.0)
    m = sphere_mass(D, p.rho)
    k = p.k_n_pair
    w = math.sqrt(k / m)
    y_eq = -(p.radius - D / 2) - m * p.g / k
    v0 = 1e-3  # amplitude v0/w = 1.9e-7 m < static overlap m g / k = 3.5e-7 m: never loses contact
    st = make_state([[0.0, y_eq, 0.006]], [D], p.rho, vel=[[0.0, v0, 0.0]])
    for q, t in enumerate((-dt, -2 * dt)):
        st.hv[0, q, 1] = v0 * math.cos(w * t)
        st.ha[0, q, 1] = -v0 * w * math.sin(w * t)
    st.step = 2
    n = int(round(periods * 2 * math.pi / w / dt))
    advance(st, drum_of(p), n)
    t = n * dt
    dy = st.pos[0, 1] - (y_eq + v0 / w * math.sin(w * t))
    dv = st.vel[0, 1] - v0 * math.cos(w * t)
    return math.hypot(dy, dv / w)


def test_ab3_third_order_convergence():
    """Global error of the smooth oscillator falls by 2^3 = 8 per halving of dt (6.5 .. 9.5)."""
    e1, e2, e3 = (_oscillator_error(dt) for dt in (1e-5, 5e-6, 2.5e-6))
    assert 6.5 < e1 / e2 < 9.5
    assert 6.5 < e2 / e3 < 9.5
