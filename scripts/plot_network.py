#!/usr/bin/env python3
"""Plot the disconnectivity graph of a network file (HDF5 written by `pellicle
minima SCENE.toml -o FILE.h5`).

Usage: plot_network.py FILE.h5 [-o OUT.png]

Draws the disconnectivity graph (Becker & Karplus 1997) of the file's `tree`:
each minimum a vertical line rising from its energy (`minima/energy`), each
join a horizontal bar at the saddle energy that first connects two sets of
minima (`tree/energy`), from which the joined set's line rises on to its next
join. The minima are ordered along the axis so that no lines cross, and each
is labelled with its index and `psi(L0)`. Minima that no converged band
reaches stand apart, their lines drawn to the top.

`lines(network)` returns the graph's segments (the data the picture draws),
for tests and for other plots.

Exits with status 1 and a message if FILE is not a pellicle network file or
holds no tree.
"""
import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # file output only
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pellicle  # noqa: E402
from pellicle_plot import load  # noqa: E402


def lines(network):
    """The graph of `network` (a pellicle.Network): `(x, verticals, bars)`
    with `x[k]` the axis position of minimum k, `verticals` a list of
    `(set, x, bottom, top)` (a minimum or join set's line) and `bars` a list
    of `(join, x_left, x_right, energy)`."""
    energy = network.minima["energy"].values
    k = len(energy)
    tree = network.tree
    joins = [] if tree is None else list(zip(tree["left"].values.astype(int), tree["right"].values.astype(int),
                                             tree["energy"].values))
    children = {k + j: (a, b) for j, (a, b, _) in enumerate(joins)}
    height = {k + j: e for j, (_, _, e) in enumerate(joins)}
    height.update({i: energy[i] for i in range(k)})
    parent = {}
    for s, (a, b) in children.items():
        parent[a] = parent[b] = s
    roots = [s for s in range(k + len(joins)) if s not in parent]
    top = max(list(energy) + [e for *_, e in joins]) * 1.02 + 1e-12
    order = []

    def leaves(s):
        if s < k:
            order.append(s)
        else:
            a, b = children[s]
            leaves(a)
            leaves(b)

    for r in sorted(roots, key=lambda s: height[s]):
        leaves(r)
    x = np.empty(k)
    x[order] = np.arange(k)
    pos = {i: x[i] for i in range(k)}
    for j, (a, b, _) in enumerate(joins):
        pos[k + j] = 0.5 * (pos[a] + pos[b])
    verticals = [(s, pos[s], height[s], height[parent[s]] if s in parent else top)
                 for s in range(k + len(joins))]
    bars = [(k + j, pos[a], pos[b], e) for j, (a, b, e) in enumerate(joins)]
    return x, verticals, bars


def draw(ax, network):
    x, verticals, bars = lines(network)
    for _, xs, bottom, top in verticals:
        ax.plot([xs, xs], [bottom, top], "-", color="tab:blue", lw=1.5)
    for _, left, right, e in bars:
        ax.plot([left, right], [e, e], "-", color="tab:blue", lw=1.5)
    psi = network.minima["end_rotation"].values
    ax.set_xticks(x, [f"{i}\n{p:+.2f}" for i, p in enumerate(psi)], fontsize="x-small")
    ax.set_xlabel("minimum (index and psi(L0) in rad)")
    ax.set_ylabel(f"energy [{network.minima['energy'].attrs.get('units', '')}]")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file", type=Path)
    ap.add_argument("-o", "--output", type=Path)
    args = ap.parse_args()
    out = args.output or args.file.with_suffix(".png")
    network = load(pellicle.open_network, args.file, "plot_network.py")
    if network.tree is None:
        sys.exit(f"plot_network.py: error: {args.file} holds no disconnectivity tree (no band converged)")
    fig, ax = plt.subplots(figsize=(max(6, 0.35 * network.minima.sizes["minimum"]), 5), layout="constrained")
    draw(ax, network)
    ax.set_title(f"{network.attrs.get('scene_name', '?')}: disconnectivity graph of "
                 f"{network.minima.sizes['minimum']} minima")
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
