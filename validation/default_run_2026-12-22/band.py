"""What the default run's +-2 s.e. band of the DEM can test (issue 18's band goal), from a results/ directory.

Usage:
    python validation/default_run_2026-12-22/band.py results > band.txt

For every fill at beta 7.5, L = 0.012 m: the number of segments K and the probability that the band
+-2 s_K / sqrt(K) holds the exact RMSD at one t (rotdisp.dem.rmsd.band_coverage); how often the two
segments' RMSD curves cross in the window (the band has zero width at each crossing) and the share of
the window where it is narrower than 1 % of the RMSD; and the share of the window inside the band for
the measured Monte Carlo, the fitted partial mixing, the matched perfect mixing and, as the yardstick
of an exact model, the DEM's own mean of its K segments (an unbiased estimate of the same curve as
rmsd_dem, the mean over every window origin).
"""

import sys
from pathlib import Path

import numpy as np
import xarray as xr

from rotdisp.cube.figures import BAND_SE
from rotdisp.dem.rmsd import band_coverage

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "cycles"))
from inputs import agreement  # the band fraction of validation/cycles


def main(results: str) -> None:
    results = Path(results)
    cube = xr.open_dataset(results / "rmsd.nc")
    if "rougheners" in cube.dims:
        cube = cube.squeeze("rougheners", drop=True)
    for fill in cube.fill.values:
        with xr.open_dataset(results / "points" / "dem" / f"fill~{fill:g}_beta~7.5_length~0.012.nc") as point:
            seg = point.rmsd_segment.transpose("segment", "t").values
            t = point.t.values
        k = seg.shape[0]
        d = cube.sel(fill=fill, beta=7.5, length=0.012).sel(t=t)
        late = t > 0.0
        dem, err = d.rmsd_dem.values[late], d.rmsd_dem_err.values[late]
        gap = seg[0, late] - seg[1, late]
        crossings = int(np.sum(np.sign(gap[1:]) != np.sign(gap[:-1])))
        narrow = float(np.mean(BAND_SE * err < 0.01 * dem))
        print(
            f"fill {fill:g}: K = {k} segments, band +-{BAND_SE:g} s.e. holds the exact curve at each t with p = "
            f"{band_coverage(k, BAND_SE):.3f}; segments 1 and 2 cross {crossings} times in {late.sum()} lags "
            f"(t <= {t[-1]:g} s), the band is narrower than 1 % of the RMSD on {narrow:.1%} of them"
        )
        curves = {
            "rmsd_mc_measured": d.rmsd_mc_measured.values,
            "rmsd_mc_p_fit": d.rmsd_mc_p_fit.values,
            "rmsd_mc_matched (perfect)": d.rmsd_mc_matched.sel(mixing="perfect").values,
            "the DEM's mean of its segments": seg.mean(axis=0),
        }
        for name, y in curves.items():
            inside = agreement(t[late], y[late], dem, err)[0]
            print(f"   {name}: inside the band on {inside:.1%} of the window")


if __name__ == "__main__":
    main(*sys.argv[1:])
