"""Wall time of the Snakemake sweep and its per-job overhead, from the jobs' benchmark files.

    python benchmarks/sweep_timing.py                  # the default config (96 points, N = 1e5), -j2
    python benchmarks/sweep_timing.py --points 16 --no-threads   # a smaller grid, one process per job

Runs in a temporary directory (the repository's results/ is not touched): times the dry-run and
the full run, then reads results/benchmarks/*/*.tsv and prints the sum of the jobs' own wall
times next to the sweep's wall time. The difference is Snakemake's scheduling and the per-job
overhead that the jobs' benchmarks do not see. ``--no-threads`` turns the workflow profile off
(``--workflow-profile none``), so that every `run:` job is spawned as its own Snakemake process,
for comparison with the default (jobs as threads of one process).
"""
from __future__ import annotations

import argparse
import csv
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
    start = time.perf_counter()
    subprocess.run(cmd, cwd=workdir, check=True, capture_output=True, text=True)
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
    ap.add_argument("--points", type=int, choices=(16, 96), default=96,
                    help="96: the default grid; 16: beta {5, 7.5}, gamma {28}")
    ap.add_argument("--particles", type=int, default=None, help="override mc.particles")
    ap.add_argument("--no-threads", action="store_true", help="--workflow-profile none: one process per job")
    args = ap.parse_args()

    config = yaml.safe_load((REPO / "config.yaml").read_text())
    if args.points == 16:
        config["grid"].update(beta=[5.0, 7.5], gamma=[28.0])
    if args.particles:
        config["mc"]["particles"] = args.particles
    extra = ["--workflow-profile", "none"] if args.no_threads else []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / "config.yaml").write_text(yaml.safe_dump(config))
        dry = snakemake(work, "-n", *extra)
        wall = snakemake(work, f"-j{args.jobs}", *extra)
        bench = work / "results" / "benchmarks"
        points = job_seconds(bench / "mc_point")
        cube = job_seconds(bench / "cube")
        figs = job_seconds(bench / "figures")
    jobs = len(points) + len(cube) + len(figs)
    mode = "one process per job" if args.no_threads else "jobs as threads (workflow profile)"
    print(f"sweep: {len(points)} points, N = {config['mc']['particles']}, -j{args.jobs}, {mode}")
    print(f"  dry-run (snakemake -n)         {dry:7.2f} s")
    print(f"  full run wall time             {wall:7.2f} s  ({jobs} jobs)")
    print(f"  mc_point jobs: sum {sum(points):7.2f} s, mean {statistics.mean(points):.3f} s, "
          f"max {max(points):.3f} s")
    print(f"  cube job {sum(cube):.2f} s, figure jobs sum {sum(figs):.2f} s")
    busy = (sum(points) + sum(cube) + sum(figs))
    print(f"  job time / ({args.jobs} x wall) = {busy / (args.jobs * wall):.2f} "
          "(1 = the cores spend all wall time inside jobs)")


if __name__ == "__main__":
    main()
