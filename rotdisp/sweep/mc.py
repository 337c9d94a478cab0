"""The Monte Carlo part of a sweep: each grid point's run, and what a job of one slice costs.

A sweep's Monte Carlo settings (:class:`MonteCarloSweep`, plain values: the workflow's ``mc``,
``time`` and ``cylinder`` blocks) are the same for every point; a point adds fill, beta, gamma,
mixing and sigma (:data:`rotdisp.points.grid.MC_DIMS`) and gets its own seed
(:func:`rotdisp.points.grid.point_seed`). A job runs one *slice*: every point at one value of each
of :data:`SLICE_DIMS`, in one process. A process start (interpreter, imports, loading the compiled
kernel) costs ~2 s and a run of the default sweep 0.06-0.2 s, so slices are large: the default's 96
points are 2 jobs of 48, one per sigma, each with both mixing hypotheses (perfect mixing costs about
twice as much as none, so the two jobs take the same time). Measured interleaved with
benchmarks/sweep_timing.py's runs on 2 cores: 15.4 s against 18.1 s for 4 jobs of (mixing, sigma)
and 25.2 s for the 8 jobs of (fill, mixing, sigma) before. A grid of one sigma is one job.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from rotdisp.kernelcache import sources_stamp
from rotdisp.montecarlo.kiln import ResidenceParams
from rotdisp.montecarlo.params import N_CHUNKS, MonteCarloParams
from rotdisp.montecarlo.theory import avalanche_rate
from rotdisp.points.grid import MC_DIMS, canonical_point, grid_points, point_label, point_seed

#: the axes of a slice: a job runs, at one value of each, every point of the other axes
SLICE_DIMS = ("sigma",)
#: the axes a slice spans
SPAN_DIMS = tuple(d for d in MC_DIMS if d not in SLICE_DIMS)

#: memory of a job's interpreter and libraries [MB]
INTERPRETER_MB = 400
#: float64 sums the kernel keeps per chunk and output time (power sums 1..4 and the count)
SUMS_PER_TIME = 5
#: bytes of state per particle in the kernel
STATE_BYTES_PER_PARTICLE = 64
#: measured cost of one avalanche (~30 ns on this 2-core machine) and the margin of a time limit
AVALANCHE_S = 30e-9
RUNTIME_MARGIN = 20
#: start-up of a job within its time limit [min]
STARTUP_MIN = 2


@dataclass(frozen=True)
class MonteCarloSweep:
    """The settings every Monte Carlo point of a sweep shares.

    particles : int     N per point
    base_seed : int     seed of the sweep; each point's seed is :func:`point_seed` of it
    t_end : float       last output time [s]
    dt_out : float      output interval [s]
    radius : float      cylinder radius R [m]
    rps : float         rotation speed n [rev/s]
    """

    particles: int
    base_seed: int
    t_end: float
    dt_out: float
    radius: float
    rps: float

    def run_params(self, point: Mapping) -> dict:
        """Keyword arguments of :func:`rotdisp.montecarlo.simulate` for one grid point."""
        return dict(
            canonical_point(point),
            particles=int(self.particles),
            seed=point_seed(int(self.base_seed), point),
            t_end=float(self.t_end),
            dt_out=float(self.dt_out),
            radius=float(self.radius),
            rps=float(self.rps),
        )

    def check_points(self, points: Sequence[Mapping]) -> list[str]:
        """One message per grid point the model rejects (empty: every point is valid)."""
        bad = []
        for point in points:
            try:
                MonteCarloParams(**self.run_params(point))
            except ValueError as err:
                bad.append(f"{point_label(point)}: {err}")
        return bad

    def n_times(self, point: Mapping) -> int:
        """Output times of every run (they all share t_end and dt_out)."""
        return MonteCarloParams(**self.run_params(point)).n_times

    def slice_cost(self, axes: Mapping[str, Sequence]) -> float:
        """Avalanches of one slice (its points on the grid ``axes``, N particles, t_end; at the
        fullest fill if fill is a slice axis): the work that sets a job's time limit."""
        rates = [avalanche_rate(f, self.radius, self.rps) for f in axes["fill"]]
        fills = rates if "fill" in SPAN_DIMS else [max(rates)]
        others = math.prod(len(axes[d]) for d in SPAN_DIMS if d != "fill")
        return others * self.particles * sum(1.0 + rate * self.t_end for rate in fills)

    def memory_mb(self, n_times: int) -> int:
        """Memory of one Monte Carlo job [MB]: interpreter and libraries plus twice the kernel's
        per-chunk sums (N_CHUNKS x output times x 5 float64) and the particles' state."""
        sums = 2 * N_CHUNKS * n_times * SUMS_PER_TIME * 8
        return INTERPRETER_MB + math.ceil((sums + STATE_BYTES_PER_PARTICLE * int(self.particles)) / 1e6)

    def runtime_min(self, axes: Mapping[str, Sequence]) -> int:
        """Time limit of one slice job [min]: 20x the avalanches at 30 ns each, plus 2 min of start-up."""
        return STARTUP_MIN + math.ceil(RUNTIME_MARGIN * AVALANCHE_S * self.slice_cost(axes) / 60)


@dataclass(frozen=True)
class ResidenceSweep:
    """The residence-time settings every Monte Carlo point of a sweep shares (the ``kiln`` block).

    The point's fill, beta, gamma, mixing, sigma, its seed and the cylinder come from
    :class:`MonteCarloSweep`.

    Attributes
    ----------
    lengths : tuple of float
        kiln lengths L_k [m]
    particles : int
        N of the residence-time runs: the first N particles of the point's RMSD run (the same
        seed, the same histories)
    theta_max : float
        end of the RTD grid and of the run, in t / t_p [1]
    theta_bins : int
        bins of the RTD on [0, theta_max]
    """

    lengths: tuple[float, ...]
    particles: int
    theta_max: float
    theta_bins: int

    def run_params(self, mc: MonteCarloSweep, point: Mapping) -> dict:
        """Keyword arguments of :class:`~rotdisp.montecarlo.rtd.ResidenceParams` for one grid point."""
        base = mc.run_params(point)
        return dict(
            canonical_point(point),
            particles=int(self.particles),
            seed=base["seed"],
            lengths=[float(x) for x in self.lengths],
            theta_max=float(self.theta_max),
            theta_bins=int(self.theta_bins),
            radius=base["radius"],
            rps=base["rps"],
        )

    def check_points(self, mc: MonteCarloSweep, points: Sequence[Mapping]) -> list[str]:
        """One message per grid point whose residence-time run is refused (empty: all valid)."""
        bad = []
        for point in points:
            try:
                ResidenceParams(**self.run_params(mc, point))
            except ValueError as err:
                bad.append(f"{point_label(point)}: kiln: {err}")
        return bad

    def slice_cost(self, mc: MonteCarloSweep, axes: Mapping[str, Sequence]) -> float:
        """Avalanches of one slice, at most: every particle of every point runs to t_max (the
        particles that leave the longest kiln earlier stop there)."""
        points = grid_points({d: axes[d] for d in SPAN_DIMS} | {d: axes[d][:1] for d in SLICE_DIMS})
        total = 0.0
        for point in points:
            p = ResidenceParams(**self.run_params(mc, point))
            total += self.particles * (1.0 + avalanche_rate(p.fill, p.radius, p.rps) * p.t_max)
        return total

    def memory_mb(self) -> int:
        """Memory of one residence-time job [MB]: interpreter and libraries plus the N x K exit
        times, three copies (the kernel's, one column's finite values, the histogram's input)."""
        return INTERPRETER_MB + math.ceil(3 * 8 * int(self.particles) * len(self.lengths) / 1e6)

    def runtime_min(self, mc: MonteCarloSweep, axes: Mapping[str, Sequence]) -> int:
        """Time limit of one residence-time slice job [min], as :meth:`MonteCarloSweep.runtime_min`."""
        return STARTUP_MIN + math.ceil(RUNTIME_MARGIN * AVALANCHE_S * self.slice_cost(mc, axes) / 60)


#: the parts of the package a Monte Carlo job runs (:func:`rotdisp.kernelcache.sources_stamp`)
RUN_SOURCES = ("montecarlo", "points", "geometry.py", "io.py", "validation.py", "paper.py")


def run_code() -> str:
    """Stamp of the code a Monte Carlo job runs: the workflow reruns the jobs when it changes."""
    return sources_stamp(*RUN_SOURCES)


def calibration_code() -> str:
    """Stamp of the code of the calibration and of the matched Monte Carlo (:mod:`rotdisp.sweep.calibrate`)."""
    return sources_stamp("sweep/calibrate.py", *RUN_SOURCES)


def cube_memory_mb(n_files: int, n_times: int) -> int:
    """Memory of the cube job [MB]: interpreter share plus three copies of 5 variables per point."""
    return INTERPRETER_MB + math.ceil(3 * SUMS_PER_TIME * 8 * n_files * n_times / 1e6)
