r"""Analysis of DEM trajectories: the paper's DEM results (Section 3, Figs. 4, 6, 7), in one Dataset.

The module users import: :class:`AnalysisParams`, :func:`analyse` and the DEM point file of the
sweep (:func:`point_dataset`). It builds on two layers below, whose public names it re-exports:

* :mod:`rotdisp.dem.rmsd`: reading trajectories (their format and frame) and the RMSD by
  segment averaging, Eq. 2 (:func:`open_trajectory`, :func:`frame_interval`, :func:`segment_rmsd`);
* :mod:`rotdisp.dem.surface`: the solid fraction map, free surface, angle of repose and fill,
  Eqs. 3-5 (:func:`solid_fraction_map`, :func:`bed_surface`).

Symbols and units (beyond those of the two modules)
---------------------------------------------------
t_0      start of an observation window [s]
T_obs    observation time of the Fig. 7 map (paper 200 s) [s]

Measured quantities and their definitions (the paper does not spell them out):

* Mean axial velocity of the bed: least-squares slope of the particle-mean z over
  every frame of the record [m/s].
* The flowing layer (passages through it, the velocity profile): :mod:`rotdisp.dem.passages`,
  from trajectories written with ``rotdisp dem --record velocities``; without velocities its
  variables are NaN and the attribute ``layer_measured`` is 0.
* The cycles through the bed (crossings of the ray into the bed, no threshold, positions only):
  :mod:`rotdisp.dem.cycles`.
* Fig. 7 map: for every observation window [t_0, t_0 + T_obs] that fits in the
  record (starts every ``window_step``, default T_obs: non-overlapping windows), each
  particle's displacement z(t_0 + T_obs) - z(t_0) is binned by its (x, y) at t_0 in
  square bins of side ``bin``; the map is the mean over all particles and windows
  that fell in a bin (NaN where none did).
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import xarray as xr

from rotdisp.dem.cycles import DEFAULT_HYSTERESIS, cycle_statistics
from rotdisp.dem.passages import (
    DEFAULT_PROFILE_BIN,
    DEFAULT_PROFILE_WIDTH,
    DEFAULT_REST,
    DEFAULT_THRESHOLD,
    has_velocities,
    layer_statistics,
)

# the shared helpers under this module's local names (the uses below are unchanged)
from rotdisp.dem.rmsd import (
    DEFAULT_MAX_BYTES,
    FRAME_ROUNDING_TOL,
    REQUIRED_VARIABLES,
    TIME_SPACING_RTOL,
    check_segments,
    data_array as _da,
    frame_interval,
    lag_stride,
    open_trajectory,
    read_frames as _read,
    scalar,
    segment_rmsd,
    slab_frames as _slab_frames,
    trajectory_attr as _attr,
    whole_frames as _frames,
)
from rotdisp.dem.surface import (
    WALL_MARGIN_CELLS,
    bed_surface,
    bin_index as _bin_index,
    cell_grid as _grid,
    solid_fraction_map,
)
from rotdisp.io import provenance
from rotdisp.validation import check_fields, check_range, count, non_negative, param, positive

__all__ = [
    # this module
    "AnalysisParams",
    "check_params",
    "analyse",
    "axial_velocity",
    "check_observation",
    "displacement_map",
    "point_dataset",
    "POINT_ATTRS",
    "POINT_ATTRS_OPTIONAL",
    # re-exported from rotdisp.dem.rmsd and rotdisp.dem.surface
    "DEFAULT_MAX_BYTES",
    "FRAME_ROUNDING_TOL",
    "REQUIRED_VARIABLES",
    "TIME_SPACING_RTOL",
    "WALL_MARGIN_CELLS",
    "open_trajectory",
    "frame_interval",
    "check_segments",
    "lag_stride",
    "segment_rmsd",
    "solid_fraction_map",
    "bed_surface",
]


@dataclass(frozen=True)
class AnalysisParams:
    """Parameters of :func:`analyse` (defaults: the paper's Section 3), validated on construction
    (ranges: the field declarations); :func:`check_params` checks them against a record."""

    segment: float = positive(60.0, "length of one RMSD segment (paper 60)", "s")
    segments: int = count(15, "number of RMSD segments (paper 15, i.e. 900 s)")
    origin_step: float | None = positive(
        None,
        "spacing of the RMSD windows' time origins; a divisor of segment (overlapping windows use the record "
        "better; the uncertainty stays that of the non-overlapping segments)",
        "s",
        nullable=True,
        none_text="segment: the paper's non-overlapping segments",
    )
    dt_out: float | None = positive(
        None,
        "interval of the output lags, a multiple of the frame interval dividing segment (the sweep's "
        "time.dt_out, so that DEM and Monte Carlo share t)",
        "s",
        nullable=True,
        none_text="the frame interval",
    )
    observation: float = positive(200.0, "observation time of the Fig. 7 displacement map (paper 200)", "s")
    bin: float = positive(0.004, "side of the square bins of the Fig. 7 map (paper 4 mm), <= 2 R", "m")
    window_step: float | None = positive(
        None, "spacing of the displacement-map windows", "s", nullable=True, none_text="the observation time"
    )
    surface_frames: int = count(200, "frames (evenly spread over the record) averaged to find the free surface")
    surface_fraction: float = param(
        0.6, help="central fraction of the surface chord used in the line fit", lo=0.0, hi=1.0, lo_open=True
    )
    surface_bin: float | None = positive(
        None, "cell side for the surface detection, <= R", "m", nullable=True, none_text="the median particle diameter"
    )
    layer_threshold: float = positive(
        DEFAULT_THRESHOLD,
        "the flowing-layer criterion: a particle is in the layer while the magnitude of v - Omega x r "
        "(its departure from rigid rotation) exceeds this fraction of Omega R (rotdisp.dem.passages; "
        "trajectories with velocities only)",
    )
    layer_rest: float = non_negative(
        DEFAULT_REST,
        "how long a particle must stay below the layer threshold to have rejoined rigid rotation (a "
        "shorter dip does not end its passage; rotdisp.dem.passages)",
        "s",
    )
    profile_bin: float = positive(
        DEFAULT_PROFILE_BIN,
        "depth bin of the velocity profile along the normal to the free surface through the axis, <= R",
        "m",
    )
    profile_width: float = positive(
        DEFAULT_PROFILE_WIDTH,
        "width of the strip about that normal whose particles make the velocity profile, <= 2 R",
        "m",
    )
    cycle_hysteresis: float = param(
        DEFAULT_HYSTERESIS,
        help="hysteresis of a crossing of the ray into the bed: a particle's next crossing counts only after it "
        "has been this far behind the ray (rotdisp.dem.cycles)",
        unit="rad",
        lo=0.0,
        hi=0.5,
        lo_open=True,
    )
    max_bytes: int = count(DEFAULT_MAX_BYTES, "memory budget of one slab of frames read at a time", "bytes")

    def __post_init__(self) -> None:
        check_fields(self)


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
    return xr.Dataset(
        {
            "mean_z": _da(
                mz,
                "time",
                {"time": ("time", t, {"units": "s", "long_name": "simulated time since rotation started"})},
                units="m",
                long_name="particle-mean axial position",
            ),
            "axial_velocity": scalar(
                v,
                "m s-1",
                "mean axial velocity of the bed",
                comment="least-squares slope of mean_z over the whole record",
            ),
        }
    )


# ---------------------------------------------------------------------------- Fig. 7


def check_observation(ds: xr.Dataset, observation: float, window_step: float | None) -> tuple[int, int]:
    """Validate the observation window against the record; return (frames per window, frames per step)."""
    dt = frame_interval(ds)
    n_obs = _frames("observation", observation, dt)
    n_frames = ds.sizes["time"]
    if n_obs + 1 > n_frames:
        raise ValueError(
            f"observation = {observation!r} s exceeds the record, {(n_frames - 1) * dt:g} s ({n_frames} frames)"
        )
    n_step = n_obs if window_step is None else _frames("window_step", window_step, dt)
    return n_obs, n_step


def displacement_map(
    traj,
    observation: float = 200.0,
    bin: float = 0.004,
    *,
    window_step: float | None = None,
    radius: float | None = None,
) -> xr.DataArray:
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
        "count": (
            ("y_bin", "x_bin"),
            count.reshape(nb, nb),
            {"units": "1", "long_name": "particle-windows that started in the bin"},
        ),
    }
    return _da(
        mean.reshape(nb, nb),
        ("y_bin", "x_bin"),
        coords,
        units="m",
        long_name=f"mean axial displacement after {n_obs * dt:g} s by position at the window start",
        observation=n_obs * dt,
        bin=b,
        windows=int(starts.size),
        window_step=n_step * dt,
        radius=radius,
    )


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
    check_range("profile_bin", p.profile_bin, 0.0, radius, lo_open=True, unit="m")
    check_range("profile_width", p.profile_width, 0.0, 2.0 * radius, lo_open=True, unit="m")
    if has_velocities(ds):
        check_range("rps", _attr(ds, "rps", None, "rev/s"), 0.0, lo_open=True, unit="rev/s")


def analyse(traj, params: AnalysisParams = AnalysisParams()) -> xr.Dataset:
    """RMSD by segments, bed surface / angle of repose / fill, axial velocity, the Fig. 7 map and the
    flowing layer (:func:`rotdisp.dem.passages.layer_statistics`; NaN without velocities) and the cycles
    through the bed (:func:`rotdisp.dem.cycles.cycle_statistics`) in one Dataset."""
    ds = open_trajectory(traj)
    check_params(ds, params)
    rmsd = segment_rmsd(
        ds,
        params.segment,
        params.segments,
        origin_step=params.origin_step,
        dt_out=params.dt_out,
        max_bytes=params.max_bytes,
    )
    surface = bed_surface(
        ds,
        frames=params.surface_frames,
        cell=params.surface_bin,
        fraction=params.surface_fraction,
        max_bytes=params.max_bytes,
    )
    vel = axial_velocity(ds, max_bytes=params.max_bytes)
    dmap = displacement_map(ds, params.observation, params.bin, window_step=params.window_step)
    layer = layer_statistics(
        ds,
        surface,
        threshold=params.layer_threshold,
        rest=params.layer_rest,
        profile_bin=params.profile_bin,
        profile_width=params.profile_width,
        max_bytes=params.max_bytes,
    )
    cyc = cycle_statistics(ds, surface, hysteresis=params.cycle_hysteresis, max_bytes=params.max_bytes)
    out = xr.merge([rmsd, surface, vel, layer, cyc], combine_attrs="override")
    out.attrs = {"windows": rmsd.attrs["windows"], "layer_measured": layer.attrs["layer_measured"]}
    out["displacement_map"] = dmap
    out = out.rename({"count": "displacement_count"})
    out["displacement_count"].attrs.update(units="1", long_name="particle-windows that started in the bin")
    return out


#: trajectory attributes a DEM point file must carry over (its axes and the drum), and those it
#: carries when present (the run's seed, particle size, phases and time step)
POINT_ATTRS = ("fill", "beta", "length", "radius", "rps")
#: trajectory attributes a DEM point file carries over when the trajectory has them
POINT_ATTRS_OPTIONAL = ("seed", "d", "warmup", "duration", "dt", "dt_out", "fill_measured")


def point_dataset(traj, params: AnalysisParams = AnalysisParams(), *, source: str | None = None) -> xr.Dataset:
    """:func:`analyse` as a DEM point file of the sweep (the contract ``rotdisp.cube.CONTRACTS["dem"]``).

    Beside the analysis it holds the measured ``fill`` [1] (the bed below the fitted free surface,
    Eqs. 4-5; the requested fill is the attribute ``fill``), and as attributes the trajectory's
    axes and drum (:data:`POINT_ATTRS`, :data:`POINT_ATTRS_OPTIONAL`, the trajectory's frame
    interval as ``frame_interval``, its ``n_rougheners`` as ``rougheners``), ``n_particles``, the
    analysis parameters, ``dt_out`` (the lag interval) and the provenance of both (``source``, ``source_parameters``,
    ``source_rotdisp_version``).
    """
    ds = open_trajectory(traj)
    missing = [a for a in POINT_ATTRS if a not in ds.attrs]
    if missing:
        raise ValueError(f"trajectory lacks attribute(s) {missing}; it was not written by rotdisp dem")
    check_params(ds, params)
    res = analyse(ds, params)
    res["fill"] = scalar(
        float(res["fill_surface"]),
        "1",
        "fill the bed has: below the fitted free surface (Eqs. 4-5)",
        comment="the requested fill is the global attribute fill",
    )
    carried = {a: ds.attrs[a] for a in POINT_ATTRS + POINT_ATTRS_OPTIONAL if a in ds.attrs}
    carried["frame_interval"] = carried.pop("dt_out", frame_interval(ds))
    if "n_rougheners" in ds.attrs:  # the wall, an optional axis of the DEM's points (rotdisp.points.grid)
        carried["rougheners"] = int(ds.attrs["n_rougheners"])
    res.attrs = provenance(
        params,
        model="dem",
        title="rotdisp DEM analysis: RMSD(t), angle of repose, fill, axial velocity",
        windows=res.attrs["windows"],
        layer_measured=res.attrs["layer_measured"],
        **carried,
        n_particles=int(ds.sizes["particle"]),
        dt_out=float(params.dt_out or frame_interval(ds)),
        source=source or str(ds.encoding.get("source", "dataset")),
        source_parameters=str(ds.attrs.get("parameters", json.dumps({}))),
        source_rotdisp_version=str(ds.attrs.get("rotdisp_version", "unknown")),
    )
    return res
