"""Wall time of the Snakemake sweep and its per-job overhead, from the jobs' benchmark files.

    python benchmarks/sweep_timing.py                  # the default Monte Carlo part (96 points, N = 1e5), -j2
    python benchmarks/sweep_timing.py --points 16      # a smaller grid
    python benchmarks/sweep_timing.py --with-dem       # the whole default config, DEM included (~30 min)

Runs in a temporary directory (the repository's results/ is not touched): times the dry-run and
the full run, then reads results/benchmarks/<rule>/*.tsv and prints, per rule, the jobs and the
sum of their own wall times next to the sweep's wall time. The difference is Snakemake's
scheduling and the per-process start-up that the jobs' benchmarks do not see.
"""

from __future__ import annotations

import argparse
import csv
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]


def snakemake(workdir: Path, *args: str) -> float:
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(REPO / "Snakefile"), *args]
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    start = time.perf_counter()
    subprocess.run(cmd, cwd=workdir, check=True, capture_output=True, text=True, env=env)
    return time.perf_counter() - start


def job_seconds(folder: Path) -> list[float]:
    out = []
    for tsv in sorted(folder.glob("*.tsv")):
        with open(tsv) as fh:
            rows = list(csv.DictReader(fh, delimiter="\t"))
        out.append(float(rows[-1]["s"]))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", type=int, default=2, help="snakemake -j (cores)")
    ap.add_argument(
        "--points", type=int, choices=(16, 96), default=96, help="96: the default grid; 16: beta {5, 7.5}, gamma {28}"
    )
    ap.add_argument("--particles", type=int, default=None, help="override mc.particles")
    ap.add_argument("--with-dem", action="store_true", help="keep the config's DEM (default: models [mc])")
    args = ap.parse_args()

    config = yaml.safe_load((REPO / "config.yaml").read_text())
    if args.points == 16:
        config["grid"].update(beta=[5.0, 7.5], gamma=[28.0])
    if args.particles:
        config["mc"]["particles"] = args.particles
    if not args.with_dem:
        config["models"] = ["mc"]
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / "config.yaml").write_text(yaml.safe_dump(config))
        dry = snakemake(work, "-n")
        wall = snakemake(work, f"-j{args.jobs}")
        bench = work / "results" / "benchmarks"
        per_rule = {d.name: job_seconds(d) for d in sorted(bench.iterdir())}
    print(f"cores: {os.cpu_count()}; models {config['models']}, N = {config['mc']['particles']}, -j{args.jobs}")
    print(f"  dry-run (snakemake -n)         {dry:7.2f} s")
    print(f"  full run wall time             {wall:7.2f} s  ({sum(map(len, per_rule.values()))} jobs)")
    for rule, times in per_rule.items():
        print(
            f"  {rule:14s} {len(times):3d} jobs: sum {sum(times):8.2f} s, mean {statistics.mean(times):7.2f} s, "
            f"max {max(times):7.2f} s"
        )
    busy = sum(sum(t) for t in per_rule.values())
    print(
        f"  job time / ({args.jobs} x wall) = {busy / (args.jobs * wall):.2f} "
        "(1 = the cores spend all wall time inside jobs)"
    )


if __name__ == "__main__":
    main()
