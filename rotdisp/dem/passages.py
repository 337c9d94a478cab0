r"""The flowing layer of a DEM trajectory, measured particle by particle: passages and the velocity profile.

What the Monte Carlo model (:mod:`rotdisp.montecarlo`, paper Section 2) assumes about an avalanche
-- where a particle leaves the bed (w1), where it lands (w2), how long it takes, how far it moves
along the axis -- measured in a trajectory written with ``rotdisp dem --record velocities``
(:mod:`rotdisp.dem.output`; a trajectory of positions only gives NaN for every quantity here).

Symbols and units
-----------------
::

  Omega    angular velocity of the drum, (0, 0, 2 pi n) [rad/s]; R cylinder radius [m]
  v_i, r_i velocity [m/s] and position [m] of particle i at a frame
  e_i      departure from rigid rotation, |v_i - Omega x r_i| [m/s]
  theta    ``layer_threshold``: the criterion's threshold as a fraction of Omega R [1] (default 0.5)
  tau      ``layer_rest``: how long a particle must stay below it to have landed [s] (default 0.25)
  a, s     the fitted free surface y = a + s x of the cross-section (:mod:`rotdisp.dem.surface`) [m, 1]
  s_0      signed distance of that line from the axis, a / sqrt(1 + s^2) [m] (> 0: above the axis)
  W        half-chord of the free surface, sqrt(R^2 - s_0^2) [m]
  w        half-chord, on the free-surface line, of the circle about the axis through a point at
           distance r from it: w = sqrt(max(r^2 - s_0^2, 0)) [m] (the Monte Carlo's w)
  w1, w2   w at the entry A and at the landing B of a passage [m]; L = w1 + w2 [m]
  t_s      time in the layer, t_B - t_A [s];  dz  axial step z_B - z_A [m] (downhill positive)
  phi_A    rotation [rad] a rigid particle at A still had to make to reach the upstream end U of its
           circle's chord (U = s_0 n - w1 t); phi_B the rotation from the downstream end D = s_0 n +
           w2 t to B (both < 0 where A lies past U or B short of D)
  t_x      the time in the layer as the Monte Carlo counts it, t_s - (phi_A + phi_B) / Omega [s]
  zeta     depth below the free-surface line along its normal, s_0 - r . n [m], with n = (-s, 1) /
           sqrt(1 + s^2) the upward normal; xi = r . t the position along the line, t the unit
           tangent pointing downhill
  u        velocity component along t (positive downhill) [m/s]

Criterion (the definition of the flowing layer)
-----------------------------------------------
A particle is in the flowing layer at a frame when ``e_i > theta Omega R``. A **passage** is a maximal
run of frames in the layer. Its entry A is where e crosses theta Omega R between the last frame
out and the first frame in, found by linear interpolation of e in time; the particle's position
at A is interpolated linearly between the same two frames. Its landing B is found likewise where e
falls back through the threshold, provided the particle then stays below it for the rest time
tau = ``layer_rest`` (default 0.25 s: a frame at least tau after B still finds it below, and none
before it found it back above); a shorter dip (a collision in the slow bottom of the layer)
does not end the passage. Without tau (0) a passage is split at every dip: in the default drum
(R = 0.05 m, n = 1/12 rev/s, fill 0.26, frames every 0.04 s) tau = 0 gave 5 times the closed form's
avalanche rate, 0.1 s still 1.7 times, 0.25 s the closed form's rate once the record's ends are
allowed for. Passages open at the record's start or end are not counted (a bias of order
(t_s + tau) / record on the passage rate). The same statistics are computed at theta / 2 and
2 theta (``*_by_threshold_dem``) and at tau / 2, 2 tau, 4 tau and 8 tau (``*_by_rest_dem``) to show how much
they hinge on the criterion.

Measured per trajectory (NaN where there is no passage or no velocity)
----------------------------------------------------------------------
- the joint density of (w1/W, w2/W) on 20 x 20 uniform bins of [0, 1]^2 (``landing_joint_density``),
  the conditional density of w2/W given w1/W (``landing_density``: each row integrates to 1 over
  w2/W; NaN rows without passages) and E[w2/W | w1/W] (``landing_mean_dem``); the hypotheses of the
  Monte Carlo are: perfect mixing, density 2 w2 / W^2 independent of w1 (Eq. 9); no mixing, w2 = w1;
- the Pearson correlation of w1 and w2 (``passage_corr_dem``: 0 perfect mixing, 1 none);
- t_s: its mean and the least-squares line t_s = t_0 + b (w1 + w2) with the standard errors of
  t_0 and b from the residual variance (``transit_*_dem``); binned means against L / W;
- t_x, the same (``transit_excess_*_dem``). The Monte Carlo's cycle is the rigid arc of the circle
  from D to U, T(w), plus its time in the layer; the DEM's is the rigid arc from B to the next A
  plus t_s. In rigid rotation (the bed's w changes by 1-2 % of W between passages in the default
  run) the DEM's arc is T(w) - (phi_B + phi_A') / Omega, so t_x is the layer time that gives the
  Monte Carlo the DEM's cycles. t_x < 0 says the passage skipped more rotation than it lasted:
  its A and B lie inside the layer, far from the chord's ends: a fragment of an avalanche. On the
  default run (docs/validation.md) the mean t_x is -1.0 s (fill 0.26) and -2.3 s (fill 0.5) at
  tau = 0.25 s and turns positive only at tau >= 1 s, where the mean step per chord is already
  1.4 tan alpha (several avalanches merged): no rest time makes the passages the Monte Carlo's
  avalanches in both their time and their step;
- dz: the geometric model (Eq. 7 with the collisional term) says dz = L (tan alpha + sigma xi),
  xi ~ N(0, 1). The measured slope is m = sum L dz / sum L^2 (``passage_slope_dem``, against
  tan alpha of Eq. 6 at the measured gamma) and sigma from the passages is
  sigma^2 = sum (dz - m L)^2 / sum L^2 x n / (n - 1) (``sigma_passage_dem``: the weighted estimate
  that does not blow up for the shortest passages), error sigma / sqrt(2 (n - 1));
- the mean axial velocity of the particles in the layer and outside it (``layer_axial_velocity_dem``,
  ``bed_axial_velocity_dem``: the bed's axial velocity is the layer fraction's mean of the two);
- the fraction of particle-frames in the layer (``layer_fraction_dem``) and the rate of passages
  per particle, passages / (N x record) [1/s] (``avalanche_rate_dem``, complete passages; the
  entries, ``entry_rate_dem``, lose nothing at the record's end: nu); the flux they carry,
  nu <dz> [m/s] (``passage_velocity_dem``), is the
  bed's axial velocity less the creep outside the layer
  (:func:`rotdisp.cube.dem_layer.bulk_velocity_budget` compares its factors nu, <L> and <dz>/<L>
  with the closed form's);
- the mean velocity profile u(zeta) over the particles within ``profile_width`` / 2 of the
  normal through the axis (|xi| < profile_width / 2), in bins of ``profile_bin`` of
  zeta in [-0.2 R, 2 R); the surface velocity u_s = u(0) (linear interpolation between bin
  centres), the layer thickness delta_0, the depth below the surface where u first changes
  sign, and the mean shear rate of the layer u_s / delta_0 [1/s]. Rigid rotation alone gives
  u = Omega (s_0 - zeta).

The frames are read in slabs (memory O(N x slab)); one compiled pass carries each particle's state
from frame to frame and adds every passage and profile sample to fixed accumulators in frame
order, so the results do not depend on the slab size.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import xarray as xr
from numba import njit

from rotdisp import geometry
from rotdisp.dem.rmsd import DEFAULT_MAX_BYTES, data_array, open_trajectory, read_frames, slab_frames
from rotdisp.points.contract import LAYER_SENSITIVITY
from rotdisp.validation import check_range

#: bins of w / W on [0, 1] (each axis of the landing densities)
W_BINS = 20
#: bins of (w1 + w2) / W on [0, 2]
CHORD_BINS = 20
#: default ``layer_rest`` [s]: a particle has rejoined rigid rotation once it has stayed below the threshold
#: this long (module docstring)
DEFAULT_REST = 0.25
#: default ``layer_threshold`` [1] (a fraction of Omega R), ``profile_bin`` and ``profile_width`` [m]
DEFAULT_THRESHOLD = 0.5
DEFAULT_PROFILE_BIN = 1.5e-3
DEFAULT_PROFILE_WIDTH = 0.01
#: the thresholds and rest times at which the sensitivity is measured, as multiples of ``layer_threshold``
#: and ``layer_rest``: the rest time up to 8 tau, where (in the default drum) t_x turns positive and
#: the step per chord passes tan alpha (docs/validation.md, "What the passages are")
THRESHOLD_FACTORS = (0.5, 1.0, 2.0)
REST_FACTORS = (0.5, 1.0, 2.0, 4.0, 8.0)
#: the variants of the criterion computed in one pass: (threshold factor, rest factor), the main one first
VARIANTS = ((1.0, 1.0), (0.5, 1.0), (2.0, 1.0), (1.0, 0.5), (1.0, 2.0), (1.0, 4.0), (1.0, 8.0))
BY_THRESHOLD = (1, 0, 2)  #: the variants along THRESHOLD_FACTORS
BY_REST = (3, 0, 4, 5, 6)  #: the variants along REST_FACTORS
#: the depth range of the velocity profile, as multiples of R: [-0.2 R, 2 R)
PROFILE_RANGE = (-0.2, 2.0)
#: the statistic (of :func:`record_statistics`) behind each figure of the sensitivity table
#: (:data:`rotdisp.points.contract.LAYER_SENSITIVITY`, its names and units)
SENSITIVITY_KEYS = {
    "passage_corr": "corr",
    "transit_time": "ts_mean",
    "transit_excess": "tx_mean",
    "passage_slope": "m",
    "sigma_passage": "sigma",
    "layer_fraction": "fraction",
    "passages": "n",
}
#: the velocity variables a trajectory needs for this analysis (rotdisp dem --record velocities)
VELOCITY_VARIABLES = ("vx", "vy", "vz")
#: the power sums kept per threshold, in this order (w = w1, w2; L = w1 + w2)
SUMS = (
    "n",
    "w1",
    "w2",
    "w1w1",
    "w2w2",
    "w1w2",
    "L",
    "LL",
    "ts",
    "Lts",
    "tsts",
    "dz",
    "Ldz",
    "dzdz",
    "tx",
    "Ltx",
    "txtx",
    "dztx",
)
#: columns of a passage record (:func:`passages`)
RECORD_COLUMNS = ("threshold", "particle", "t_entry", "w1", "w2", "t_s", "dz", "t_x")


def has_velocities(ds: xr.Dataset) -> bool:
    """Whether the trajectory holds the particles' velocities (``rotdisp dem --record velocities``)."""
    return all(v in ds.variables for v in VELOCITY_VARIABLES)


# ---------------------------------------------------------------------------- the compiled pass


@njit(cache=True)
def _half_chord(x, y, s0sq):
    return math.sqrt(max(x * x + y * y - s0sq, 0.0))


@njit(cache=True)
def wrap_angle(a):
    """The angle ``a`` [rad] reduced to (-pi, pi]."""
    return a - 2.0 * math.pi * math.ceil((a - math.pi) / (2.0 * math.pi))


@njit(cache=True)
def _arc_to_end(px, py, w, s0, nx, ny, tx, ty, side):
    """The angle [rad] of rigid rotation (counter-clockwise, Omega > 0) from the chord end of the circle
    through (px, py) to that point: the upstream end U = s0 n - w t with ``side`` = -1 (negative: the
    point is before U), the downstream end D = s0 n + w t with ``side`` = +1 (positive: after D)."""
    ex = s0 * nx + side * w * tx
    ey = s0 * ny + side * w * ty
    return wrap_angle(math.atan2(py, px) - math.atan2(ey, ex))


@njit(cache=True)
def add_passage(k, i, t_entry, w1, w2, ts, tx, dz, W, acc_joint, acc_w2, acc_chord, sums, rec):
    """Add one passage of threshold ``k`` and particle ``i`` to the accumulators (:func:`scan_frames`;
    also the cycles of :mod:`rotdisp.dem.cycles`, with the cycle time as ``ts``)."""
    nb = acc_joint.shape[1]
    nc = acc_chord.shape[1]
    chord = w1 + w2
    b1 = min(int(w1 / W * nb), nb - 1)
    b2 = min(int(w2 / W * nb), nb - 1)
    acc_joint[k, b1, b2] += 1
    acc_w2[k, b1] += w2
    bc = min(int(chord / W * 0.5 * nc), nc - 1)
    acc_chord[k, bc, 0] += 1.0
    acc_chord[k, bc, 1] += ts
    acc_chord[k, bc, 2] += dz
    s = sums[k]
    s[0] += 1.0
    s[1] += w1
    s[2] += w2
    s[3] += w1 * w1
    s[4] += w2 * w2
    s[5] += w1 * w2
    s[6] += chord
    s[7] += chord * chord
    s[8] += ts
    s[9] += chord * ts
    s[10] += ts * ts
    s[11] += dz
    s[12] += chord * dz
    s[13] += dz * dz
    s[14] += tx
    s[15] += chord * tx
    s[16] += tx * tx
    s[17] += dz * tx
    m = int(rec[0, 0])
    if m < rec.shape[0] - 1:
        r = rec[m + 1]
        r[0] = k
        r[1] = i
        r[2] = t_entry
        r[3] = w1
        r[4] = w2
        r[5] = ts
        r[6] = dz
        r[7] = tx
    rec[0, 0] = m + 1


#: the states of a particle in :func:`scan_frames`: rigid; in the layer (entered in the record, or
#: before it); below the threshold for less than the rest time (after a known or an unknown entry)
RIGID, IN, IN_OPEN, RESTING, RESTING_OPEN = 0.0, 1.0, 2.0, 3.0, 4.0


@njit(cache=True)
def scan_frames(
    x, y, z, vx, vy, vz, t, geom, thresholds, rests, state, prev, acc_joint, acc_w2, acc_chord, sums, layer, prof, rec
):
    """Add the frames of one slab to the accumulators (module docstring), in frame order.

    ``x`` ... ``vz`` (frames, N) [m, m/s]; ``t`` (frames,) [s]; ``geom`` = (omega, s_0, W, n_x, n_y,
    t_x, t_y, half profile width, lowest profile depth, profile bin) [SI]; ``thresholds`` (K,) [m/s]
    and ``rests`` (K,) [s]: the K variants of the criterion. Carried between slabs: ``state`` (K, 9,
    N): the particle's state (:data:`RIGID` ...), entry time, w1 and z at the entry, time, w2 and z
    at the candidate landing, the arcs phi_A and phi_B of the entry and the candidate landing from
    their chord ends [rad] (module docstring); ``prev`` (6, N): the previous frame's x, y, z, e, t and a
    has-a-previous-frame flag. Accumulated: ``acc_joint`` (K, W_BINS, W_BINS) passage counts,
    ``acc_w2`` (K, W_BINS) sums of w2 by w1 bin, ``acc_chord`` (K, CHORD_BINS, 3) count, sum t_s,
    sum dz by L / W bin, ``sums`` (K, len(SUMS)), ``layer`` (K, 4) particle-frames in the layer,
    the sums of vz in and outside it and the entries, ``prof`` (2, depth bins) sums of u and counts; ``rec`` (1 +
    cap, 7): its row 0 counts the passages, rows 1 .. cap hold the first cap (:data:`RECORD_COLUMNS`).
    """
    omega, s0, W = geom[0], geom[1], geom[2]
    nx, ny, tx, ty = geom[3], geom[4], geom[5], geom[6]
    half_width, depth_lo, depth_bin = geom[7], geom[8], geom[9]
    s0sq = s0 * s0
    n_frames, n = x.shape
    n_thr = thresholds.size
    nd = prof.shape[1]
    for f in range(n_frames):
        tf = t[f]
        for i in range(n):
            xi, yi, zi = x[f, i], y[f, i], z[f, i]
            ex = vx[f, i] + omega * yi
            ey = vy[f, i] - omega * xi
            ez = vz[f, i]
            e = math.sqrt(ex * ex + ey * ey + ez * ez)
            # the velocity profile along the normal through the axis
            along = xi * tx + yi * ty
            if abs(along) < half_width:
                zeta = s0 - (xi * nx + yi * ny)
                kd = int(math.floor((zeta - depth_lo) / depth_bin))
                if 0 <= kd < nd:
                    prof[0, kd] += vx[f, i] * tx + vy[f, i] * ty
                    prof[1, kd] += 1.0
            has_prev = prev[5, i] > 0.0
            for k in range(n_thr):
                thr, rest = thresholds[k], rests[k]
                inside = e > thr
                if inside:
                    layer[k, 0] += 1.0
                    layer[k, 1] += ez
                else:
                    layer[k, 2] += ez
                st = state[k, :, i]
                if not has_prev:
                    st[0] = IN_OPEN if inside else RIGID
                    continue
                px, py, pz, pe, pt = prev[0, i], prev[1, i], prev[2, i], prev[3, i], prev[4, i]
                flag = st[0]
                if flag == RIGID:
                    if inside:  # entry A between the previous frame and this one
                        q = (thr - pe) / (e - pe)
                        st[0] = IN
                        st[1] = pt + q * (tf - pt)
                        ax, ay = px + q * (xi - px), py + q * (yi - py)
                        st[2] = _half_chord(ax, ay, s0sq)
                        st[3] = pz + q * (zi - pz)
                        st[7] = -_arc_to_end(ax, ay, st[2], s0, nx, ny, tx, ty, -1.0)
                        layer[k, 3] += 1.0
                    continue
                if flag == IN or flag == IN_OPEN:
                    if inside:
                        continue
                    q = (pe - thr) / (pe - e)  # the candidate landing B
                    st[4] = pt + q * (tf - pt)
                    bx, by = px + q * (xi - px), py + q * (yi - py)
                    st[5] = _half_chord(bx, by, s0sq)
                    st[6] = pz + q * (zi - pz)
                    st[8] = _arc_to_end(bx, by, st[5], s0, nx, ny, tx, ty, 1.0)
                    st[0] = RESTING if flag == IN else RESTING_OPEN
                elif inside:  # resting, and back in the layer before the rest time: the same passage
                    st[0] = IN if flag == RESTING else IN_OPEN
                    continue
                if tf - st[4] >= rest:  # below the threshold for the rest time: landed at B
                    if st[0] == RESTING:
                        add_passage(
                            k,
                            i,
                            st[1],
                            st[2],
                            st[5],
                            st[4] - st[1],
                            st[4] - st[1] - (st[7] + st[8]) / omega,
                            st[6] - st[3],
                            W,
                            acc_joint,
                            acc_w2,
                            acc_chord,
                            sums,
                            rec,
                        )
                    st[0] = RIGID
            prev[0, i] = xi
            prev[1, i] = yi
            prev[2, i] = zi
            prev[3, i] = e
            prev[4, i] = tf
            prev[5, i] = 1.0


# ---------------------------------------------------------------------------- driving the pass


def surface_geometry(surface: xr.Dataset, radius: float) -> dict[str, float]:
    """The free-surface line of :func:`rotdisp.dem.surface.bed_surface`'s result: s_0, W and the unit
    normal n (upward) and tangent t (downhill) [m, m, 1] (module docstring)."""
    a, s = float(surface["surface_intercept"]), float(surface["surface_slope"])
    norm = math.sqrt(1.0 + s * s)
    s0 = a / norm
    sign = 1.0 if s >= 0.0 else -1.0
    return {
        "s0": s0,
        "W": math.sqrt(max(radius * radius - s0 * s0, 0.0)),
        "nx": -s / norm,
        "ny": 1.0 / norm,
        "tx": -sign / norm,
        "ty": -sign * s / norm,
    }


class Scan(NamedTuple):
    """One pass of :func:`scan_frames` over a trajectory, for :func:`passages` and :func:`layer_statistics`."""

    ds: xr.Dataset  #: the trajectory
    line: dict  #: the free-surface line (:func:`surface_geometry`)
    thresholds: np.ndarray  #: the variants' thresholds [m s-1]
    acc: dict  #: the accumulators (first index: the variant) and the record of passages ``rec``
    depth: np.ndarray  #: the profile's bin centres [m]


def _scan(traj, surface, threshold, rest, max_bytes, profile_bin=None, profile_width=None, cap=None) -> Scan:
    """Open and check the trajectory ``traj`` and run :func:`scan_frames` over its record for every
    variant of :data:`VARIANTS`; ``profile_bin`` and ``profile_width`` [m] default to the radius (a
    profile of one bin). ``cap``: the passages themselves are wanted, up to ``cap`` of them, and the
    velocities are required; None: the statistics only (without velocities the accumulators stay zero)."""
    ds = open_trajectory(traj)
    radius, rps = float(ds.attrs["radius"]), float(ds.attrs["rps"])
    profile_bin = radius if profile_bin is None else profile_bin
    profile_width = radius if profile_width is None else profile_width
    _check(ds, radius, rps, threshold, rest, profile_bin, profile_width)
    if cap is not None and not has_velocities(ds):
        raise ValueError(
            f"trajectory lacks variable(s) {list(VELOCITY_VARIABLES)}: write it with rotdisp dem --record velocities"
        )
    line = surface_geometry(surface, radius)
    n_frames, n, cap = ds.sizes["time"], ds.sizes["particle"], cap or 0
    if not line["W"] > 0.0:
        raise ValueError(
            f"the fitted free surface lies {line['s0']:g} m from the axis, outside the cylinder R = {radius:g} m"
        )
    omega = 2.0 * math.pi * rps
    thresholds = np.array([f * threshold * omega * radius for f, _ in VARIANTS])
    rests = np.array([f * rest for _, f in VARIANTS])
    k = thresholds.size
    depth_lo, depth_hi = PROFILE_RANGE[0] * radius, PROFILE_RANGE[1] * radius
    nd = int(math.ceil((depth_hi - depth_lo) / profile_bin - 1e-9))
    geom = np.array(
        [
            omega,
            line["s0"],
            line["W"],
            line["nx"],
            line["ny"],
            line["tx"],
            line["ty"],
            0.5 * profile_width,
            depth_lo,
            profile_bin,
        ]
    )
    acc = {
        "state": np.zeros((k, 9, n)),
        "prev": np.zeros((6, n)),
        "joint": np.zeros((k, W_BINS, W_BINS), dtype=np.int64),
        "w2": np.zeros((k, W_BINS)),
        "chord": np.zeros((k, CHORD_BINS, 3)),
        "sums": np.zeros((k, len(SUMS))),
        "layer": np.zeros((k, 4)),
        "prof": np.zeros((2, nd)),
        "rec": np.zeros((cap + 1, len(RECORD_COLUMNS))),
    }
    t = np.asarray(ds["time"].values, dtype=np.float64)
    if has_velocities(ds):
        slab = slab_frames(n, max_bytes, arrays=7)  # six float64 reads and the stored-type copy
        for i0 in range(0, n_frames, slab):
            sl = slice(i0, min(i0 + slab, n_frames))
            cols = [read_frames(ds, v, sl) for v in ("x", "y", "z", *VELOCITY_VARIABLES)]
            scan_frames(
                *cols,
                t[sl],
                geom,
                thresholds,
                rests,
                acc["state"],
                acc["prev"],
                acc["joint"],
                acc["w2"],
                acc["chord"],
                acc["sums"],
                acc["layer"],
                acc["prof"],
                acc["rec"],
            )
    return Scan(ds, line, thresholds, acc, depth_lo + profile_bin * (np.arange(nd) + 0.5))


def _check(ds, radius, rps, threshold, rest, profile_bin, profile_width):
    check_range("radius", radius, 0.0, lo_open=True, unit="m")
    check_range("layer_threshold", threshold, 0.0, lo_open=True)
    check_range("layer_rest", rest, 0.0, unit="s")
    check_range("profile_bin", profile_bin, 0.0, radius, lo_open=True, unit="m")
    check_range("profile_width", profile_width, 0.0, 2.0 * radius, lo_open=True, unit="m")
    if has_velocities(ds):
        check_range("rps", rps, 0.0, lo_open=True, unit="rev/s")  # the criterion is relative to Omega R


def passages(
    traj,
    surface: xr.Dataset,
    *,
    threshold: float = DEFAULT_THRESHOLD,
    rest: float = DEFAULT_REST,
    max_bytes: int = DEFAULT_MAX_BYTES,
    capacity: int = 1_000_000,
) -> xr.Dataset:
    """Every passage of the record (up to ``capacity``) at ``threshold`` (a fraction of Omega R; module
    docstring) as a table on dim ``passage``: ``particle``, ``t_entry`` [s], ``w1``, ``w2`` [m], ``t_s``
    [s], ``dz`` [m], in the order they ended. For tests and small records: the analysis keeps only
    the accumulators (:func:`layer_statistics`). ``surface`` is :func:`rotdisp.dem.surface.bed_surface`'s."""
    scan = _scan(traj, surface, threshold, rest, max_bytes, cap=int(capacity))
    line, rec = scan.line, scan.acc["rec"]
    m = min(int(rec[0, 0]), int(capacity))
    rows = rec[1 : m + 1]
    rows = rows[rows[:, 0] == 0]  # the main variant
    units = {"particle": ("1", "particle index"), "t_entry": ("s", "time of the entry A")}
    units.update(
        w1=("m", "half-chord w1 at the entry A"),
        w2=("m", "half-chord w2 at the landing B"),
        t_s=("s", "time in the flowing layer"),
        dz=("m", "axial step of the passage"),
        t_x=("s", "time in the layer as the Monte Carlo counts it, t_s - (phi_A + phi_B) / Omega"),
    )
    out = xr.Dataset(
        {
            name: data_array(
                rows[:, RECORD_COLUMNS.index(name)].astype(np.int64 if name == "particle" else np.float64),
                "passage",
                units=u,
                long_name=ln,
            )
            for name, (u, ln) in units.items()
        }
    )
    out.attrs.update(threshold=threshold, half_chord=line["W"], s0=line["s0"], total=int(rec[0, 0]))
    return out


def _line(n, sx, sy, sxx, sxy, syy) -> tuple[float, float, float, float]:
    """Least squares y = a + b x from power sums: (a, b, se(a), se(b)), the errors from the residual
    variance; NaN where n < 3 or x does not vary."""
    nan = math.nan
    mx = sx / n
    cxx, cxy, cyy = sxx - sx * sx / n, sxy - sx * sy / n, syy - sy * sy / n
    if not (n > 2 and cxx > 0):
        return nan, nan, nan, nan
    b = cxy / cxx
    res = max(cyy - b * cxy, 0.0) / (n - 2)
    return sy / n - b * mx, b, math.sqrt(res * (1.0 / n + mx * mx / cxx)), math.sqrt(res / cxx)


def _step_timing(v: dict) -> dict[str, float]:
    """The spread of the step about its line dz = c0 + c1 L, sqrt(sum r^2 / sum L^2) [1] (r the residual), and
    the regression of the t_x line's residual e on r through 0: kappa = sum r e / sum r^2 [s/m] and the sd of
    the rest, sqrt((sum e^2 - kappa^2 sum r^2) / n) [s] (NaN where L does not vary or r vanishes)."""
    n = v["n"]
    nan = math.nan
    cll = v["LL"] - v["L"] ** 2 / n
    if not (n > 2 and cll > 0 and v["LL"] > 0):
        return dict(spread=nan, kappa=nan, noise=nan)

    def c(a, b):  # the centred cross-product of a and b
        return v[a + b] - v[a] * v[b] / n

    rr = max(c("dz", "dz") - c("L", "dz") ** 2 / cll, 0.0)
    ee = max(c("tx", "tx") - c("L", "tx") ** 2 / cll, 0.0)
    re = c("dz", "tx") - c("L", "dz") * c("L", "tx") / cll
    kappa = re / rr if rr > 0 else nan
    noise = math.sqrt(max(ee - kappa * kappa * rr, 0.0) / n) if rr > 0 else nan
    return dict(spread=math.sqrt(rr / v["LL"]), kappa=kappa, noise=noise)


def record_statistics(s: np.ndarray) -> dict[str, float]:
    """Correlation, the t_s and t_x laws and their errors, the dz slope and sigma from one variant's
    power sums (:data:`SUMS`, as :func:`add_passage` adds them)."""
    v = dict(zip(SUMS, s))
    n = v["n"]
    nan = math.nan
    keys = ("corr", "ts_mean", "t0", "t0_err", "slope", "slope_err", "tx_mean", "x0", "x0_err", "xslope")
    line = ("c0", "c1", "c0_err", "c1_err", "spread", "kappa", "noise")
    out = dict.fromkeys((*keys, "xslope_err", "m", "sigma", "sigma_err", "L_mean", "dz_mean", *line), nan)
    out["n"] = n
    if n < 1:
        return out
    out.update(ts_mean=v["ts"] / n, tx_mean=v["tx"] / n, L_mean=v["L"] / n, dz_mean=v["dz"] / n)
    with np.errstate(invalid="ignore", divide="ignore"):
        c11 = v["w1w1"] - v["w1"] ** 2 / n
        c22 = v["w2w2"] - v["w2"] ** 2 / n
        c12 = v["w1w2"] - v["w1"] * v["w2"] / n
        out["corr"] = c12 / math.sqrt(c11 * c22) if c11 > 0 and c22 > 0 else nan
        for y, names in (
            ("ts", ("t0", "slope", "t0_err", "slope_err")),
            ("tx", ("x0", "xslope", "x0_err", "xslope_err")),
            ("dz", ("c0", "c1", "c0_err", "c1_err")),
        ):
            law = _line(n, v["L"], v[y], v["LL"], v["L" + y], v[y + y])
            out.update(zip(names, law))
        out.update(_step_timing(v))
        if v["LL"] > 0:
            m = v["Ldz"] / v["LL"]
            out["m"] = m
            if n > 1:
                sig = math.sqrt(max(v["dzdz"] - m * v["Ldz"], 0.0) / v["LL"] * n / (n - 1))
                out.update(sigma=sig, sigma_err=sig / math.sqrt(2.0 * (n - 1)))
    return out


def excess_law(st: dict, prefix: str, chord: str, scalar) -> dict:
    """The variables ``<prefix>_t0_dem``, ``<prefix>_slope_dem`` and their ``_err`` of the least-squares law
    t_x = t0 + slope L from :func:`record_statistics`' result ``st`` (``chord`` names L in the long names;
    ``scalar(value, units, long_name)`` makes each variable)."""
    law = f"the least-squares law t_x = t0 + slope ({chord})"
    return {
        f"{prefix}_t0_dem": scalar(st["x0"], "s", f"intercept of {law}"),
        f"{prefix}_t0_err_dem": scalar(st["x0_err"], "s", f"standard error of {prefix}_t0_dem"),
        f"{prefix}_slope_dem": scalar(st["xslope"], "s m-1", f"slope of {law}"),
        f"{prefix}_slope_err_dem": scalar(st["xslope_err"], "s m-1", f"standard error of {prefix}_slope_dem"),
    }


def _profile_figures(u: np.ndarray, depth: np.ndarray) -> tuple[float, float]:
    """u_s = u(0) by linear interpolation between bin centres, and delta_0, the first depth below the
    surface where u changes sign (NaN where the profile does not say)."""
    ok = np.isfinite(u)
    d, v = depth[ok], u[ok]
    if d.size < 2 or not d[0] <= 0.0 <= d[-1]:
        return math.nan, math.nan
    u_s = float(np.interp(0.0, d, v))
    if not u_s > 0.0:
        return u_s, math.nan
    below = np.flatnonzero(d > 0.0)
    prev_d, prev_u = 0.0, u_s
    for j in below:
        if v[j] <= 0.0:
            return u_s, float(prev_d + prev_u / (prev_u - v[j]) * (d[j] - prev_d))
        prev_d, prev_u = d[j], v[j]
    return u_s, math.nan


def layer_statistics(
    traj,
    surface: xr.Dataset,
    *,
    threshold: float = DEFAULT_THRESHOLD,
    rest: float = DEFAULT_REST,
    profile_bin: float = DEFAULT_PROFILE_BIN,
    profile_width: float = DEFAULT_PROFILE_WIDTH,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> xr.Dataset:
    """The flowing layer of the record (module docstring) as a Dataset: the passage statistics at
    ``threshold`` (a fraction of Omega R) and at its halves and doubles, and the velocity profile in
    bins of ``profile_bin`` [m] within ``profile_width`` [m] of the normal through the axis.
    ``surface`` is :func:`rotdisp.dem.surface.bed_surface`'s result (its line, gamma and beta). A
    trajectory without velocities gives the same variables, NaN (attribute ``layer_measured`` 0)."""
    ds, line, _, acc, depth = _scan(traj, surface, threshold, rest, max_bytes, profile_bin, profile_width)
    measured = has_velocities(ds)
    W = line["W"]
    n_frames, n = ds.sizes["time"], ds.sizes["particle"]
    t = np.asarray(ds["time"].values, dtype=np.float64)
    record = float(t[-1] - t[0])
    stats = [record_statistics(s) for s in acc["sums"]]
    main = 0
    st = stats[main]
    nan = math.nan

    def scalar(value, units, long_name, **attrs):
        return data_array(float(value) if measured else nan, (), units=units, long_name=long_name, **attrs)

    # the landing densities at the main threshold
    joint = acc["joint"][main].astype(np.float64)
    total = joint.sum()
    width = 1.0 / W_BINS
    rows = joint.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cond = np.where(rows[:, None] > 0, joint / (rows[:, None] * width), nan)
        joint_d = joint / (total * width * width) if total > 0 else np.full_like(joint, nan)
        entry = rows / (total * width) if total > 0 else np.full(W_BINS, nan)
        mean_w2 = np.where(rows > 0, acc["w2"][main] / np.maximum(rows, 1) / W, nan)
        ch = acc["chord"][main]
        ts_b = np.where(ch[:, 0] > 0, ch[:, 1] / np.maximum(ch[:, 0], 1), nan)
        dz_b = np.where(ch[:, 0] > 0, ch[:, 2] / np.maximum(ch[:, 0], 1), nan)
        prof = np.where(acc["prof"][1] > 0, acc["prof"][0] / np.maximum(acc["prof"][1], 1), nan)
    if not measured:
        prof = np.full_like(prof, nan)
    u_s, delta0 = _profile_figures(prof, depth)
    rate = st["n"] / (n * record) if record > 0 else nan
    entry_rate = acc["layer"][main, 3] / (n * record) if record > 0 else nan
    frac = acc["layer"][:, 0] / float(n * n_frames)
    with np.errstate(invalid="ignore", divide="ignore"):
        vz_layer = acc["layer"][main, 1] / acc["layer"][main, 0]
        vz_bed = acc["layer"][main, 2] / (n * n_frames - acc["layer"][main, 0])
    centres = (np.arange(W_BINS) + 0.5) * width
    coords = {
        "w1_frac": ("w1_frac", centres, {"units": "1", "long_name": "entry half-chord w1 / W, bin centre"}),
        "w2_frac": ("w2_frac", centres, {"units": "1", "long_name": "landing half-chord w2 / W, bin centre"}),
        "chord_frac": (
            "chord_frac",
            (np.arange(CHORD_BINS) + 0.5) * 2.0 / CHORD_BINS,
            {"units": "1", "long_name": "(w1 + w2) / W, bin centre"},
        ),
        "layer_depth": (
            "layer_depth",
            depth,
            {
                "units": "m",
                "long_name": "depth below the free-surface line along its normal through the axis, bin centre",
            },
        ),
        "layer_threshold": (
            "layer_threshold",
            np.array(THRESHOLD_FACTORS) * threshold,
            {"units": "1", "long_name": "threshold of the layer criterion |v - Omega x r| > threshold Omega R"},
        ),
        "layer_rest": (
            "layer_rest",
            np.array(REST_FACTORS) * rest,
            {"units": "s", "long_name": "time below the threshold after which a particle has landed"},
        ),
    }
    field = lambda v, dims, units, long_name: data_array(  # noqa: E731
        v if measured else np.full(np.shape(v), nan), dims, units=units, long_name=long_name
    )
    sensitivity = {}
    for k, st_k in enumerate(stats):
        st_k["fraction"] = frac[k]
    for dim, pick, what in (("layer_threshold", BY_THRESHOLD, "threshold"), ("layer_rest", BY_REST, "rest time")):
        tag = dim.split("_")[1]
        for name, units in LAYER_SENSITIVITY.items():
            v = np.array([stats[k][SENSITIVITY_KEYS[name]] for k in pick])
            sensitivity[f"{name}_by_{tag}_dem"] = field(
                v, dim, units, f"{name}_dem at each {what} of the layer criterion"
            )
    tan_a = geometry.tan_alpha(float(surface.attrs["beta"]), float(surface["gamma"]))
    out = xr.Dataset(
        {
            "landing_density": field(
                cond,
                ("w1_frac", "w2_frac"),
                "1",
                "conditional density of the landing half-chord w2/W given the entry half-chord w1/W",
            ),
            "landing_joint_density": field(
                joint_d, ("w1_frac", "w2_frac"), "1", "joint density of (w1/W, w2/W) over the passages"
            ),
            "landing_mean_dem": field(mean_w2, "w1_frac", "1", "mean landing half-chord E[w2/W | w1/W]"),
            "entry_density_dem": field(entry, "w1_frac", "1", "density of the entry half-chord w1/W"),
            "transit_time_binned_dem": field(ts_b, "chord_frac", "s", "mean time in the flowing layer by (w1 + w2)/W"),
            "passage_dz_binned_dem": field(dz_b, "chord_frac", "m", "mean axial step of a passage by (w1 + w2)/W"),
            "passage_count_binned_dem": field(ch[:, 0], "chord_frac", "1", "passages by (w1 + w2)/W"),
            "velocity_profile_dem": field(
                prof,
                "layer_depth",
                "m s-1",
                "mean velocity along the free surface (downhill positive) against depth on the normal through the axis",
            ),
            "velocity_profile_count_dem": field(
                acc["prof"][1], "layer_depth", "1", "particle-frames in each depth bin of the velocity profile"
            ),
            "passages_dem": scalar(st["n"], "1", "passages through the flowing layer counted in the record"),
            "passage_corr_dem": scalar(
                st["corr"], "1", "correlation of the entry and landing half-chords w1, w2 (0: perfect mixing, 1: none)"
            ),
            "transit_time_dem": scalar(st["ts_mean"], "s", "mean time in the flowing layer per passage, t_s"),
            "transit_t0_dem": scalar(st["t0"], "s", "intercept t0 of the least-squares law t_s = t0 + slope (w1 + w2)"),
            "transit_t0_err_dem": scalar(st["t0_err"], "s", "standard error of transit_t0_dem"),
            "transit_slope_dem": scalar(
                st["slope"], "s m-1", "slope of the least-squares law t_s = t0 + slope (w1 + w2)"
            ),
            "transit_slope_err_dem": scalar(st["slope_err"], "s m-1", "standard error of transit_slope_dem"),
            "transit_excess_dem": scalar(
                st["tx_mean"],
                "s",
                "mean time in the layer as the Monte Carlo counts it, t_x = t_s - (phi_A + phi_B) / Omega",
            ),
            **excess_law(st, "transit_excess", "w1 + w2", scalar),
            "passage_slope_dem": scalar(
                st["m"], "1", "axial step per chord, sum (w1+w2) dz / sum (w1+w2)^2 (the model: tan alpha)"
            ),
            "tan_alpha_passage_dem": scalar(tan_a, "1", "tan alpha of Eq. 6 at the measured gamma, for comparison"),
            "sigma_passage_dem": scalar(
                st["sigma"], "1", "spread of dz/(w1 + w2) about passage_slope_dem, sigma measured from the passages"
            ),
            "sigma_passage_err_dem": scalar(st["sigma_err"], "1", "standard error of sigma_passage_dem"),
            "passage_chord_dem": scalar(st["L_mean"], "m", "mean chord w1 + w2 of a passage"),
            "passage_dz_dem": scalar(st["dz_mean"], "m", "mean axial step of a passage"),
            "avalanche_rate_dem": scalar(rate, "s-1", "complete passages per particle per second"),
            "entry_rate_dem": scalar(
                entry_rate,
                "s-1",
                "entries into the layer per particle per second (the passage rate without the loss at the end)",
            ),
            "passage_velocity_dem": scalar(
                entry_rate * st["dz_mean"],
                "m s-1",
                "axial velocity carried by the passages, entry rate x mean axial step of a passage",
            ),
            "half_chord_dem": scalar(W, "m", "half-chord W of the fitted free surface, sqrt(R^2 - s0^2)"),
            "layer_fraction_dem": scalar(frac[main], "1", "fraction of particle-frames in the flowing layer"),
            "surface_velocity_dem": scalar(u_s, "m s-1", "velocity along the free surface at the surface line, u_s"),
            "layer_thickness_dem": scalar(
                delta0, "m", "depth below the surface where the velocity along it changes sign, delta_0"
            ),
            "shear_rate_dem": scalar(u_s / delta0, "s-1", "mean shear rate of the flowing layer, u_s / delta_0"),
            "layer_axial_velocity_dem": scalar(vz_layer, "m s-1", "mean axial velocity of the particles in the layer"),
            "bed_axial_velocity_dem": scalar(
                vz_bed, "m s-1", "mean axial velocity of the particles outside the layer (the bed's creep)"
            ),
            **sensitivity,
        },
        coords=coords,
    )
    out.attrs.update(layer_measured=int(measured), layer_threshold=threshold, layer_rest=rest)
    return out
