"""``rotdisp kiln``: the bed depth along a kiln for a feed rate (Kramers-Croockewit, :mod:`rotdisp.montecarlo.kiln`).

Prints the uniform depth, the hold-up, the mean residence time and the profile at 11 positions;
``-o`` writes the whole profile (``points`` values) to a NetCDF file.
"""

from __future__ import annotations

import argparse

#: rows of the printed profile
PRINTED_ROWS = 11


def add_parser(sub) -> None:
    """Register ``rotdisp kiln`` on the sub-parsers ``sub`` (:func:`rotdisp.cli.build_parser`)."""
    from rotdisp.montecarlo.kiln import KilnParams
    from rotdisp.validation import add_command

    p = add_command(
        sub,
        "kiln",
        KilnParams,
        help="bed depth along a kiln for a feed rate (Kramers-Croockewit)",
        description="Bed depth h(z) along a rotary kiln from the Kramers-Croockewit (Saeman) equation "
        "Q = (4/3) pi n W(h)^3 [tan alpha - cot gamma dh/dz], z from the feed end (0) to the discharge "
        "end (L), integrated upstream from the discharge depth. SI units; angles in degrees.",
        output="NetCDF file for the whole profile (optional)",
        output_required=False,
    )
    p.set_defaults(func=run)


def profile_dataset(p, prof):
    """The profile of :func:`rotdisp.montecarlo.kiln.bed_profile` as a Dataset with units and provenance."""
    import xarray as xr

    from rotdisp.io import provenance

    names = {
        "depth": ("m", "bed depth h (Eq. 5)"),
        "fill": ("1", "fraction of the cross-section occupied by the bed (Eq. 4)"),
        "velocity": ("m s-1", "mean axial velocity of the bed Q / A(h)"),
    }
    data = {k: ("z", prof[k], {"units": u, "long_name": ln}) for k, (u, ln) in names.items()}
    coords = {"z": ("z", prof["z"], {"units": "m", "long_name": "axial position from the feed end"})}
    attrs = provenance(
        p,
        model="kiln",
        title="rotdisp: bed depth along a kiln (Kramers-Croockewit)",
        uniform_depth=prof["uniform_depth"],
        holdup=prof["holdup"],
        mean_residence=prof["mean_residence"],
    )
    return xr.Dataset(data, coords=coords, attrs=attrs)


def run(args: argparse.Namespace) -> int:
    """Run ``rotdisp kiln`` with the parsed ``args``; returns the exit status."""
    from rotdisp.io import check_output, write_netcdf
    from rotdisp.montecarlo.kiln import KilnParams, bed_profile
    from rotdisp.validation import from_args

    p = from_args(KilnParams, argparse.Namespace(**{k: v for k, v in vars(args).items() if k != "output"}))
    output = check_output(args.output) if args.output else None
    prof = bed_profile(p)
    print(f"uniform depth h_u = {prof['uniform_depth']:.6g} m")
    print(f"hold-up H = {prof['holdup']:.6g} m3, mean residence time H / Q = {prof['mean_residence']:.6g} s")
    print(f"{'z [m]':>12} {'h [m]':>12} {'fill [1]':>10} {'v [m/s]':>12}")
    rows = sorted({round(k * (p.points - 1) / (PRINTED_ROWS - 1)) for k in range(PRINTED_ROWS)})
    for i in rows:
        print(f"{prof['z'][i]:12.6g} {prof['depth'][i]:12.6g} {prof['fill'][i]:10.4f} {prof['velocity'][i]:12.6g}")
    if output is not None:
        write_netcdf(profile_dataset(p, prof), output)
    return 0
