r"""Event-driven Monte Carlo model of axial dispersion in rolling mode (paper Section 2).

Model
-----
A bed of uniform depth h fills the fraction ``fill`` of the cross-section of a cylinder of
radius R inclined at beta and rotating at n rev/s (symbols and units: :mod:`rotdisp.geometry`).
Each of N point particles alternates between

1. rigid-body rotation on its circle of radius r = sqrt(d^2 + w^2) about the axis, at
   constant axial position, for the time T(w) = atan2(w, d) / (pi n) it takes to sweep the
   arc of that circle inside the bed (d = R - h); and
2. an instantaneous avalanche from A (distance w1 = w from the surface centre line, on the
   rising side) down the line of steepest descent to B (w2, on the falling side), which moves
   it axially by

       Delta z = (w1 + w2) (tan alpha + sigma xi),     xi ~ N(0, 1)          (Eq. 7 + collisional term)

   with tan alpha from Eq. 6 and sigma the collisional dispersion constant (paper: 0.055;
   0 switches it off). The landing point is drawn from one of the mixing models (the table:
   :mod:`rotdisp.montecarlo.landing`)::

       perfect:    p(w2) = 2 w2 / W^2 on [0, W], independent of w1          (Eq. 9, W = sqrt(2Rh - h^2))
       none:       w2 = w1
       partial:    with probability p (mixing_p, [0, 1]) w2 is redrawn from Eq. 9, else
                   w2 = w1: p = 1 is perfect, p = 0 none, and corr(w1, w2) = 1 - p in the
                   stationary state
       tabulated:  w2 / W drawn from a conditional density f(x2 | x1) of x2 = w2 / W given
                   x1 = w1 / W, constant within the n1 x n2 uniform bins of a table (the DEM's
                   measured landing_density), by the exact inverse of its piecewise-linear CDF.

Time in the flowing layer. A particle that leaves the bed at A (w1) at time t spends

       t_s(w1, w2) = t0 + slope (w1 + w2)          [s]; t0 [s], slope [s/m]

in the layer and rejoins rigid rotation at B (w2) at t + t_s; its axial step Delta z is booked
at the middle of the passage, t + t_s / 2 (the step nearest, in the time-integrated square, to
a steady motion through the layer). The default t0 = slope = 0 is the paper's instantaneous
avalanche, number for number. The cycle of a particle is T(w1) + t_s, so the layer stretches
the period of the RMSD's oscillation (at fill 0.5 from tau = 1/(2n) to tau + t_s) and lowers the
bulk velocity by the factor E[T] / E[T + t_s]. t_s may be negative, a cycle shorter than its rigid
arc (the DEM's cycles through the bed, :mod:`rotdisp.dem.cycles`: a layer several diameters deep
takes a particle out of rigid rotation before its circle reaches the surface). It is floored at
-min(T(w1), T(w2)) / 2, which keeps a particle's steps in order (successive bookings at least
T(w2) / 2 apart) and changes no t_s >= 0; for the DEM's cycles the floor binds only for chords
near the surface's centre, where T(w) -> 0 (fill < 0.5). A step booked before t = 0 is not counted
(z(0) is the position after it), so the observation starts in the stationary state.

Start (``start``). By default (``bed``, the paper's) the particles are uniform over the bed
cross-section at z = 0 (the layer empty), so a particle on the circle of half-chord w first reaches
the surface after a time uniform on [0, T(w)]. The bed's area element is T(w) w dw, i.e. T(w)
times Eq. 9's density of landing points: for perfect, partial and no mixing (and any layer time)
this start is the model's stationary state on the rigid arcs, as a warmed-up bed is. A tabulated
landing has a stationary law pi of its own (a DEM's cycles never land near the surface centre,
where the flowing layer covers the bed), and ``stationary`` starts the particles in it: on the arc
of half-chord w with density pi(w) T(w), at a uniform phase along it
(:mod:`rotdisp.montecarlo.landing`). Without it, a tabulated run begins with a transient in which
the particles started where the chain never lands make short, slow cycles
(docs/validation.md, "The cycles through the bed").
The cycles' model (issue 18: what the DEM's cycles measure, :mod:`rotdisp.dem.cycles`). Three
generalisations, each off by default (Eq. 7's numbers, bit for bit):

- the step line: Delta z = c0 + c1 (w1 + w2) + sigma (w1 + w2) xi       [m]; c0 (``step_offset``) [m],
  c1 (``step_slope``, default tan alpha) [1];
- the layer time's scatter: t_s = t0 + slope (w1 + w2) + kappa sigma (w1 + w2) xi + noise eta, with the
  same xi as the step (``transit_kappa`` [s/m]: a longer step takes longer) and eta ~ N(0, 1) independent
  (``transit_noise`` [s]), floored as above;
- the step's motion: made at a uniform rate over ``step_width`` w [s] centred on the middle of t_s,
  z(t) = z + Delta z clip((t - t_mid) / w + 1/2, 0, 1), booked at every output time it covers, and started
  no earlier than the particle's previous step ended (a DEM particle makes its step over about 1.3 s).

and a start in the equilibrium renewal state (``start = "renewal"``, mixing tabulated): a cycle (the layer
from w1, then the rigid arc of w2) is drawn with probability proportional to pi(w1) P(w2 | w1) (t_s + T(w2))
(pi the landing chain's stationary law) and the particle a uniform time into it, so that the run is
stationary from t = 0 on, the flowing layer included (<z(t)> = v t exactly; the ``stationary`` start puts
nobody in the layer at t = 0).

Closed forms (fill 0.5, every mixing model but tabulated, a constant layer time, with the step line, a
noisy layer time or a step width; long times): :mod:`rotdisp.montecarlo.theory`.

Outputs on the grid t_j = j dt_out, j = 0 .. M (t_M <= t_end), with z(t) right-continuous
(an avalanche at t_j counts at t_j):

       mean_dz(t) = <z(t) - z(0)>,
       rmsd(t)    = <(z(t) - z(0))^2> - <z(t) - z(0)>^2                        (Eq. 2)

plus their sampling standard errors, sqrt(rmsd / N) and sqrt((m4 - rmsd^2) / N) with m4 the
fourth central moment, and the mean number of avalanches per particle.

Algorithm
---------
No time stepping: each particle's avalanche times and displacements are generated exactly, one
event after another. Every avalanche at time t_k changes the particle's z from z to z' and
adds z'^p - z^p (p = 1..4), and 1 to the count, in bin ceil(t_k / dt_out) of a difference
array; a cumulative sum over the bins at the end gives the power sums at every output time. Cost
O(avalanches + output times), memory O(N + output times) (no N x T array). Particles are
processed in a fixed number of chunks in parallel, each with its own difference array, and each
particle draws from its own random stream (:mod:`rotdisp.montecarlo.rng`), so a seed gives the same numbers
for any number of threads.
"""

from rotdisp.montecarlo.params import MIXING, SIGMA_PAPER, MonteCarloParams

__all__ = ["MIXING", "SIGMA_PAPER", "MonteCarloParams", "simulate", "summarise", "to_dataset"]

#: the model's functions, imported on first use (xarray, scipy and the kernels are not needed to parse
#: a command line: ``rotdisp --help`` stays fast)
_MODEL = ("simulate", "summarise", "to_dataset")


def __getattr__(name: str):
    if name in _MODEL:
        from rotdisp.montecarlo import model

        return getattr(model, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
