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
#                        standard errors on t [s] (rotdisp.montecarlo.simulate); a later model
#                        writes points/<model>/ beside it
#     rmsd.nc            the cube: rmsd_mc, mean_dz_mc, rmsd_se_mc, mean_dz_se_mc, avalanches_mc on
#                        (fill, beta, gamma, mixing, sigma, t), tn(t), seed_mc, tan_alpha(beta, gamma);
#                        units, long names, provenance and the config used as attributes
#     figures/           rmsd_mc_perfect.png (Fig. 3), rmsd_mc_collisional.png (Fig. 4),
#                        rmsd_mc_nomix.png (Fig. 5), collapse.png (Eq. 12)
#     logs/mc_point/, logs/cube/, logs/figures/
#                        one log per job (for a point: the equivalent `rotdisp mc` command line)
#     benchmarks/mc_point/, benchmarks/cube/, benchmarks/figures/
#                        one Snakemake benchmark TSV per job (wall time s, memory MB); with jobs
#                        run as threads, memory and CPU columns are those of the whole process
#     report.html        from `snakemake --report results/report.html`
#
# Rules live in workflow/rules/, the config schema in workflow/schemas/, report captions in
# workflow/report/; the science is in the rotdisp package. profiles/default/config.yaml (read
# automatically) runs the short jobs as threads of this process.

from snakemake.utils import min_version

min_version("9.0")


configfile: "config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/mc.smk"
include: "workflow/rules/cube.smk"
include: "workflow/rules/figures.smk"


rule all:
    input:
        cube="results/rmsd.nc",
        figures=figure_files(),
    default_target: True
