"""The numbers of the study's Monte Carlo part (docs/study.md), from its cube.

Run the study's Monte Carlo (no DEM) in a directory of its own, then this script on its cube:

    snakemake -j2 --configfile config.yaml config_study.yaml --config 'models=[mc]'
    .venv/bin/python validation/study_mc.py results/rmsd.nc > validation/study_mc/numbers.txt

It prints, at gamma = 28 degree (errors: one standard error, the two sigma runs' errors taken as
independent, which overstates them: the runs share their seeds):

- question (iv): the geometric share RMSD(t_end; sigma 0) / RMSD(t_end; sigma) of every fill, beta
  and mixing hypothesis, and the share D_ax(sigma 0) / D_ax(sigma) of the longest kiln with the
  renewal-reward closed form of perfect mixing (``d_ax_renewal_mc``);
- question (iii): Eq. 12's scaled RMSD at t_end, its mean over beta and gamma and its relative
  spread, per fill and mixing hypothesis (sigma 0), and Pe of the 5 m kiln per fill;
- question (v): the ripple of RMSD(t) (sigma 0, beta 7.5): its period
  (:func:`rotdisp.cube.oscillation.oscillation_period`) and its amplitude in the first and the last
  two revolutions of the record (the RMS residual about a least-squares quadratic over each window),
  whose ratio is 1 for an undamped ripple and 0 for one that has died out.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import xarray as xr

from rotdisp.cube import scaled_rmsd
from rotdisp.cube.oscillation import oscillation_period

GAMMA = 28.0
BETA = 7.5
#: window of the ripple's amplitude [revolutions]
WINDOW_REV = 2.0


def ratio(a, sa, b, sb) -> tuple[float, float]:
    """a / b and its standard error (independent errors)."""
    r = a / b
    return r, abs(r) * math.hypot(sa / a, sb / b)


def ripple(t: np.ndarray, y: np.ndarray) -> float:
    """RMS residual of ``y`` about its least-squares quadratic in ``t`` [units of y]."""
    coef = np.polyfit(t, y, 2)
    return float(np.sqrt(np.mean((y - np.polyval(coef, t)) ** 2)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cube", help="the study's cube (results/rmsd.nc)")
    args = ap.parse_args()
    with xr.open_dataset(args.cube) as c:
        c = c.load()
    sigma = float(max(c["sigma"].values))
    t = c["t"].values
    rps = float(c.attrs["rps"])
    print(f"cube {args.cube}: rotdisp {c.attrs.get('rotdisp_version')}, gamma = {GAMMA:g} deg, sigma = {sigma:g}")
    print(f"N = {int(c.attrs['particles_mc'])} (RMSD), {int(c.attrs['particles_rtd'])} (kilns); t_end = {t[-1]:g} s")

    print("\n(iv) geometric share of RMSD(t_end): RMSD(sigma 0) / RMSD(sigma)")
    for m in c["mixing"].values:
        for f in c["fill"].values:
            cells = []
            for b in c["beta"].values:
                at = dict(fill=f, beta=b, gamma=GAMMA, mixing=m)
                a, b_ = (c["rmsd_mc"].sel(at | {"sigma": s}).values[-1] for s in (0.0, sigma))
                sa, sb = (c["rmsd_se_mc"].sel(at | {"sigma": s}).values[-1] for s in (0.0, sigma))
                r, e = ratio(a, sa, b_, sb)
                cells.append(f"beta {b:g}: {r:.3f} +- {e:.3f}")
            print(f"  {m:8s} fill {f:<5g} " + "; ".join(cells))

    longest = float(c["kiln_length"].values[-1])
    print(f"\n(iv) geometric share of D_ax, L_k = {longest:g} m: D_ax(sigma 0) / D_ax(sigma) [closed form]")
    for m in c["mixing"].values:
        for f in c["fill"].values:
            cells = []
            for b in c["beta"].values:
                at = dict(fill=f, beta=b, gamma=GAMMA, mixing=m)
                k = dict(kiln_length=longest)
                d = [float(c["d_ax_mc"].sel(at | k | {"sigma": s})) for s in (0.0, sigma)]
                e = [float(c["d_ax_se_mc"].sel(at | k | {"sigma": s})) for s in (0.0, sigma)]
                r, se = ratio(d[0], e[0], d[1], e[1])
                closed = [float(c["d_ax_renewal_mc"].sel(at | {"sigma": s})) for s in (0.0, sigma)]
                text = f" [{closed[0] / closed[1]:.3f}]" if all(np.isfinite(closed)) else ""
                cells.append(f"beta {b:g}: {r:.2f} +- {se:.2f}{text}")
            print(f"  {m:8s} fill {f:<5g} " + "; ".join(cells))

    print("\n(iii) Eq. 12: RMSD(t_end) / (tan^2 alpha R^2) at sigma 0, mean over beta and gamma (relative spread)")
    scaled = scaled_rmsd(c)
    for m in c["mixing"].values:
        cells = []
        for f in c["fill"].values:
            v = scaled.sel(fill=f, mixing=m, sigma=0.0).values[..., -1].ravel()
            cells.append(f"fill {f:g}: {v.mean():.4g} ({v.std() / v.mean():.2%})")
        print(f"  {m:8s} " + "; ".join(cells))
    print(f"\n(iii) Pe of the 5 m kiln at beta {BETA:g}: perfect mixing, no mixing (sigma 0 / {sigma:g})")
    for f in c["fill"].values:
        cells = []
        for m in c["mixing"].values:
            for s in (0.0, sigma):
                at = dict(fill=f, beta=BETA, gamma=GAMMA, mixing=m, sigma=s, kiln_length=5.0)
                cells.append(
                    f"{m} {s:g}: {float(c['peclet_mc'].sel(at)):.3g} +- {float(c['peclet_se_mc'].sel(at)):.2g}"
                )
        print(f"  fill {f:<5g} " + "; ".join(cells))

    window = WINDOW_REV / rps
    first, last = t <= window, t >= t[-1] - window
    print(f"\n(v) the ripple of RMSD(t), beta {BETA:g}, sigma 0: period [s, revolutions] and its amplitude")
    print(f"    (RMS about a quadratic) in the first and last {WINDOW_REV:g} revolutions [m^2], and last / first")
    for m in c["mixing"].values:
        for f in c["fill"].values:
            y = c["rmsd_mc"].sel(fill=f, beta=BETA, gamma=GAMMA, mixing=m, sigma=0.0).values
            p = oscillation_period(t, y, rps)
            a0, a1 = ripple(t[first], y[first]), ripple(t[last], y[last])
            print(
                f"  {m:8s} fill {f:<5g} period {p:.3f} s = {p * rps:.3f} rev; amplitude {a0:.3g} -> {a1:.3g}, "
                f"ratio {a1 / a0:.3f}"
            )


if __name__ == "__main__":
    main()
