r"""Analysis of DEM trajectories: the paper's DEM results (Section 3, Figs. 4, 6, 7).

Works on a trajectory file in the engine's format (NetCDF, dims ``time`` x
``particle``, variables ``x``, ``y``, ``z`` [m] with ``z`` unwrapped, plus
``diameter(particle)`` [m] and the run's parameters as global attributes) or
on an ``xarray.Dataset`` of the same shape. Files are opened lazily and read in
slabs of frames, so memory stays O(particles x chunk) however long the record
(the paper's 15360 particles x 9000 frames are never held as float64 at once).

Frame (the engine's contract): origin on the cylinder axis, ``z`` along the axis
positive downhill (direction of bulk flow), ``x`` horizontal, ``y`` such that
gravity is g = (0, -g cos beta, +g sin beta); the cylinder turns with
Omega = (0, 0, +2 pi n), counter-clockwise in the (x, y) plane, so the bed
climbs the wall on the +x side and the free surface rises towards +x.

Symbols and units
-----------------
z_i(t)   axial position of particle i, unwrapped [m]
t        lag time since the start of a segment / observation window [s]
n        rotation speed [rev/s]; tn = t n is the number of revolutions [1]
T_s, K   segment length [s] and number of segments (paper: 60 s, 15)
R, L     cylinder radius and periodic cell length [m]
beta     inclination of the axis to the horizontal [degree]
psi      angle of the free surface to the horizontal in the cross-section [degree]
gamma    dynamic angle of repose, the steepest slope of the surface [degree]
h        bed depth at the deepest point, wall to surface [m]
phi      half-angle of the bed segment seen from the axis [rad]
c        solid (packing) fraction [1]; V_i = pi d_i^3 / 6 particle volume [m^3]

Equations
---------
(2)  RMSD(t) = < (z(t) - z(0))^2 > - < z(t) - z(0) >^2          average over every particle
     evaluated per segment k from its own start t_k (z(0) = z(t_k)), then
     RMSD(t) = (1/K) sum_k RMSD_k(t); its uncertainty is the standard error of that
     segment mean, s_K / sqrt(K) with s_K the sample standard deviation (ddof=1) of
     RMSD_k(t) between segments (segments treated as independent).
(3)  cos psi = cos gamma / cos beta  ->  gamma = arccos(cos psi cos beta)
(4)  fill = (phi - sin phi cos phi) / pi
(5)  phi = arccos(1 - h / R)

Measured quantities and their definitions (the paper does not spell them out):

* Free surface: the time-averaged solid fraction c(x, y) of the bed projected on
  the cross-section (square cells of side ``surface_bin``, default the median
  particle diameter; every particle's volume counted in the cell of its centre,
  c = sum V_i / (frames * bin^2 * L)). In each column of cells the surface is the
  topmost height where c falls through half the bulk solid fraction c_b (linear
  interpolation between cell centres), the common "half bulk density" surface.
  c_b is the median of c over cells well inside the bed (two cells below the
  surface and one diameter plus two cells from the wall). A straight line
  y = a + s x is fitted by least squares to the surface points of the central
  ``surface_fraction`` of the chord, which keeps the curved ends at the wall
  (the bed climbing the wall, the rougheners' reach) out of the fit.
  psi = atan |s|, then gamma from Eq. 3.
* Fill, two estimates: ``fill_surface`` from the fitted chord, h = R + a / sqrt(1 + s^2)
  (the signed distance of the chord from the axis), Eqs. 4-5; and ``fill_packing``
  = sum V_i / (c_b pi R^2 L), the particle volume spread at the bulk solid fraction.
* Mean axial velocity of the bed: least-squares slope of the particle-mean z over
  every frame of the record [m/s].
* Fig. 7 map: for every observation window [t_0, t_0 + T_obs] that fits in the
  record (starts every ``window_step``, default T_obs: non-overlapping windows), each
  particle's displacement z(t_0 + T_obs) - z(t_0) is binned by its (x, y) at t_0 in
  square bins of side ``bin``; the map is the mean over all particles and windows
  that fell in a bin (NaN where none did).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np
import xarray as xr

from rotdisp import geometry
from rotdisp.validation import INT64_MAX, check_fields, check_int, check_range, param

#: memory budget for one slab of frames read from the file [bytes] (float64 copy)
DEFAULT_MAX_BYTES = 64 * 2**20
#: relative tolerance on the frame interval: frames must be evenly spaced in time
TIME_SPACING_RTOL = 1e-6
#: how close (in frames) a requested duration must be to a whole number of frames
FRAME_ROUNDING_TOL = 1e-6
#: a surface cell column is used only if its crossing lies this many cells inside the wall
WALL_MARGIN_CELLS = 2

REQUIRED_VARIABLES = ("x", "y", "z", "diameter")


@dataclass(frozen=True)
class AnalysisParams:
    """Parameters of :func:`analyse` (defaults: the paper's Section 3), validated on construction
    (ranges: the field declarations); :func:`check_params` checks them against a record."""

    segment: float = param(60.0, help="length of one RMSD segment (paper 60)", unit="s", lo=0.0, lo_open=True)
    segments: int = param(15, help="number of RMSD segments (paper 15, i.e. 900 s)", kind=int, lo=1, hi=INT64_MAX)
    origin_step: float | None = param(None, help="spacing of the RMSD windows' time origins; a divisor of segment "
                                      "(overlapping windows use the record better; the uncertainty stays that of "
                                      "the non-overlapping segments)", unit="s", lo=0.0, lo_open=True, nullable=True,
                                      none_text="segment: the paper's non-overlapping segments")
    dt_out: float | None = param(None, help="interval of the output lags, a multiple of the frame interval dividing "
                                 "segment (the sweep's time.dt_out, so that DEM and Monte Carlo share t)", unit="s",
                                 lo=0.0, lo_open=True, nullable=True, none_text="the frame interval")
    observation: float = param(200.0, help="observation time of the Fig. 7 displacement map (paper 200)", unit="s",
                               lo=0.0, lo_open=True)
    bin: float = param(0.004, help="side of the square bins of the Fig. 7 map (paper 4 mm), <= 2 R", unit="m",
                       lo=0.0, lo_open=True)
    window_step: float | None = param(None, help="spacing of the displacement-map windows", unit="s", lo=0.0,
                                      lo_open=True, nullable=True, none_text="the observation time")
    surface_frames: int = param(200, help="frames (evenly spread over the record) averaged to find the free surface",
                                kind=int, lo=1, hi=INT64_MAX)
    surface_fraction: float = param(0.6, help="central fraction of the surface chord used in the line fit", lo=0.0,
                                    hi=1.0, lo_open=True)
    surface_bin: float | None = param(None, help="cell side for the surface detection, <= R", unit="m", lo=0.0,
                                      lo_open=True, nullable=True, none_text="the median particle diameter")
    max_bytes: int = param(DEFAULT_MAX_BYTES, help="memory budget of one slab of frames read at a time",
                           unit="bytes", kind=int, lo=1, hi=INT64_MAX)

    def __post_init__(self) -> None:
        check_fields(self)


# ---------------------------------------------------------------------------- input

def open_trajectory(source: str | PathLike | xr.Dataset) -> xr.Dataset:
    """Open a trajectory lazily (nothing but coordinates is read) and check its layout."""
    if isinstance(source, xr.Dataset):
        ds = source
    else:
        path = Path(source)
        if not path.is_file():
            raise ValueError(f"trajectory = {str(path)!r} is not an existing file")
        ds = xr.open_dataset(path, decode_times=False, decode_timedelta=False)  # time is plain seconds
    missing = [v for v in REQUIRED_VARIABLES if v not in ds.variables]
    if missing:
        raise ValueError(f"trajectory lacks variable(s) {missing}; the DEM contract requires {list(REQUIRED_VARIABLES)}")
    for v in ("x", "y", "z"):
        if ds[v].dims != ("time", "particle"):
            raise ValueError(f"trajectory variable {v!r} has dims {ds[v].dims}, expected ('time', 'particle')")
    if ds.sizes["time"] < 2:
        raise ValueError(f"trajectory has {ds.sizes['time']} frame(s); at least 2 are needed")
    frame_interval(ds)  # evenly spaced frames
    return ds


def frame_interval(ds: xr.Dataset) -> float:
    """Interval between frames [s]; raises ``ValueError`` if the frames are not evenly spaced."""
    raw = np.asarray(ds["time"].values)
    eps = np.finfo(raw.dtype).eps if np.issubdtype(raw.dtype, np.floating) else 0.0
    t = raw.astype(np.float64)
    steps = np.diff(t)
    dt = float(np.mean(steps))
    # allowed jitter: a relative 1e-6 of the step, or the rounding of the stored times
    if not dt > 0.0 or np.max(np.abs(steps - dt)) > TIME_SPACING_RTOL * dt + 4.0 * eps * np.max(np.abs(t)):
        raise ValueError("trajectory time coordinate is not evenly spaced and increasing "
                         f"(steps between {steps.min():g} and {steps.max():g} s)")
    return dt


def _attr(ds: xr.Dataset, name: str, value: float | None, unit: str) -> float:
    """An explicit ``value`` or the trajectory's global attribute ``name``."""
    if value is None:
        if name not in ds.attrs:
            raise ValueError(f"{name} [{unit}] is neither given nor a global attribute of the trajectory")
        value = ds.attrs[name]
    return float(value)


def _frames(name: str, span: float, dt: float) -> int:
    """Whole number of frame intervals in ``span`` [s]; ValueError unless it is a positive multiple of dt."""
    check_range(name, span, 0.0, lo_open=True, unit="s")
    k = span / dt
    if abs(k - round(k)) > FRAME_ROUNDING_TOL * max(1.0, k) or round(k) < 1:
        raise ValueError(f"{name} = {span!r} s must be a positive whole multiple of the frame interval {dt:g} s")
    return int(round(k))


def _slab_frames(n_particles: int, max_bytes: int, arrays: int = 1) -> int:
    """Frames per read slab so that ``arrays`` float64 copies fit in ``max_bytes``."""
    check_int("max_bytes", max_bytes, 1)
    return max(1, int(max_bytes) // (8 * arrays * max(1, n_particles)))


def _read(ds: xr.Dataset, name: str, index) -> np.ndarray:
    """Frames ``index`` (slice, int or int array) of variable ``name`` as float64 (only they are read)."""
    return np.asarray(ds[name].isel(time=index).values, dtype=np.float64)


def _particle_volumes(ds: xr.Dataset) -> np.ndarray:
    d = np.asarray(ds["diameter"].values, dtype=np.float64)
    return math.pi / 6.0 * d**3


def _da(values, dims, coords=None, *, units: str, long_name: str, **attrs) -> xr.DataArray:
    return xr.DataArray(values, dims=dims, coords=coords, attrs={"units": units, "long_name": long_name, **attrs})


# ---------------------------------------------------------------------------- RMSD (Eq. 2)

def check_segments(ds: xr.Dataset, segment: float, segments: int) -> int:
    """Validate the segment layout against the record; return the frames per segment."""
    dt = frame_interval(ds)
    n_seg = _frames("segment", segment, dt)
    k = check_int("segments", segments, 1)
    n_frames = ds.sizes["time"]
    need = k * n_seg + 1
    if need > n_frames:
        record = (n_frames - 1) * dt
        raise ValueError(f"segments = {k} of segment = {segment!r} s need {k * segment:g} s "
                         f"({need} frames) but the record is {record:g} s ({n_frames} frames); "
                         f"at most {(n_frames - 1) // n_seg} segments of that length fit")
    return n_seg


def lag_stride(ds: xr.Dataset, segment: float, dt_out: float | None) -> int:
    """Frames between two output lags: ``dt_out`` [s] (default: the frame interval) must be a
    whole multiple of the frame interval and divide ``segment``."""
    dt = frame_interval(ds)
    if dt_out is None:
        return 1
    stride = _frames("dt_out", dt_out, dt)
    if _frames("segment", segment, dt) % stride:
        raise ValueError(f"segment = {segment!r} s must be a whole multiple of dt_out = {dt_out!r} s")
    return stride


def segment_rmsd(traj: str | PathLike | xr.Dataset, segment: float = 60.0, segments: int = 15,
                 *, origin_step: float | None = None, dt_out: float | None = None,
                 max_bytes: int = DEFAULT_MAX_BYTES) -> xr.Dataset:
    """RMSD(t) [m^2] by segment averaging (Eq. 2; paper Section 3 / Fig. 4).

    The first ``segments`` x ``segment`` seconds of the record (which starts after the warm-up) are
    used. Paper (``origin_step`` None): they are cut into ``segments`` consecutive, non-overlapping
    segments; for each, Eq. 2 over every particle with z(0) the position at the segment's start, and
    RMSD(t) is the mean over the segments. With ``origin_step`` [s] (a divisor of ``segment``),
    windows of ``segment`` seconds start every ``origin_step`` seconds within that span (overlapping:
    the record is used better) and RMSD(t) is the mean over all of them. The uncertainty is always
    that of independent, non-overlapping blocks: ``rmsd_se`` is the standard error of the mean of
    the non-overlapping segments, s_K / sqrt(K) (ddof = 1; NaN for one segment), an upper bound for
    the overlapping-origin mean. Lags are sampled every ``dt_out`` seconds (default: every frame).

    Returns a Dataset on lag time ``t`` = j dt_out (with ``tn`` = t n when the trajectory has
    ``rps``): ``rmsd``, ``rmsd_se``, ``mean_dz``, ``mean_dz_se`` and the non-overlapping segments'
    curves ``rmsd_segment`` / ``mean_dz_segment``.
    """
    ds = open_trajectory(traj)
    n_seg = check_segments(ds, segment, segments)
    dt = frame_interval(ds)
    stride = lag_stride(ds, segment, dt_out)
    n_o = n_seg if origin_step is None else _frames("origin_step", origin_step, dt)
    if n_seg % n_o:
        raise ValueError(f"segment = {segment!r} s must be a whole multiple of origin_step = {origin_step!r} s")
    k_seg = int(segments)
    origins = np.arange(0, (k_seg - 1) * n_seg + 1, n_o)
    lags = np.arange(0, n_seg + 1, stride)
    slab = max(1, _slab_frames(ds.sizes["particle"], max_bytes, arrays=3))  # float64 dz, its squares, the read
    rmsd = np.empty((origins.size, lags.size))
    mean = np.empty((origins.size, lags.size))
    for k, start in enumerate(origins):
        z0 = _read(ds, "z", int(start))
        for i0 in range(0, lags.size, slab):
            i1 = min(i0 + slab, lags.size)
            dz = _read(ds, "z", slice(int(start + lags[i0]), int(start + lags[i1 - 1]) + 1, stride)) - z0
            m = dz.mean(axis=1)
            mean[k, i0:i1] = m
            # central second moment computed about the mean (no cancellation of <dz^2> - <dz>^2)
            rmsd[k, i0:i1] = np.mean((dz - m[:, None]) ** 2, axis=1)
    blocks = np.flatnonzero(origins % n_seg == 0)  # the non-overlapping segments
    return _rmsd_dataset(ds, rmsd, mean, blocks, origins, dt if dt_out is None else float(dt_out))


def _rmsd_dataset(ds, rmsd, mean, blocks, origins, dt_out) -> xr.Dataset:
    from rotdisp.cube import time_grid

    k_seg = blocks.size
    t = time_grid(dt_out, rmsd.shape[1])
    frame_t = np.asarray(ds["time"].values, dtype=np.float64)
    coords = {
        "t": ("t", t, {"units": "s", "long_name": "lag time since the start of the window"}),
        "segment": ("segment", np.arange(k_seg), {"units": "1", "long_name": "non-overlapping segment index"}),
        "segment_start": ("segment", frame_t[origins[blocks]],
                          {"units": "s", "long_name": "simulated time at the start of the segment"}),
    }
    if "rps" in ds.attrs:
        coords["tn"] = ("t", t * float(ds.attrs["rps"]),
                        {"units": "1", "long_name": "revolutions of the cylinder during the lag, t n"})
    seg_r, seg_m = rmsd[blocks], mean[blocks]
    with np.errstate(invalid="ignore", divide="ignore"):
        se = seg_r.std(axis=0, ddof=1) / math.sqrt(k_seg) if k_seg > 1 else np.full(t.size, np.nan)
        se_dz = seg_m.std(axis=0, ddof=1) / math.sqrt(k_seg) if k_seg > 1 else np.full(t.size, np.nan)
    note = (f"mean over {origins.size} windows starting every {(origins[1] - origins[0]) * float(np.diff(frame_t[:2])[0]):g} s"
            if origins.size > k_seg else f"mean over {k_seg} non-overlapping segments")
    block_note = (f"sample standard deviation (ddof=1) between the {k_seg} non-overlapping segments / sqrt({k_seg}); "
                  "independent blocks, an upper bound when windows overlap")
    out = xr.Dataset(
        {
            "rmsd": _da(rmsd.mean(axis=0), "t", units="m2",
                        long_name="mean square axial displacement about the bed mean, RMSD (Eq. 2)", comment=note),
            "rmsd_se": _da(se, "t", units="m2", long_name="standard error of RMSD from the segment spread",
                           comment=block_note),
            "mean_dz": _da(mean.mean(axis=0), "t", units="m",
                           long_name="mean axial displacement of the bed since the start of the window", comment=note),
            "mean_dz_se": _da(se_dz, "t", units="m", long_name="standard error of mean_dz from the segment spread",
                              comment=block_note),
            "rmsd_segment": _da(seg_r, ("segment", "t"), units="m2", long_name="RMSD of each segment (Eq. 2)"),
            "mean_dz_segment": _da(seg_m, ("segment", "t"), units="m",
                                   long_name="mean axial displacement of each segment"),
        },
        coords=coords,
        attrs={"windows": int(origins.size)},
    )
    return out


# ---------------------------------------------------------------------------- bed surface, Eq. 3, fill

def _frame_selection(n_frames: int, frames: int) -> np.ndarray:
    """At most ``frames`` frame indices spread evenly over the record (first and last included)."""
    f = check_int("surface_frames", frames, 1)
    return np.unique(np.round(np.linspace(0, n_frames - 1, min(f, n_frames))).astype(np.int64))


def _grid(radius: float, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Edges and centres of square cells of side ``cell`` covering [-R, R], symmetric about the axis."""
    m = int(math.ceil(radius / cell - 1e-9))
    edges = cell * np.arange(-m, m + 1, dtype=np.float64)
    return edges, 0.5 * (edges[:-1] + edges[1:])


def _bin_index(v: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Cell index of each value (-1 outside the grid)."""
    cell = edges[1] - edges[0]
    i = np.floor((v - edges[0]) / cell).astype(np.int64)
    i[(i < 0) | (i >= edges.size - 1)] = -1
    return i


def solid_fraction_map(traj, *, frames: int = 200, cell: float | None = None, radius: float | None = None,
                       length: float | None = None, max_bytes: int = DEFAULT_MAX_BYTES) -> xr.DataArray:
    """Time-averaged solid fraction c(x, y) [1] of the bed projected on the cross-section.

    Each particle's volume counts in the cell holding its centre:
    c = sum V_i / (frames * cell^2 * L), averaged over at most ``frames`` frames spread evenly.
    """
    ds = open_trajectory(traj)
    radius = check_range("radius", _attr(ds, "radius", radius, "m"), 0.0, lo_open=True, unit="m")
    length = check_range("length", _attr(ds, "length", length, "m"), 0.0, lo_open=True, unit="m")
    vol = _particle_volumes(ds)
    if cell is None:
        cell = float(np.median(np.asarray(ds["diameter"].values, dtype=np.float64)))
    cell = check_range("surface_bin", cell, 0.0, radius, lo_open=True, unit="m")
    idx = _frame_selection(ds.sizes["time"], frames)
    edges, centres = _grid(radius, cell)
    nb = centres.size
    acc = np.zeros(nb * nb)
    slab = _slab_frames(ds.sizes["particle"], max_bytes, arrays=5)  # x, y reads, two indices, key
    for j0 in range(0, idx.size, slab):
        sel = idx[j0:j0 + slab]
        ix = _bin_index(_read(ds, "x", sel), edges)
        iy = _bin_index(_read(ds, "y", sel), edges)
        ok = (ix >= 0) & (iy >= 0)
        w = np.broadcast_to(vol, ix.shape)[ok]
        acc += np.bincount((iy * nb + ix)[ok], weights=w, minlength=nb * nb)
    c = acc.reshape(nb, nb) / (idx.size * cell * cell * length)
    coords = {
        "y_cell": ("y_cell", centres, {"units": "m", "long_name": "transverse position y of the cell centre"}),
        "x_cell": ("x_cell", centres, {"units": "m", "long_name": "horizontal position x of the cell centre"}),
    }
    return _da(c, ("y_cell", "x_cell"), coords, units="1",
               long_name="time-averaged solid fraction in the cross-section",
               frames_averaged=int(idx.size), cell=cell, radius=radius, length=length)


def _surface_points(c: np.ndarray, centres: np.ndarray, threshold: float, radius: float,
                    margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Topmost height in each column where c falls through ``threshold`` (NaN where none inside the wall)."""
    cell = centres[1] - centres[0]
    ys = np.full(centres.size, np.nan)
    for j in range(centres.size):  # one column per cell: tens of iterations, not a hot loop
        col = c[:, j]
        above = np.nonzero(col >= threshold)[0]
        if above.size == 0:
            continue
        i = above[-1]  # topmost dense cell; the one above it is below the threshold
        if i + 1 >= col.size:
            continue
        y = centres[i] + (col[i] - threshold) / (col[i] - col[i + 1]) * cell
        if math.hypot(centres[j], y) < radius - margin:
            ys[j] = y
    return centres, ys


def _fit_surface(x: np.ndarray, y: np.ndarray, fraction: float) -> tuple[float, float, np.ndarray]:
    """Least-squares line y = a + s x through the central ``fraction`` of the valid surface points."""
    ok = np.isfinite(y)
    if ok.sum() < 3:
        raise ValueError("no free surface found: fewer than 3 cell columns have a bed surface inside the wall "
                         "(is the bed empty, or surface_bin too coarse?)")
    xa, xb = x[ok].min(), x[ok].max()
    mid, half = 0.5 * (xa + xb), 0.5 * fraction * (xb - xa)
    use = ok & (np.abs(x - mid) <= half + 1e-12)
    if use.sum() < 3:
        raise ValueError(f"surface_fraction = {fraction!r} leaves fewer than 3 surface points to fit")
    s, a = np.polyfit(x[use], y[use], 1)
    return float(a), float(s), use


def bed_surface(traj, *, frames: int = 200, cell: float | None = None, fraction: float = 0.6,
                beta: float | None = None, radius: float | None = None, length: float | None = None,
                max_bytes: int = DEFAULT_MAX_BYTES) -> xr.Dataset:
    """Free-surface angle psi, angle of repose gamma (Eq. 3), packing fraction and fill of the bed.

    See the module docstring for the definitions. ``beta`` [degree], ``radius`` and
    ``length`` [m] default to the trajectory's attributes.
    """
    ds = open_trajectory(traj)
    fraction = check_range("surface_fraction", fraction, 0.0, 1.0, lo_open=True)
    beta = check_range("beta", _attr(ds, "beta", beta, "degree"), 0.0, 90.0, hi_open=True, unit="degree")
    cmap = solid_fraction_map(ds, frames=frames, cell=cell, radius=radius, length=length, max_bytes=max_bytes)
    radius, length, cell = cmap.attrs["radius"], cmap.attrs["length"], cmap.attrs["cell"]
    c = cmap.values
    centres = cmap["x_cell"].values
    d_med = float(np.median(np.asarray(ds["diameter"].values, dtype=np.float64)))
    margin = WALL_MARGIN_CELLS * cell
    xc, yc = np.meshgrid(centres, centres)  # yc[i, j] = centres[i]
    inside = np.hypot(xc, yc) < radius - d_med - margin
    # pass 1: threshold from a high quantile of the interior; pass 2: half the measured bulk fraction
    dense = c[inside & (c > 0)]
    if dense.size == 0:
        raise ValueError("no particles inside the cylinder: the bed is empty")
    c_bulk = float(np.quantile(dense, 0.9))
    for _ in range(2):
        x, y = _surface_points(c, centres, 0.5 * c_bulk, radius, margin)
        a, s, used = _fit_surface(x, y, fraction)
        depth_below = (a + s * xc - yc) / math.sqrt(1.0 + s * s)  # > 0 below the fitted surface
        interior = inside & (depth_below > 2.0 * cell)
        if interior.sum() >= 3:
            c_bulk = float(np.median(c[interior]))
    x, y = _surface_points(c, centres, 0.5 * c_bulk, radius, margin)
    a, s, used = _fit_surface(x, y, fraction)
    psi = math.degrees(math.atan(abs(s)))
    gamma = float(geometry.gamma_from_psi(beta, psi))
    resid = y[used] - (a + s * x[used])
    fill_packing = float(_particle_volumes(ds).sum() / (c_bulk * math.pi * radius**2 * length))
    xcoord = {"x_cell": cmap["x_cell"]}
    out = xr.Dataset(
        {
            "psi": _da(psi, (), units="degree", long_name="angle of the free surface to the horizontal in the "
                       "cross-section, psi"),
            "gamma": _da(gamma, (), units="degree", long_name="dynamic angle of repose from Eq. 3, gamma",
                         comment="gamma = arccos(cos psi cos beta)"),
            "surface_slope": _da(s, (), units="1", long_name="slope dy/dx of the fitted free surface",
                                 comment="positive: the surface rises towards +x (rotation +z)"),
            "surface_intercept": _da(a, (), units="m", long_name="height y of the fitted free surface at x = 0"),
            "surface_rms_residual": _da(float(np.sqrt(np.mean(resid**2))), (), units="m",
                                        long_name="rms distance of the surface points from the fitted line"),
            "surface_y": _da(y, "x_cell", xcoord, units="m",
                             long_name="height of the free surface (half bulk solid fraction) per column"),
            "surface_used": _da(used.astype(np.int8), "x_cell", xcoord, units="1",
                                long_name="1 where the column entered the line fit (central part of the chord)"),
            "packing_fraction": _da(c_bulk, (), units="1", long_name="bulk solid fraction of the bed interior"),
            "fill_surface": _da(float(geometry.fill_from_chord(a, s, radius)), (), units="1",
                                long_name="fill from the fitted free surface (Eqs. 4-5)"),
            "fill_packing": _da(fill_packing, (), units="1",
                                long_name="fill from the particle volume at the bulk solid fraction"),
            "solid_fraction": cmap,
        }
    )
    out.attrs.update(beta=beta, radius=radius, length=length)
    return out


# ---------------------------------------------------------------------------- mean axial velocity

def axial_velocity(traj, *, max_bytes: int = DEFAULT_MAX_BYTES) -> xr.Dataset:
    """Particle-mean axial position per frame and its least-squares slope, the bed's axial velocity [m/s]."""
    ds = open_trajectory(traj)
    n_frames = ds.sizes["time"]
    slab = _slab_frames(ds.sizes["particle"], max_bytes, arrays=2)  # stored-type read and its float64 copy
    mz = np.empty(n_frames)
    for i0 in range(0, n_frames, slab):
        i1 = min(i0 + slab, n_frames)
        mz[i0:i1] = _read(ds, "z", slice(i0, i1)).mean(axis=1)
    t = np.asarray(ds["time"].values, dtype=np.float64)
    tc = t - t.mean()
    v = float(np.dot(tc, mz - mz.mean()) / np.dot(tc, tc))
    return xr.Dataset({
        "mean_z": _da(mz, "time", {"time": ("time", t, {"units": "s", "long_name": "simulated time since "
                                                    "rotation started"})},
                      units="m", long_name="particle-mean axial position"),
        "axial_velocity": _da(v, (), units="m s-1", long_name="mean axial velocity of the bed",
                              comment="least-squares slope of mean_z over the whole record"),
    })


# ---------------------------------------------------------------------------- Fig. 7

def check_observation(ds: xr.Dataset, observation: float, window_step: float | None) -> tuple[int, int]:
    """Validate the observation window against the record; return (frames per window, frames per step)."""
    dt = frame_interval(ds)
    n_obs = _frames("observation", observation, dt)
    n_frames = ds.sizes["time"]
    if n_obs + 1 > n_frames:
        raise ValueError(f"observation = {observation!r} s exceeds the record, {(n_frames - 1) * dt:g} s "
                         f"({n_frames} frames)")
    n_step = n_obs if window_step is None else _frames("window_step", window_step, dt)
    return n_obs, n_step


def displacement_map(traj, observation: float = 200.0, bin: float = 0.004, *,
                     window_step: float | None = None, radius: float | None = None) -> xr.DataArray:
    """Fig. 7: mean axial displacement [m] after ``observation`` seconds, binned on (x, y) at the window start.

    Windows start at the record's first frame and then every ``window_step`` seconds
    (default: ``observation``, non-overlapping) while they fit in the record; the map
    pools every particle of every window. Returned on bin-centre coordinates
    ``y_bin``, ``x_bin`` with the particle-window count per bin as coordinate ``count``.
    """
    ds = open_trajectory(traj)
    radius = check_range("radius", _attr(ds, "radius", radius, "m"), 0.0, lo_open=True, unit="m")
    b = check_range("bin", bin, 0.0, 2.0 * radius, lo_open=True, unit="m")
    n_obs, n_step = check_observation(ds, observation, window_step)
    n_frames = ds.sizes["time"]
    starts = np.arange(0, n_frames - n_obs, n_step)
    edges, centres = _grid(radius, b)
    nb = centres.size
    total = np.zeros(nb * nb)
    count = np.zeros(nb * nb, dtype=np.int64)
    for s in starts:  # two frames per window are read
        ix = _bin_index(_read(ds, "x", int(s)), edges)
        iy = _bin_index(_read(ds, "y", int(s)), edges)
        dz = _read(ds, "z", int(s + n_obs)) - _read(ds, "z", int(s))
        ok = (ix >= 0) & (iy >= 0)
        key = (iy * nb + ix)[ok]
        total += np.bincount(key, weights=dz[ok], minlength=nb * nb)
        count += np.bincount(key, minlength=nb * nb)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    dt = frame_interval(ds)
    coords = {
        "y_bin": ("y_bin", centres, {"units": "m", "long_name": "transverse position y of the bin centre"}),
        "x_bin": ("x_bin", centres, {"units": "m", "long_name": "horizontal position x of the bin centre"}),
        "count": (("y_bin", "x_bin"), count.reshape(nb, nb),
                  {"units": "1", "long_name": "particle-windows that started in the bin"}),
    }
    return _da(mean.reshape(nb, nb), ("y_bin", "x_bin"), coords, units="m",
               long_name=f"mean axial displacement after {n_obs * dt:g} s by position at the window start",
               observation=n_obs * dt, bin=b, windows=int(starts.size), window_step=n_step * dt, radius=radius)


# ---------------------------------------------------------------------------- everything at once

def check_params(ds: xr.Dataset, p: AnalysisParams) -> None:
    """Validate the parameters of :func:`analyse` against the record before any work is done
    (their own ranges were checked when ``p`` was made)."""
    n_seg = check_segments(ds, p.segment, p.segments)
    lag_stride(ds, p.segment, p.dt_out)
    if p.origin_step is not None and n_seg % _frames("origin_step", p.origin_step, frame_interval(ds)):
        raise ValueError(f"segment = {p.segment!r} s must be a whole multiple of origin_step = {p.origin_step!r} s")
    check_observation(ds, p.observation, p.window_step)
    radius = check_range("radius", _attr(ds, "radius", None, "m"), 0.0, lo_open=True, unit="m")
    check_range("length", _attr(ds, "length", None, "m"), 0.0, lo_open=True, unit="m")
    check_range("beta", _attr(ds, "beta", None, "degree"), 0.0, 90.0, hi_open=True, unit="degree")
    check_range("bin", p.bin, 0.0, 2.0 * radius, lo_open=True, unit="m")
    if p.surface_bin is not None:
        check_range("surface_bin", p.surface_bin, 0.0, radius, lo_open=True, unit="m")


def analyse(traj, params: AnalysisParams = AnalysisParams()) -> xr.Dataset:
    """RMSD by segments, bed surface / angle of repose / fill, axial velocity and the Fig. 7 map in one Dataset."""
    ds = open_trajectory(traj)
    check_params(ds, params)
    rmsd = segment_rmsd(ds, params.segment, params.segments, origin_step=params.origin_step, dt_out=params.dt_out,
                        max_bytes=params.max_bytes)
    surface = bed_surface(ds, frames=params.surface_frames, cell=params.surface_bin,
                          fraction=params.surface_fraction, max_bytes=params.max_bytes)
    vel = axial_velocity(ds, max_bytes=params.max_bytes)
    dmap = displacement_map(ds, params.observation, params.bin, window_step=params.window_step)
    out = xr.merge([rmsd, surface, vel], combine_attrs="override")
    out.attrs = {"windows": rmsd.attrs["windows"]}
    out["displacement_map"] = dmap
    out = out.rename({"count": "displacement_count"})
    out["displacement_count"].attrs.update(units="1", long_name="particle-windows that started in the bin")
    return out


#: trajectory attributes a DEM point file must carry over (its axes and the drum), and those it
#: carries when present (the run's seed, particle size, phases and time step)
POINT_ATTRS = ("fill", "beta", "length", "radius", "rps")
POINT_ATTRS_OPTIONAL = ("seed", "d", "warmup", "duration", "dt", "dt_out", "fill_measured")


def point_dataset(traj, params: AnalysisParams = AnalysisParams(), *, source: str | None = None) -> xr.Dataset:
    """:func:`analyse` as a DEM point file of the sweep (the contract ``rotdisp.cube.CONTRACTS["dem"]``).

    Beside the analysis it holds the measured ``fill`` [1] (the bed below the fitted free surface,
    Eqs. 4-5; the requested fill is the attribute ``fill``), and as attributes the trajectory's
    axes and drum (:data:`POINT_ATTRS`, :data:`POINT_ATTRS_OPTIONAL`, the trajectory's frame
    interval as ``frame_interval``), ``n_particles``, the analysis parameters, ``dt_out`` (the
    lag interval) and the provenance of both (``source``, ``source_parameters``,
    ``source_rotdisp_version``).
    """
    import json

    from rotdisp.io import provenance

    ds = open_trajectory(traj)
    missing = [a for a in POINT_ATTRS if a not in ds.attrs]
    if missing:
        raise ValueError(f"trajectory lacks attribute(s) {missing}; it was not written by rotdisp dem")
    check_params(ds, params)
    res = analyse(ds, params)
    res["fill"] = _da(float(res["fill_surface"]), (), units="1",
                      long_name="fill the bed has: below the fitted free surface (Eqs. 4-5)",
                      comment="the requested fill is the global attribute fill")
    carried = {a: ds.attrs[a] for a in POINT_ATTRS + POINT_ATTRS_OPTIONAL if a in ds.attrs}
    carried["frame_interval"] = carried.pop("dt_out", frame_interval(ds))
    res.attrs = provenance(
        params, model="dem", title="rotdisp DEM analysis: RMSD(t), angle of repose, fill, axial velocity",
        windows=res.attrs["windows"], **carried, n_particles=int(ds.sizes["particle"]),
        dt_out=float(params.dt_out or frame_interval(ds)),
        source=source or str(ds.encoding.get("source", "dataset")),
        source_parameters=str(ds.attrs.get("parameters", json.dumps({}))),
        source_rotdisp_version=str(ds.attrs.get("rotdisp_version", "unknown")),
    )
    return res
