r"""Figures of the DEM in the cube (paper Section 3, Figs. 4, 6, 7) and of its DEM point files.

Every function returns a ``matplotlib.figure.Figure`` drawn with the Agg canvas (no pyplot),
registered with the file stem the workflow writes under ``results/figures/`` in
:data:`rotdisp.cube.registry.FIGURES`, which draws and saves them (:func:`rotdisp.cube.registry.draw`).

- :func:`rmsd_dem_vs_mc`      Fig. 4 a, b: per fill, the DEM's RMSD(t) at beta (band +-2
  ``rmsd_dem_err``), the Monte Carlo at the paper's gamma = 28 deg, sigma = 0.055 (``rmsd_mc``,
  perfect mixing; omitted, with a note, when not on the grid) and the matched Monte Carlo
  (``rmsd_mc_matched``, perfect mixing: the DEM's measured gamma and fill, calibrated sigma), and
  where the cube has them the Monte Carlo with the DEM's measured avalanche (``rmsd_mc_measured``)
  and at the p of partial mixing fitted to the DEM (``rmsd_mc_p_fit``, dotted); each panel states
  the ripple's period of the DEM's curve and of the Monte Carlo's (:mod:`rotdisp.cube.oscillation`).
  This figure and the next show t up to twice the DEM's window (``dem_panels.DEM_VIEW``).
- :func:`rmsd_dem_vs_nomix`   at fill 0.5 (or the largest fill), the DEM against the matched Monte
  Carlo of both mixing hypotheses (Section 3: transverse mixing is weak at fill 0.5).
- :func:`sigma_calibration`   per (fill, L): the horizontal drum's DEM RMSD (beta = 0) against the
  fitted Monte Carlo ``sigma_cal^2 rmsd_cal_unit`` (tan alpha = 0 leaves only the collisional
  term, exactly proportional to sigma^2), and the paper's sigma = 0.055 dashed.
- ``displacement_map``, ``snapshot``: Figs. 7 and 6, drawn from DEM point files and a trajectory
  (:mod:`rotdisp.cube.dem_maps`).
- :func:`collapse_with_dem`   the Monte Carlo collapse of Eq. 12 (:func:`rotdisp.cube.figures.collapse`)
  with the DEM's geometric part (beta > 0: its RMSD minus the horizontal drum's at the same fill
  and L, :func:`dem_geometric_part`) scaled by tan^2 alpha(beta, gamma_dem) R^2 (Eq. 6 at its
  measured gamma).
- :func:`length_independence` the DEM's RMSD(t) per cell length L at each fill (two or more L).
- :func:`axial_velocity`      the DEM's bulk axial velocity against the closed form
  (:func:`rotdisp.montecarlo.theory.bulk_velocity`) at its measured gamma and fill.

Time runs along t n (revolutions) with t (s) on the top axis; RMSD is drawn in mm^2, lengths in
m and velocities in mm/s. Every figure states the DEM's scale: N, L and the record length
(``segments_dem`` x ``segment_dem`` s). The cube's beta axis joins the Monte Carlo's and the
DEM's, so each model is NaN where it did not run: only curves with data are drawn. What the
figures share (the cube's DEM, the scale line, the RMSD curves) is :mod:`rotdisp.cube.dem_panels`.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from rotdisp import geometry, paper
from rotdisp.cube import figures
from rotdisp.cube.dem_maps import MM_PER_M
from rotdisp.cube.dem_panels import (
    DEM_COLOUR,
    betas_with_data,
    dem_band,
    dem_points_at,
    dem_view,
    length_label,
    matched_curve,
    measured_curve,
    p_fit_curve,
    particle_numbers,
    points_by_fill,
    require,
    rmsd_axes,
    rmsd_curve,
    scale_text,
    tn_of,
    value_at,
)
from rotdisp.cube.figures import BAND_SE, LINESTYLES, new_figure
from rotdisp.cube.oscillation import rmsd_periods
from rotdisp.montecarlo.theory import bulk_velocity

#: the paper's collisional constant and DEM angle of repose (Section 3, Fig. 4) [1, degree]
PAPER_SIGMA = paper.SIGMA
PAPER_GAMMA = paper.GAMMA
#: one marker per cell length L
MARKERS = ("o", "s", "^", "D", "v", "P")
#: DEM curves drawn as markers show about this many of them
MARKS_PER_CURVE = 40
#: size of a figure of one RMSD panel [inches]: room for the legend
WIDE_PANEL = (7.5, 4.8)
PAPER_COLOUR, MATCHED_COLOUR, NOMIX_COLOUR, MEASURED_COLOUR = "C0", "C1", "C2", "C3"


# ---------------------------------------------------------------------------- the figures


def rmsd_dem_vs_mc(
    cube: xr.Dataset, *, beta: float, sigma_paper: float = PAPER_SIGMA, gamma_paper: float = PAPER_GAMMA
):
    """Fig. 4 a, b: per fill, the DEM at ``beta`` [degree], the Monte Carlo at the paper's values
    (``gamma_paper`` [degree], ``sigma_paper`` [1], perfect mixing) and the matched Monte Carlo."""
    require(cube, "rmsd_dem_vs_mc", ("rmsd_dem", "rmsd_dem_err", "rmsd_mc_matched", "gamma_dem", "fill_dem"))
    points = dem_points_at(cube, beta, "rmsd_dem_vs_mc")
    by_fill = points_by_fill(points)
    ripple = rmsd_periods(cube)
    fig, axes = new_figure(1, len(by_fill))
    for ax, (fill, lengths) in zip(axes[0], by_fill.items()):
        for j, L in enumerate(lengths):
            sel = dict(fill=fill, beta=beta, length=L)
            ls = LINESTYLES[j % len(LINESTYLES)]
            dem_band(ax, cube, sel, "DEM" + length_label(lengths, L), linestyle=ls)
            matched_curve(ax, cube, sel, "perfect", color=MATCHED_COLOUR, linestyle=ls)
            measured_curve(ax, cube, sel, color=MEASURED_COLOUR, linestyle=ls)
            p_fit_curve(ax, cube, sel, color=MEASURED_COLOUR, linestyle=":")
        _period_text(ax, ripple, [dict(fill=fill, beta=beta, length=L) for L in lengths])
        _paper_mc(ax, cube, fill, beta, gamma_paper, sigma_paper)
        rmsd_axes(ax, cube, f"fill = {fill:g}")
        dem_view(ax, cube, [dict(fill=fill, beta=beta, length=L) for L in lengths])
    fig.suptitle(
        f"RMSD: DEM and Monte Carlo (MC), beta = {beta:g} deg (Fig. 4)\n{scale_text(cube, points)}", fontsize="medium"
    )
    return fig


def _period_text(ax, ripple: xr.Dataset, sels: list[dict]) -> None:
    """The ripple's period (:func:`rotdisp.cube.oscillation.rmsd_periods`) of each curve at the points
    ``sels``, in the panel's lower right corner."""
    lines = []
    for sel in sels:
        dem = float(ripple["period_dem"].sel(sel))
        parts = [f"DEM {dem:.2f} s"]
        for name, text in (("mc_perfect", "perfect"), ("mc_measured", "measured")):
            if f"period_{name}" in ripple:
                p = float(ripple[f"period_{name}"].sel(sel))
                parts.append(f"{text} {p:.2f} s ({100.0 * (p / dem - 1.0):+.0f} %)")
        lines.append("ripple period: " + ", ".join(parts))
    ax.text(0.98, 0.02, "\n".join(lines), ha="right", va="bottom", transform=ax.transAxes, fontsize="x-small")


def _paper_mc(ax, cube: xr.Dataset, fill: float, beta: float, gamma: float, sigma: float) -> None:
    """The Monte Carlo at the paper's (gamma, sigma), perfect mixing; a legend note when not on the grid."""
    label = f"MC, paper's values (gamma {gamma:g} deg, sigma {sigma:g}), perfect mixing"
    sel = dict(fill=fill, beta=beta, gamma=gamma, sigma=sigma, mixing="perfect")
    if "rmsd_mc" in cube and all(v in cube[d].values for d, v in sel.items()):
        err = cube["rmsd_se_mc"].sel(sel) if "rmsd_se_mc" in cube else None
        if rmsd_curve(ax, cube, cube["rmsd_mc"].sel(sel), label, err, color=PAPER_COLOUR) is not None:
            return
    ax.plot([], [], " ", label=f"({label}: not on the grid)")


def rmsd_dem_vs_nomix(cube: xr.Dataset, *, beta: float, fill: float = 0.5):
    """The DEM at ``fill`` (else the largest fill it ran) and ``beta`` [degree] against the matched
    Monte Carlo with perfect mixing and without mixing (w2 = w1)."""
    require(cube, "rmsd_dem_vs_nomix", ("rmsd_dem", "rmsd_dem_err", "rmsd_mc_matched", "gamma_dem", "fill_dem"))
    by_fill = points_by_fill(dem_points_at(cube, beta, "rmsd_dem_vs_nomix"))
    near = [f for f in by_fill if math.isclose(f, fill, rel_tol=1e-9)]
    chosen = near[0] if near else max(by_fill)
    lengths = by_fill[chosen]
    fig, axes = new_figure(1, 1)
    fig.set_size_inches(WIDE_PANEL)
    ax = axes[0, 0]
    for j, L in enumerate(lengths):
        sel = dict(fill=chosen, beta=beta, length=L)
        ls = LINESTYLES[j % len(LINESTYLES)]
        dem_band(ax, cube, sel, "DEM" + length_label(lengths, L), linestyle=ls)
        matched_curve(ax, cube, sel, "perfect", color=MATCHED_COLOUR, linestyle=ls)
        matched_curve(ax, cube, sel, "none", color=NOMIX_COLOUR, linestyle=ls)
    note = "" if near else f" (no DEM at fill {fill:g}: the largest fill)"
    rmsd_axes(ax, cube, f"fill = {chosen:g}{note}")
    dem_view(ax, cube, [dict(fill=chosen, beta=beta, length=L) for L in lengths])
    fig.suptitle(
        f"RMSD: DEM and the matched Monte Carlo (MC) of both mixing\nhypotheses, beta = {beta:g} deg; "
        f"{scale_text(cube, [(chosen, L) for L in lengths])}",
        fontsize="medium",
    )
    return fig


def sigma_calibration(cube: xr.Dataset):
    """Per (fill, L): the horizontal drum's DEM RMSD (beta = 0) against the fitted Monte Carlo
    sigma_cal^2 rmsd_cal_unit, and the curve at the paper's sigma = 0.055 dashed."""
    require(cube, "sigma_calibration", ("rmsd_dem", "rmsd_dem_err", "sigma_cal", "sigma_cal_err", "rmsd_cal_unit"))
    points = dem_points_at(cube, paper.BETA_HORIZONTAL, "sigma_calibration")
    fills = sorted({f for f, _ in points})
    lengths = sorted({L for _, L in points})
    fig, axes = new_figure(len(lengths), len(fills))
    for row, L in zip(axes, lengths):
        for ax, fill in zip(row, fills):
            if (fill, L) not in points:
                ax.text(
                    0.5,
                    0.5,
                    f"no horizontal-drum run\nat fill {fill:g}, L {L:g} m",
                    ha="center",
                    va="center",
                    transform=ax.transAxes,
                )
                ax.set_axis_off()
                continue
            sel = dict(fill=fill, length=L)
            dem_band(ax, cube, dict(sel, beta=paper.BETA_HORIZONTAL), "DEM, horizontal drum")
            s, e = value_at(cube, "sigma_cal", **sel), value_at(cube, "sigma_cal_err", **sel)
            unit = cube["rmsd_cal_unit"].sel(sel)
            rmsd_curve(ax, cube, s**2 * unit, f"MC fit: sigma_cal = {s:.4f} +- {e:.4f}", color=MATCHED_COLOUR)
            rmsd_curve(
                ax,
                cube,
                PAPER_SIGMA**2 * unit,
                f"MC at the paper's sigma = {PAPER_SIGMA:g}",
                color=PAPER_COLOUR,
                linestyle="--",
            )
            rmsd_axes(ax, cube, f"fill = {fill:g}, L = {L:g} m")
    fig.suptitle(
        "sigma calibrated on the horizontal drum (beta = 0): Monte Carlo (MC)\nRMSD = sigma$^2$ x "
        f"(RMSD at sigma = 1), paper: sigma = {PAPER_SIGMA:g}\n{scale_text(cube, points)}",
        fontsize="medium",
    )
    return fig


def dem_geometric_part(cube: xr.Dataset, fill: float, beta: float, length: float) -> tuple[xr.DataArray, xr.DataArray]:
    """The DEM's geometric part of the RMSD at (fill, beta, L) [m^2] and its standard error: its
    RMSD minus the horizontal drum's (beta = 0, purely collisional) at the same fill and L, the
    parts being additive (as the Monte Carlo's are exactly); the error sqrt(err_beta^2 + err_0^2)
    of the two independent runs. ``ValueError`` if the horizontal drum has no data there."""
    total, horizontal = (cube["rmsd_dem"].sel(fill=fill, beta=b, length=length) for b in (beta, paper.BETA_HORIZONTAL))
    if not bool(np.isfinite(horizontal).any()):
        raise ValueError(
            f"figure collapse: no horizontal-drum DEM (beta = 0) at fill {fill:g}, L {length:g} m "
            "to subtract the collisional part"
        )
    err = np.hypot(*(cube["rmsd_dem_err"].sel(fill=fill, beta=b, length=length) for b in (beta, paper.BETA_HORIZONTAL)))
    return total - horizontal, err


def collapse_with_dem(cube: xr.Dataset, *, sigma: float = 0.0):
    """:func:`rotdisp.cube.figures.collapse` of the Monte Carlo (its betas with data) with the DEM's
    geometric part (:func:`dem_geometric_part`) / (tan^2 alpha R^2) at every beta > 0, tan alpha from
    Eq. 6 at the measured gamma_dem, with a band of +-2 combined standard errors; one marker per
    cell length, the colour of the Monte Carlo's beta where it has it."""
    require(cube, "collapse", ("rmsd_mc", "tan_alpha", "rmsd_dem", "rmsd_dem_err", "gamma_dem"), ("radius_dem",))
    mc_betas = betas_with_data(cube, "rmsd_mc")
    if not mc_betas:
        raise ValueError("figure collapse: rmsd_mc has no data at any beta")
    fig = figures.collapse(cube.sel(beta=mc_betas), sigma=sigma)
    dem_betas = [b for b in betas_with_data(cube, "rmsd_dem") if b != paper.BETA_HORIZONTAL]
    if not dem_betas:
        raise ValueError("figure collapse: rmsd_dem has no data at any beta > 0")
    fills = cube["fill"].values
    axes = np.reshape(fig.axes, (-1, fills.size))
    radius = float(cube.attrs["radius_dem"])
    tn = tn_of(cube)
    shown = []
    for col, fill in enumerate(fills):
        for ax in axes[:, col]:
            assert ax.get_title().startswith(f"fill = {fill:g},"), ax.get_title()  # collapse's panel order
            handles = []
            for beta in dem_betas:
                for j, L in enumerate(cube["length"].values):
                    sel = dict(fill=fill, beta=beta, length=L)
                    gamma = value_at(cube, "gamma_dem", **sel)
                    if not bool(np.isfinite(cube["rmsd_dem"].sel(sel)).any()) or not np.isfinite(gamma):
                        continue
                    geo, err = dem_geometric_part(cube, fill, beta, L)
                    ok = np.isfinite(geo.values)
                    if not ok.any():
                        continue
                    shown.append((float(fill), float(L)))
                    scale = geometry.tan_alpha(beta, gamma) ** 2 * radius**2
                    colour = f"C{mc_betas.index(beta) % 10}" if beta in mc_betas else DEM_COLOUR
                    x, y, e = tn.values[ok], geo.values[ok] / scale, np.nan_to_num(err.values[ok]) / scale
                    ax.fill_between(x, y - BAND_SE * e, y + BAND_SE * e, color=colour, alpha=0.15, linewidth=0)
                    (line,) = ax.plot(
                        x,
                        y,
                        linestyle="none",
                        marker=MARKERS[j % len(MARKERS)],
                        markersize=3.5,
                        markerfacecolor="none",
                        color=colour,
                        markevery=max(1, int(ok.sum()) // MARKS_PER_CURVE),
                        label=f"DEM beta {beta:g} deg minus beta 0, L = {L:g} m, gamma_dem = {gamma:.1f} deg",
                    )
                    handles.append(line)
            if handles:
                ax.legend(handles=handles, loc="upper left", fontsize="x-small")
    if not shown:
        raise ValueError("figure collapse: rmsd_dem has no data with a measured gamma_dem at any beta > 0")
    fig.suptitle(
        f"{fig.get_suptitle()}\nDEM geometric part (markers, band +-{BAND_SE:g} s.e.): RMSD(beta) - RMSD(beta = 0) "
        f"at the same fill and L,\nscaled by tan$^2\\alpha$(beta, gamma_dem) R$^2$, R = {radius:g} m\n"
        f"{scale_text(cube, shown)}",
        fontsize="medium",
    )
    return fig


def length_independence(cube: xr.Dataset, *, beta: float):
    """The DEM's RMSD(t) at ``beta`` [degree] for every cell length L, one panel per fill;
    ``ValueError`` when the DEM has data at fewer than two lengths."""
    require(cube, "length_independence", ("rmsd_dem", "rmsd_dem_err", "gamma_dem"))
    points = dem_points_at(cube, beta, "length_independence")
    lengths = sorted({L for _, L in points})
    if len(lengths) < 2:
        raise ValueError(
            f"figure length_independence needs DEM data at two or more lengths at beta = {beta!r}; "
            f"it has length = {lengths} m (the cube's length axis: {cube['length'].values.tolist()})"
        )
    by_fill = points_by_fill(points)
    fig, axes = new_figure(1, len(by_fill))
    for ax, (fill, ls) in zip(axes[0], by_fill.items()):
        for L in ls:
            sel = dict(fill=fill, beta=beta, length=L)
            n = "/".join(map(str, particle_numbers(cube, fill, L)))
            dem_band(
                ax,
                cube,
                sel,
                f"L = {L:g} m, N = {n}, gamma_dem = {value_at(cube, 'gamma_dem', **sel):.2f} deg",
                color=f"C{lengths.index(L) % 10}",
            )
        rmsd_axes(ax, cube, f"fill = {fill:g}")
    fig.suptitle(
        f"Independence of the periodic cell length L, DEM, beta = {beta:g} deg\n{scale_text(cube, points)}",
        fontsize="medium",
    )
    return fig


def axial_velocity(cube: xr.Dataset):
    """The DEM's bulk axial velocity against the closed form v = 4 n tan(alpha) W^3 / (3 fill R^2)
    at its measured gamma_dem and fill_dem: against beta (left), measured against predicted with
    the identity line (right); one colour per fill, one marker per cell length."""
    require(cube, "axial_velocity", ("axial_velocity_dem", "gamma_dem", "fill_dem"), ("radius_dem", "rps_dem"))
    radius, rps = float(cube.attrs["radius_dem"]), float(cube.attrs["rps_dem"])
    fig, axes = new_figure(1, 2)
    by_beta, identity = axes[0]
    shown, extremes = [], [0.0]
    for i, fill in enumerate(cube["fill"].values):
        for j, L in enumerate(cube["length"].values):
            pt = cube[["axial_velocity_dem", "gamma_dem", "fill_dem"]].sel(fill=fill, length=L)
            ok = np.isfinite(pt.to_array()).all("variable").values
            if not ok.any():
                continue
            shown.append((float(fill), float(L)))
            betas = cube["beta"].values[ok]
            measured = pt["axial_velocity_dem"].values[ok] * MM_PER_M
            predicted = (
                np.array(
                    [
                        bulk_velocity(f, b, g, radius, rps)
                        for f, b, g in zip(pt["fill_dem"].values[ok], betas, pt["gamma_dem"].values[ok])
                    ]
                )
                * MM_PER_M
            )
            style = dict(color=f"C{i % 10}", marker=MARKERS[j % len(MARKERS)])
            what = f"fill {fill:g}, L = {L:g} m"
            by_beta.plot(betas, measured, linestyle="none", label=f"DEM, {what}", **style)
            by_beta.plot(
                betas, predicted, linestyle="--", markerfacecolor="none", label=f"closed form, {what}", **style
            )
            identity.plot(predicted, measured, linestyle="none", label=what, **style)
            extremes += [*measured, *predicted]
    if not shown:
        raise ValueError(
            "figure axial_velocity: axial_velocity_dem has no point with a measured gamma_dem and fill_dem"
        )
    lo, hi = min(extremes), max(extremes)
    pad = 0.05 * (hi - lo or 1.0)
    identity.plot([lo - pad, hi + pad], [lo - pad, hi + pad], color="0.5", linewidth=0.8, label="1:1")
    by_beta.set_xlabel("beta (degree)")
    by_beta.set_ylabel("bulk axial velocity (mm s$^{-1}$)")
    by_beta.set_title("against inclination: DEM (filled), closed form (open, dashed)")
    identity.set_xlabel("closed form at gamma_dem, fill_dem (mm s$^{-1}$)")
    identity.set_ylabel("DEM (mm s$^{-1}$)")
    identity.set_title("measured against predicted")
    identity.set_xlim(lo - pad, hi + pad)
    identity.set_ylim(lo - pad, hi + pad)
    identity.set_aspect("equal", adjustable="box")
    for ax in (by_beta, identity):
        ax.legend(loc="upper left", fontsize="x-small")
    fig.suptitle(
        f"Bulk axial velocity, DEM and the closed form (R = {radius:g} m, n = {rps:.4g} rev/s)\n"
        f"{scale_text(cube, shown)}",
        fontsize="medium",
    )
    return fig
