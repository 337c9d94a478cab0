r"""The DEM's flowing layer in the cube (issue 18): passages, the velocity profile, the bulk-velocity budget.

The quantities are measured by :mod:`rotdisp.dem.passages` (symbols and the layer criterion there)
and gathered on the DEM's axes (fill, beta, length). Figures return a ``matplotlib.figure.Figure``
on the Agg canvas, registered in :data:`rotdisp.cube.registry.FIGURES`:

- :func:`passages`       per DEM point at beta: the joint density of (w1/W, w2/W) with the Monte Carlo's
  two hypotheses (perfect mixing: w2 independent of w1, density 2 w2 / W^2, mean 2 W / 3; no mixing:
  w2 = w1) and the measured E[w2 | w1]; the conditional density of w2/W in three bands of w1/W
  against 2 w2 / W^2; t_s against w1 + w2 with the fitted law; the mean dz against (w1 + w2) tan alpha
  with the geometric model's 1:1 line.
- :func:`layer_profile`  per DEM point at beta: the mean velocity along the surface against depth on the
  normal through the axis, with rigid rotation, u_s, delta_0 and the shear rate.

A point whose trajectory holds no velocities (``rotdisp dem --record velocities`` not given) has NaN
there: its panel says so instead of failing.

Bulk velocity (:func:`bulk_velocity_budget`)
--------------------------------------------
The closed form (:func:`rotdisp.montecarlo.theory.bulk_velocity`) is the product of three factors,

    v = nu_cf x tan(alpha) x <L>_cf,   nu_cf = n W^2 / (fill R^2),   <L>_cf = 4 W / 3,

the avalanche rate per particle (:func:`rotdisp.montecarlo.theory.avalanche_rate`), the axial step per
unit chord (Eq. 7) and the mean chord w1 + w2 of perfect mixing (w1 and w2 both of mean 2 W / 3), with W
the flat-surface half-chord at the measured fill. The passages carry nu x <dz> = nu x (<dz>/<L>) x <L>;
the ratios of the measured factors to the closed form's say which effect makes the DEM's flux differ
(a higher passage rate: more particles cross the layer per turn, e.g. a dilated layer; a longer mean
chord: the effective chord; a larger step per chord: the path is not the line of steepest descent),
and ``creep_fraction`` how much of the bed's axial velocity moves outside the layer at all.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from rotdisp import geometry
from rotdisp.cube.dem_maps import MM_PER_M
from rotdisp.cube.dem_panels import DEM_COLOUR, dem_points_at, require, scale_text, value_at
from rotdisp.cube.figures import new_figure
from rotdisp.montecarlo.theory import avalanche_rate, bulk_velocity

#: w1/W bands of the conditional-density panel
W1_BANDS = ((0.2, 0.4), (0.5, 0.7), (0.8, 1.0))
#: the mean landing half-chord of perfect mixing, E[w2] / W for the density 2 w2 / W^2
PERFECT_MEAN = 2.0 / 3.0
NO_DATA = "no flowing-layer data at this point:\nthe trajectory has no velocities\n(rotdisp dem --record velocities)"
LAYER_VARIABLES = ("landing_joint_density", "landing_density", "transit_time_binned_dem", "passage_dz_binned_dem")


def _no_data(ax, text: str = NO_DATA) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, fontsize="small")
    ax.set_xticks([])
    ax.set_yticks([])


def _titled(fig, what: str, beta: float, cube: xr.Dataset, points):
    """``fig`` with the title ``what`` at ``beta`` [degree] and the DEM's scale."""
    fig.suptitle(f"{what}, DEM, beta = {beta:g} deg\n{scale_text(cube, points)}", fontsize="medium")
    return fig


def _point_title(fill: float, length: float, lengths: int) -> str:
    return f"fill = {fill:g}" + (f", L = {length:g} m" if lengths > 1 else "")


def passages(cube: xr.Dataset, *, beta: float):
    """Passages through the flowing layer at ``beta`` [degree], one column per DEM point (module docstring)."""
    require(cube, "passages", (*LAYER_VARIABLES, "landing_mean_dem", "transit_t0_dem", "gamma_dem", "half_chord_dem"))
    points = dem_points_at(cube, beta, "passages")
    n_l = len({L for _, L in points})
    fig, axes = new_figure(4, len(points))
    for col, (fill, L) in enumerate(points):
        sel = dict(fill=fill, beta=beta, length=L)
        pt = cube.sel(sel)
        density, cond, ts, dz = (axes[r, col] for r in range(4))
        title = _point_title(fill, L, n_l)
        if not np.isfinite(pt["landing_joint_density"].values).any():
            for ax in axes[:, col]:
                _no_data(ax)
            density.set_title(title)
            continue
        W = float(pt["half_chord_dem"])
        w1, w2 = pt["w1_frac"].values, pt["w2_frac"].values
        edges = np.linspace(0.0, 1.0, w1.size + 1)
        mesh = density.pcolormesh(edges, edges, pt["landing_joint_density"].values.T, cmap="viridis", shading="flat")
        fig.colorbar(mesh, ax=density, label="joint density of (w1/W, w2/W)")
        density.plot([0, 1], [0, 1], color="w", linestyle="--", label="no mixing: w2 = w1")
        density.axhline(PERFECT_MEAN, color="C1", linestyle=":", label="perfect mixing: mean 2W/3")
        density.plot(w1, pt["landing_mean_dem"].values, "o", color="C3", markersize=3, label="DEM: E[w2 | w1]")
        density.set_xlabel("entry w1 / W")
        density.set_ylabel("landing w2 / W")
        density.legend(loc="lower right", fontsize="x-small")
        corr = value_at(cube, "passage_corr_dem", **sel)
        n = value_at(cube, "passages_dem", **sel)
        density.set_title(f"{title}: corr(w1, w2) = {corr:.2f}, {n:.0f} passages", fontsize="small")

        grid = np.linspace(0.0, 1.0, 50)
        cond.plot(grid, 2.0 * grid, color="C1", linestyle=":", label="perfect mixing: 2 w2 / W$^2$ (x W)")
        for k, (lo, hi) in enumerate(W1_BANDS):
            rows = (w1 >= lo) & (w1 < hi)
            weights = pt["landing_joint_density"].values[rows].sum(axis=1)
            if weights.sum() > 0:
                mean_rows = (pt["landing_density"].values[rows] * weights[:, None]).sum(axis=0) / weights.sum()
                cond.step(w2, mean_rows, where="mid", color=f"C{k + 4}", label=f"DEM, w1/W in [{lo:g}, {hi:g})")
                cond.axvline(0.5 * (lo + hi), color=f"C{k + 4}", linestyle="--", linewidth=0.7)
        cond.set_xlabel("landing w2 / W (dashed: w1 of the band, no mixing)")
        cond.set_ylabel("density of w2 / W given w1 / W")
        cond.legend(loc="upper left", fontsize="x-small")

        chord = pt["chord_frac"].values * W * MM_PER_M
        t0, slope = value_at(cube, "transit_t0_dem", **sel), value_at(cube, "transit_slope_dem", **sel)
        t0_e, slope_e = value_at(cube, "transit_t0_err_dem", **sel), value_at(cube, "transit_slope_err_dem", **sel)
        ts.plot(chord, pt["transit_time_binned_dem"].values, "o", color=DEM_COLOUR, label="DEM, binned mean")
        ts.plot(
            chord,
            t0 + slope * chord / MM_PER_M,
            color="C1",
            label=f"t_s = {t0:.3f}({t0_e:.3f}) s + {slope:.2f}({slope_e:.2f}) s/m (w1 + w2)",
        )
        ts.set_xlabel("w1 + w2 (mm)")
        ts.set_ylabel("time in the layer t_s (s)")
        ts.legend(loc="upper left", fontsize="x-small")

        tan_a = geometry.tan_alpha(beta, value_at(cube, "gamma_dem", **sel))
        model = chord * tan_a
        dz.plot(model, pt["passage_dz_binned_dem"].values * MM_PER_M, "o", color=DEM_COLOUR, label="DEM, binned mean")
        dz.plot(model, model, color="C1", label="geometric model: dz = (w1 + w2) tan alpha")
        m = value_at(cube, "passage_slope_dem", **sel)
        dz.plot(model, chord * m, color="C2", linestyle="--", label=f"DEM fit: dz = {m:.4f} (w1 + w2)")
        sig, sig_e = value_at(cube, "sigma_passage_dem", **sel), value_at(cube, "sigma_passage_err_dem", **sel)
        note = f"sigma from passages = {sig:.4f} +- {sig_e:.4f}"
        if "sigma_cal" in cube:
            note += f"\nsigma_cal (horizontal drum) = {value_at(cube, 'sigma_cal', fill=fill, length=L):.4f}"
        dz.text(0.97, 0.03, note, ha="right", va="bottom", transform=dz.transAxes, fontsize="x-small")
        dz.set_xlabel("(w1 + w2) tan alpha (mm), alpha at gamma_dem")
        dz.set_ylabel("axial step dz (mm)")
        dz.legend(loc="upper left", fontsize="x-small")
    return _titled(fig, "Passages through the flowing layer", beta, cube, points)


def layer_profile(cube: xr.Dataset, *, beta: float):
    """The mean velocity profile of the flowing layer at ``beta`` [degree], one panel per DEM point."""
    require(
        cube,
        "layer_profile",
        ("velocity_profile_dem", "surface_velocity_dem", "layer_thickness_dem", "half_chord_dem", "fill_dem"),
        ("radius_dem", "rps_dem"),
    )
    points = dem_points_at(cube, beta, "layer_profile")
    n_l = len({L for _, L in points})
    radius, omega = float(cube.attrs["radius_dem"]), 2.0 * math.pi * float(cube.attrs["rps_dem"])
    fig, axes = new_figure(1, len(points))
    for ax, (fill, L) in zip(axes[0], points):
        sel = dict(fill=fill, beta=beta, length=L)
        u = cube["velocity_profile_dem"].sel(sel)
        ax.set_title(_point_title(fill, L, n_l))
        if not np.isfinite(u.values).any():
            _no_data(ax)
            continue
        depth = u["layer_depth"].values * MM_PER_M
        ax.plot(u.values * MM_PER_M, depth, "o-", color=DEM_COLOUR, markersize=3, label="DEM")
        W = value_at(cube, "half_chord_dem", **sel)
        s0 = math.copysign(math.sqrt(max(radius**2 - W**2, 0.0)), value_at(cube, "fill_dem", **sel) - 0.5)
        ax.plot(omega * (s0 - depth / MM_PER_M) * MM_PER_M, depth, color="0.5", linestyle=":", label="rigid rotation")
        u_s, delta0 = value_at(cube, "surface_velocity_dem", **sel), value_at(cube, "layer_thickness_dem", **sel)
        ax.axvline(0.0, color="0.3", linewidth=0.6)
        ax.axhline(0.0, color="C1", linestyle="--", label=f"free surface: u_s = {u_s * MM_PER_M:.1f} mm/s")
        if np.isfinite(delta0):
            shear = value_at(cube, "shear_rate_dem", **sel)
            ax.axhline(
                delta0 * MM_PER_M,
                color="C2",
                linestyle="--",
                label=f"delta_0 = {delta0 * MM_PER_M:.1f} mm, u_s / delta_0 = {shear:.1f} s$^{{-1}}$",
            )
        seen = depth[np.isfinite(u.values)]
        ax.set_ylim(seen.max() + 2.0, seen.min() - 2.0)
        ax.set_xlabel("velocity along the surface, downhill positive (mm s$^{-1}$)")
        ax.set_ylabel("depth below the free surface (mm)")
        ax.legend(loc="lower right", fontsize="x-small")
    return _titled(fig, "Velocity profile of the flowing layer", beta, cube, points)


def bulk_velocity_budget(cube: xr.Dataset) -> xr.Dataset:
    """The DEM's bulk axial velocity against the closed form, factor by factor (module docstring), on the
    DEM's axes: ``velocity_ratio`` (axial_velocity_dem / closed form), ``passage_ratio`` (the flux the
    passages carry / closed form) = ``rate_ratio`` x ``chord_ratio`` x ``slope_ratio``, and
    ``half_chord_ratio`` (the fitted surface's W / the flat one's at the measured fill) and
    ``creep_fraction`` (the share of the bed's axial velocity carried outside the layer) [1]. The fill
    of the closed form is min(fill_dem, 0.5) (the closed forms' range, as the matched Monte Carlo)."""
    need = ("axial_velocity_dem", "passage_velocity_dem", "entry_rate_dem", "passage_chord_dem", "passage_dz_dem")
    need += ("layer_fraction_dem", "bed_axial_velocity_dem")
    require(cube, "bulk_velocity_budget", (*need, "gamma_dem", "fill_dem", "half_chord_dem"), ("radius_dem", "rps_dem"))
    radius, rps = float(cube.attrs["radius_dem"]), float(cube.attrs["rps_dem"])
    fill = np.minimum(cube["fill_dem"], 0.5)
    beta = cube["beta"].broadcast_like(fill)
    shape = fill.shape

    def closed(f):
        out = np.full(shape, np.nan)
        for k in np.ndindex(shape):
            args = (float(fill.values[k]), float(beta.values[k]), float(cube["gamma_dem"].values[k]))
            if all(np.isfinite(args)) and args[0] > 0:
                out[k] = f(*args)
        return xr.DataArray(out, dims=fill.dims, coords=fill.coords)

    v_cf = closed(lambda f, b, g: bulk_velocity(f, b, g, radius, rps))
    rate_cf = closed(lambda f, b, g: avalanche_rate(f, radius, rps))
    w_cf = closed(lambda f, b, g: geometry.half_chord(geometry.depth_from_fill(f, radius), radius))
    tan_a = closed(lambda f, b, g: geometry.tan_alpha(b, g))
    with np.errstate(invalid="ignore", divide="ignore"):
        parts = {
            "velocity_ratio": (cube["axial_velocity_dem"] / v_cf, "DEM bulk axial velocity / the closed form"),
            "passage_ratio": (
                cube["passage_velocity_dem"] / v_cf,
                "axial velocity the passages carry / the closed form",
            ),
            "rate_ratio": (
                cube["entry_rate_dem"] / rate_cf,
                "entries per particle per second / n W^2 / (fill R^2)",
            ),
            "chord_ratio": (cube["passage_chord_dem"] / (4.0 * w_cf / 3.0), "mean w1 + w2 / (4 W / 3)"),
            "slope_ratio": (
                cube["passage_dz_dem"] / cube["passage_chord_dem"] / tan_a,
                "mean dz / mean (w1 + w2) / tan alpha (Eq. 6 at gamma_dem)",
            ),
            "half_chord_ratio": (
                cube["half_chord_dem"] / w_cf,
                "W of the fitted surface / W of the flat bed of that fill",
            ),
            "creep_fraction": (
                (1.0 - cube["layer_fraction_dem"]) * cube["bed_axial_velocity_dem"] / cube["axial_velocity_dem"],
                "share of the bed's axial velocity carried outside the flowing layer (creep)",
            ),
        }
    return xr.Dataset(
        {k: v.assign_attrs(units="1", long_name=ln) for k, (v, ln) in parts.items()},
        attrs={"comment": "passage_ratio = rate_ratio x chord_ratio x slope_ratio (rotdisp.cube.dem_layer)"},
    )
