# The study of the paper's five open questions (end of its Section 4), at the default's reduced DEM
# scale; merged over config.yaml (a study config, not the default):
#   snakemake -j2 --configfile config_study.yaml        (or with a cluster profile, docs/cluster.md)
# What each question needs and what answers it: docs/study.md.
#
# Monte Carlo: the four fills, four inclinations, three angles of repose, both mixing hypotheses,
# sigma 0 and the paper's 0.055 (geometric and collisional parts, question iv): 192 points, with the
# residence times of the three kilns. DEM: the four fills at beta 7.5 and the horizontal drum, each
# at the default's 12 mm cell and at 21 mm (question ii: L-independence at other fills), each with
# the paper's roughened wall (52 roughener lines) and a smooth wall (0 lines; question i): 32 runs;
# the calibration of sigma at every (fill, L, wall) and the Monte Carlo matched to every DEM point
# (questions iii and v). The two walls of a (fill, beta, L) share their seed (the same particle
# sizes and insertion: their difference is the wall's).
#
# Cost: the DEM dominates. 4.4e6 steps per run (as the default); the bed of the 12 mm cell has 506,
# 878, 1210 and 1798 particles at fill 0.15, 0.26, 0.35 and 0.5 (the default's density), 1.75x that
# at 21 mm: 1.07e11 particle-steps per wall, 2.14e11 in all, 26 hours of one 1-thread job at the
# 2.3e6 particle-steps/s measured on this 2-core host (two jobs at a time: about 13 hours), or a few
# hours on a cluster. (The default run's four DEM runs are 2.4e10 particle-steps.) To run the
# smooth wall at fewer points, drop it here (rougheners: [52]) and run it as its own sweep in
# another directory, e.g. at fill 0.26 and 0.5 and L = 12 mm only (docs/study.md):
#   snakemake -j2 --configfile config_study.yaml --config 'dem={grid: {fill: [0.26, 0.5], beta: [7.5], length: [0.012], rougheners: [0]}}'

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
    rougheners: [0, 52]
