# rotdisp sweep: the Monte Carlo model and the DEM over parameter grids, the paper's method between
# them (sigma calibrated on the horizontal drum, the Monte Carlo matched to every DEM point), all
# gathered into one NetCDF cube.
#
#   snakemake -j2                                  run the default config (config.yaml)
#   snakemake -j2 --configfile config_paper.yaml   the paper's scale (merged over config.yaml)
#   snakemake -j2 --config 'mc={particles: 20000}' or change single values
#   snakemake --report results/report.html         browsable report of the figures
#
# Results layout (everything under results/, safe to delete):
#
#   results/
#     points/mc/fill~F_beta~B_gamma~G_mixing~M_sigma~S.nc
#                        one Monte Carlo run per grid point (rotdisp.montecarlo.simulate)
#     points/rtd/fill~F_beta~B_gamma~G_mixing~M_sigma~S.nc
#                        its residence times in the kilns of kiln.lengths (rotdisp.montecarlo.rtd)
#     dem/fill~F_beta~B_length~L.nc
#                        one DEM trajectory per DEM point (rotdisp dem; while running also
#                        .ckpt.npz and .parts/, from which a killed run continues)
#     points/dem/fill~F_beta~B_length~L.nc
#                        its analysis (rotdisp dem-analyse): RMSD(t) on the sweep's t, gamma, fill, ...
#     points/cal/fill~F_length~L.nc
#                        sigma calibrated on the horizontal drum (beta 0) of each (fill, L)
#     points/mc_matched/fill~F_beta~B_mixing~M_length~L.nc
#                        the Monte Carlo at a DEM point's measured gamma and fill and calibrated sigma
#     points/mc_measured/, points/p_fit/, points/rtd_measured/ (fill~F_beta~B_length~L.nc)
#                        the Monte Carlo with a DEM point's measured avalanche, p of partial mixing
#                        fitted to its RMSD, the measured Monte Carlo's residence times in the kilns
#                        (every points/ file is in the point contract of rotdisp.points.contract; with
#                        dem.grid.rougheners every DEM-derived name ends in _rougheners~N, the wall)
#     rmsd.nc            the cube (rotdisp.cube): rmsd_mc, ... on (fill, beta, gamma, mixing, sigma, t);
#                        rmsd_dem, rmsd_dem_err, gamma_dem, fill_dem, axial_velocity_dem on
#                        (fill, beta, length[, t]); sigma_cal(fill, length); rmsd_mc_matched on
#                        (fill, beta, mixing, length, t); rtd_mc, mean_residence_mc, d_ax_mc,
#                        peclet_mc, ... on (fill, beta, gamma, mixing, sigma, kiln_length[, theta]);
#                        rtd_mc_measured, peclet_mc_measured, ... on (fill, beta, length, kiln_length);
#                        the DEM's wall rougheners (an axis where swept, else a scalar);
#                        tn(t), tan_alpha(beta, gamma); units, long
#                        names, provenance and the config used as attributes
#     figures/           rmsd_mc_perfect.png (Fig. 3), rmsd_mc_collisional.png (Fig. 4),
#                        rmsd_mc_nomix.png (Fig. 5), collapse.png (Eq. 12), rmsd_dem_vs_mc.png (Fig. 4
#                        with the DEM), rmsd_dem_vs_nomix.png, sigma_calibration.png,
#                        displacement_map.png (Fig. 7), snapshot.png (Fig. 6), axial_velocity.png,
#                        length_independence.png (two or more L), fill_dependence.png and
#                        landing_correlation.png (two or more fills), rtd.png, peclet.png,
#                        dispersion_share.png (the kiln)
#     logs/<rule>/<job>.log, benchmarks/<rule>/<job>.tsv
#                        one log and one Snakemake benchmark (wall time s, memory MB of its process) per
#                        job; a slice's log holds each point's equivalent `rotdisp mc` command
#     report.html        from `snakemake --report results/report.html`
#
# Rules live in workflow/rules/, the config schema in workflow/schemas/, report captions in
# workflow/report/, the software environment in workflow/envs/ (`--sdm conda`), the jobs' thin
# scripts in workflow/scripts/; the science is in the rotdisp package. Every job is its own process; one job draws every figure.

from snakemake.utils import min_version

min_version("9.0")


configfile: "config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/mc.smk"
if "dem" in MODELS:

    include: "workflow/rules/dem.smk"


include: "workflow/rules/cube.smk"
include: "workflow/rules/figures.smk"


rule all:
    localrule: True
    input:
        cube=CUBE_FILE,
        figures=figure_files(),
    default_target: True
