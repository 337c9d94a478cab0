r"""Figures of the study of the paper's open questions (config_study.yaml, docs/study.md).

- :func:`fill_dependence`  against the fill (questions i, iii and v): the calibrated sigma
  (``sigma_cal``, +-2 errors) per cell length, the DEM's measured angle of repose (``gamma_dem``) at
  beta and on the horizontal drum, and the amplitude of the RMSD oscillations of the DEM and of
  the matched Monte Carlo of both mixing hypotheses, relative to the RMSD at the end of the window.
- :func:`landing_correlation`  the correlation of the start and the landing point of the DEM's
  passages, corr(w1, w2) (``passage_corr_dem``), against the fill at beta and on the horizontal
  drum, with the two hypotheses' values marked: 0 for perfect mixing (the landing point drawn from
  Eq. 9, independent of the start) and 1 for no mixing (w2 = w1); beside it 1 - p_fit, what partial
  mixing fitted to the DEM's RMSD gives for it (p_fit ~ 1 - corr, :mod:`rotdisp.sweep.calibrate`).

Both draw every wall of the cube: where the cube has the wall as an axis (``rougheners``,
:data:`rotdisp.points.grid.WALL_DIMS`), the smooth wall (0 lines, open squares) against the
roughened one (filled circles; question i), each line labelled with its wall.

The oscillation amplitude (:func:`oscillation_amplitude`) is the root mean square of the residual
of RMSD(t) about its least-squares straight line a + b t over 0 < t <= t_w (the DEM's window), in
units of the line's value at t_w: zero for a straight line, about 0.1-0.3 for the paper's Fig. 4 at
fill 0.26 and 0.5.
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from rotdisp import paper
from rotdisp.cube.figures import LINESTYLES, MIXING_TEXT, new_figure
from rotdisp.points.grid import WALL_DIMS

#: the wall's axis in the cube
WALL = WALL_DIMS[0]
#: the hypotheses' values of corr(w1, w2): perfect mixing (independent landing) and none (w2 = w1)
HYPOTHESIS_CORR = {"perfect": 0.0, "none": 1.0}


def oscillation_amplitude(rmsd, t) -> float:
    """RMS residual of ``rmsd`` about its least-squares line a + b t over the finite values with
    t > 0, over the line's value at the last such t [1] (module docstring); NaN with fewer than 3."""
    rmsd, t = np.asarray(rmsd, dtype=float), np.asarray(t, dtype=float)
    ok = np.isfinite(rmsd) & (t > 0)
    if ok.sum() < 3:
        return float("nan")
    x, y = t[ok], rmsd[ok]
    b, a = np.polyfit(x, y, 1)
    end = a + b * x[-1]
    return float(np.sqrt(np.mean((y - (a + b * x)) ** 2)) / end) if end > 0 else float("nan")


def _window(cube: xr.Dataset, sel: dict) -> np.ndarray:
    """The DEM's times with data at ``sel`` (its window)."""
    return np.isfinite(cube["rmsd_dem"].sel(sel).values)


def walls(cube: xr.Dataset) -> list[tuple[dict, str]]:
    """The cube's walls as ``(selection, label)``: one ``({}, "")`` without a wall axis, else one
    per value of ``rougheners`` (label ``"smooth wall"`` for 0, ``"N rougheners"`` otherwise)."""
    if WALL not in cube.dims:
        return [({}, "")]
    return [
        ({WALL: float(n)}, "smooth wall" if float(n) == 0.0 else f"{float(n):g} rougheners") for n in cube[WALL].values
    ]


def _needs(cube: xr.Dataset, names) -> None:
    for name in names:
        if name not in cube:
            raise ValueError(f"variable {name!r} is not in the cube (no DEM); it has {sorted(cube.data_vars)}")


def _cases(cube: xr.Dataset):
    """Every (cell length, wall) of the cube: ``(style, selection, label text)``, the line style by
    the cell length (:data:`~rotdisp.cube.figures.LINESTYLES`), the marker by the wall (open squares
    for the smooth wall, filled circles otherwise)."""
    cases = []
    for j, L in enumerate(cube["length"].values):
        for sel, wall in walls(cube):
            smooth = sel.get(WALL) == 0.0
            style = dict(linestyle=LINESTYLES[j % len(LINESTYLES)], marker="s" if smooth else "o", markersize=4)
            if smooth:
                style["markerfacecolor"] = "none"
            cases.append((style, {"length": L, **sel}, f"L = {L:g} m" + (f", {wall}" if wall else "")))
    return cases


def fill_dependence(cube: xr.Dataset, *, beta: float) -> Figure:
    """sigma_cal, gamma_dem and the oscillation amplitude against the fill (module docstring)."""
    _needs(cube, ("sigma_cal", "sigma_cal_err", "gamma_dem", "rmsd_dem"))
    fills = cube["fill"].values
    t = cube["t"].values
    fig, axes = new_figure(1, 3)
    ax_s, ax_g, ax_a = axes[0]
    for style, at, text in _cases(cube):
        s = cube["sigma_cal"].sel(at).values
        e = cube["sigma_cal_err"].sel(at).values
        ax_s.errorbar(fills, s, yerr=2.0 * e, color="C0", capsize=2, label=text, **style)
        for k, b in enumerate((beta, paper.BETA_HORIZONTAL)):
            if b in cube["beta"].values:
                g = cube["gamma_dem"].sel(at | {"beta": b}).values
                ax_g.plot(fills, g, color=f"C{k}", label=f"beta = {b:g} deg, {text}", **style)
        dem_amp, mc_amp = [], {m: [] for m in ("perfect", "none")}
        for fill in fills:
            sel = dict(at, fill=fill, beta=beta)
            if beta not in cube["beta"].values or not _window(cube, sel).any():
                dem_amp.append(np.nan)
                for m in mc_amp:
                    mc_amp[m].append(np.nan)
                continue
            w = _window(cube, sel)
            dem_amp.append(oscillation_amplitude(cube["rmsd_dem"].sel(sel).values[w], t[w]))
            for m in mc_amp:
                mc = cube["rmsd_mc_matched"].sel(sel | {"mixing": m}).values if "rmsd_mc_matched" in cube else None
                mc_amp[m].append(np.nan if mc is None else oscillation_amplitude(mc[w], t[w]))
        ax_a.plot(fills, dem_amp, color="k", label=f"DEM, {text}", **style)
        for k, (m, amp) in enumerate(mc_amp.items()):
            ax_a.plot(fills, amp, color=f"C{k + 1}", label=f"matched MC, {MIXING_TEXT[m]}, {text}", **style)
    ax_s.axhline(paper.SIGMA, color="0.5", linestyle="--", linewidth=0.8, label=f"paper {paper.SIGMA:g}")
    ax_s.set_ylabel("sigma_cal (1)")
    ax_s.set_title("collisional sigma, calibrated on the horizontal drum", fontsize="medium")
    ax_g.set_ylabel("gamma_dem (deg)")
    ax_g.set_title("measured dynamic angle of repose", fontsize="medium")
    ax_a.set_ylabel("RMS residual about a line / RMSD(t_w) (1)")
    ax_a.set_title(f"RMSD oscillation amplitude, beta = {beta:g} deg", fontsize="medium")
    for ax in (ax_s, ax_g, ax_a):
        ax.set_xlabel("fill (1)")
        ax.legend(fontsize="x-small")
    both = len(walls(cube)) > 1
    fig.suptitle("Against the fill (questions iii and v)" + ("; smooth against roughened wall (i)" if both else ""))
    return fig


def landing_correlation(cube: xr.Dataset, *, beta: float) -> Figure:
    """corr(w1, w2) of the DEM's passages (and corr(w_k, w_k+1) of its cycles, where the cube has them)
    against the fill, the hypotheses' 0 and 1 marked (module docstring)."""
    _needs(cube, ("passage_corr_dem",))
    fills = cube["fill"].values
    fig, axes = new_figure(1, 2)
    ax, key = axes[0]
    for m, value in HYPOTHESIS_CORR.items():
        ax.axhline(value, color="0.5", linestyle="--" if m == "perfect" else ":", linewidth=0.9)
        ax.annotate(
            f"{MIXING_TEXT[m]}: {value:g}",
            (fills[0], value),
            xytext=(2, 3),
            textcoords="offset points",
            fontsize="small",
        )
    for style, at, text in _cases(cube):
        for k, b in enumerate((beta, paper.BETA_HORIZONTAL)):
            if b not in cube["beta"].values:
                continue
            corr = cube["passage_corr_dem"].sel(at | {"beta": b}).values
            ax.plot(fills, corr, color=f"C{k}", label=f"DEM corr(w1, w2), beta = {b:g} deg, {text}", **style)
        if "cycle_corr_dem" in cube and beta in cube["beta"].values:  # the cycles (rotdisp.dem.cycles)
            corr = cube["cycle_corr_dem"].sel(at | {"beta": beta}).values
            ax.plot(
                fills, corr, color="C3", label=f"DEM cycles' corr(w_k, w_k+1), beta = {beta:g} deg, {text}", **style
            )
        if "p_fit" in cube and beta in cube["beta"].values:
            p = cube["p_fit"].sel(at | {"beta": beta}).values
            e = cube["p_fit_err"].sel(at | {"beta": beta}).values if "p_fit_err" in cube else None
            ax.errorbar(
                fills, 1.0 - p, yerr=None if e is None else 2.0 * e, color="C2", capsize=2,
                label=f"1 - p_fit (partial mixing fitted to the RMSD), beta = {beta:g} deg, {text}", **style,
            )  # fmt: skip
    ax.set_xlabel("fill (1)")
    ax.set_ylabel("corr(w1, w2) (1)")
    ax.set_ylim(-0.15, 1.15)
    ax.set_title("Landing against start of the DEM's passages", fontsize="medium")
    key.axis("off")  # the legend's panel: the labels are long
    key.legend(*ax.get_legend_handles_labels(), loc="upper left", fontsize="x-small")
    return fig
