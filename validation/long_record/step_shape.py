"""How a DEM particle makes its axial step, and what that does to RMSD(t) (issue 18, fill 0.26 gap).

Usage:
    python validation/long_record/step_shape.py TRAJ POINT MEASURED [SEGMENTS [AGAINST]] > step_shape_fill_FILL.txt

TRAJ: a DEM trajectory; POINT: its `rotdisp dem-analyse` point file (the fitted surface, RMSD and its s.e.);
MEASURED: the measured Monte Carlo's point file of that DEM point (validation/long_record/long_record.py writes
all three; the default run's results/ hold them for two segments). SEGMENTS: the record's segments (8 for the
long records, 2 for the default). AGAINST: a DEM point file of a longer record of the same point (its first segments
are TRAJ's), whose RMSD and s.e. every curve is then judged against. Run from the folder the landing table's path in
MEASURED is relative to (the default run's: the folder holding results/). Exploratory: not part of the workflow.

The Monte Carlo is a renewal process of cycles: a particle's z is constant on its rigid arc and jumps by the whole
step dz_k at the middle of its time in the layer. This script cuts the DEM's record into the same cycles
(rotdisp.dem.cycles: crossing to crossing of the ray into the bed) and measures:

1. the intra-cycle motion: when, between its crossings, a particle makes its step (per cycle the 10 %-90 % rise
   time of (z - z_k) / dz_k, |dz_k| > 1 mm; the profile of the step over the cycle's phase);
2. RMSD(t) of three versions of the DEM's own record, with the analysis's windows (rotdisp.dem.rmsd.segment_rmsd):
   the raw z; the step function z_k + dz_k [t >= h_k] (h_k the first frame by which half of the step is made),
   which is the renewal model's picture of the same cycles; and a uniform ramp of width w = median rise / 0.8
   (the width whose 10 %-90 % rise is the measured one) centred on h_k;
3. the measured Monte Carlo (validation/cycles/variants.py's loop, the point's landing table, t_x line and
   stationary start) with, one by one, what the cycles measure: the step line dz = c0 + c1 L with its spread
   (instead of Eq. 7 and the horizontal drum's sigma), the timing (the t_x residual's regression kappa on the step
   residual and the rest as independent noise, validation/cycles/coupling.py), the ramp of width w, and the
   equilibrium renewal start (variants.py's start 2: a cycle drawn by its length, the particle anywhere in it).
None of these is fitted to the RMSD. Each curve is set against the raw DEM: RMSD at 0.72, 2.88, 5.04, 10.08 and
20.16 s, the share of the window inside +-2 s.e., the RMS relative deviation (validation/cycles/inputs.agreement)
and the oscillation period (rotdisp.cube.oscillation).
"""

import math
import sys
from pathlib import Path

import numpy as np
import xarray as xr

from rotdisp.cube.oscillation import oscillation_period
from rotdisp.dem.cycles import cycles
from rotdisp.dem.rmsd import segment_rmsd
from rotdisp.montecarlo.landing import read_landing_cdf

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "validation" / "cycles"))
from inputs import agreement, point_surface, timing_regression  # noqa: E402
from variants import rmsd  # noqa: E402

#: the default's analysis windows (config.yaml dem.analysis) and lag interval (time.dt_out) [s]
SEGMENT, ORIGIN_STEP, DT_OUT = 20.16, 1.44, 0.12
#: the lags printed [s]
AT = (0.72, 2.88, 5.04, 10.08, 20.16)
#: a cycle's rise time is measured where its step is larger than this [m]
RISE_MIN_STEP = 1e-3
#: Monte Carlo particles per curve
PARTICLES = 100_000


def versions(traj: xr.Dataset, cyc: xr.Dataset):
    """The step-function and ramp versions of the record's z (frames x particles), the per-cycle rise times [s]
    and the profile of the step over the cycle's phase (20 bins; least squares over the cycles)."""
    t = traj.time.values
    z = traj.z.values.astype(np.float64)
    pid, start, dt, dz = (cyc[v].values for v in ("particle", "t_start", "dt", "dz"))
    step, halves, rise = z.copy(), [], []
    num, den = np.zeros(20), np.zeros(20)
    for i in range(z.shape[1]):
        sel = np.flatnonzero(pid == i)
        sel = sel[np.argsort(start[sel])]
        if not sel.size:
            continue
        zi, h = z[:, i], np.empty(sel.size)
        for k, c in enumerate(sel):
            a, b = np.searchsorted(t, start[c]), np.searchsorted(t, start[c] + dt[c])
            made = (zi[a:b] - np.interp(start[c], t, zi)) * (1.0 if dz[c] >= 0 else -1.0)
            half = np.flatnonzero(made >= 0.5 * abs(dz[c]))
            h[k] = t[a + half[0]] if half.size else start[c] + 0.5 * dt[c]
            phase = np.minimum(((t[a:b] - start[c]) / dt[c] * 20).astype(int), 19)
            np.add.at(num, phase, made * abs(dz[c]))
            np.add.at(den, phase, dz[c] ** 2)
            if abs(dz[c]) > RISE_MIN_STEP and made.size:
                frac = made / abs(dz[c])
                lo, hi = np.flatnonzero(frac >= 0.1), np.flatnonzero(frac >= 0.9)
                if lo.size and hi.size:
                    rise.append(t[a + hi[0]] - t[a + lo[0]])
        inside = (t >= start[sel[0]]) & (t <= start[sel[-1]] + dt[sel[-1]])
        z_k = np.interp(start[sel[0]], t, zi) + np.concatenate([[0.0], np.cumsum(dz[sel])])
        step[inside, i] = z_k[np.searchsorted(h, t[inside], side="right")]
        halves.append((i, sel, h, z_k, inside))
    rise = np.array(rise)
    width = float(np.median(rise)) / 0.8
    ramp = z.copy()
    for i, sel, h, z_k, inside in halves:
        k = np.clip(np.searchsorted(h, t[inside]), 0, h.size - 1)  # the nearest half-step at or after t
        prev = np.maximum(k - 1, 0)
        use_prev = (k > 0) & (t[inside] - h[prev] < h[k] - t[inside])
        k = np.where(use_prev, prev, k)
        ramp[inside, i] = z_k[k] + dz[sel][k] * np.clip((t[inside] - h[k]) / width + 0.5, 0.0, 1.0)
    return step, ramp, rise, width, num / np.maximum(den, 1e-300)


def curve(traj: xr.Dataset, z: np.ndarray, segments: int) -> np.ndarray:
    ds = traj.copy()
    ds["z"] = (("time", "particle"), z)
    return segment_rmsd(ds, segment=SEGMENT, segments=segments, origin_step=ORIGIN_STEP, dt_out=DT_OUT).rmsd.values


def main(traj_path: str, point_path: str, measured_path: str, segments: str = "8", against: str | None = None) -> None:
    segments = int(segments)
    traj = xr.open_dataset(traj_path).load()
    surface = point_surface(point_path, float(traj.attrs["beta"]))
    with xr.open_dataset(point_path) as point:
        t, dem, err = point.t.values, point.rmsd.values, point.rmsd_se.values
        dem_mean = point.mean_dz.values
        fill, rps = float(point.attrs["fill"]), float(point.attrs["rps"])
    with xr.open_dataset(measured_path) as m:
        a = dict(m.attrs)
    raw = dem
    if against is not None:
        with xr.open_dataset(against) as long:
            t, dem, err = long.t.values, long.rmsd.values, long.rmsd_se.values
            long_mean = long.mean_dz.values
    cyc = cycles(traj, surface)
    L, dz, tx = (cyc.w1 + cyc.w2).values, cyc.dz.values, cyc.t_x.values
    print(f"# python validation/long_record/step_shape.py {' '.join(sys.argv[1:])}")
    print(f"fill {fill:g} (requested {traj.attrs['fill']:g}), {cyc.sizes['cycle']} cycles, {segments} segments")

    (c0, c1), *_ = np.linalg.lstsq(np.c_[np.ones_like(L), L], dz, rcond=None)
    res = dz - c0 - c1 * L
    spread = math.sqrt(np.sum(res**2) / np.sum(L**2))
    rt = tx - a["transit_t0"] - a["transit_slope"] * L
    kappa, noise = timing_regression(res, rt)
    print(
        f"step: Eq. 7 tan alpha {a['tan_alpha']:.4f} with the horizontal drum's sigma {a['sigma']:.4f}; the cycles' "
        f"line dz = {c0 * 1e3:.2f} mm + {c1:.4f} L, spread {spread:.4f}; E[dz^2] {np.mean(dz**2) * 1e6:.0f} mm^2"
    )
    print(
        f"timing: t_x = {a['transit_t0']:.3f} s + {a['transit_slope']:.2f} s/m L, residual sd {np.std(rt):.3f} s, "
        f"kappa {kappa:.1f} s/m on the step residual, independent noise {noise:.3f} s"
    )

    step, ramp, rise, width, profile = versions(traj, cyc)
    e = step - traj.z.values
    print(
        f"intra-cycle motion: 10-90 % rise per cycle median {np.median(rise):.2f} s (quartiles "
        f"{np.percentile(rise, 25):.2f}, {np.percentile(rise, 75):.2f}; {rise.size} cycles with |dz| > 1 mm); "
        f"uniform ramp of the same rise w = {width:.2f} s; mean cycle {np.mean(cyc.dt.values):.2f} s"
    )
    print("  share of the step made, by phase of the cycle (20 bins, crossing to crossing):")
    print("  " + " ".join(f"{p:.2f}" for p in profile))
    print(
        f"  step function - raw z: mean square {np.mean(e**2) * 1e6:.1f} mm^2; "
        f"{np.mean(np.abs(e) > 1e-3) * 100:.0f} % of particle-frames more than 1 mm apart"
    )

    cdf = read_landing_cdf(a["landing_table"], a["landing_variable"])
    seed = int(a["seed"])
    n_t = t.size

    def mc(**kw):
        return rmsd(a, PARTICLES, seed, n_t, cdf, **kw)

    line = {"c0": c0, "c1": c1, "sigma": spread}
    timing = {"kappa": kappa, "noise": noise}
    rows = (
        (f"DEM, raw z ({segments} segments)", (raw, dem_mean)),
        ("DEM, step function", (curve(traj, step, segments), dem_mean)),
        (f"DEM, ramp {width:.2f} s", (curve(traj, ramp, segments), dem_mean)),
        ("MC as the workflow's (Eq. 7, sigma h)", mc()),
        ("MC, step line", mc(**line)),
        ("MC, step line + timing", mc(**line, **timing)),
        (f"MC, step line + timing + ramp {width:.2f} s", mc(**line, **timing, width=width)),
        (f"MC, Eq. 7 + ramp {width:.2f} s", mc(width=width)),
        ("MC, step line + timing, renewal start", mc(**line, **timing, start=2)),
        ("MC, step line + timing + ramp, renewal start", mc(**line, **timing, width=width, start=2)),
        ("MC, step line + ramp, renewal start", mc(**line, width=width, start=2)),
    )
    judge = f"the DEM point {against}" if against else "the raw DEM"
    lags = ", ".join(f"{s:g}" for s in AT)
    print(f"RMSD [mm^2] at {lags} s; share inside +-2 s.e. of {judge}; RMS deviation; period; mean dz at 20.16 s [mm]")
    if against:
        rows = ((f"DEM, {against}", (dem, long_mean)),) + rows
    for label, (y, mean) in rows:
        band, rms = agreement(t, y, dem, err)
        at = " ".join(f"{np.interp(s, t, y) * 1e6:7.1f}" for s in AT)
        period, drift = oscillation_period(t, y, rps), np.interp(AT[-1], t, mean) * 1e3
        print(f"  {label:44s} {at}   band {band:.3f}   RMS {rms:.3f}   {period:.2f} s   {drift:6.1f}")


if __name__ == "__main__":
    main(*sys.argv[1:])
