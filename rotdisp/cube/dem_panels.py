r"""What the DEM figures of :mod:`rotdisp.cube.dem_figures` share: the cube's DEM and its RMSD curves.

- the cube's DEM: a figure's required variables (:func:`require`), the (fill, L) points and betas
  with data, N per point and the scale line every figure states (:func:`scale_text`);
- drawing: RMSD(t) [m^2, drawn in mm^2] against t n [revolutions] with t [s] on the top axis, the
  DEM with its band of +-``BAND_SE`` standard errors and the matched Monte Carlo.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import xarray as xr

from rotdisp.cube.figures import BAND_SE, MIXING_TEXT, MM2_PER_M2, select
from rotdisp.dem.rmsd import band_coverage

DEM_COLOUR = "k"
#: panels of the DEM against the Monte Carlo show t up to this many times the DEM's window
DEM_VIEW = 2.0
#: room above and below the curves in such a panel, as a fraction of their range
VIEW_MARGIN = 0.05


# ---------------------------------------------------------------------------- the cube's DEM


def require(cube: xr.Dataset, figure: str, variables: Iterable[str] = (), attrs: Iterable[str] = ()) -> None:
    """Raise ``ValueError`` naming every variable and attribute of the cube ``figure`` needs but lacks."""
    gone = [v for v in variables if v not in cube.variables]
    gone_attrs = [a for a in attrs if a not in cube.attrs]
    if gone or gone_attrs:
        what = "; ".join([f"variable(s) {gone}"] * bool(gone) + [f"attribute(s) {gone_attrs}"] * bool(gone_attrs))
        raise ValueError(f"figure {figure}: the cube lacks {what}; it has variables {sorted(cube.data_vars)}")


def dem_points_at(cube: xr.Dataset, beta: float, figure: str) -> list[tuple[float, float]]:
    """The (fill, length) pairs where ``rmsd_dem`` has data at ``beta`` (an error if none)."""
    has = np.isfinite(select(cube["rmsd_dem"], beta=beta)).any("t")
    pts = [
        (float(f), float(L))
        for f in has["fill"].values
        for L in has["length"].values
        if bool(has.sel(fill=f, length=L))
    ]
    if not pts:
        raise ValueError(
            f"figure {figure}: rmsd_dem has no data at beta = {beta!r}; "
            f"the DEM ran at beta = {betas_with_data(cube, 'rmsd_dem')}"
        )
    return pts


def betas_with_data(cube: xr.Dataset, var: str) -> list[float]:
    """The betas [degree] at which ``var`` is not NaN throughout (the cube's beta axis joins the models')."""
    return [float(b) for b in cube["beta"].values if bool(np.isfinite(cube[var].sel(beta=b)).any())]


def particle_numbers(cube: xr.Dataset, fill: float, length: float) -> list[int]:
    """N of the DEM at (fill, length): the variable ``n_particles_dem(fill, beta, length)`` where the
    numbers differ between points, else the cube's attribute ``n_particles_dem``."""
    if "n_particles_dem" in cube.variables:
        v = cube["n_particles_dem"]
        v = v.sel({d: x for d, x in (("fill", fill), ("length", length)) if d in v.dims}).values
        return sorted({int(n) for n in np.ravel(v) if np.isfinite(n)})
    if "n_particles_dem" in cube.attrs:
        return [int(cube.attrs["n_particles_dem"])]
    raise ValueError("the cube has neither a variable nor an attribute n_particles_dem (the DEM's particle number N)")


def _record(cube: xr.Dataset) -> str:
    """The DEM's record: segments x segment length (and the number of time origins, if the cube says)."""
    require(cube, "DEM scale", attrs=("segment_dem", "segments_dem"))
    seg, k = float(cube.attrs["segment_dem"]), int(cube.attrs["segments_dem"])
    text = f"record {k} x {seg:g} s segments = {k * seg:g} s"
    return text + (f", {int(cube.attrs['windows_dem'])} windows" if "windows_dem" in cube.attrs else "")


def scale_text(cube: xr.Dataset, points: Iterable[tuple[float, float]]) -> str:
    """The DEM's scale at the (fill, length) ``points`` drawn: N, L and the record length; where N
    differs between the points, a second line gives N per fill (and per L where a fill has several)."""
    points = sorted(set(points))
    counts = {p: "/".join(map(str, particle_numbers(cube, *p))) for p in points}
    lengths = ", ".join(f"{L:g}" for L in sorted({L for _, L in points}))
    if len(set(counts.values())) == 1:
        return f"DEM: N = {next(iter(counts.values()))}, L = {lengths} m, {_record(cube)}"
    per_fill = []
    for fill, ls in points_by_fill(points).items():
        n = [f"{counts[fill, L]} (L {L:g} m)" if len(ls) > 1 else counts[fill, L] for L in ls]
        per_fill.append(f"{', '.join(n)} at fill {fill:g}")
    return f"DEM: L = {lengths} m, {_record(cube)}\nN = {'; '.join(per_fill)}"


def value_at(cube: xr.Dataset, var: str, **sel) -> float:
    """The scalar ``var`` at ``sel`` (the selectors on its own dims only)."""
    return float(cube[var].sel({d: v for d, v in sel.items() if d in cube[var].dims}))


# ---------------------------------------------------------------------------- drawing


def tn_of(cube: xr.Dataset) -> xr.DataArray:
    """Revolutions t n on t: the cube's coordinate tn, else t rps_dem."""
    if "tn" in cube.coords:
        return cube["tn"]
    require(cube, "tn", attrs=("rps_dem",))
    return cube["t"] * float(cube.attrs["rps_dem"])


def rmsd_curve(ax, cube: xr.Dataset, da: xr.DataArray, label: str, err: xr.DataArray | None = None, **style):
    """RMSD(t) of ``da`` [m^2] in mm^2 against t n where it has data, with a band of +-2 ``err``;
    None (nothing drawn) when ``da`` is NaN throughout."""
    s = da.dropna("t")
    if s.size == 0:
        return None
    x = tn_of(cube).sel(t=s["t"]).values
    y = s.values * MM2_PER_M2
    (line,) = ax.plot(x, y, label=label, **style)
    if err is not None:
        e = np.nan_to_num(err.sel(t=s["t"]).values) * MM2_PER_M2
        ax.fill_between(x, y - BAND_SE * e, y + BAND_SE * e, color=line.get_color(), alpha=0.25, linewidth=0)
    return line


def rmsd_axes(ax, cube: xr.Dataset, title: str) -> None:
    """Labels (t n in revolutions, RMSD in mm^2), the top axis in seconds, the legend, the title."""
    ax.set_xlabel("t n (revolutions)")
    ax.set_ylabel("RMSD (mm$^2$)")
    tn = tn_of(cube).values
    if tn.size > 1 and tn[-1] > 0:
        rps = float(tn[-1] / cube["t"].values[-1])
        top = ax.secondary_xaxis("top", functions=(lambda x: x / rps, lambda t: t * rps))
        top.set_xlabel("t (s)")
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize="x-small")


def dem_view(ax, cube: xr.Dataset, sels: Iterable[dict]) -> None:
    """Show t up to ``DEM_VIEW`` times the longest DEM curve of the points ``sels`` (at most the
    cube's last t), and RMSD over what is drawn there: a DEM record much shorter than the Monte
    Carlo's t (the default run's 20 s of 120 s) is not squeezed against the axis."""
    t_dem = max(float(cube["rmsd_dem"].sel(s).dropna("t")["t"].max()) for s in sels)
    tn = tn_of(cube)
    hi = min(float(tn.values[-1]), DEM_VIEW * float(tn.sel(t=t_dem)))
    if not hi > 0.0:
        return
    xy = [np.column_stack([line.get_xdata(), line.get_ydata()]) for line in ax.get_lines()]
    xy += [path.vertices for band in ax.collections for path in band.get_paths()]
    xy = np.concatenate([np.asarray(a, dtype=float).reshape(-1, 2) for a in xy])
    y = xy[(xy[:, 0] <= hi) & np.isfinite(xy[:, 1]), 1]
    ax.set_xlim(0.0, hi)
    if y.size:
        lo, top = min(0.0, float(y.min())), float(y.max())
        ax.set_ylim(lo - VIEW_MARGIN * (top - lo), top + VIEW_MARGIN * (top - lo))


def dem_band(ax, cube, sel: dict, label: str = "DEM", **style):
    """The DEM's RMSD at ``sel`` with its band of +-``BAND_SE`` standard errors (``rmsd_dem_err``), its
    label saying how often such a band holds the exact curve (:func:`rotdisp.dem.rmsd.band_coverage`)."""
    require(cube, "DEM band", attrs=("segments_dem",))
    coverage = band_coverage(int(cube.attrs["segments_dem"]), BAND_SE)
    held = f" (holds the exact curve at each t with p = {coverage:.2f})" if np.isfinite(coverage) else ""
    return rmsd_curve(
        ax,
        cube,
        cube["rmsd_dem"].sel(sel),
        f"{label}, band +-{BAND_SE:g} s.e.{held}",
        cube["rmsd_dem_err"].sel(sel),
        **{"color": DEM_COLOUR, "zorder": 3, **style},
    )


def matched_curve(ax, cube, sel: dict, mixing: str, **style):
    """The matched Monte Carlo at the DEM point ``sel`` (fill, beta, length) and ``mixing``."""
    sel = dict(sel, mixing=mixing)
    da = select(cube["rmsd_mc_matched"], **sel)
    err = cube["rmsd_se_mc_matched"].sel(sel) if "rmsd_se_mc_matched" in cube else None
    g, f = value_at(cube, "gamma_dem", **sel), value_at(cube, "fill_dem", **sel)
    cal = f", sigma {value_at(cube, 'sigma_cal', **sel):.3g}" if "sigma_cal" in cube else ""
    label = f"MC matched, {MIXING_TEXT.get(mixing, mixing)} (gamma {g:.1f} deg, fill {f:.3f}{cal})"
    return rmsd_curve(ax, cube, da, label, err, **style)


def measured_curve(ax, cube, sel: dict, **style):
    """The Monte Carlo with the measured avalanche at the DEM point ``sel`` (fill, beta, length),
    ``rmsd_mc_measured``; None (nothing drawn) where the cube has none."""
    if "rmsd_mc_measured" not in cube:
        return None
    err = cube["rmsd_se_mc_measured"].sel(sel) if "rmsd_se_mc_measured" in cube else None
    return rmsd_curve(
        ax, cube, cube["rmsd_mc_measured"].sel(sel), "MC, the DEM's measured avalanche (nothing fitted)", err, **style
    )


def p_fit_curve(ax, cube, sel: dict, **style):
    """The Monte Carlo at the p of partial mixing fitted to the DEM's RMSD (``rmsd_mc_p_fit``,
    ``p_fit`` +- ``p_fit_err``); None where the cube has none."""
    if "rmsd_mc_p_fit" not in cube:
        return None
    p, e = value_at(cube, "p_fit", **sel), value_at(cube, "p_fit_err", **sel)
    return rmsd_curve(
        ax, cube, cube["rmsd_mc_p_fit"].sel(sel), f"MC, partial mixing fitted: p = {p:.2f} +- {e:.2f}", **style
    )


def points_by_fill(points: list[tuple[float, float]]) -> dict[float, list[float]]:
    """The (fill, L) ``points`` as fill -> its lengths, both ascending."""
    out: dict[float, list[float]] = {}
    for f, L in sorted(points):
        out.setdefault(f, []).append(L)
    return out


def length_label(lengths: list[float], L: float) -> str:
    """``", L = ... m"`` when a figure shows more than one length, else nothing."""
    return f", L = {L:g} m" if len(lengths) > 1 else ""
