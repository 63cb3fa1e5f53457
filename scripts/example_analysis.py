#!/usr/bin/env python3
"""An example analysis with the reader package (python/pellicle): the lowest
barrier of a neb sweep, and the strains of its saddle against its endpoints'.

Usage: example_analysis.py SUMMARY.h5 [-o OUT.png]

Loads the summary of a neb sweep (`pellicle sweep SWEEP.toml`, e.g.
configs/sweeps/chiral-map.toml, whose summary is
configs/sweeps/chiral-map/summary.h5) into pandas, picks the done point of the
lowest forward barrier, loads that point's path file and draws the strains of
MODEL.md §2 against v (one panel each): the saddle's (the path's saddle image)
against those of the two endpoints (the band's first and last image). Prints
what it picked. Writes OUT.png (default: lowest-barrier.png beside the summary).
"""
import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # file output only
import matplotlib.pyplot as plt  # noqa: E402
import pellicle  # noqa: E402

STRAINS = ["lambda_rod", "lambda_con", "kappa1", "kappa2", "tau", "kappa_con"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("summary", type=Path, help="a neb sweep's OUTPUT/summary.h5")
    parser.add_argument("-o", "--output", type=Path,
                        help="the PNG (default: lowest-barrier.png beside SUMMARY)")
    args = parser.parse_args(argv)

    sweep = pellicle.open_sweep(args.summary)
    if sweep.attrs["job"] != "neb":
        sys.exit(f"example_analysis.py: error: {args.summary} is a {sweep.attrs['job']} sweep, not neb")
    axes = [k for k in sweep.coords if k != "point"]
    table = sweep.to_dataframe()  # one row per point: the axes, status, done, barriers, file, ...
    done = table[table.done == 1]
    if done.empty:
        sys.exit(f"example_analysis.py: error: {args.summary}: no point is done yet")
    best = done.sort_values("forward_barrier").iloc[0]
    where = ", ".join(f"{k} = {best[k]:g}" for k in axes)
    print(f"lowest forward barrier of {len(done)} done points: point {best.name} ({where}): "
          f"{best.forward_barrier:.6g} (backward {best.backward_barrier:.6g}), {best.file}")

    band = pellicle.open_path(args.summary.parent / best.file)
    k = band.saddle.attrs["image"]
    order = "first-order saddle" if band.saddle.attrs["is_first_order"] else "NOT a first-order saddle"
    print(f"saddle: image {k} of {len(band.images)}, E = {band.images[k].attrs['energy']:.8g} ({order}); "
          f"endpoints E = {band.images[0].attrs['energy']:.8g}, {band.images[-1].attrs['energy']:.8g}")

    shapes = [(band.images[0], "start (image 0)", "tab:blue", "-"),
              (band.images[k], f"saddle (image {k})", "tab:red", "-"),
              (band.images[-1], f"end (image {len(band.images) - 1})", "tab:green", "--")]
    fig, panels = plt.subplots(2, 3, figsize=(13, 7), sharex=True, layout="constrained")
    for ax, name in zip(panels.flat, STRAINS):
        for shape, label, colour, style in shapes:
            strain = shape.samples[name]
            ax.plot(strain.v, strain, style, color=colour, label=label)
        ax.set_title(f"{name} [{strain.attrs['units']}]", fontsize="medium")
        ax.grid(alpha=0.3)
    for ax in panels[-1]:
        ax.set_xlabel(f"v [{strain.v.attrs['units']}]")
    panels[0, 0].legend(fontsize="small")
    fig.suptitle(f"{band.attrs['scene_name']} at {where}: forward barrier {best.forward_barrier:.5g}; "
                 f"the saddle's strains against the endpoints'")
    out = args.output or args.summary.with_name("lowest-barrier.png")
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
