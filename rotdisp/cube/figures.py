r"""Figures of the results cube (:mod:`rotdisp.cube`): the paper's Figs. 3-5 and the collapse of Eq. 12.

Every function takes the cube (an ``xarray.Dataset``) and the conditions to draw, and returns a
``matplotlib.figure.Figure`` drawn with the Agg canvas (no pyplot, no global backend state);
:func:`save` writes it atomically. Curves carry a band of +-2 sampling standard errors
(``rmsd_se_<model>``) where the cube has them. RMSD is drawn in mm^2 (the cube holds m^2).

- :func:`rmsd_perfect`     Fig. 3: RMSD(t), perfect mixing, sigma = 0, one panel per fill.
- :func:`rmsd_collisional` Fig. 4 (Monte Carlo part): perfect mixing with collisional dispersion
  sigma; the sigma = 0 curve is shown dashed for reference (the contributions add, Section 2),
  and DEM data (``rmsd_dem``), once the cube has them.
- :func:`rmsd_nomix`       Fig. 5: RMSD(t) without mixing (w2 = w1), sigma = 0.
- :func:`collapse`         RMSD / (tan^2 alpha R^2) against tn for every (beta, gamma), one panel
  per fill and mixing hypothesis, sigma = 0: by Eq. 12 the curves of one panel coincide.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from rotdisp.cube.gather import scaled_rmsd
from rotdisp.io import save_figure

#: width of the error band, in sampling standard errors
BAND_SE = 2.0
#: RMSD is drawn in mm^2 (the cube holds m^2): 1 m^2 = 1e6 mm^2
MM2_PER_M2 = 1e6
#: width and height of one panel [inch]
PANEL_SIZE = (5.0, 3.6)
DPI = 120
LINESTYLES = ("-", "--", ":", "-.")
MIXING_TEXT = {"perfect": "perfect mixing", "none": "no mixing (w2 = w1)"}


def new_figure(nrows: int, ncols: int) -> tuple[Figure, np.ndarray]:
    """A figure of ``nrows`` x ``ncols`` panels of :data:`PANEL_SIZE` on the Agg canvas, and its axes (2-d)."""
    fig = Figure(figsize=(PANEL_SIZE[0] * ncols, PANEL_SIZE[1] * nrows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_2d(fig.subplots(nrows, ncols, squeeze=False))
    return fig, axes


def select(da: xr.DataArray, **sel) -> xr.DataArray:
    """``da.sel(**sel)`` with an error that names the missing value and lists the cube's values."""
    for dim, value in sel.items():
        values = da[dim].values
        if value not in values:
            raise ValueError(f"{dim} = {value!r} is not in the cube; it has {dim} = {values.tolist()}")
    return da.sel(sel)


def _tn_axis(ax, cube: xr.Dataset) -> None:
    """Add a top axis in revolutions tn when the cube has the auxiliary coordinate tn(t)."""
    if "tn" not in cube.coords or cube["t"].size < 2:
        return
    rps = float(cube["tn"].values[-1] / cube["t"].values[-1])
    top = ax.secondary_xaxis("top", functions=(lambda t: t * rps, lambda tn: tn / rps))
    top.set_xlabel("t n (revolutions)")


def _curve(ax, cube: xr.Dataset, var: str, sel: dict, label: str, **style) -> None:
    y = select(cube[var], **sel).values * MM2_PER_M2
    t = cube["t"].values
    (line,) = ax.plot(t, y, label=label, **style)
    se_var = var.replace("rmsd_", "rmsd_se_", 1)
    if se_var in cube and se_var != var:
        se = select(cube[se_var], **sel).values * MM2_PER_M2
        ax.fill_between(t, y - BAND_SE * se, y + BAND_SE * se, color=line.get_color(), alpha=0.25, linewidth=0)


def _label_rmsd(ax, title: str) -> None:
    ax.set_xlabel("t (s)")
    ax.set_ylabel("RMSD (mm$^2$)")
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize="small")


def _conditions(cube: xr.Dataset, beta: float, gamma: float, model: str) -> str:
    n = cube.attrs.get(f"particles_{model}")
    text = f"beta = {beta:g} deg, gamma = {gamma:g} deg"
    return f"{text}, N = {int(n)}" if n is not None else text


def rmsd_panels(
    cube: xr.Dataset,
    *,
    mixing: str,
    sigma: float,
    beta: float,
    gamma: float,
    model: str = "mc",
    reference_sigma: float | None = None,
    title: str = "",
) -> Figure:
    """RMSD(t) of ``rmsd_<model>`` at one (mixing, sigma, beta, gamma), one panel per fill.

    With ``reference_sigma`` the curve at that sigma is drawn dashed in each panel as well. (The
    DEM against the Monte Carlo, Fig. 4 with DEM data, is :mod:`rotdisp.cube.dem_figures`.)
    """
    var = f"rmsd_{model}"
    if var not in cube:
        raise ValueError(f"variable {var!r} is not in the cube; it has {sorted(cube.data_vars)}")
    fills = cube["fill"].values
    fig, axes = new_figure(1, len(fills))
    sel = {"mixing": mixing, "beta": beta, "gamma": gamma}
    curves = [(sigma, f"Monte Carlo, {MIXING_TEXT.get(mixing, mixing)}, sigma = {sigma:g}", {})]
    if reference_sigma is not None:
        reference = f"Monte Carlo, sigma = {reference_sigma:g} (geometric only)"
        curves.append((reference_sigma, reference, {"color": "0.45", "linestyle": "--"}))
    for ax, fill in zip(axes[0], fills):
        for curve_sigma, label, style in curves:
            _curve(ax, cube, var, dict(sel, fill=fill, sigma=curve_sigma), label, **style)
        _label_rmsd(ax, f"fill = {fill:g}")
        _tn_axis(ax, cube)
    fig.suptitle(f"{title}{': ' if title else ''}{_conditions(cube, beta, gamma, model)}")
    return fig


def rmsd_perfect(cube: xr.Dataset, *, beta: float, gamma: float, model: str = "mc") -> Figure:
    """Fig. 3: perfect mixing, geometric dispersion only (sigma = 0)."""
    title = "RMSD, perfect mixing, no collisional dispersion (Fig. 3)"
    return rmsd_panels(cube, mixing="perfect", sigma=0.0, beta=beta, gamma=gamma, model=model, title=title)


def rmsd_collisional(cube: xr.Dataset, *, beta: float, gamma: float, sigma: float, model: str = "mc") -> Figure:
    """Fig. 4 (Monte Carlo part): perfect mixing with collisional dispersion ``sigma``; sigma = 0 dashed."""
    ref = 0.0 if 0.0 in cube["sigma"].values and sigma != 0.0 else None
    title = "RMSD, perfect mixing with collisional dispersion (Fig. 4)"
    return rmsd_panels(
        cube, mixing="perfect", sigma=sigma, beta=beta, gamma=gamma, model=model, reference_sigma=ref, title=title
    )


def rmsd_nomix(cube: xr.Dataset, *, beta: float, gamma: float, model: str = "mc") -> Figure:
    """Fig. 5: no mixing in avalanches (w2 = w1), sigma = 0."""
    title = "RMSD, no mixing, no collisional dispersion (Fig. 5)"
    return rmsd_panels(cube, mixing="none", sigma=0.0, beta=beta, gamma=gamma, model=model, title=title)


def collapse(cube: xr.Dataset, *, sigma: float = 0.0, model: str = "mc") -> Figure:
    """RMSD / (tan^2 alpha R^2) against tn for every (beta, gamma): rows mixing, columns fill (Eq. 12)."""
    scaled = select(scaled_rmsd(cube, model), sigma=sigma)
    order = list(MIXING_TEXT)  # perfect mixing first, as in the paper
    mixings = sorted(scaled["mixing"].values, key=lambda m: order.index(m) if m in order else len(order))
    fills = scaled["fill"].values
    fig, axes = new_figure(len(mixings), len(fills))
    tn = cube["tn"].values if "tn" in cube.coords else cube["t"].values
    xlabel = "t n (revolutions)" if "tn" in cube.coords else "t (s)"
    for row, mixing in zip(axes, mixings):
        for ax, fill in zip(row, fills):
            # only the betas the model ran (the beta axis is shared: the DEM's horizontal drum adds 0)
            betas = [b for b in scaled["beta"].values if np.isfinite(scaled.sel(beta=b)).any()]
            for i, beta in enumerate(betas):
                for j, gamma in enumerate(scaled["gamma"].values):  # colour: beta, line style: gamma
                    y = scaled.sel(mixing=mixing, fill=fill, beta=beta, gamma=gamma).values
                    ax.plot(
                        tn,
                        y,
                        linewidth=1.0,
                        color=f"C{i % 10}",
                        linestyle=LINESTYLES[j % len(LINESTYLES)],
                        label=f"beta {beta:g}, gamma {gamma:g} deg",
                    )
            ax.set_xlabel(xlabel)
            ax.set_ylabel("RMSD / (tan$^2\\alpha$ R$^2$) (1)")
            ax.set_title(f"fill = {fill:g}, {MIXING_TEXT.get(mixing, mixing)}")
    handles, labels = axes[0, 0].get_legend_handles_labels()  # the same (beta, gamma) in every panel
    fig.legend(handles, labels, loc="outside right upper", fontsize="small", title="(beta, gamma)")
    fig.suptitle(f"Scaling collapse of Eq. 12, sigma = {sigma:g}: one curve per panel expected")
    return fig


def save(fig: Figure, path: str | os.PathLike, dpi: int = DPI) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically, with the umask's mode (:func:`rotdisp.io.save_figure`)."""
    return save_figure(fig, path, dpi)
