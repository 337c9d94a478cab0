# Workflow profile, read automatically by `snakemake` run in this directory (or with
# --snakefile pointing at this repository's Snakefile); `--workflow-profile none` turns it off.
#
# The jobs are short `run:` blocks that each call one rotdisp function (a Monte Carlo run takes
# ~0.1 s). Run as threads of the Snakemake process, they share its imports and its loaded numba
# kernels; without this setting every job would start a new Python and Snakemake (~2 s each).
force-use-threads: true
