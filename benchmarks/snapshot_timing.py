"""Time of the Fig. 6 snapshot (``snapshot.png``) of a DEM trajectory: the figure's construction
(projection and depth sort of every particle) and its rendering to PNG, median of ``--repeat``.

    python benchmarks/snapshot_timing.py results/dem/fill~0.5_beta~7.5_length~0.012.nc
    python benchmarks/snapshot_timing.py TRAJ --frame 0 --repeat 5

Prints the particle number, the core count and both times [s].
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from rotdisp.cube import dem_maps, registry
from rotdisp.dem.analysis import open_trajectory


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("trajectory", help="a DEM trajectory written by `rotdisp dem`")
    p.add_argument("--frame", type=int, default=-1, help="frame to draw (default: the last)")
    p.add_argument("--repeat", type=int, default=3, help="repetitions; the median is printed")
    a = p.parse_args(argv)
    with open_trajectory(a.trajectory) as ds:
        ds = ds.load()
    built, rendered = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            dem_maps.snapshot(ds, frame=a.frame)
            built.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            registry.draw("snapshot", Path(tmp) / "snapshot.png", trajectory=ds, frame=a.frame)
            rendered.append(time.perf_counter() - t0)
    print(
        f"snapshot of {ds.sizes['particle']} particles, {os.cpu_count()} cores: figure built in "
        f"{statistics.median(built):.2f} s, built and rendered to PNG in {statistics.median(rendered):.2f} s "
        f"(medians of {a.repeat})"
    )


if __name__ == "__main__":
    main()
