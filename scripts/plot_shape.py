#!/usr/bin/env python3
"""Plot a pellicle shape file (HDF5 written by `pellicle relax -o FILE.h5`).

Usage: plot_shape.py FILE.h5 [-o OUT.png]

Draws to one PNG (default: FILE with a .png suffix):
  * the relaxed surface `surface/x` in 3D, coloured by the local energy
    density `samples/energy_density` (a function of v only, so constant
    around each hoop), every fourth strip of faces along u darkened (the
    rods' stripes); for a shape without axial symmetry (group `around`) the
    2-D surface coloured by its own density `around/samples/energy_density`
    on (v, u), with 16 of its rods (u = const lines, pellicle_plot.rod_columns)
    drawn where they face the viewer;
  * the strain profiles against `samples/v`: the stretches (lambda_rod,
    lambda_con), the curvatures and twist (kappa1, kappa2, tau, kappa_con),
    and the shape fields (r, psi, z, and the shear gamma for the reduced model);
    for a shape without axial symmetry those of its u-average (the file's
    `samples`).

Exits with status 1 and a message if FILE is not a pellicle shape file.
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # file output only, no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pellicle  # noqa: E402
from matplotlib import cm  # noqa: E402
from pellicle_plot import density_norm, density_surface, draw_rods, load, striped_surface  # noqa: E402

# (panel title, sampled fields) for the profile panels, top to bottom.
PANELS = [
    ("stretches", ["lambda_rod", "lambda_con"]),
    ("curvatures and twist", ["kappa1", "kappa2", "tau", "kappa_con"]),
    ("shape fields", ["r", "psi", "z"]),
]


def plot_surface(ax, shape):
    """3D surface coloured by energy density, with equal axis scales: an
    axisymmetric shape's striped by hoops of w(v), one without axial symmetry
    by w(u, v) with its rods drawn."""
    x = pellicle.surface(shape)
    around = shape.around
    w = (around.samples if around is not None else shape.samples)["energy_density"]
    norm = density_norm(float(w.min()), float(w.max()))
    if around is not None:
        density_surface(ax, x, w.values, norm)
    else:
        striped_surface(ax, x, w.values, norm)
    ax.set_box_aspect(np.ptp(x.reshape(-1, 3), axis=0))
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    if around is not None:
        draw_rods(ax, x)
    bar = plt.colorbar(cm.ScalarMappable(norm, "viridis"), ax=ax, shrink=0.6, pad=0.1)
    where = "w(u, v)" if around is not None else "w"
    bar.set_label(f"energy density {where} [{w.attrs['units']}]")


def plot_profiles(axes, shape):
    """One panel per entry of PANELS, each field against v."""
    samples = shape.samples
    for ax, (title, names) in zip(axes, PANELS):
        for name in names + (["gamma"] if title == "shape fields" else []):
            if name not in samples:
                continue  # gamma exists only for the reduced model
            da = samples[name]
            ax.plot(samples.v, da, label=f"{name} [{da.attrs['units']}]")
        ax.set_title(title, fontsize="medium")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small", loc="best")
    axes[-1].set_xlabel(f"v [{samples.v.attrs['units']}]")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("file", type=Path, help="pellicle shape file (.h5)")
    parser.add_argument("-o", "--output", type=Path, help="PNG to write (default: FILE.png)")
    args = parser.parse_args(argv)
    out = args.output or args.file.with_suffix(".png")

    shape = load(pellicle.open_shape, args.file, "plot_shape.py")
    fig = plt.figure(figsize=(13, 8), layout="constrained")
    left, right = fig.subfigures(1, 2, width_ratios=[1.1, 1])
    plot_surface(left.add_subplot(projection="3d"), shape)
    plot_profiles(right.subplots(len(PANELS), 1, sharex=True), shape)
    title = (f"{shape.attrs['scene_name']}: energy {shape.attrs['energy']:.6g}, "
             f"solver {shape.solver['status']}")
    if shape.around is not None:
        a = shape.around.attrs
        title += (f"\nwithout axial symmetry (n_u = {a['n_u']}): {a['negative_eigenvalues']} negative "
                  f"eigenvalue(s) of the 2-D Hessian, finer rule {a['finer_rule_relative_difference']:.2g}; "
                  f"profiles of the u-average")
    fig.suptitle(title)
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
