# Default run of the rotdisp sweep (`snakemake -j2`, or `make run`).
#
# Every key is required and checked against workflow/schemas/config.schema.yaml before any job
# runs; a grid point that the model rejects (gamma <= beta, ...) is an error naming the point.
# Change values here, or on the command line without editing this file:
#   snakemake -j2 --config 'mc={particles: 20000, base_seed: 1}' 'grid={beta: [7.5], gamma: [28]}'
#   snakemake -j2 --configfile my_grid.yaml      (deep-merged over this file; lists are replaced)
# Changing one grid value reruns only the new points, the cube and the figures.

# Models to run. "mc": the event-driven Monte Carlo model (rotdisp.montecarlo, paper Section 2).
models: [mc]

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

# The cylinder, the same for every run.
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

# Figures (results/figures/): the paper's conditions at which Figs. 3-5 are drawn. A figure whose
# conditions are not on the grid (or that needs sigma 0 when the grid lacks it) is skipped, with a
# note on the terminal; the collapse figure needs only sigma 0.
figures:
  # inclination [degree] and angle of repose [degree] of Figs. 3, 4, 5
  beta: 7.5
  gamma: 28.0
  # collisional dispersion constant of Fig. 4 [1] (a grid sigma > 0)
  sigma_collisional: 0.055
