r"""Residence-time distributions of a kiln from the Monte Carlo model: first-passage times, E(t), Pe.

A pulse of N particles is fed at z = 0 at t = 0 (uniform over the bed's cross-section, or in the
landing table's stationary state, as in :mod:`rotdisp.montecarlo`) into a kiln of length L_k [m];
a particle leaves the kiln the first time its axial position passes the exit, z >= L_k. Its
residence (exit) time is

    t_exit(L_k) = t_m,   m = min{ k : z_k >= L_k },    z_k = sum_{j <= k} Delta z_j      (Eq. 7 + sigma term)

with t_k the time of its k-th avalanche. The model's avalanche is instantaneous at its event
time t_k (paper Section 2: "the particle is assumed to spend a negligible time in it"), so the
crossing has no time of its own inside the avalanche: the first-passage time is exactly the
time of the avalanche whose landing point B is the first at or beyond L_k. No time grid is
involved. With a time in the flowing layer t_s = t0 + slope (w1 + w2) (the measured avalanche
of a DEM point, :mod:`rotdisp.montecarlo`) the particle leaves the surface at t_m, moves along the
avalanche path at a uniform rate and lands at t_m + t_s; it crosses the exit on the way, at ::

    t_exit(L_k) = t_m + t_s (L_k - z_{m-1}) / Delta z_m                                  [s]

(Delta z_m > 0 for a step that crosses; t_s = 0 gives t_m exactly), and rejoins rigid rotation
at t_m + t_s. z is unbounded on both sides: with sigma > 0 a step may be negative and a particle
may move behind the feed point and come back (an *open* inlet), and a particle that has passed
L_k is gone (an *absorbing* exit, first passage).

Kernel: :func:`exit_times` draws every particle's history from its own random stream
(:mod:`rotdisp.montecarlo.rng`) with the same draws in the same order as the RMSD kernel
(:func:`rotdisp.montecarlo.kernel.start_position` and :func:`~rotdisp.montecarlo.kernel.avalanche`
are shared), so a seed gives the same particle histories in both; it stops a particle when it has
passed the longest kiln or at t_max. Memory O(N K) for K kiln lengths (the N x K exit times);
the particles are spread over the threads one by one (each draws from its own stream and writes its
own row), so the result is bitwise independent of the thread count.

Axial dispersion model (ADM) and its fit
    The ADM, dc/dt + v dc/dz = D_ax d^2c/dz^2, with the boundary conditions of the model (open
    inlet, unbounded upstream; absorbing exit at L_k: the first-passage problem) has the exact
    RTD of a pulse, the inverse Gaussian density ::

        E(t) = L_k / sqrt(4 pi D_ax t^3) exp(-(L_k - v t)^2 / (4 D_ax t))                 [1/s]

    with mean t_bar = L_k / v and variance s^2 = 2 D_ax L_k / v^3. (This is not Levenspiel's
    open-open vessel, whose concentration measured at L_k has mean (L_k / v)(1 + 2 / Pe).) It
    is fitted by these moments: v = L_k / t_bar, D_ax = s^2 L_k^2 / (2 t_bar^3) and

        Pe = v L_k / D_ax = 2 t_bar^2 / s^2                                             [1]

    from the sample mean and variance of the exit times of the particles that left by t_max
    (the fraction that did is reported; without mixing at fill 0.5 the particles near the axis
    never leave, and those moments describe only the ones that did). Standard errors: delta
    method with the sample's central moments (mu_3, mu_4).

Long kilns
    For perfect mixing the avalanche sequence is a Markov renewal-reward process, the first
    passage to L_k has variance (D L_k / v^3)(1 + O(1 / L_k)) with D the long-time slope of
    RMSD(t) (:func:`rotdisp.montecarlo.theory.perfect_mixing_slope`), so D_ax -> D / 2
    (:func:`rotdisp.montecarlo.theory.long_kiln_dispersion`) and t_bar -> L_k / v as L_k grows.
    Without mixing each particle keeps its velocity v(w): the spread grows like L_k, so Pe tends
    to a constant instead of growing like L_k.

The RTD is stored normalised: E(theta) = t_p E(t) on theta = t / t_p, t_p = L_k / v with v the
bulk velocity of :func:`rotdisp.montecarlo.theory.bulk_velocity`, a histogram of the exit times
over all N particles (so its integral is the fraction out by theta_max; the run, and the moments,
go on to t_max = theta_max t_p of the longest kiln).
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr
from numba import njit, prange

from rotdisp import (
    geometry,
    kernelcache,  # noqa: F401  (cache invalidation across kernel files; before @njit)
)
from rotdisp.io import provenance
from rotdisp.montecarlo import theory
from rotdisp.montecarlo.kernel import (
    START_RENEWAL,
    cycle,
    kernel_inputs,
    renewal_position,
    start_position,
    uses_cycles_model,
)
from rotdisp.montecarlo.kiln import ResidenceParams
from rotdisp.montecarlo.rng import stream
from rotdisp.points.contract import RTD_PROFILES
from rotdisp.validation import check_range


@njit(cache=True, error_model="numpy")
def exit_history(out, s, inputs, full):
    """One particle's first-passage times into its row ``out`` (K,) from its stream state ``s``; ``inputs``
    are :func:`exit_times`' arguments from ``radius`` on (``full`` as :func:`~rotdisp.montecarlo.kernel.history`
    takes it)."""
    radius, d, W, step, timing, mode, p_mix, cdf, start_kind, start, longest, omega, lengths, t_max = inputs
    n_len = lengths.size
    two_over_omega = 2.0 / omega
    width = timing[4]
    pending = start_kind == START_RENEWAL
    w2 = dz = t_s = landed = 0.0
    if pending:  # the first avalanche is the one in progress
        s, w1, t, period, w2, dz, t_s, landed = renewal_position(
            s, d, W, omega, start, step, timing, mode, p_mix, cdf, longest
        )
    else:
        s, w1, t, period = start_position(s, radius, d, W, omega, start)
    z = 0.0
    k = 0
    t_free = -np.inf
    while t <= t_max:
        if pending:
            pending = False
        else:
            s, w2, dz, t_s, landed = cycle(s, w1, period, d, W, two_over_omega, step, timing, mode, p_mix, cdf, full)
        z_old = z
        if full and width > 0.0:  # the step made at a uniform rate over [t_a, t_a + width], its part after t = 0
            t_a = max(t + 0.5 * (t_s - width), t_free)
            t_free = t_a + width
            t_first = max(t_a, 0.0)
            if t_free > 0.0:
                z = z + dz * ((t_free - t_first) / width)
            while k < n_len and z >= lengths[k]:
                out[k] = t_first + width * ((lengths[k] - z_old) / dz)
                k += 1
        else:
            if t + 0.5 * t_s >= 0.0:  # a step booked before t = 0 (t_s < 0) precedes the feed, as in the kernel
                z = z + dz
            while k < n_len and z >= lengths[k]:
                # the avalanche at t lands at or beyond L_k: first passage, on the way through the layer
                # (a cycle shorter than its arc, t_s < 0: at the step's booking time t + t_s / 2)
                out[k] = t + t_s * ((lengths[k] - z_old) / dz) if t_s > 0.0 else t + 0.5 * t_s
                k += 1
        if k == n_len:
            break
        period = landed
        t += t_s
        t += period
        w1 = w2


@njit(cache=True, parallel=True, error_model="numpy")
def exit_times(
    n_particles, seed, radius, d, W, step, timing, mode, p_mix, cdf, start_kind, start, longest, omega, lengths, t_max
):
    """First-passage times [s] of z through each of ``lengths`` (ascending) for every particle,
    shape (N, K); +inf for a particle that has not passed by t_max (module docstring). The
    arguments from ``radius`` to ``omega`` are those of the RMSD kernel
    (:func:`~rotdisp.montecarlo.kernel.kernel_inputs`)."""
    out = np.full((n_particles, lengths.size), np.inf)
    full = uses_cycles_model(step, timing)
    for i in prange(n_particles):  # each particle its own stream and its own row: any thread count
        inputs = (radius, d, W, step, timing, mode, p_mix, cdf, start_kind, start, longest, omega, lengths, t_max)
        if full:
            exit_history(out[i], stream(seed, i), inputs, True)
        else:
            exit_history(out[i], stream(seed, i), inputs, False)
    return out


def first_passage(p: ResidenceParams) -> np.ndarray:
    """Run :func:`exit_times` for ``p``: exit times [s], shape (particles, len(lengths)), +inf if not
    out (the landing table of ``mixing = "tabulated"`` read from ``p.landing_table``)."""
    mc = p.mc_params()
    cdf = None
    if p.mixing == "tabulated":
        from rotdisp.montecarlo.landing import read_landing_cdf

        cdf = read_landing_cdf(p.landing_table, p.landing_variable)
    return exit_times(p.particles, p.seed, *kernel_inputs(mc, cdf), np.asarray(p.lengths, dtype=np.float64), p.t_max)


def adm_moments(times: np.ndarray, length: float) -> dict[str, float]:
    """The ADM's moment fit (module docstring) to the finite exit ``times`` [s] of one kiln of ``length`` [m].

    Returns the fraction of ``times`` that is finite (``exited``), ``mean`` [s], ``var`` [s^2],
    ``velocity`` [m/s], ``d_ax`` [m^2/s], ``peclet`` [1] and the standard errors ``mean_se``,
    ``d_ax_se``, ``peclet_se`` (NaN where fewer than two particles left).
    """
    t = np.asarray(times, dtype=np.float64)
    done = t[np.isfinite(t)]
    n = done.size
    out = {"exited": n / t.size if t.size else math.nan}
    if n < 2:
        return out | dict.fromkeys(
            ("mean", "var", "velocity", "d_ax", "peclet", "mean_se", "d_ax_se", "peclet_se"), math.nan
        )
    mean = float(done.mean())
    dev = done - mean
    var, mu3, mu4 = (float(np.mean(dev**k)) for k in (2, 3, 4))
    # delta method: ln D_ax = ln s^2 - 3 ln t_bar + const, ln Pe = 2 ln t_bar - ln s^2 + const,
    # Var(t_bar) = s^2 / n, Var(s^2) = (mu4 - s^4) / n, Cov(t_bar, s^2) = mu3 / n
    rv = (mu4 - var * var) / (n * var * var)  # Var(ln s^2)
    rm = var / (n * mean * mean)  # Var(ln t_bar)
    cov = mu3 / (n * mean * var)  # Cov(ln t_bar, ln s^2)
    d_ax = var * length**2 / (2.0 * mean**3)
    pe = 2.0 * mean * mean / var
    return out | {
        "mean": mean,
        "var": var,
        "velocity": length / mean,
        "d_ax": d_ax,
        "peclet": pe,
        "mean_se": math.sqrt(var / n),
        "d_ax_se": d_ax * math.sqrt(max(rv + 9.0 * rm - 6.0 * cov, 0.0)),
        "peclet_se": pe * math.sqrt(max(rv + 4.0 * rm - 4.0 * cov, 0.0)),
    }


def adm_rtd(t, length: float, velocity: float, d_ax: float):
    """E(t) [1/s] of the ADM with an open inlet and an absorbing exit (module docstring): the
    inverse Gaussian density of mean length / velocity and variance 2 d_ax length / velocity^3."""
    check_range("length", length, 0.0, lo_open=True, unit="m")
    check_range("velocity", velocity, 0.0, lo_open=True, unit="m/s")
    check_range("d_ax", d_ax, 0.0, lo_open=True, unit="m^2/s")
    t = np.asarray(t, dtype=np.float64)
    safe = np.where(t > 0.0, t, 1.0)
    e = (
        length
        / np.sqrt(4.0 * math.pi * d_ax * safe**3)
        * np.exp(-((length - velocity * safe) ** 2) / (4.0 * d_ax * safe))
    )
    return np.where(t > 0.0, e, 0.0)


#: long names of the variables of a residence-time point file (dims and units: the point contract,
#: :data:`rotdisp.points.contract.RTD_PROFILES`)
LONG_NAMES = {
    "rtd": "residence-time distribution of a pulse fed at z = 0, normalised: E(theta) = t_p E(t), "
    "t_p = L_k / v (bulk velocity), a histogram over all particles (integral: the fraction out by theta_max)",
    "mean_residence": "mean residence (first-passage) time of the particles that left",
    "mean_residence_se": "sampling standard error of mean_residence",
    "residence_var": "variance of the residence time of the particles that left",
    "d_ax": "axial dispersion coefficient D_ax of the ADM (open inlet, absorbing exit) fitted by moments",
    "d_ax_se": "sampling standard error of d_ax (delta method)",
    "peclet": "Peclet number Pe = v L_k / D_ax = 2 t_bar^2 / s^2 of the ADM fit",
    "peclet_se": "sampling standard error of peclet (delta method)",
    "exited": "fraction of the particles that left the kiln by t_max",
    "plug_time": "plug-flow time t_p = L_k / v with v the bulk velocity (theory)",
    "d_ax_renewal": "long-kiln D_ax = D / 2, the renewal-reward closed form (theory; perfect mixing only, else NaN)",
}
#: the variables of a residence-time point file: name -> (dims, units, long_name)
VARIABLES = {name: (dims, units, LONG_NAMES[name]) for name, (dims, units) in RTD_PROFILES.items()}


def residence(p: ResidenceParams) -> xr.Dataset:
    """The residence-time point file of ``p``: :data:`VARIABLES` on ``kiln_length`` [m] and
    ``theta`` [1], with the point's values, the kilns and the provenance as attributes."""
    times = first_passage(p)
    lengths = np.asarray(p.lengths)
    v = p.velocity
    t_p = lengths / v
    edges = np.linspace(0.0, p.theta_max, p.theta_bins + 1)
    dtheta = p.theta_max / p.theta_bins
    fields = {k: np.full(lengths.size, np.nan) for k, (dims, _, _) in VARIABLES.items() if dims == ("kiln_length",)}
    rtd = np.zeros((lengths.size, p.theta_bins))
    for k, L in enumerate(lengths):
        fit = adm_moments(times[:, k], L)
        for name, key in (
            ("mean_residence", "mean"),
            ("mean_residence_se", "mean_se"),
            ("residence_var", "var"),
            ("d_ax", "d_ax"),
            ("d_ax_se", "d_ax_se"),
            ("peclet", "peclet"),
            ("peclet_se", "peclet_se"),
            ("exited", "exited"),
        ):
            fields[name][k] = fit[key]
        theta = times[:, k][np.isfinite(times[:, k])] / t_p[k]
        rtd[k] = np.histogram(theta, bins=edges)[0] / (p.particles * dtheta)
    fields["plug_time"] = t_p
    fields["rtd"] = rtd
    fields["d_ax_renewal"] = (
        theory.long_kiln_dispersion(p.fill, p.beta, p.gamma, p.sigma, p.radius, p.rps)
        if p.mixing == "perfect"
        else math.nan
    )
    data = {name: (dims, fields[name], {"units": u, "long_name": ln}) for name, (dims, u, ln) in VARIABLES.items()}
    coords = {
        "kiln_length": ("kiln_length", lengths, {"units": "m", "long_name": "kiln length L_k (the exit at z = L_k)"}),
        "theta": (
            "theta",
            0.5 * (edges[:-1] + edges[1:]),
            {"units": "1", "long_name": "residence time over the plug-flow time, theta = t / t_p (bin centres)"},
        ),
    }
    attrs = provenance(
        p,
        model="montecarlo_rtd",
        title="rotdisp Monte Carlo model: residence-time distributions of a kiln",
        velocity=v,
        t_max=p.t_max,
        tan_alpha=geometry.tan_alpha(p.beta, p.gamma),
    )
    attrs["lengths"] = lengths
    return xr.Dataset(data, coords=coords, attrs=attrs)
