$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  Configuration of the rotdisp sweep (config.yaml): its structure and types. The allowed range of
  every model parameter is declared once, in the field metadata of the model's parameter class
  (rotdisp.montecarlo.MonteCarloParams; `rotdisp mc --help` shows them), and checked at parse time
  for every grid point by workflow/rules/common.smk, with the cross-field rules (gamma > beta).
type: object
additionalProperties: false
required: [models, grid, cylinder, time, mc, kiln, figures]

$defs:
  numbers:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: number}

properties:
  models:
    description: models to run; mc = Monte Carlo (rotdisp.montecarlo), dem = DEM (rotdisp.dem)
    type: array
    minItems: 1
    uniqueItems: true
    items: {enum: [mc, dem]}

  grid:
    description: sweep axes; every combination is one run
    type: object
    additionalProperties: false
    required: [fill, beta, gamma, mixing, sigma]
    properties:
      fill:
        description: fraction of the cross-section occupied by the bed [1]
        $ref: "#/$defs/numbers"
      beta:
        description: inclination of the cylinder axis [degree]
        $ref: "#/$defs/numbers"
      gamma:
        description: dynamic angle of repose [degree]
        $ref: "#/$defs/numbers"
      mixing:
        description: avalanche mixing hypothesis
        type: array
        minItems: 1
        uniqueItems: true
        items: {enum: [perfect, none]}
      sigma:
        description: collisional dispersion constant [1]
        $ref: "#/$defs/numbers"

  cylinder:
    type: object
    additionalProperties: false
    required: [radius, rps]
    properties:
      radius: {description: "cylinder radius R [m]", type: number}
      rps: {description: "rotation speed n [rev/s]", type: number}

  time:
    type: object
    additionalProperties: false
    required: [t_end, dt_out]
    properties:
      t_end: {description: "last output time [s]", type: number}
      dt_out: {description: "output interval [s]", type: number}

  mc:
    type: object
    additionalProperties: false
    required: [particles, base_seed]
    properties:
      particles: {description: "particles N per run", type: integer}
      base_seed: {description: "base seed of the per-point seeds", type: integer}

  kiln:
    description: >
      residence times of a kiln for every Monte Carlo point (rotdisp.montecarlo.rtd); the ranges are
      those of rotdisp.montecarlo.kiln.ResidenceParams (MAX_LENGTHS, MAX_BINS), which checks them again
    type: object
    additionalProperties: false
    required: [lengths, particles, theta_max, theta_bins]
    properties:
      lengths:
        description: "kiln lengths L_k [m], ascending, each > 0"
        type: array
        minItems: 1
        maxItems: 64
        uniqueItems: true
        items: {type: number, exclusiveMinimum: 0}
      particles: {description: "particles per point", type: integer, minimum: 1}
      theta_max: {description: "end of the RTD grid and of the run in t / t_p [1]", type: number, exclusiveMinimum: 1}
      theta_bins: {description: "bins of the RTD on [0, theta_max]", type: integer, minimum: 1, maximum: 100000}

  figures:
    type: object
    additionalProperties: false
    required: [beta, gamma, sigma_collisional]
    properties:
      beta: {description: "inclination of Figs. 3-5 [degree]; off the grid: Figs. 3-5 skipped", type: number}
      gamma: {description: "angle of repose of Figs. 3-5 [degree]; off the grid: Figs. 3-5 skipped", type: number}
      sigma_collisional: {description: "sigma of Fig. 4 [1], > 0; off the grid: Fig. 4 skipped", type: number}

  dem:
    description: the DEM, its analysis and calibration (rotdisp.sweep.dem); ranges checked per point
    type: object
    additionalProperties: false
    required: [grid, run, analysis, base_seed, threads, throughput, checkpoint_interval, retries, calibration]
    properties:
      grid:
        type: object
        additionalProperties: false
        required: [fill, beta, length]
        properties:
          fill: {$ref: "#/$defs/numbers"}
          beta: {$ref: "#/$defs/numbers"}
          length: {$ref: "#/$defs/numbers"}
          rougheners:
            description: >-
              roughener lines on the wall [1] (0: a smooth wall), the wall as a grid axis of the DEM, its
              calibration and matched Monte Carlo; absent: every point has the wall of run.n_rougheners
              (Table 1: 52). Ranges checked per point (rotdisp.dem.params.DEMParams.n_rougheners)
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: integer, minimum: 0}
      run: {description: "rotdisp dem options (DEMParams fields)", type: object}
      analysis: {description: "rotdisp dem-analyse options (AnalysisParams fields)", type: object}
      base_seed: {type: integer}
      threads: {type: integer, minimum: 1}
      backend:
        description: "the engine of the DEM runs (rotdisp dem --backend): cpu, or cuda (one GPU per run, the gpu extra)"
        enum: [cpu, cuda]
        default: cpu
      batch:
        description: "every DEM run of the campaign in one job (rotdisp dem-batch; with cuda: one GPU for all drums)"
        type: boolean
        default: false
      throughput: {description: "particle-steps/s of one DEM job", type: number, exclusiveMinimum: 0}
      checkpoint_interval: {type: number, exclusiveMinimum: 0}
      retries: {type: integer, minimum: 0}
      calibration:
        type: object
        additionalProperties: false
        required: [t_max]
        properties:
          t_max: {description: "fit window [s] of sigma and of p (null: the whole RMSD window)", type: ["number", "null"]}
      measured:
        description: >-
          per DEM point the Monte Carlo with its measured avalanche and p of partial mixing fitted to its
          RMSD (rotdisp.sweep.calibrate); needs the DEM analysis's passage variables
        type: boolean
        default: true

