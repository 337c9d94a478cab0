"""The synthetic cube of the figure tests (tests/test_cube_dem_figures.py, test_cube_study_figures.py).

It has the layout of the sweep's results/rmsd.nc: the Monte Carlo on (fill, beta, gamma, mixing,
sigma, t), the DEM on (fill, beta, length, t) NaN after its window and at the betas it did not
run, and the union beta axis (the Monte Carlo NaN at beta = 0). Every array holds distinct random
numbers, so that a curve taken from the wrong point cannot match.
"""

import numpy as np
import xarray as xr

from rotdisp import geometry

R, RPS = 0.05, 1 / 12  # the drum [m, rev/s]
FILLS, BETAS, GAMMAS = [0.26, 0.5], [0.0, 5.0, 7.5], [24.0, 28.0]
MC_BETAS, DEM_BETAS = [5.0, 7.5], [0.0, 7.5]
T = np.arange(13) * 0.5  # s; the DEM's window ends at 4 s
DEM_T = T <= 4.0
N_PER_FILL = {0.26: 800, 0.5: 1600}


def synthetic_cube(lengths=(0.021,), n_as_variable=False, seed=0) -> xr.Dataset:
    """The cube (module docstring) at the DEM's cell ``lengths``, random numbers from ``seed``; the
    DEM's particle count as a variable n_particles_dem (``n_as_variable``) or as one attribute."""
    rng = np.random.default_rng(seed)
    dims_mc = ("fill", "beta", "gamma", "mixing", "sigma", "t")
    coords = dict(
        fill=FILLS,
        beta=BETAS,
        gamma=GAMMAS,
        mixing=["none", "perfect"],
        sigma=[0.0, 0.055],
        length=list(lengths),
        t=("t", T, {"units": "s"}),
    )
    mc_shape = (2, 3, 2, 2, 2, T.size)
    mc_ok = xr.DataArray(np.isin(BETAS, MC_BETAS), dims="beta", coords={"beta": BETAS})

    def mc():
        return xr.DataArray(rng.uniform(1e-6, 1e-4, mc_shape), dims=dims_mc).where(mc_ok)

    dem_ok = xr.DataArray(np.isin(BETAS, DEM_BETAS), dims="beta", coords={"beta": BETAS}) & xr.DataArray(
        DEM_T, dims="t", coords={"t": T}
    )

    def dem(*extra_dims, lo=1e-6, hi=1e-4):
        shape = (2, 3, len(lengths)) + tuple(2 for _ in extra_dims) + (T.size,)
        return xr.DataArray(
            rng.uniform(lo, hi, shape),
            dims=("fill", "beta", "length", *extra_dims, "t"),
            coords={"beta": BETAS, "t": T},
        ).where(dem_ok)

    def measured(lo, hi):
        v = xr.DataArray(
            rng.uniform(lo, hi, (2, 3, len(lengths))), dims=("fill", "beta", "length"), coords={"beta": BETAS}
        )
        return v.where(xr.DataArray(np.isin(BETAS, DEM_BETAS), dims="beta", coords={"beta": BETAS}))

    velocity = measured(1e-4, 2e-3)
    velocity.loc[dict(beta=0.0)] = rng.normal(0.0, 1e-5, (2, len(lengths)))
    cube = xr.Dataset(
        {
            "rmsd_mc": mc(),
            "rmsd_se_mc": mc() * 0.01,
            "mean_dz_mc": mc(),
            "tan_alpha": (("beta", "gamma"), [[geometry.tan_alpha(b, g) for g in GAMMAS] for b in BETAS]),
            "rmsd_dem": dem(),
            "rmsd_dem_err": dem(lo=1e-8, hi=1e-6),
            "mean_dz_dem": dem(),
            "mean_dz_se_dem": dem(),
            "gamma_dem": measured(27.0, 29.5),
            "fill_dem": measured(0.22, 0.25),
            "axial_velocity_dem": velocity,
            "sigma_cal": (("fill", "length"), rng.uniform(0.04, 0.06, (2, len(lengths)))),
            "sigma_cal_err": (("fill", "length"), rng.uniform(0.001, 0.005, (2, len(lengths)))),
            "rmsd_cal_unit": (
                ("fill", "length", "t"),
                np.where(DEM_T, rng.uniform(1e-3, 1e-2, (2, len(lengths), T.size)), np.nan),
            ),
            "rmsd_mc_matched": dem("mixing"),
            "rmsd_se_mc_matched": dem("mixing", lo=1e-9, hi=1e-8),
        },
        coords={**coords, "tn": ("t", T * RPS, {"units": "1"})},
        attrs=dict(
            radius_mc=R, rps_mc=RPS, particles_mc=300, radius_dem=R, rps_dem=RPS, segment_dem=4.0, segments_dem=2
        ),
    )
    n = xr.DataArray(
        [[[N_PER_FILL[f] * L / lengths[0] for L in lengths]] * 3 for f in FILLS], dims=("fill", "beta", "length")
    )
    cube = cube.merge(layer_dataset(cube, rng))
    if n_as_variable:
        cube["n_particles_dem"] = n
    else:
        cube.attrs["n_particles_dem"] = 1000
    return cube


def layer_dataset(cube, rng) -> xr.Dataset:
    """The flowing layer's variables on the DEM's axes (random, NaN where the DEM did not run; the point
    at fill 0.5 has none, as a trajectory without velocities)."""
    dem = ("fill", "beta", "length")
    shape = tuple(cube.sizes[d] for d in dem)
    ok = xr.DataArray(np.isin(BETAS, DEM_BETAS), dims="beta", coords={"beta": BETAS}) & xr.DataArray(
        [True, False], dims="fill", coords={"fill": FILLS}
    )
    nb, nc, nd = 20, 20, 30
    centres = (np.arange(nb) + 0.5) / nb

    def var(lo, hi, *extra):
        sizes = {"w1_frac": nb, "w2_frac": nb, "chord_frac": nc, "layer_depth": nd}
        return xr.DataArray(rng.uniform(lo, hi, shape + tuple(sizes[e] for e in extra)), dims=dem + extra).where(ok)

    out = xr.Dataset(
        {
            "landing_joint_density": var(0.0, 2.0, "w1_frac", "w2_frac"),
            "landing_density": var(0.0, 2.0, "w1_frac", "w2_frac"),
            "landing_mean_dem": var(0.3, 0.9, "w1_frac"),
            "transit_time_binned_dem": var(0.1, 1.0, "chord_frac"),
            "passage_dz_binned_dem": var(1e-3, 5e-3, "chord_frac"),
            "velocity_profile_dem": var(-0.05, 0.2, "layer_depth"),
            "passages_dem": var(100, 1000),
            "passage_corr_dem": var(0.0, 1.0),
            "half_chord_dem": var(0.035, 0.045),
            "surface_velocity_dem": var(0.05, 0.2),
            "layer_thickness_dem": var(0.005, 0.01),
            "shear_rate_dem": var(5.0, 30.0),
            "entry_rate_dem": var(0.1, 0.3),
            "passage_chord_dem": var(0.04, 0.06),
            "passage_dz_dem": var(0.004, 0.008),
            "layer_fraction_dem": var(0.1, 0.4),
            "bed_axial_velocity_dem": var(1e-5, 1e-4),
            **{
                v: var(0.01, 1.0)
                for v in (
                    "transit_t0_dem",
                    "transit_t0_err_dem",
                    "transit_slope_dem",
                    "transit_slope_err_dem",
                    "passage_slope_dem",
                    "sigma_passage_dem",
                    "sigma_passage_err_dem",
                )
            },
        },
        coords={
            "w1_frac": centres,
            "w2_frac": centres,
            "chord_frac": 2 * centres,
            "layer_depth": np.linspace(-0.01, 0.1, nd),
        },
    )
    out["passage_velocity_dem"] = out["entry_rate_dem"] * out["passage_dz_dem"]  # as rotdisp.dem.passages
    return out
