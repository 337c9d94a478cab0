# Figures of the cube (rotdisp.cube.figures), flagged for `snakemake --report results/report.html`.


rule fig_perfect:
    """Fig. 3: RMSD(t), perfect mixing, no collisional dispersion, paper conditions."""
    input:
        cube="results/rmsd.nc",
    output:
        png=report("results/figures/rmsd_mc_perfect.png", caption="../report/rmsd_mc_perfect.rst",
                   category="Monte Carlo", labels={"figure": "Fig. 3: perfect mixing"}),
    log:
        "results/logs/figures/rmsd_mc_perfect.log",
    benchmark:
        "results/benchmarks/figures/rmsd_mc_perfect.tsv"
    params:
        kwargs={"beta": FIG["beta"], "gamma": FIG["gamma"]},
        name="rmsd_mc_perfect",
        module="figures",
        code=FIGURE_CODE,
    resources:
        runtime=5,
    localrule: True  # cheap: on a cluster it runs on the submitting host
    conda:
        "../envs/rotdisp.yaml"
    script:
        "../scripts/figure.py"


rule fig_collisional:
    """Fig. 4, Monte Carlo curves: perfect mixing with collisional dispersion (sigma = 0 dashed)."""
    input:
        cube="results/rmsd.nc",
    output:
        png=report("results/figures/rmsd_mc_collisional.png", caption="../report/rmsd_mc_collisional.rst",
                   category="Monte Carlo", labels={"figure": "Fig. 4: collisional dispersion"}),
    log:
        "results/logs/figures/rmsd_mc_collisional.log",
    benchmark:
        "results/benchmarks/figures/rmsd_mc_collisional.tsv"
    params:
        kwargs={"beta": FIG["beta"], "gamma": FIG["gamma"], "sigma": FIG["sigma_collisional"]},
        name="rmsd_mc_collisional",
        module="figures",
        code=FIGURE_CODE,
    resources:
        runtime=5,
    localrule: True  # cheap: on a cluster it runs on the submitting host
    conda:
        "../envs/rotdisp.yaml"
    script:
        "../scripts/figure.py"


rule fig_nomix:
    """Fig. 5: RMSD(t) without mixing in avalanches (w2 = w1), no collisional dispersion."""
    input:
        cube="results/rmsd.nc",
    output:
        png=report("results/figures/rmsd_mc_nomix.png", caption="../report/rmsd_mc_nomix.rst",
                   category="Monte Carlo", labels={"figure": "Fig. 5: no mixing"}),
    log:
        "results/logs/figures/rmsd_mc_nomix.log",
    benchmark:
        "results/benchmarks/figures/rmsd_mc_nomix.tsv"
    params:
        kwargs={"beta": FIG["beta"], "gamma": FIG["gamma"]},
        name="rmsd_mc_nomix",
        module="figures",
        code=FIGURE_CODE,
    resources:
        runtime=5,
    localrule: True  # cheap: on a cluster it runs on the submitting host
    conda:
        "../envs/rotdisp.yaml"
    script:
        "../scripts/figure.py"


rule fig_collapse:
    """Eq. 12: RMSD / (tan^2 alpha R^2) against tn for every (beta, gamma) of the grid, sigma = 0
    (with the DEM at its measured gamma when the sweep has it)."""
    input:
        cube="results/rmsd.nc",
    output:
        png=report("results/figures/collapse.png",
                   caption="../report/collapse_with_dem.rst" if "dem" in MODELS else "../report/collapse.rst",
                   category="Monte Carlo", labels={"figure": "Eq. 12: scaling collapse"}),
    log:
        "results/logs/figures/collapse.log",
    benchmark:
        "results/benchmarks/figures/collapse.tsv"
    params:
        kwargs={"sigma": 0.0},
        name="collapse",
        module="dem_figures" if "dem" in MODELS else "figures",
        code=FIGURE_CODE,
    resources:
        runtime=5,
    localrule: True  # cheap: on a cluster it runs on the submitting host
    conda:
        "../envs/rotdisp.yaml"
    script:
        "../scripts/figure.py"


# The DEM's figures (rotdisp.cube.dem_figures), one rule each: the cube, or DEM point files, or a trajectory.
for _name, (_inputs, _kwargs) in DEM_FIGURES.items():

    rule:
        name:
            f"fig_{_name}"
        input:
            **_inputs,
        output:
            png=report(f"results/figures/{_name}.png", caption=f"../report/{_name}.rst", category="DEM",
                       labels={"figure": _name}),
        log:
            f"results/logs/figures/{_name}.log",
        benchmark:
            f"results/benchmarks/figures/{_name}.tsv"
        params:
            name=_name,
            module="dem_figures",
            kwargs=_kwargs,
            code=FIGURE_CODE,
        resources:
            runtime=10,
        localrule: True
        conda:
            "../envs/rotdisp.yaml"
        script:
            "../scripts/figure.py"

