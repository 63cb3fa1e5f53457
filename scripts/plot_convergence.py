#!/usr/bin/env python3
"""Plot a convergence study (HDF5 written by `pellicle converge -o STEM`).

Usage: plot_convergence.py STEM.h5 [-o OUT.png]

Draws the error of the quantity of interest against the wall time on log-log axes,
one line per refined knob (levels with zero error, i.e. the reference level itself,
are left out since they have no place on a log axis). Exits with status 1 and a
message if the file is not a pellicle convergence file.
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pellicle  # noqa: E402
from pellicle_plot import load  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file", type=Path)
    ap.add_argument("-o", "--output", type=Path)
    args = ap.parse_args()
    out = args.output or args.file.with_suffix(".png")
    study = load(pellicle.open_convergence, args.file, "plot_convergence.py")
    fig, ax = plt.subplots(figsize=(7, 5))
    for knob, g in study.knobs.items():
        t, err, val = g["seconds"].values, g["error"].values, g["value"].values
        keep = err > 0
        if not keep.any():
            continue
        label = f"{knob} ({g.attrs['reference_kind']} reference"
        if "observed_order" in g.attrs:
            label += f", order {g.attrs['observed_order']:.2f}"
        ax.loglog(t[keep], err[keep], "o-", label=label + ")")
        for ti, ei, vi in zip(t[keep], err[keep], val[keep]):
            ax.annotate(f"{vi:g}", (ti, ei), textcoords="offset points", xytext=(4, 4), fontsize="x-small")
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel("error of the quantity of interest [energy]")
    ax.set_title(f"{study.attrs['scene_name']}: error against run time")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
