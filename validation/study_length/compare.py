"""Question (ii) of the study (docs/study.md): L-independence at other fills, the 21 mm cell against 12 mm.

Usage:
    python validation/study_fills/fill_numbers.py RESULTS_21 0.021 > validation/study_length/numbers_21mm.txt
    python validation/study_length/compare.py validation/study_fills/numbers.txt \\
        validation/study_length/numbers_21mm.txt RESULTS_21 > validation/study_length/numbers.txt

RESULTS_21: the results/ of the default config with the DEM in the 21 mm cell at the fills asked, e.g.
    snakemake -j2 --config 'dem={grid: {fill: [0.5, 0.15], beta: [7.5], length: [0.021]}}'
The two numbers files are fill_numbers.py's, one per cell (the 12 mm cell's is question (iii)'s run). Printed
per fill found in both: each quantity in both cells, and where both have a standard error (sigma_cal, the
RMSD at 5, 10 and 20 s) the difference in units of the combined error, z = (x21 - x12) / sqrt(e21^2 + e12^2)
(|z| < 2: no difference at two standard errors); and the DEM's own split of question (iv): the horizontal
drum's RMSD (collisional alone: no geometric step there) over the inclined drum's at 20 s; and for question
(v) the curvature of the trend under the ripple (rotdisp.cube.oscillation.trend) of the DEM and of the matched
and measured Monte Carlo in the 21 mm cell. Also writes
length_rmsd.png beside the output: the 21 mm cell's RMSD(t) (+-2 s.e.) with the 12 mm cell's at 5, 10, 20 s.
"""

import math
import re
import sys
from pathlib import Path

import numpy as np
import xarray as xr

from rotdisp.cube.oscillation import rmsd_periods, trend

NUMBER = r"([-+0-9.eE]+)"
PM = rf"{NUMBER} \+- {NUMBER}"
#: the quantities of a fill_numbers.py block: name -> regular expression of its value (and error)
FIELDS = {
    "gamma": rf"gamma {NUMBER} deg \(horizontal {NUMBER}\)",
    "sigma_cal": rf"sigma_cal {PM}",
    "corr": rf"corr\(w1, w2\) {NUMBER}",
    "one_minus_p_fit": rf"1 - p_fit {PM}",
    "delta_0": rf"delta_0 {NUMBER} mm",
    "u_s": rf"u_s {NUMBER} m/s",
    "velocity_ratio": rf"v_ax / closed form {NUMBER}",
    "rmsd": rf"\n   DEM RMSD at [^:]*: {PM} / {PM} / {PM}",
    "rmsd_horizontal": rf"horizontal DEM RMSD at [^:]*: {PM} / {PM} / {PM}",
    "period": rf"ripple period: DEM {NUMBER} s, perfect mixing {NUMBER} s, measured MC {NUMBER} s",
    "amplitude": rf"amplitude: DEM {NUMBER}, perfect mixing {NUMBER}",
}
TIMES = (5.04, 10.08, 20.16)


def read_numbers(path: Path) -> dict[float, dict[str, tuple[float, ...]]]:
    """fill -> quantity -> its numbers, from a fill_numbers.py output (a missing line: absent)."""
    text = path.read_text()
    blocks = re.split(r"^fill ", text, flags=re.M)[1:]
    out = {}
    for block in blocks:
        fill = float(block.split()[0])
        block = "\n" + block
        out[fill] = {k: tuple(map(float, m.groups())) for k, rx in FIELDS.items() if (m := re.search(rx, block))}
    return out


def z(a: tuple[float, float], b: tuple[float, float]) -> float:
    """(b - a) in units of the combined standard error."""
    return (b[0] - a[0]) / math.hypot(a[1], b[1])


def draw(cube: xr.Dataset, small: dict, fills: list[float], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(fills), figsize=(5 * len(fills), 3.8), constrained_layout=True, squeeze=False)
    for ax, fill in zip(axes[0], fills, strict=True):
        d = cube.sel(fill=fill, beta=7.5, length=0.021)
        ok = np.isfinite(d.rmsd_dem.values)
        t, r, e = d.t.values[ok], d.rmsd_dem.values[ok] * 1e6, d.rmsd_dem_err.values[ok] * 1e6
        ax.plot(t, r, color="C0", label="DEM, L = 21 mm")
        ax.fill_between(t, r - 2 * e, r + 2 * e, color="C0", alpha=0.25, lw=0)
        rm = small[fill]["rmsd"]
        ax.errorbar(
            TIMES,
            rm[0::2],
            yerr=[2 * x for x in rm[1::2]],
            fmt="s",
            color="C3",
            capsize=3,
            label="DEM, L = 12 mm (+-2 s.e.)",
        )
        ax.set(title=f"fill {fill:g}, beta 7.5 degree", xlabel="t [s]", ylabel="RMSD [mm$^2$]")
        ax.legend(loc="upper left", fontsize=8)
    fig.savefig(out, dpi=120)


def curvature(cube: xr.Dataset, fill: float) -> dict[str, float]:
    """c2 T / c1 of the trend under the ripple (rotdisp.cube.oscillation.trend, each curve at its own
    period) over the DEM's window T, at beta 7.5 in the 21 mm cell: > 0 faster than linear."""
    periods = rmsd_periods(cube).sel(fill=fill, beta=7.5, length=0.021)
    d = cube.sel(fill=fill, beta=7.5, length=0.021)
    window = d.rmsd_dem.notnull()
    curves = {
        "dem": d.rmsd_dem,
        "mc_perfect": d.rmsd_mc_matched.sel(mixing="perfect"),
        "mc_none": d.rmsd_mc_matched.sel(mixing="none"),
        "mc_measured": d.rmsd_mc_measured,
    }
    out = {}
    for name, y in curves.items():
        y = y.where(window, drop=True)
        _, c1, c2 = trend(y.t.values, y.values, float(periods[f"period_{name}"]))
        out[name] = c2 * float(y.t.max()) / c1
    return out


def main(numbers_12: Path, numbers_21: Path, results_21: Path) -> None:
    small, large = read_numbers(numbers_12), read_numbers(numbers_21)
    fills = sorted(set(small) & set(large))
    with xr.open_dataset(results_21 / "rmsd.nc") as cube:
        if "rougheners" in cube.dims:
            cube = cube.squeeze("rougheners", drop=True)
        cube = cube.load()
    for fill in fills:
        a, b = small[fill], large[fill]
        print(f"fill {fill:g}: 12 mm -> 21 mm")
        print(
            f"   gamma (beta 7.5 / 0) {a['gamma'][0]:.2f} / {a['gamma'][1]:.2f} -> "
            f"{b['gamma'][0]:.2f} / {b['gamma'][1]:.2f} deg"
        )
        print(
            f"   sigma_cal {a['sigma_cal'][0]:.4f} +- {a['sigma_cal'][1]:.4f} -> {b['sigma_cal'][0]:.4f} +- "
            f"{b['sigma_cal'][1]:.4f} (z = {z(a['sigma_cal'], b['sigma_cal']):+.1f})"
        )
        for i, t in enumerate(TIMES):
            x, y = a["rmsd"][2 * i : 2 * i + 2], b["rmsd"][2 * i : 2 * i + 2]
            print(f"   RMSD({t:g} s) {x[0]:.1f} +- {x[1]:.1f} -> {y[0]:.1f} +- {y[1]:.1f} mm^2 (z = {z(x, y):+.1f})")
        for key, label in (
            ("corr", "corr(w1, w2)"),
            ("delta_0", "delta_0 [mm]"),
            ("u_s", "u_s [m/s]"),
            ("velocity_ratio", "v_ax / closed form"),
        ):
            print(f"   {label} {a[key][0]:g} -> {b[key][0]:g}")
        print(
            f"   1 - p_fit {a['one_minus_p_fit'][0]:.2f} +- {a['one_minus_p_fit'][1]:.2f} -> "
            f"{b['one_minus_p_fit'][0]:.2f} +- {b['one_minus_p_fit'][1]:.2f}"
        )
        print(
            f"   ripple period DEM {a['period'][0]:.2f} -> {b['period'][0]:.2f} s (perfect mixing "
            f"{a['period'][1]:.2f} -> {b['period'][1]:.2f} s); amplitude DEM {a['amplitude'][0]:.3f} -> "
            f"{b['amplitude'][0]:.3f}"
        )
        if "rmsd_horizontal" in b:
            h, r = b["rmsd_horizontal"][4:6], b["rmsd"][4:6]
            share = h[0] / r[0]
            err = share * math.hypot(h[1] / h[0], r[1] / r[0])
            print(
                f"   (iv) the DEM's collisional share at 20.16 s (horizontal / inclined RMSD, 21 mm): "
                f"{share:.2f} +- {err:.2f}"
            )
        k = curvature(cube, fill)
        print(
            "   (v) the trend's curvature c2 T / c1 under the ripple (21 mm; > 0 faster than linear): DEM "
            f"{k['dem']:+.2f}, perfect mixing {k['mc_perfect']:+.2f}, no mixing {k['mc_none']:+.2f}, measured MC "
            f"{k['mc_measured']:+.2f}"
        )
    draw(cube, small, fills, Path(__file__).with_name("length_rmsd.png"))


if __name__ == "__main__":
    main(*(Path(a) for a in sys.argv[1:4]))
