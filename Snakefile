# rotdisp sweep: the Monte Carlo model over a parameter grid, gathered into one NetCDF cube.
#
#   snakemake -j2                                  run the default config (config.yaml)
#   snakemake -j2 --configfile my.yaml             or --config 'mc={particles: 20000, base_seed: 1}'
#   snakemake --report results/report.html         browsable report of the figures
#
# Results layout (everything under results/, safe to delete):
#
#   results/
#     points/mc/fill~F_beta~B_gamma~G_mixing~M_sigma~S.nc
#                        one Monte Carlo run per grid point: rmsd [m2], mean_dz [m] and their
#                        standard errors on t [s] (rotdisp.montecarlo.simulate), in the point
#                        contract of rotdisp.cube.contract; a further model writes points/<model>/
#     rmsd.nc            the cube: rmsd_mc, mean_dz_mc, rmsd_se_mc, mean_dz_se_mc, avalanches_mc on
#                        (fill, beta, gamma, mixing, sigma, t), tn(t), seed_mc, tan_alpha(beta, gamma);
#                        units, long names, provenance and the config used as attributes
#     figures/           rmsd_mc_perfect.png (Fig. 3), rmsd_mc_collisional.png (Fig. 4),
#                        rmsd_mc_nomix.png (Fig. 5), collapse.png (Eq. 12)
#     logs/mc_slice/fill~F_mixing~M_sigma~S.log, logs/cube/, logs/figures/
#                        one log per job (a slice's log: each point's equivalent `rotdisp mc` command)
#     benchmarks/mc_slice/, benchmarks/cube/, benchmarks/figures/
#                        one Snakemake benchmark TSV per job (wall time s, memory MB of its process)
#     report.html        from `snakemake --report results/report.html`
#
# Rules live in workflow/rules/, the config schema in workflow/schemas/, report captions in
# workflow/report/, the software environment in workflow/envs/ (`--sdm conda`), the jobs' thin
# scripts in workflow/scripts/; the science is in the rotdisp package. Every job is its own process.

from snakemake.utils import min_version

min_version("9.0")


configfile: "config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/mc.smk"
include: "workflow/rules/dem.smk"
include: "workflow/rules/cube.smk"
include: "workflow/rules/figures.smk"


rule all:
    input:
        cube="results/rmsd.nc",
        figures=figure_files(),
    default_target: True
