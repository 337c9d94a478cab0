"""Where the measured Monte Carlo's surplus at fill 0.5 comes from: memory, step law, timing (issue 18).

Usage:
    python validation/cycles/memory.py RESULTS FILL LENGTH >> validation/cycles/memory.txt

RESULTS: a results/ directory with the DEM at (FILL, beta 7.5, LENGTH), its horizontal drum and the cube (the
default run's). Exploratory: not part of the workflow.

Why. The measured Monte Carlo (mixing "tabulated" with the cycles' table, t_x line and sigma) follows the DEM's
RMSD at fill 0.5 to about 10 s and then grows faster (docs/validation.md, "The cycles through the bed"). It
draws each landing point w_k+1 from the DEM's conditional density given w_k alone (a first-order Markov chain of
half-chords), steps tan(alpha) L + sigma L xi per chord L = w_k + w_k+1 and takes t_x = t_0 + b L beyond the
rigid half-arcs. Each of the three is checked here against every particle's sequence of cycles
(rotdisp.dem.cycles.cycles):

1. memory: corr(w_k, w_k+j) of the DEM against the chain on the same 20 x 20 bins (from its transition matrix
   P: pi, P^j and the bins' mean w), lags with at least MIN_PAIRS pairs (longer lags come only from particles
   that cycle fast: biased);
2. the step law: var of the sum of n consecutive steps, the DEM's against the Monte Carlo's law applied to the
   DEM's own chords;
3. step law and timing at fixed times: Var(Z(s + tau) - Z(s)) over particles, Z piecewise linear between a
   particle's crossings, averaged over origins s every 0.48 s, with the DEM's steps and times and with the Monte
   Carlo's step law and/or timing on the DEM's chords.
"""

import sys
from pathlib import Path

import numpy as np
import xarray as xr
from inputs import cycle_table

from rotdisp import geometry

BINS = 20
LAGS = 8
#: a lag, or a sum over n cycles, is shown only where at least this many pairs or particles have it
MIN_PAIRS = 500
#: lags tau of the fixed-time dispersion [s] and the spacing of its origins [s]
TAUS = (5.04, 10.08, 15.12, 20.16)
ORIGIN_STEP = 0.48


def sequences(table: xr.Dataset) -> list[dict[str, np.ndarray]]:
    """Each particle's cycles in time order: w1, w2, dz, dt, t_start and the chord L [m, s]."""
    order = np.lexsort((table.t_start.values, table.particle.values))
    p = table.particle.values[order]
    cols = {k: table[k].values[order] for k in ("w1", "w2", "dz", "dt", "t_start")}
    out = [{k: v[s] for k, v in cols.items()} for s in np.split(np.arange(p.size), np.flatnonzero(np.diff(p)) + 1)]
    for s in out:
        s["L"] = s["w1"] + s["w2"]
    return out


def pairs(seqs, key, lag):
    """(x_k, x_k+lag) of one particle's sequence, pooled over particles."""
    keep = [s[key] for s in seqs if s[key].size > lag]
    if not keep:
        return np.empty(0), np.empty(0)
    return np.concatenate([x[:-lag] for x in keep]), np.concatenate([x[lag:] for x in keep])


def chain(seqs, width):
    """The first-order chain of the binned (w_k, w_k+1): transition matrix, stationary law, bins' mean w."""
    w1 = np.concatenate([s["w1"] for s in seqs])
    w2 = np.concatenate([s["w2"] for s in seqs])
    b1, b2 = (np.minimum((w / width * BINS).astype(int), BINS - 1) for w in (w1, w2))
    counts = np.zeros((BINS, BINS))
    np.add.at(counts, (b1, b2), 1.0)
    rows = counts.sum(axis=1, keepdims=True)
    P = np.where(rows > 0, counts / np.maximum(rows, 1), 0.0)
    pi = counts.sum(axis=0) / counts.sum()
    mean_w = np.array([w2[b2 == k].mean() if np.any(b2 == k) else 0.0 for k in range(BINS)])
    return P, pi, mean_w


def chain_corr(P, pi, mean_w, lag):
    dev = mean_w - pi @ mean_w
    return float(pi @ (dev * (np.linalg.matrix_power(P, lag) @ dev)) / (pi @ dev**2))


def memory(seqs, width):
    P, pi, mean_w = chain(seqs, width)
    print("   lag   corr(w_k, w_k+j): DEM   first-order chain   corr(L_k, L_k+j) DEM   corr(dz_k, dz_k+j) DEM   pairs")
    for j in range(1, LAGS + 1):
        count = pairs(seqs, "w1", j)[0].size
        if count < MIN_PAIRS:
            break
        c = {k: np.corrcoef(*pairs(seqs, k, j))[0, 1] for k in ("w1", "L", "dz")}
        model = chain_corr(P, pi, mean_w, j)
        print(f"   {j:3d}   {c['w1']:+.3f}{model:+20.3f}{c['L']:+23.3f}{c['dz']:+25.3f}   {count:7d}")
    x = (np.arange(BINS) + 0.5) / BINS
    print(f"   the chain's stationary law: w/W >= {x[np.argmax(pi > 1e-3)] - 0.5 / BINS:.2f} (P > 0.001 per bin)")


def step_law(seqs, tan_a, sigma, rng):
    L = np.concatenate([s["L"] for s in seqs])
    dz = np.concatenate([s["dz"] for s in seqs])
    m = float(np.sum(L * dz) / np.sum(L * L))
    resid = dz - m * L
    mc = tan_a**2 * np.var(L) + sigma**2 * np.mean(L * L)
    print(
        f"   var(dz) {np.var(dz) * 1e6:.2f} mm^2 = m^2 var(L) {m * m * np.var(L) * 1e6:.2f} (m = {m / tan_a:.3f} tan"
        f" alpha) + residual {np.var(resid) * 1e6:.2f} (sigma of the inclined drum's cycles "
        f"{np.sqrt(np.mean(resid**2) / np.mean(L * L)):.4f}, the Monte Carlo's {sigma:.4f}); the Monte Carlo's law "
        f"on the same chords: {mc * 1e6:.2f} mm^2"
    )
    print("   n   var(sum of n dz): DEM   Monte Carlo's law on the DEM's chords   m L alone   particles")
    for n in range(1, 5):
        keep = [s for s in seqs if s["dz"].size >= n]
        if len(keep) < MIN_PAIRS:
            break
        dem = [s["dz"][:n].sum() for s in keep]
        law = [(tan_a * s["L"][:n] + sigma * s["L"][:n] * rng.standard_normal(n)).sum() for s in keep]
        geo = [m * s["L"][:n].sum() for s in keep]
        print(f"   {n}   {np.var(dem) * 1e6:20.2f}{np.var(law) * 1e6:40.2f}{np.var(geo) * 1e6:12.2f}   {len(keep):9d}")


def fixed_time(seqs, tan_a, sigma, d, rps, rng):
    omega = 2 * np.pi * rps

    def half(w):
        return np.arctan2(w, d) / omega

    L = np.concatenate([s["L"] for s in seqs])
    tx = np.concatenate([s["dt"] - half(s["w1"]) - half(s["w2"]) for s in seqs])
    b, t0 = np.polyfit(L, tx, 1)
    variants = {}
    for name, law_steps, law_times in (
        ("DEM", False, False),
        ("MC steps", True, False),
        ("MC times", False, True),
        ("MC both", True, True),
    ):
        paths = []
        for s in seqs:
            dz = tan_a * s["L"] + sigma * s["L"] * rng.standard_normal(s["L"].size) if law_steps else s["dz"]
            dt = half(s["w1"]) + half(s["w2"]) + t0 + b * s["L"] if law_times else s["dt"]
            paths.append((s["t_start"][0] + np.r_[0.0, np.cumsum(dt)], np.r_[0.0, np.cumsum(dz)]))
        variants[name] = paths
    t_lo = np.median([t[0] for t, _ in variants["DEM"]])
    t_hi = np.median([t[-1] for t, _ in variants["DEM"]])
    print(f"   fixed-time dispersion [mm^2] (t_x line t_0 {t0:+.3f} s, b {b:.2f} s/m):")
    print("   tau [s]" + "".join(f"{k:>11s}" for k in variants))
    for tau in TAUS:
        row = []
        for paths in variants.values():
            vals = []
            for s0 in np.arange(t_lo, t_hi - tau, ORIGIN_STEP):
                inside = [(t, z) for t, z in paths if t[0] <= s0 and t[-1] >= s0 + tau]
                if len(inside) >= MIN_PAIRS:
                    vals.append(np.var([np.interp(s0 + tau, t, z) - np.interp(s0, t, z) for t, z in inside]))
            row.append(np.mean(vals) * 1e6 if vals else np.nan)
        print(f"   {tau:7.2f}" + "".join(f"{v:11.1f}" for v in row))


def main(results: Path, fill: float, length: float) -> None:
    with xr.open_dataset(results / "rmsd.nc") as cube:
        gamma = float(cube.gamma_dem.sel(fill=fill, beta=7.5, length=length))
        sigma = float(cube.sigma_cycle_dem.sel(fill=fill, beta=0.0, length=length))
        rps = float(cube.attrs["rps_dem"])
    table = cycle_table(results, fill, 7.5, length)
    seqs = sequences(table)
    rng = np.random.default_rng(1)
    print(f"# python validation/cycles/memory.py {results} {fill:g} {length:g}")
    print(f"fill {fill:g}, L = {length * 1e3:g} mm: {table.sizes['cycle']} cycles of {len(seqs)} particles")
    print("1. memory")
    memory(seqs, float(table.attrs["half_chord"]))
    print("2. step law")
    tan_a = geometry.tan_alpha(7.5, gamma)
    step_law(seqs, tan_a, sigma, rng)
    print("3. step law and timing at fixed times")
    fixed_time(seqs, tan_a, sigma, float(table.attrs["surface_distance"]), rps, rng)


if __name__ == "__main__":
    main(Path(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]))
