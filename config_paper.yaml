# The paper's scale (Table 1, Section 3), merged over config.yaml:
#   snakemake -j2 --configfile config_paper.yaml            (or with a cluster profile, docs/cluster.md)
#
# Two cell lengths, L = 0.21 m (the paper's) and 0.105 m (the paper's check of L-independence),
# both fills with the paper's particle numbers (15360 and 31460 at L = 0.21 m; 7680 and 15730 at
# 0.105 m), the paper's inclination and the horizontal drum, 40 s of warm-up and 15 segments of
# 60 s (900 s recorded), frames and the sweep's output every 0.1 s, the Fig. 7 map after 200 s.
#
# Cost: 9.41e7 steps per run (1 s settling + 40 s + 900 s at dt = 1e-5 s); 1.45e12 particle-steps
# at fill 0.26 and 2.96e12 at fill 0.5 for L = 0.21 m, half that for 0.105 m: 1.32e13 particle-steps
# for the eight runs. At the measured 1.46e7 particle-steps/s of one 2-thread job on this 2-core
# machine that is about 250 hours (27 h and 56 h for the two L = 0.21 m inclined runs), i.e. about
# 500 core-hours at 7.3e6 particle-steps/s per core. Each trajectory takes 12 bytes per particle and
# frame: 0.17 GB (fill 0.26) and 3.4 GB (fill 0.5) at L = 0.21 m.

time:
  t_end: 120.0
  dt_out: 0.1

dem:
  grid:
    fill: [0.26, 0.5]
    beta: [7.5]
    length: [0.105, 0.21]
  run:
    settle: 1.0
    warmup: 40.0
    dt_out: 0.1
    record: velocities  # the flowing-layer analysis needs them (3.3 GB per run at fill 0.26 instead of 1.7)
  analysis:
    segment: 60.0
    segments: 15
    origin_step: null    # the paper's non-overlapping segments (5.0: windows every 5 s, better statistics)
    observation: 200.0
  base_seed: 20140102
  threads: 2
  throughput: 1.46e7
  checkpoint_interval: 5.0
  retries: 10
  calibration:
    t_max: null
