#!/usr/bin/env python3
"""Plot a pellicle branch file (HDF5 written by `pellicle continue SCENE.toml
--param KEY --to VALUE -o FILE.h5`).

Usage: plot_branch.py FILE.h5 [-o OUT.png]

Draws to one PNG (default: FILE with a .png suffix):
  * the energy `branches/energy` against the parameter `branches/parameter`
    (each branch's points, as the package splits them), one colour per branch,
    solid where the point is a
    minimum (`unstable` = 0) and dashed where it has unstable directions;
  * where the first branch is monotone in the parameter (no fold), the same
    energies relative to the first branch's at the same parameter (so that
    branches that meet it show where they meet);
  * the end rotation `end_rotation` (psi(L0)) against the parameter, styled alike
    (where every end rotation is zero, the top's rotation being held, the
    rotation at mid-height from `samples/psi` instead);
  * the located bifurcations `branches/bifurcations` on every panel: folds
    as triangles, branch points as circles;
  * the snap-throughs `jumps` as arrows from the fold to the minimum the shape
    falls to (energy and end-rotation panels) and, where the file has barrier
    rows (`jumps/barriers`), a fourth panel: the forward and backward
    barriers between the two minima against the parameter;
  * a strip of shapes (at most 6): the first branch's first point, each
    bifurcation of the first branch, and the last point of every other branch,
    each drawn in 3D from `samples/r`, `samples/psi`, `samples/z` (every fourth
    strip of faces along u darkened so that the rods' twist shows), titled with
    its branch and parameter.

Exits with status 1 and a message if FILE is not a pellicle branch file.
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # file output only, no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pellicle  # noqa: E402
from pellicle_plot import load, quad_surface  # noqa: E402

MAX_SHAPES = 6
N_U = 48  # points around the circumference of a drawn shape


def runs(mask):
    """The maximal runs `(start, stop)` of equal values of the boolean `mask`,
    each extended by one point into the next run so that the drawn pieces join."""
    out, start = [], 0
    for i in range(1, len(mask) + 1):
        if i == len(mask) or mask[i] != mask[start]:
            out.append((start, min(i + 1, len(mask)), bool(mask[start])))
            start = i
    return out


def draw_branch(ax, x, y, stable, colour, label):
    """`y` against `x`, solid where `stable`, dashed elsewhere."""
    for k, (a, b, s) in enumerate(runs(stable)):
        ax.plot(x[a:b], y[a:b], "-" if s else "--", color=colour, label=label if k == 0 else None)


def surface(samples_r, samples_psi, samples_z, r0):
    """The surface points `[v, u, xyz]` of one sampled shape."""
    u = np.linspace(0.0, 2 * np.pi * r0, N_U)
    theta = u[None, :] / r0 + samples_psi[:, None]
    r = samples_r[:, None]
    return np.stack([r * np.cos(theta), r * np.sin(theta), np.repeat(samples_z[:, None], N_U, 1)], -1)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file")
    parser.add_argument("-o", "--output")
    args = parser.parse_args(argv)
    continuation = load(pellicle.open_branch, args.file, "plot_branch.py")
    key = continuation.attrs["parameter"]
    scene = continuation.attrs["scene"]
    r0 = 1.0
    for line in scene.splitlines():
        if line.replace(" ", "").startswith("R0="):
            r0 = float(line.split("=", 1)[1].split("#")[0])
    branches = continuation.branches
    jumps = continuation.jumps
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]

    first = branches[0]
    p0, e0 = first.points["parameter"].values, first.points["energy"].values
    monotone = len(p0) > 1 and (np.all(np.diff(p0) > 0) or np.all(np.diff(p0) < 0))

    # the start, the folds where a minimum disappears, the other branches' ends,
    # then the first branch's bifurcations
    shapes = [(0, 0)]
    if jumps is not None:
        for k, j in zip(jumps["branch"].values.astype(int), jumps["bifurcation"].values.astype(int)):
            shapes.append((int(k), int(branches[k].bifurcations["point"][j])))
    shapes += [(k, len(b.points["parameter"]) - 1) for k, b in enumerate(branches) if k > 0]
    if first.bifurcations is not None:
        shapes += [(0, int(i)) for i in first.bifurcations["point"].values]
    shapes = list(dict.fromkeys(shapes))[:MAX_SHAPES]

    barriers = [b for b in continuation.barriers if len(b["parameter"]) > 0]
    top = 4 if barriers else 3
    fig = plt.figure(figsize=(3.2 * MAX_SHAPES, 8.5))
    grid = fig.add_gridspec(2, 12)
    shape_width = 12 // MAX_SHAPES
    width = 12 // top
    panels = [fig.add_subplot(grid[0, i * width:(i + 1) * width]) for i in range(top)]
    (ax_e, ax_rel, ax_psi) = panels[:3]
    # where the top's rotation is held (every end rotation zero), the rotation
    # at mid-height shows the twist instead
    held = all(np.all(np.abs(b.points["end_rotation"].values) < 1e-12) for b in branches)
    rotation = "psi(L0/2)" if held else "psi(L0)"

    def twist(b):
        if not held:
            return b.points["end_rotation"].values
        psi = b.samples["psi"].values
        return psi[:, psi.shape[1] // 2]

    for k, b in enumerate(branches):
        p, e, psi = b.points["parameter"].values, b.points["energy"].values, twist(b)
        stable = b.points["unstable"].values == 0
        c = colours[k % len(colours)]
        label = f"branch {b.name}"
        draw_branch(ax_e, p, e, stable, c, label)
        draw_branch(ax_psi, p, psi, stable, c, label)
        if monotone:
            order = np.argsort(p0)
            inside = (p >= p0.min()) & (p <= p0.max())
            rel = e[inside] - np.interp(p[inside], p0[order], e0[order])
            draw_branch(ax_rel, p[inside], rel, stable[inside], c, label)
        if b.bifurcations is not None:
            idx = b.bifurcations["point"].values.astype(int)
            fold = b.bifurcations["fold"].values.astype(bool)
            for i, is_fold in zip(idx, fold):
                style = dict(marker="v" if is_fold else "o", color="k", zorder=5, markersize=7, linestyle="none")
                ax_e.plot(p[i], e[i], **style)
                ax_psi.plot(p[i], psi[i], **style)
                if monotone:
                    ax_rel.plot(p[i], e[i] - np.interp(p[i], p0[np.argsort(p0)], e0[np.argsort(p0)]), **style)
    if jumps is not None:
        j = {name: jumps[name].values for name in jumps.data_vars}
        for a, b, e0, e1, r0_, r1 in zip(j["fold"], j["past"], j["fold_energy"], j["energy"],
                                         j["fold_end_rotation"], j["end_rotation"]):
            arrow = dict(arrowstyle="->", color="crimson", lw=1.5)
            ax_e.annotate("", xy=(b, e1), xytext=(a, e0), arrowprops=arrow)
            ax_psi.annotate("", xy=(b, r1), xytext=(a, r0_), arrowprops=arrow)
    if barriers:
        ax_b = panels[3]
        for k, b in enumerate(barriers):
            p = b["parameter"].values
            ax_b.plot(p, b["forward"].values, "o-", color=colours[k % len(colours)],
                      label=f"jump {k}: forward (from the minimum that disappears)")
            ax_b.plot(p, b["backward"].values, "s--", color=colours[k % len(colours)], label=f"jump {k}: backward")
        ax_b.set(xlabel=key, ylabel="barrier", title="barriers between the coexisting minima (NEB)")
        ax_b.legend(fontsize=6)
    # the energy axis shows the minima: unstable branches far above are clipped
    stable_e = np.concatenate([b.points["energy"].values[b.points["unstable"].values == 0] for b in branches])
    if len(stable_e) > 1 and np.ptp(stable_e) > 0:
        lo, hi = stable_e.min(), stable_e.max()
        ax_e.set_ylim(lo - 0.15 * (hi - lo), hi + 0.35 * (hi - lo))
    ax_e.plot([], [], "kv", linestyle="none", label="fold")
    ax_e.plot([], [], "ko", linestyle="none", label="branch point")
    if jumps is not None:
        ax_e.plot([], [], color="crimson", label="snap-through")
    ax_e.set(xlabel=key, ylabel="energy", title="energy (solid: minimum, dashed: unstable)")
    ax_psi.set(xlabel=key, ylabel=f"{rotation} [rad]",
               title="end rotation psi(L0)" if not held else "rotation at mid-height psi(L0/2) (the top's is held)")
    if monotone:
        ax_rel.set(xlabel=key, ylabel="energy - branch 000", title="energy relative to the first branch")
    else:
        ax_rel.set_axis_off()
        ax_rel.text(0.5, 0.5, "the first branch folds:\nno relative energies", ha="center", transform=ax_rel.transAxes)
    ax_e.legend(fontsize=7)

    for j, (k, i) in enumerate(shapes):
        b = branches[k]
        s = b.samples.isel(point=i)
        x = surface(s["r"].values, s["psi"].values, s["z"].values, r0)
        ax = fig.add_subplot(grid[1, j * shape_width:(j + 1) * shape_width], projection="3d")
        faces = np.full(x.shape[:2] + (4,), (0.55, 0.7, 0.9, 1.0))
        faces[:, ::4, :3] *= 0.45
        quad_surface(ax, x, faces)
        point = b.points.isel(point=i)
        ax.set_title(f"branch {b.name}, {key} = {float(point['parameter']):.5g}\n"
                     f"E = {float(point['energy']):.6g}, unstable {int(point['unstable'])}", fontsize=8)
        ax.set_box_aspect((1, 1, max(1.0, float(np.ptp(x[..., 2])) / max(float(np.ptp(x[..., 0])), 1e-9))))
        ax.set_axis_off()
    out = Path(args.output) if args.output else Path(args.file).with_suffix(".png")
    fig.suptitle(f"{Path(args.file).name}: continuation in {key}")
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
