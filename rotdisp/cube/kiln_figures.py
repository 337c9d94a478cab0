r"""Figures of the kiln's residence times in the cube (``rtd_mc``, ``peclet_mc``, ...; :mod:`rotdisp.montecarlo.rtd`).

- :func:`rtd`     E(theta), theta = t / t_p, of a pulse for every (mixing, sigma) of the grid at one
  (beta, gamma): one row per fill, one column per kiln length, each curve with its fitted axial
  dispersion model (open inlet, absorbing exit: the inverse Gaussian of the same mean and variance)
  dashed. The histogram is merged into wider bins where the panel's range holds many of them.
- :func:`peclet`  Pe = v L_k / D_ax against L_k: one row per fill, one column per mixing hypothesis,
  a line per (beta, sigma) at one gamma with +-2 standard errors; for perfect mixing the long-kiln
  limit of the renewal-reward closed form, Pe = v L_k / D_ax,inf (D_ax,inf = ``d_ax_renewal_mc``),
  dotted.
- :func:`dispersion_share`  the geometric share of RMSD(t) and of D_ax (paper question iv).

Where the cube has the DEM's points with their measured avalanche (``rtd_mc_measured``,
``peclet_mc_measured``, ...: the Monte Carlo with the DEM's landing table, time in the layer, gamma,
fill and sigma, :func:`rotdisp.sweep.calibrate.measured_residence`), :func:`rtd` and :func:`peclet`
draw them beside the two hypotheses, in black, at the DEM's (requested) fill and beta, one line
style per cell length; their t_p is that of their own gamma and fill.
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from rotdisp import paper
from rotdisp.cube.figures import BAND_SE, LINESTYLES, MIXING_TEXT, new_figure, select
from rotdisp.montecarlo.rtd import adm_rtd

#: bins a panel of :func:`rtd` shows at most across its range (narrower ones are merged)
PANEL_BINS = 80
#: the range of a panel: from this quantile of its earliest curve to 1 - it of its latest
PANEL_QUANTILE = 0.002


def _require(cube: xr.Dataset, *names: str) -> None:
    missing = [n for n in names if n not in cube]
    if missing:
        raise ValueError(
            f"variable(s) {missing} not in the cube (no residence times: the kiln block); it has "
            f"{sorted(cube.data_vars)}"
        )


def _mixings(cube: xr.Dataset) -> list[str]:
    order = list(MIXING_TEXT)
    return sorted(cube["mixing"].values.tolist(), key=lambda m: order.index(m) if m in order else len(order))


def _panel_range(curves: list[np.ndarray], theta: np.ndarray) -> tuple[float, float]:
    lo, hi = [], []
    for e in curves:
        c = np.cumsum(e)
        if c[-1] <= 0:
            continue
        c = c / c[-1]
        lo.append(theta[np.searchsorted(c, PANEL_QUANTILE)])
        hi.append(theta[min(np.searchsorted(c, 1.0 - PANEL_QUANTILE), theta.size - 1)])
    if not lo:
        return float(theta[0]), float(theta[-1])
    pad = 0.1 * (max(hi) - min(lo)) + (theta[1] - theta[0])
    return max(0.0, min(lo) - pad), min(float(theta[-1]), max(hi) + pad)


def _rebinned(theta: np.ndarray, e: np.ndarray, factor: int) -> tuple[np.ndarray, np.ndarray]:
    n = (theta.size // factor) * factor
    return theta[:n].reshape(-1, factor).mean(axis=1), e[:n].reshape(-1, factor).mean(axis=1)


def measured(cube: xr.Dataset, name: str, *, fill: float, beta: float) -> list[tuple[float, xr.DataArray]]:
    """``<name>_mc_measured`` of the DEM points at (fill, beta) as ``(cell length, values)`` pairs,
    those with data only; empty where the cube has no measured Monte Carlo there (module docstring)."""
    var = f"{name}_mc_measured"
    if var not in cube or fill not in cube[var]["fill"].values or beta not in cube[var]["beta"].values:
        return []
    at = cube[var].sel(fill=fill, beta=beta)
    return [(float(L), at.sel(length=L)) for L in at["length"].values if np.isfinite(at.sel(length=L)).any()]


def _adm_line(ax, lo, hi, length, mean, d_ax, t_p, color):
    """The fitted ADM of one curve, dashed, where the fit exists."""
    if np.isfinite(mean) and np.isfinite(d_ax) and d_ax > 0:
        fine = np.linspace(lo, hi, 400)
        ax.plot(fine, t_p * adm_rtd(fine * t_p, length, length / mean, d_ax), "--", color=color, linewidth=0.8)


def rtd(cube: xr.Dataset, *, beta: float, gamma: float) -> Figure:
    """E(theta) of every (mixing, sigma) at (beta, gamma) with its fitted ADM (module docstring)."""
    _require(cube, "rtd_mc", "mean_residence_mc", "d_ax_mc", "plug_time_mc")
    fills, lengths = cube["fill"].values, cube["kiln_length"].values
    fills = [f for f in fills if np.isfinite(select(cube["rtd_mc"], fill=f, beta=beta, gamma=gamma)).any()]
    theta = cube["theta"].values
    dtheta = float(theta[1] - theta[0]) if theta.size > 1 else 1.0
    fig, axes = new_figure(len(fills), len(lengths))
    sel = {"beta": beta, "gamma": gamma}
    combos = [(m, s) for m in _mixings(cube) for s in cube["sigma"].values]
    for row, fill in zip(axes, fills):
        dem = measured(cube, "rtd", fill=fill, beta=beta)
        for ax, length in zip(row, lengths):
            at = dict(sel, fill=fill, kiln_length=length)
            curves = [select(cube["rtd_mc"], **at, mixing=m, sigma=s).values for m, s in combos]
            dem_curves = [(L, e.sel(kiln_length=length).values) for L, e in dem]
            lo, hi = _panel_range(curves + [e for _, e in dem_curves], theta)
            factor = max(1, int((hi - lo) / dtheta / PANEL_BINS))
            for k, ((mixing, sigma), e) in enumerate(zip(combos, curves)):
                x, y = _rebinned(theta, e, factor)
                label = f"{MIXING_TEXT.get(mixing, mixing)}, sigma = {sigma:g}"
                (line,) = ax.step(x, y, where="mid", linewidth=1.0, color=f"C{k % 10}", label=label)
                point = dict(at, mixing=mixing, sigma=sigma)
                mean = float(select(cube["mean_residence_mc"], **point))
                d_ax = float(select(cube["d_ax_mc"], **point))
                t_p = float(select(cube["plug_time_mc"], **point))
                _adm_line(ax, lo, hi, length, mean, d_ax, t_p, line.get_color())
            for j, (L, e) in enumerate(dem_curves):
                x, y = _rebinned(theta, e, factor)
                style = LINESTYLES[j % len(LINESTYLES)]
                label = f"MC with the DEM's measured avalanche, L = {L:g} m"
                ax.step(x, y, where="mid", linewidth=1.2, color="k", linestyle=style, label=label)
                point = dict(fill=fill, beta=beta, length=L, kiln_length=length)
                mean, d_ax, t_p = (
                    float(cube[f"{v}_mc_measured"].sel(point)) for v in ("mean_residence", "d_ax", "plug_time")
                )
                _adm_line(ax, lo, hi, length, mean, d_ax, t_p, "k")
            ax.set_xlim(lo, hi)
            ax.set_xlabel("theta = t / t_p (1)")
            ax.set_ylabel("E(theta) (1)")
            ax.set_title(f"fill = {fill:g}, L_k = {length:g} m")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize="small", title="dashed: fitted ADM")
    n = cube.attrs.get("particles_rtd")
    fig.suptitle(
        f"Residence-time distributions of a pulse: beta = {beta:g} deg, gamma = {gamma:g} deg"
        + (f", N = {int(n)}" if n is not None else "")
    )
    return fig


def _pe_curve(ax, lengths, pe, se, color: str, j: int, marker: str, linewidth: float, label: str) -> None:
    """Pe against the kiln length with its +-BAND_SE standard-error bars, in line style ``j``."""
    ax.errorbar(
        lengths,
        pe,
        yerr=BAND_SE * se,
        color=color,
        linestyle=LINESTYLES[j % len(LINESTYLES)],
        marker=marker,
        markersize=3,
        linewidth=linewidth,
        capsize=2,
        label=label,
    )


def peclet(cube: xr.Dataset, *, gamma: float) -> Figure:
    """Pe against the kiln length for every (beta, sigma) at ``gamma`` (module docstring)."""
    _require(cube, "peclet_mc", "peclet_se_mc", "plug_time_mc", "d_ax_renewal_mc")
    fills, mixings = cube["fill"].values, _mixings(cube)
    fills = [f for f in fills if np.isfinite(cube["peclet_mc"].sel(fill=f)).any()]
    lengths = cube["kiln_length"].values
    betas = [b for b in cube["beta"].values if np.isfinite(cube["peclet_mc"].sel(beta=b)).any()]
    # the measured Monte Carlo at the DEM's inclinations (not its horizontal drum: no transport)
    dem_betas = [b for b in cube["beta"].values if b != paper.BETA_HORIZONTAL]
    fig, axes = new_figure(len(fills), len(mixings))
    for row, fill in zip(axes, fills):
        for ax, mixing in zip(row, mixings):
            for i, beta in enumerate(betas):
                for j, sigma in enumerate(cube["sigma"].values):
                    at = dict(fill=fill, beta=beta, gamma=gamma, mixing=mixing, sigma=sigma)
                    pe = select(cube["peclet_mc"], **at).values
                    se = select(cube["peclet_se_mc"], **at).values
                    _pe_curve(ax, lengths, pe, se, f"C{i % 10}", j, "o", 1.0, f"beta {beta:g} deg, sigma {sigma:g}")
                    d_inf = float(select(cube["d_ax_renewal_mc"], **at))
                    if np.isfinite(d_inf) and d_inf > 0:
                        v = lengths / select(cube["plug_time_mc"], **at).values
                        ax.plot(lengths, v * lengths / d_inf, ":", color=f"C{i % 10}", linewidth=1.0)
            dem = [(b, L, pe) for b in dem_betas for L, pe in measured(cube, "peclet", fill=fill, beta=b)]
            for j, (b, L, pe) in enumerate(dem):
                se = cube["peclet_se_mc_measured"].sel(fill=fill, beta=b, length=L).values
                label = f"MC with the DEM's measured avalanche, beta {b:g} deg, L = {L:g} m"
                _pe_curve(ax, lengths, pe.values, se, "k", j, "s", 1.2, label)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("kiln length L_k (m)")
            ax.set_ylabel("Pe = v L_k / D_ax (1)")
            ax.set_title(f"fill = {fill:g}, {MIXING_TEXT.get(mixing, mixing)}")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(
        handles, labels, loc="outside right upper", fontsize="small", title="dotted: long-kiln limit (renewal-reward)"
    )
    fig.suptitle(f"Peclet number of the fitted axial dispersion model, gamma = {gamma:g} deg")
    return fig


def dispersion_share(cube: xr.Dataset, *, beta: float, gamma: float, sigma: float) -> Figure:
    """Geometric against collisional dispersion: the geometric share X(sigma = 0) / X(sigma) of the
    RMSD(t) (left: every fill and mixing hypothesis at beta, gamma) and of D_ax (right: perfect
    mixing, the longest kiln, against beta for every fill and gamma; crosses, the renewal-reward
    long-kiln limit). The two parts add (Section 2: the a^2 and sigma^2 terms), so the collisional
    share is one minus it."""
    _require(cube, "rmsd_mc", "d_ax_mc", "d_ax_renewal_mc")
    fig, axes = new_figure(1, 2)
    left, right = axes[0]
    t = cube["t"].values
    for i, fill in enumerate(cube["fill"].values):
        for j, mixing in enumerate(_mixings(cube)):
            at = dict(fill=fill, beta=beta, gamma=gamma, mixing=mixing)
            geo = select(cube["rmsd_mc"], **at, sigma=0.0).values
            total = select(cube["rmsd_mc"], **at, sigma=sigma).values
            with np.errstate(invalid="ignore", divide="ignore"):
                share = np.where(total > 0, geo / total, np.nan)
            left.plot(
                t,
                share,
                color=f"C{i % 10}",
                linestyle=LINESTYLES[j % len(LINESTYLES)],
                linewidth=1.0,
                label=f"fill {fill:g}, {MIXING_TEXT.get(mixing, mixing)}",
            )
    left.set_ylim(0.0, 1.05)
    left.set_xlabel("t (s)")
    left.set_ylabel("RMSD(sigma = 0) / RMSD(sigma) (1)")
    left.set_title(f"RMSD(t), beta = {beta:g}, gamma = {gamma:g} deg", fontsize="medium")
    left.legend(fontsize="small")
    longest = cube["kiln_length"].values[-1]
    betas = [b for b in cube["beta"].values if np.isfinite(cube["d_ax_mc"].sel(beta=b)).any()]
    for i, fill in enumerate(cube["fill"].values):
        for j, g in enumerate(cube["gamma"].values):
            at = dict(fill=fill, gamma=g, mixing="perfect", kiln_length=longest)
            d0 = np.array([float(select(cube["d_ax_mc"], **at, beta=b, sigma=0.0)) for b in betas])
            d1 = np.array([float(select(cube["d_ax_mc"], **at, beta=b, sigma=sigma)) for b in betas])
            style = dict(color=f"C{i % 10}", linestyle=LINESTYLES[j % len(LINESTYLES)], linewidth=1.0)
            right.plot(betas, d0 / d1, marker="o", markersize=3, label=f"fill {fill:g}, gamma {g:g} deg", **style)
            at.pop("kiln_length")
            r0 = [float(select(cube["d_ax_renewal_mc"], **at, beta=b, sigma=0.0)) for b in betas]
            r1 = [float(select(cube["d_ax_renewal_mc"], **at, beta=b, sigma=sigma)) for b in betas]
            right.plot(betas, np.array(r0) / np.array(r1), "x", color=style["color"], markersize=6)
    right.set_ylim(0.0, 1.05)
    right.set_xlabel("beta (deg)")
    right.set_ylabel("D_ax(sigma = 0) / D_ax(sigma) (1)")
    right.set_title(f"D_ax, perfect mixing, L_k = {longest:g} m (x: long-kiln limit)", fontsize="medium")
    right.legend(fontsize="small")
    fig.suptitle(f"Geometric share of the dispersion at sigma = {sigma:g} (question iv); collisional = 1 - it")
    return fig
