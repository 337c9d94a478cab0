# The study of the paper's five open questions (end of its Section 4), at the default's reduced DEM
# scale; merged over config.yaml (a study config, not the default):
#   snakemake -j2 --configfile config_study.yaml        (or with a cluster profile, docs/cluster.md)
# What each question needs and what answers it: docs/study.md.
#
# Monte Carlo: the four fills, four inclinations, three angles of repose, both mixing hypotheses,
# sigma 0 and the paper's 0.055 (geometric and collisional parts, question iv): 192 points, with the
# residence times of the three kilns. DEM: the four fills at beta 7.5 and the horizontal drum, each
# at the default's 12 mm cell and at 21 mm (question ii: L-independence at other fills), 16 runs;
# the calibration of sigma at every (fill, L) and the matched Monte Carlo (questions iii and v).
#
# Cost: the DEM dominates. 4.4e6 steps per run (as the default); the bed of the 12 mm cell has 506,
# 878, 1210 and 1798 particles at fill 0.15, 0.26, 0.35 and 0.5 (the default's density), 1.75x that
# at 21 mm: 1.07e11 particle-steps in all, 13 hours of one 1-thread job at the 2.3e6 particle-steps/s
# measured on this 2-core host (two jobs at a time: about 6.5 hours), or a few hours on a cluster.
# (The default run's four DEM runs are 2.4e10 particle-steps.)

# Question (i), the smooth wall: the wall without rougheners as a DEM grid axis is not yet in the
# workflow (docs/study.md); until then run the fills 0.26 and 0.5 once more in another directory
# with the rougheners off:
#   snakemake -j2 --configfile config_study.yaml --config 'dem={grid: {fill: [0.26, 0.5], beta: [7.5], length: [0.012]}, run: {n_rougheners: 0}}'

grid:
  fill: [0.15, 0.26, 0.35, 0.5]
  beta: [2.5, 5.0, 7.5, 10.0]
  gamma: [24.0, 28.0, 32.0]
  mixing: [perfect, none]
  sigma: [0.0, 0.055]

dem:
  grid:
    fill: [0.15, 0.26, 0.35, 0.5]
    beta: [7.5]
    length: [0.012, 0.021]
