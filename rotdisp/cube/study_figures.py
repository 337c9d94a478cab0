r"""Figures of the study of the paper's open questions (config_study.yaml, docs/study.md).

- :func:`fill_dependence`  against the fill (questions iii and v): the calibrated sigma
  (``sigma_cal``, +-2 errors) per cell length, the DEM's measured angle of repose (``gamma_dem``) at
  beta and on the horizontal drum, and the amplitude of the RMSD oscillations of the DEM and of
  the matched Monte Carlo of both mixing hypotheses, relative to the RMSD at the end of the window.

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


def fill_dependence(cube: xr.Dataset, *, beta: float) -> Figure:
    """sigma_cal, gamma_dem and the oscillation amplitude against the fill (module docstring)."""
    for name in ("sigma_cal", "sigma_cal_err", "gamma_dem", "rmsd_dem"):
        if name not in cube:
            raise ValueError(f"variable {name!r} is not in the cube (no DEM); it has {sorted(cube.data_vars)}")
    fills, lengths = cube["fill"].values, cube["length"].values
    t = cube["t"].values
    fig, axes = new_figure(1, 3)
    ax_s, ax_g, ax_a = axes[0]
    for j, L in enumerate(lengths):
        style = dict(linestyle=LINESTYLES[j % len(LINESTYLES)], marker="o", markersize=4)
        s = cube["sigma_cal"].sel(length=L).values
        e = cube["sigma_cal_err"].sel(length=L).values
        ax_s.errorbar(fills, s, yerr=2.0 * e, color="C0", capsize=2, label=f"L = {L:g} m", **style)
        for k, b in enumerate((beta, paper.BETA_HORIZONTAL)):
            if b in cube["beta"].values:
                g = cube["gamma_dem"].sel(beta=b, length=L).values
                ax_g.plot(fills, g, color=f"C{k}", label=f"beta = {b:g} deg, L = {L:g} m", **style)
        dem_amp, mc_amp = [], {m: [] for m in ("perfect", "none")}
        for fill in fills:
            sel = dict(fill=fill, beta=beta, length=L)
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
        ax_a.plot(fills, dem_amp, color="k", label=f"DEM, L = {L:g} m", **style)
        for k, (m, amp) in enumerate(mc_amp.items()):
            ax_a.plot(fills, amp, color=f"C{k + 1}", label=f"matched MC, {MIXING_TEXT[m]}, L = {L:g} m", **style)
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
    fig.suptitle("Against the fill (questions iii and v); the smooth wall (question i) is not yet a grid axis")
    return fig
