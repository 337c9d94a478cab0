# Default run of the rotdisp sweep (`snakemake -j2`, or `make run`).
#
# Every key is required and checked against workflow/schemas/config.schema.yaml before any job
# runs; a grid point that the model rejects (gamma <= beta, ...) is an error naming the point.
# Change values here, or on the command line without editing this file:
#   snakemake -j2 --config 'mc={particles: 20000, base_seed: 1}' 'grid={beta: [7.5], gamma: [28]}'
#   snakemake -j2 --configfile my_grid.yaml      (deep-merged over this file; lists are replaced)
# Changing one grid value reruns only the new points, the cube and the figures.

# Models to run. "mc": the event-driven Monte Carlo model (rotdisp.montecarlo, paper Section 2);
# "dem": the soft-sphere DEM (rotdisp.dem, Section 3) with its analysis, the calibration of sigma on
# the horizontal drum and the Monte Carlo matched to every DEM point (rotdisp.sweep.calibrate).
models: [mc, dem]

# The sweep: every combination of the values below is one run (one file under results/points/).
# The paper's conditions (Figs. 3-5) are fill 0.26 and 0.5, beta 7.5, gamma 28, sigma 0 and 0.055.
grid:
  # fraction of the cross-section occupied by the bed (Eq. 4) [1], each in (0, 0.5]
  fill: [0.26, 0.5]
  # inclination of the cylinder axis to the horizontal [degree], each in [0, 90) and below every gamma
  beta: [2.5, 5.0, 7.5, 10.0]
  # dynamic angle of repose [degree], each in (0, 90) and above every beta (Eq. 6 needs gamma > beta)
  gamma: [24.0, 28.0, 32.0]
  # avalanche mixing: perfect (landing point drawn from Eq. 9, independent of the start) or none (w2 = w1)
  mixing: [perfect, none]
  # collisional dispersion: std of the extra Gaussian axial step per unit (w1 + w2) [1], >= 0;
  # 0 = geometric dispersion only (Figs. 3, 5), 0.055 = the paper's value (Fig. 4)
  sigma: [0.0, 0.055]

# The cylinder, the same for every run of both models (the DEM runs in it too; dem.run refuses radius and rps).
cylinder:
  # radius R [m], > 0 (paper: 0.05)
  radius: 0.05
  # rotation speed n [rev/s], > 0 (paper: 1/12, written out because YAML has no fractions)
  rps: 0.08333333333333333

# Output time grid of every run: t = 0, dt_out, 2 dt_out, ..., t_end [s] (paper: 10 revolutions).
time:
  # last output time [s], > 0
  t_end: 120.0
  # output interval [s], in (0, t_end]; 0.12 s gives 1001 output times
  dt_out: 0.12

# Monte Carlo model settings.
mc:
  # number of particles N per run, integer >= 1 (paper: 1e5). The sampling error of the RMSD
  # falls like 1/sqrt(N); the run time grows linearly with N.
  particles: 100000
  # base seed, integer in [0, 2^63): each grid point runs with a seed derived from it and the
  # point's values (rotdisp.cube.point_seed), so changing the grid does not change other points.
  base_seed: 20140101

# Residence times of a kiln (rotdisp.montecarlo.rtd), for every Monte Carlo grid point: a pulse fed
# at z = 0, each particle's first passage through z = L_k (exact: the time of the avalanche that
# lands at or beyond L_k), the RTD E(theta) on theta = t / t_p (t_p = L_k / v, v the bulk velocity),
# the mean residence time, and D_ax and Pe = v L_k / D_ax of the axial dispersion model fitted by
# moments (cube: rtd_mc, mean_residence_mc, d_ax_mc, peclet_mc; figures rtd.png, peclet.png,
# dispersion_share.png). Each point uses the first `particles` particles of its RMSD run (same
# seed, same histories). Cost: two jobs (one per sigma); each particle runs until it passes the
# longest kiln or theta_max plug-flow times, at most 1.2e8 avalanches a job at 500 particles
# (rotdisp.sweep.mc.ResidenceSweep.slice_cost; with perfect mixing a particle stops near one
# plug-flow time, so about a third of that), against 1.3e8 for an RMSD job of 1e5 particles.
kiln:
  # kiln lengths L_k [m], ascending, each > 0 (at most 64)
  lengths: [1.0, 5.0, 20.0]
  # particles per point, integer >= 1 (D_ax and Pe have a relative error ~ sqrt(2 / N): 6 % here)
  particles: 500
  # end of the RTD grid and of the run, in units of t_p [1], > 1; particles still in the kiln then
  # are counted in exited_mc
  theta_max: 3.0
  # bins of E(theta) on [0, theta_max], integer in [1, 100000]: with perfect mixing Pe is 1e3-1e5,
  # so the RTD is narrow (sqrt(2 / Pe) down to 0.005) and the bins must be too (0.001 here)
  theta_bins: 3000

# Figures (results/figures/): the paper's conditions at which Figs. 3-5 are drawn. A figure whose
# conditions are not on the grid (or that needs sigma 0 when the grid lacks it) is skipped, with a
# note on the terminal; the collapse figure needs only sigma 0.
figures:
  # inclination [degree] and angle of repose [degree] of Figs. 3, 4, 5
  beta: 7.5
  gamma: 28.0
  # collisional dispersion constant of Fig. 4 [1] (a grid sigma > 0)
  sigma_collisional: 0.055

# The DEM (paper Section 3, Table 1 unless set here). Reduced scale so that the whole default run
# (`make run`) finishes within about 30 min on 2 cores: a 12 mm periodic cell (4 particle diameters;
# the paper's is 210 mm) with the paper's bed density, i.e. 878 particles at fill 0.26 and 1798 at
# fill 0.5, 0.5 s settling + 3.6 s warm-up (paper 40 s) + a record of 2 x 20.16 s (paper 15 x 60 s):
# 4.4e6 steps per run, 2.4e10 particle-steps for the four runs (two fills, beta 7.5 and the
# horizontal drum): about 25 min as two 1-thread jobs at a time at the 8e6 particle-steps/s per job
# this 2-core host gave in session 2; measured 108 min (39 + 69, fill by fill) at the 1.9e6-2.3e6 it
# gave on 2026-12-16 (docs/performance.md, "How long it took"). Expect larger errors than the paper's:
# two segments, few particles, a short cell (docs/validation.md, "What the default's short cell
# costs": at fill 0.26, L = 0.021 m gave sigma, gamma and RMSD within the errors of L = 0.012 m).
# The paper's own scale is config_paper.yaml (`snakemake --configfile config_paper.yaml`).
dem:
  # the DEM's inputs; every combination is one run, and the horizontal drum (beta 0) is added for
  # every (fill, length) because the calibration of sigma needs it
  grid:
    # requested fill [1] (the bed's actual fill is measured), each in (0, 0.6]
    fill: [0.26, 0.5]
    # inclination [degree], each in [0, 90)
    beta: [7.5]
    # periodic cell length L [m], each a multiple of the roughener diameter (3 mm) and >= 10.35 mm
    length: [0.012]
  # rotdisp dem options (Table 1 defaults otherwise; `rotdisp dem --help` lists every one with its
  # unit and range). fill, beta, length and seed come from the point; duration from the analysis;
  # radius and rps from the cylinder block.
  run:
    settle: 0.5      # settling with the cylinder at rest [s]
    warmup: 3.6      # rotation before the record (paper 40) [s], a multiple of the frame interval
    dt_out: 0.04     # frame interval [s] (default: time.dt_out, which it must divide); 0.04 s resolves
                     # the flowing layer's passages (t_s of a few tenths of a second)
    record: velocities  # frames also hold vx, vy, vz [m/s], which the flowing-layer analysis (passages,
                     # velocity profile; rotdisp.dem.passages) needs; positions: x, y, z only, its variables NaN
  # rotdisp dem-analyse options; the lag interval is time.dt_out (DEM and Monte Carlo share t)
  analysis:
    segment: 20.16     # RMSD window [s] (paper 60), a multiple of time.dt_out: 1.68 revolutions
    segments: 2        # non-overlapping segments (paper 15): the record, and the blocks of the error
    origin_step: 1.44  # windows start every 1.44 s within the record (overlapping; the mean uses them all); divides segment
    observation: 20.16 # observation time of the Fig. 7 map (paper 200) [s]
  # base seed of the per-point seeds of the DEM runs (sizes and insertion)
  base_seed: 20140102
  # threads per DEM job (results are bitwise the same for any number). 1: with -j2 two DEM jobs run
  # at once, one per core, which gives more particle-steps/s in all than one 2-thread job and does
  # not slow down badly when another process takes a core (OpenMP threads wait for each other)
  threads: 1
  # the engine of the DEM runs: cpu, or cuda (numba-cuda on one GPU per run: `pip install -e '.[gpu]'`,
  # docs/gpu.md; set throughput to the GPU's particle-steps/s, benchmarks/dem_gpu.py measures it)
  backend: cpu
  # every DEM run in one job (rotdisp dem-batch): with backend cuda one GPU advances all drums together
  batch: false
  # measured throughput of one DEM job [particle-steps/s]: the slowest measured on this 2-core host,
  # one thread at L = 0.012 m on 2026-12-16 (8e6 in session 2; docs/performance.md, "How long it took"). Sets
  # each job's runtime (twice the estimate, more on a retry) and so its --max-wall; too high only
  # means a --max-wall stop and a retry that continues from the checkpoint
  throughput: 2.3e6
  # simulated time between checkpoints [s]: what a hard kill can lose (a --max-wall stop checkpoints first)
  checkpoint_interval: 2.0
  # attempts after a failure or a --max-wall stop; each continues from the checkpoint
  retries: 3
  # calibration of sigma and fit of p of partial mixing: fit window 0 < t <= t_max [s] (null: the
  # whole RMSD window)
  calibration:
    t_max: null
  # per DEM point the Monte Carlo with its measured avalanche, from the particles' cycles through the
  # bed (landing table, time in the layer; sigma from the cycles of the horizontal drum at its fill and
  # L) and p fitted to its RMSD (rotdisp.sweep.calibrate); needs the DEM analysis's cycle variables
  measured: true

