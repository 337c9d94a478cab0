r"""Reading DEM trajectories, and the RMSD by segment averaging (paper Section 3, Eq. 2, Fig. 4).

The trajectory input shared by every analysis (:mod:`rotdisp.dem.surface`,
:mod:`rotdisp.dem.analysis`) lives here, the lowest layer. A trajectory is a file in the engine's
format (NetCDF, dims ``time`` x ``particle``, variables ``x``, ``y``, ``z`` [m] with ``z``
unwrapped, plus ``diameter(particle)`` [m] and the run's parameters as global attributes) or an
``xarray.Dataset`` of the same shape. Files are opened lazily and read in slabs of frames, so
memory stays O(particles x chunk) however long the record (the paper's 15360 particles x 9000
frames are never held as float64 at once).

Shared with the other analyses (public for that reason): :func:`open_trajectory`,
:func:`trajectory_attr` (a value given or the trajectory's attribute), :func:`whole_frames` (a span
in frame intervals), :func:`slab_frames` and :func:`read_frames` (bounded reads), :func:`data_array`
(a variable with its units and long name).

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

Equations
---------
(2)  RMSD(t) = < (z(t) - z(0))^2 > - < z(t) - z(0) >^2          average over every particle
     evaluated per segment k from its own start t_k (z(0) = z(t_k)), then
     RMSD(t) = (1/K) sum_k RMSD_k(t); its uncertainty is the standard error of that
     segment mean, s_K / sqrt(K) with s_K the sample standard deviation (ddof=1) of
     RMSD_k(t) between segments (segments treated as independent).

Coverage of a band of +-z standard errors (:func:`band_coverage`): with Gaussian segment values,
independent between segments, (mean - exact) / (s_K / sqrt(K)) is Student's t with K - 1 degrees of
freedom, so at each t the band covers the exact RMSD(t) with probability

     P(|T_{K-1}| <= z) = 2 F_{K-1}(z) - 1         (K = 2: (2/pi) atan z, 0.705 for z = 2; K = 15: 0.935)

and the band has zero width wherever two segments' curves cross (K = 2: at every crossing), where no
curve but the mean itself lies inside. The mean over overlapping windows lies closer to the exact
curve than the segments' mean, so its band covers at least that.
"""

from __future__ import annotations

import math
from os import PathLike
from pathlib import Path

import numpy as np
import xarray as xr

from rotdisp.points.grid import time_grid
from rotdisp.validation import check_int, check_range, shown

#: memory budget for one slab of frames read from the file [bytes] (float64 copy)
DEFAULT_MAX_BYTES = 64 * 2**20
#: relative tolerance on the frame interval: frames must be evenly spaced in time
TIME_SPACING_RTOL = 1e-6
#: how close (in frames) a requested duration must be to a whole number of frames
FRAME_ROUNDING_TOL = 1e-6

REQUIRED_VARIABLES = ("x", "y", "z", "diameter")
#: how a trajectory may spell the contract's units (UDUNITS names)
UNIT_SPELLINGS = {"m": ("m", "meter", "metre", "meters", "metres"), "s": ("s", "second", "seconds")}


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
        raise ValueError(
            f"trajectory lacks variable(s) {missing}; the DEM contract requires {list(REQUIRED_VARIABLES)}"
        )
    for v in ("x", "y", "z"):
        if ds[v].dims != ("time", "particle"):
            raise ValueError(f"trajectory variable {v!r} has dims {ds[v].dims}, expected ('time', 'particle')")
    if ds.sizes["time"] < 2:
        raise ValueError(f"trajectory has {ds.sizes['time']} frame(s); at least 2 are needed")
    for v, unit in (("x", "m"), ("y", "m"), ("z", "m"), ("diameter", "m"), ("time", "s")):
        given = ds[v].attrs.get("units", unit)  # an unlabelled variable is taken to be in SI units
        if str(given).strip() not in UNIT_SPELLINGS[unit]:
            raise ValueError(f"{_source(ds)} variable {v!r} has units {given!r}; the DEM contract's are {unit!r}")
    if ds.sizes["particle"] < 1:
        raise ValueError("trajectory has 0 particles; at least 1 is needed")
    if ds["diameter"].dims != ("particle",):
        raise ValueError(f"trajectory variable 'diameter' has dims {ds['diameter'].dims}, expected ('particle',)")
    d = np.asarray(ds["diameter"].values, dtype=np.float64)
    if not (np.isfinite(d).all() and (d > 0.0).all()):
        raise ValueError(
            f"{_source(ds)} variable 'diameter' [m] has a value that is not finite and > 0 "
            f"(particle {int(np.flatnonzero(~(np.isfinite(d) & (d > 0.0)))[0])})"
        )
    frame_interval(ds)  # evenly spaced frames
    return ds


def _source(ds: xr.Dataset) -> str:
    """How messages name the trajectory: its file, where it was read from one."""
    src = ds.encoding.get("source")
    return f"trajectory {str(src)!r}" if src else "trajectory"


def frame_interval(ds: xr.Dataset) -> float:
    """Interval between frames [s]; raises ``ValueError`` if the frames are not evenly spaced."""
    raw = np.asarray(ds["time"].values)
    eps = np.finfo(raw.dtype).eps if np.issubdtype(raw.dtype, np.floating) else 0.0
    t = raw.astype(np.float64)
    steps = np.diff(t)
    dt = float(np.mean(steps))
    # allowed jitter: a relative 1e-6 of the step, or the rounding of the stored times
    if not dt > 0.0 or np.max(np.abs(steps - dt)) > TIME_SPACING_RTOL * dt + 4.0 * eps * np.max(np.abs(t)):
        raise ValueError(
            "trajectory time coordinate is not evenly spaced and increasing "
            f"(steps between {steps.min():g} and {steps.max():g} s)"
        )
    return dt


def trajectory_attr(ds: xr.Dataset, name: str, value: float | None, unit: str) -> float:
    """An explicit ``value`` or the trajectory's global attribute ``name``."""
    if value is None:
        if name not in ds.attrs:
            raise ValueError(f"{name} [{unit}] is neither given nor a global attribute of the trajectory")
        value = ds.attrs[name]
    return float(value)


def whole_frames(name: str, span: float, dt: float) -> int:
    """Whole number of frame intervals in ``span`` [s]; ValueError unless it is a positive multiple of dt."""
    check_range(name, span, 0.0, lo_open=True, unit="s")
    k = span / dt
    if abs(k - round(k)) > FRAME_ROUNDING_TOL * max(1.0, k) or round(k) < 1:
        raise ValueError(f"{name} = {span!r} s must be a positive whole multiple of the frame interval {dt:g} s")
    return int(round(k))


def slab_frames(n_particles: int, max_bytes: int, arrays: int = 1) -> int:
    """Frames per read slab so that ``arrays`` float64 copies fit in ``max_bytes``."""
    check_int("max_bytes", max_bytes, 1)
    return max(1, int(max_bytes) // (8 * arrays * max(1, n_particles)))


def read_frames(ds: xr.Dataset, name: str, index) -> np.ndarray:
    """Frames ``index`` (slice, int or int array) of variable ``name`` as float64 (only they are read);
    ``ValueError`` naming the file, the variable and the frame if a value is NaN or infinite."""
    a = np.asarray(ds[name].isel(time=index).values, dtype=np.float64)
    if not np.isfinite(a).all():
        frames = np.arange(ds.sizes["time"])[index]
        bad = np.flatnonzero(~np.isfinite(a).reshape(np.size(frames), -1).all(axis=1))[0]
        raise ValueError(
            f"{_source(ds)} variable {name!r} [m] has a NaN or infinite value at frame "
            f"{int(np.ravel(frames)[bad])} (time index); positions must be finite"
        )
    return a


def data_array(values, dims, coords=None, *, units: str, long_name: str, **attrs) -> xr.DataArray:
    """A DataArray with its ``units`` and ``long_name`` (and further ``attrs``): every analysis variable has both."""
    return xr.DataArray(values, dims=dims, coords=coords, attrs={"units": units, "long_name": long_name, **attrs})


def scalar(value, units: str, long_name: str, **attrs) -> xr.DataArray:
    """A 0-d :func:`data_array` (one number of a run: an angle, a fill, a velocity)."""
    return data_array(value, (), units=units, long_name=long_name, **attrs)


# ---------------------------------------------------------------------------- RMSD (Eq. 2)


def band_coverage(segments: int, half_width: float = 2.0) -> float:
    """Probability that the band +-``half_width`` standard errors (s_K / sqrt(K), ddof 1) of ``segments``
    = K segments covers the exact RMSD at one t (module docstring): P(|T_{K-1}| <= half_width) [1];
    NaN for K = 1 (no standard error)."""
    from scipy.special import stdtr

    k = check_int("segments", segments, 1)
    z = check_range("half_width", half_width, 0.0, lo_open=True)
    return math.nan if k == 1 else float(2.0 * stdtr(k - 1, z) - 1.0)


def check_segments(ds: xr.Dataset, segment: float, segments: int) -> int:
    """Validate the segment layout against the record; return the frames per segment."""
    dt = frame_interval(ds)
    n_seg = whole_frames("segment", segment, dt)
    k = check_int("segments", segments, 1)
    n_frames = ds.sizes["time"]
    need = k * n_seg + 1
    if need > n_frames:
        record = (n_frames - 1) * dt
        raise ValueError(
            f"segments = {k} of segment = {segment!r} s need {k * segment:g} s "
            f"({shown(need)} frames) but the record is {record:g} s ({n_frames} frames); "
            f"at most {(n_frames - 1) // n_seg} segments of that length fit"
        )
    return n_seg


def lag_stride(ds: xr.Dataset, segment: float, dt_out: float | None) -> int:
    """Frames between two output lags: ``dt_out`` [s] (default: the frame interval) must be a
    whole multiple of the frame interval and divide ``segment``."""
    dt = frame_interval(ds)
    if dt_out is None:
        return 1
    stride = whole_frames("dt_out", dt_out, dt)
    if whole_frames("segment", segment, dt) % stride:
        raise ValueError(f"segment = {segment!r} s must be a whole multiple of dt_out = {dt_out!r} s")
    return stride


def segment_rmsd(
    traj: str | PathLike | xr.Dataset,
    segment: float = 60.0,
    segments: int = 15,
    *,
    origin_step: float | None = None,
    dt_out: float | None = None,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> xr.Dataset:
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
    n_o = n_seg if origin_step is None else whole_frames("origin_step", origin_step, dt)
    if n_seg % n_o:
        raise ValueError(f"segment = {segment!r} s must be a whole multiple of origin_step = {origin_step!r} s")
    k_seg = int(segments)
    origins = np.arange(0, (k_seg - 1) * n_seg + 1, n_o)
    lags = np.arange(0, n_seg + 1, stride)
    slab = max(1, slab_frames(ds.sizes["particle"], max_bytes, arrays=3))  # float64 dz, its squares, the read
    rmsd = np.empty((origins.size, lags.size))
    mean = np.empty((origins.size, lags.size))
    for k, start in enumerate(origins):
        z0 = read_frames(ds, "z", int(start))
        for i0 in range(0, lags.size, slab):
            i1 = min(i0 + slab, lags.size)
            dz = read_frames(ds, "z", slice(int(start + lags[i0]), int(start + lags[i1 - 1]) + 1, stride)) - z0
            m = dz.mean(axis=1)
            mean[k, i0:i1] = m
            # central second moment computed about the mean (no cancellation of <dz^2> - <dz>^2)
            rmsd[k, i0:i1] = np.mean((dz - m[:, None]) ** 2, axis=1)
    blocks = np.flatnonzero(origins % n_seg == 0)  # the non-overlapping segments
    return _rmsd_dataset(ds, rmsd, mean, blocks, origins, dt if dt_out is None else float(dt_out))


def _rmsd_dataset(ds, rmsd, mean, blocks, origins, dt_out) -> xr.Dataset:
    k_seg = blocks.size
    t = time_grid(dt_out, rmsd.shape[1])
    frame_t = np.asarray(ds["time"].values, dtype=np.float64)
    coords = {
        "t": ("t", t, {"units": "s", "long_name": "lag time since the start of the window"}),
        "segment": ("segment", np.arange(k_seg), {"units": "1", "long_name": "non-overlapping segment index"}),
        "segment_start": (
            "segment",
            frame_t[origins[blocks]],
            {"units": "s", "long_name": "simulated time at the start of the segment"},
        ),
    }
    if "rps" in ds.attrs:
        coords["tn"] = (
            "t",
            t * float(ds.attrs["rps"]),
            {"units": "1", "long_name": "revolutions of the cylinder during the lag, t n"},
        )

    def block_se(segments):
        with np.errstate(invalid="ignore", divide="ignore"):
            return segments.std(axis=0, ddof=1) / math.sqrt(k_seg) if k_seg > 1 else np.full(t.size, np.nan)

    step = (origins[1] - origins[0]) * float(np.diff(frame_t[:2])[0]) if origins.size > 1 else 0.0
    note = (
        f"mean over {origins.size} windows starting every {step:g} s"
        if origins.size > k_seg
        else f"mean over {k_seg} non-overlapping segments"
    )
    block_note = (
        f"sample standard deviation (ddof=1) between the {k_seg} non-overlapping segments / sqrt({k_seg}); "
        "independent blocks, an upper bound when windows overlap"
    )
    variables = {}
    for name, windows, unit, long_name, se_of in (
        ("rmsd", rmsd, "m2", "mean square axial displacement about the bed mean, RMSD (Eq. 2)", "RMSD"),
        ("mean_dz", mean, "m", "mean axial displacement of the bed since the start of the window", "mean_dz"),
    ):
        variables[name] = data_array(windows.mean(axis=0), "t", units=unit, long_name=long_name, comment=note)
        se_name = f"standard error of {se_of} from the segment spread"
        variables[f"{name}_se"] = data_array(
            block_se(windows[blocks]), "t", units=unit, long_name=se_name, comment=block_note
        )
    variables["rmsd_segment"] = data_array(
        rmsd[blocks], ("segment", "t"), units="m2", long_name="RMSD of each segment (Eq. 2)"
    )
    variables["mean_dz_segment"] = data_array(
        mean[blocks], ("segment", "t"), units="m", long_name="mean axial displacement of each segment"
    )
    out = xr.Dataset(variables, coords=coords, attrs={"windows": int(origins.size)})
    return out
