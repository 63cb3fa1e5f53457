#!/usr/bin/env python3
"""Plot a 2-axis product sweep (the summary `OUTPUT/summary.h5` written by
`pellicle sweep SWEEP.toml`) as a heat map.

Usage: plot_sweep.py SUMMARY.h5 [-o OUT.png] [--quantity Q] [--x KEY --y KEY]
                     [--scale auto|linear|log] [--no-values] [--no-pitchfork]

Draws to one PNG (default: SUMMARY with a .png suffix):
  * the quantity Q of every point (a per-point dataset of the summary; default
    `forward_barrier` for a neb sweep, `energy` for relax, `end_energy` for
    continue; the job's energies are in the scene's energy units, barriers
    being the saddle's energy minus an endpoint's) as cells over the two axes
    `axes/KEY`, at the axes' actual values (cell edges halfway between them, in
    the logarithm where an axis is closer to geometric than to arithmetic
    spacing, which is then drawn on a log axis), each cell labelled with its
    value unless --no-values;
  * a log colour scale when every value is positive and they span more than
    two decades (--scale auto; barriers vanish at the pitchfork);
  * the points not done (`done` = 0: failed or missing) hatched grey, with a
    legend naming why (for neb, endpoints that relax to one minimum: no
    twisted minima), and the points done with a warning status (exit 2 not
    converged, exit 3 not a minimum / not a first-order saddle, among
    axisymmetric shapes or in three dimensions) outlined red;
  * where the axes are `moduli.T` and `boundary.delta` of a family-b scene
    (compressed by delta, the top free to turn), the closed-form pitchfork of
    the compressed cylinder, delta_c = L0 T / (K_rod R0^2 + T) (README,
    Continuation; 4T/(100 + T) for the default scene), where its uniform twist
    goes unstable, with L0, R0 and K_rod read from a point's scene; not with
    --no-pitchfork.

By default the axis that varies fastest over the points' index is x, the other
y. Exits with status 1 and a one-line message if SUMMARY is not a pellicle
sweep file, does not have exactly two axes (unless --x and --y name two), is
not a product grid over them, or has no dataset Q.
"""
import argparse
import sys
import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # file output only, no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pellicle  # noqa: E402
import xarray as xr  # noqa: E402
from matplotlib import colors  # noqa: E402
from matplotlib.patches import Patch, Rectangle  # noqa: E402
from pellicle_plot import load  # noqa: E402

PROGRAM = "plot_sweep.py"
DEFAULT_QUANTITY = {"neb": "forward_barrier", "relax": "energy", "continue": "end_energy"}
# the per-point datasets that are not quantities
NOT_QUANTITIES = {"index", "done", "file", "reason"}
SAME_MINIMUM = "relax to the same minimum"  # neb's reason when there is no transition


def axis_names(summary):
    """The keys of the sweep's axes, sorted: the coordinates of the Dataset of
    `pellicle.open_sweep` besides `point`."""
    return sorted(k for k in summary.coords if k != "point")


def axis_keys(summary, x=None, y=None):
    """The keys `(x, y)` of the two axes drawn: `x`, `y` if given (both must be
    axes), else the summary's two axes, the one that varies fastest over the
    points' index as x (`summary`: the Dataset of `pellicle.open_sweep`).
    Raises ValueError unless there are exactly two (or the two named exist)."""
    keys = axis_names(summary)
    if x is not None or y is not None:
        if x is None or y is None:
            raise ValueError("give both --x and --y, or neither")
        for k in (x, y):
            if k not in keys:
                raise ValueError(f"the sweep has no axis {k!r} (its axes: {', '.join(keys)})")
        if x == y:
            raise ValueError("--x and --y name the same axis")
        return x, y
    if len(keys) != 2:
        raise ValueError(f"a heat map needs a sweep of 2 axes, this one has {len(keys)} "
                         f"({', '.join(keys) or 'none'})")
    order = np.argsort(summary["point"].values, kind="stable")
    changes = [np.count_nonzero(np.diff(summary[k].values[order])) for k in keys]
    return (keys[1], keys[0]) if changes[1] >= changes[0] else (keys[0], keys[1])


def positions(summary, x, y):
    """The axes' distinct values `xs`, `ys` (ascending) and every point's cell
    `(i, j)`: `xs[j]`, `ys[i]`. Raises ValueError unless each combination of an
    x value and a y value is exactly one point (a product grid; the other axes,
    if any, constant)."""
    xv, yv = summary[x].values, summary[y].values
    xs, j = np.unique(xv, return_inverse=True)
    ys, i = np.unique(yv, return_inverse=True)
    for k in axis_names(summary):
        if k not in (x, y) and len(np.unique(summary[k].values)) > 1:
            raise ValueError(f"the axis {k!r} varies too: not a product grid over {x} and {y}")
    counts = np.zeros((len(ys), len(xs)), dtype=int)
    np.add.at(counts, (i, j), 1)
    if not np.all(counts == 1):
        raise ValueError(f"not a product grid over {x} and {y}: {len(xv)} points for "
                         f"{len(xs)} x {len(ys)} value pairs")
    return xs, ys, i, j


def cells(summary, name, x, y):
    """The per-point variable `name` on the grid: `a[i, j]` at `(xs[j], ys[i])`."""
    xs, ys, i, j = positions(summary, x, y)
    out = np.zeros((len(ys), len(xs)), dtype=summary[name].dtype)
    out[i, j] = summary[name].values
    return out


def default_quantity(summary):
    """The quantity drawn when none is asked for: the job's headline number."""
    return DEFAULT_QUANTITY.get(summary.attrs.get("job", ""), "forward_barrier")


def grid(summary, quantity=None, x=None, y=None):
    """The heat map's data: the x axis's values `xs`, the y axis's `ys` and the
    masked array `z[i, j]` of `quantity` at `(xs[j], ys[i])`, masked exactly
    where the point is not done (`done` = 0). `summary` is the Dataset of
    `pellicle.open_sweep`, or an open summary file (h5py), which is read by
    its name; `quantity` defaults to the job's headline number, `x` and `y` to
    the axes as `axis_keys` chooses. Raises ValueError for a sweep that is not
    a 2-axis product grid or has no such quantity."""
    if not isinstance(summary, xr.Dataset):
        summary = pellicle.open_sweep(summary.filename)
    x, y = axis_keys(summary, x, y)
    quantity = quantity or default_quantity(summary)
    if quantity not in summary.data_vars or quantity in NOT_QUANTITIES:
        names = sorted(k for k in summary.data_vars if k not in NOT_QUANTITIES)
        raise ValueError(f"the summary has no quantity {quantity!r} (it has: {', '.join(names)})")
    values = cells(summary, quantity, x, y).astype(float)
    done = cells(summary, "done", x, y)
    xs, ys, _, _ = positions(summary, x, y)
    return xs, ys, np.ma.masked_array(values, mask=done == 0)


def geometric(values):
    """Whether the ascending `values` are positive and closer to geometric
    spacing than to arithmetic (relative spread of the log steps smaller than
    that of the steps); never for fewer than three values."""
    if len(values) < 3 or values[0] <= 0:
        return False
    lin, log = np.diff(values), np.diff(np.log(values))
    return np.std(log) / np.mean(log) < np.std(lin) / np.mean(lin)


def edges(values, log):
    """Cell edges around the ascending `values`: halfway between neighbours
    (in the logarithm if `log`), the ends extended by half a step."""
    v = np.log(values) if log else np.asarray(values, dtype=float)
    if len(v) == 1:
        e = np.array([v[0] - 0.5, v[0] + 0.5]) if log or v[0] == 0 else v[0] * np.array([0.5, 1.5])
    else:
        mid = 0.5 * (v[1:] + v[:-1])
        e = np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])
    return np.exp(e) if log else e


def point_scene(path, summary):
    """The scene (parsed TOML) of one point of the sweep: the `.toml` next to
    the first point's result in the summary's folder, or None."""
    folder = Path(path).parent
    for name in summary["file"].values:
        if name:
            scene = folder / Path(name).with_suffix(".toml")
            if scene.is_file():
                return tomllib.loads(scene.read_text())
    for scene in sorted(folder.glob("p*-*.toml")):
        return tomllib.loads(scene.read_text())
    return None


def pitchfork(scene):
    """The closed-form pitchfork of the compressed cylinder of a family-b
    scene as a function of T, `delta_c(T) = L0 T / (K_rod R0^2 + T)` (the
    uniform twist goes unstable there; README, Continuation), or None for a
    scene of another family or model."""
    if scene is None or scene.get("model", "full") != "full":
        return None
    if scene.get("boundary", {}).get("preset") != "b":
        return None
    l0, r0 = scene["geometry"]["L0"], scene["geometry"]["R0"]
    k_rod = scene["moduli"]["K_rod"]
    return lambda t: l0 * t / (k_rod * r0**2 + t)


def not_done_label(reasons, status, job):
    """Legend text for the points not done, by why: neb endpoints that relax
    to one minimum (no twisted minima), other failures, missing points."""
    same = sum(1 for r, s in zip(reasons, status) if s == 1 and SAME_MINIMUM in r)
    failed = sum(1 for s in status if s == 1) - same
    missing = len(status) - same - failed
    parts = []
    if same:
        what = "no twisted minima" if job == "neb" else "no distinct minima"
        parts.append(f"{what}: endpoints relax to one minimum ({same})")
    if failed:
        parts.append(f"failed ({failed})")
    if missing:
        parts.append(f"missing ({missing})")
    return "not done — " + ", ".join(parts)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", help="a sweep summary, OUTPUT/summary.h5")
    parser.add_argument("-o", "--output", help="the PNG (default: FILE with a .png suffix)")
    parser.add_argument("--quantity", help="the per-point dataset drawn (default: the job's: "
                        "forward_barrier for neb, energy for relax, end_energy for continue)")
    parser.add_argument("--x", help="the axis drawn along x (with --y)")
    parser.add_argument("--y", help="the axis drawn along y (with --x)")
    parser.add_argument("--scale", choices=["auto", "linear", "log"], default="auto",
                        help="the colour scale (auto: log if positive over more than two decades)")
    parser.add_argument("--no-values", action="store_true", help="do not write the values in the cells")
    parser.add_argument("--no-pitchfork", action="store_true",
                        help="do not draw the closed-form pitchfork delta_c(T)")
    args = parser.parse_args(argv)
    summary = load(pellicle.open_sweep, args.file, PROGRAM)
    try:
        x, y = axis_keys(summary, args.x, args.y)
        quantity = args.quantity or default_quantity(summary)
        xs, ys, z = grid(summary, quantity, x, y)
    except ValueError as e:
        sys.exit(f"{PROGRAM}: error: {args.file}: {e}")
    job = summary.attrs.get("job", "")
    status = cells(summary, "status", x, y)
    reason_cells = cells(summary, "reason", x, y)
    units = summary[quantity].attrs.get("units", "")
    units = "" if units == "1" else units  # counts and codes: no unit to name
    scene = point_scene(args.file, summary)

    xlog, ylog = geometric(xs), geometric(ys)
    xe, ye = edges(xs, xlog), edges(ys, ylog)
    shown = z.compressed()
    log = args.scale == "log" or (
        args.scale == "auto" and len(shown) > 0 and shown.min() > 0 and shown.max() > 100 * shown.min())
    if log and (len(shown) == 0 or shown.min() <= 0):
        sys.exit(f"{PROGRAM}: error: a log colour scale needs positive values of {quantity}")
    norm = (colors.LogNorm(shown.min(), shown.max()) if log
            else colors.Normalize(*(shown.min(), shown.max()) if len(shown) else (0, 1)))

    fig, ax = plt.subplots(figsize=(7.4, 6.2))
    ax.set_facecolor("0.85")  # under the hatching of the points not done
    mesh = ax.pcolormesh(xe, ye, z, norm=norm, cmap="viridis", shading="flat")
    bar = fig.colorbar(mesh, ax=ax)
    bar.set_label(f"{quantity}" + (f" ({units})" if units else ""))
    handles = []
    missing = np.ma.getmaskarray(z)
    for a, b in zip(*np.nonzero(missing)):
        ax.add_patch(Rectangle((xe[b], ye[a]), xe[b + 1] - xe[b], ye[a + 1] - ye[a],
                               facecolor="0.85", edgecolor="0.55", hatch="//", linewidth=0))
    if missing.any():
        label = not_done_label(reason_cells[missing], status[missing], job)
        handles.append(Patch(facecolor="0.85", edgecolor="0.55", hatch="//", label=label))
    warned = ~missing & ((status == 2) | (status == 3))
    for a, b in zip(*np.nonzero(warned)):
        ax.add_patch(Rectangle((xe[b], ye[a]), xe[b + 1] - xe[b], ye[a + 1] - ye[a],
                               fill=False, edgecolor="red", linewidth=1.8))
    if warned.any():
        handles.append(Patch(fill=False, edgecolor="red", linewidth=1.8,
                             label=f"done with exit 2 (not converged) or 3 (not a "
                                   f"{'first-order saddle' if job == 'neb' else 'minimum'}, "
                                   f"or unstable in three dimensions) ({int(warned.sum())})"))
    if not args.no_values:
        for a in range(len(ys)):
            for b in range(len(xs)):
                if missing[a, b]:
                    continue
                value = z[a, b]
                light = np.mean(mesh.cmap(norm(value))[:3]) > 0.5
                ax.text(np.sqrt(xe[b] * xe[b + 1]) if xlog else 0.5 * (xe[b] + xe[b + 1]),
                        np.sqrt(ye[a] * ye[a + 1]) if ylog else 0.5 * (ye[a] + ye[a + 1]),
                        f"{value:.3g}", ha="center", va="center", fontsize=7,
                        color="black" if light else "white")

    delta_c = None if args.no_pitchfork or {x, y} != {"moduli.T", "boundary.delta"} else pitchfork(scene)
    if delta_c is not None:
        t_key_is_x = x == "moduli.T"
        lo, hi = (xe[0], xe[-1]) if t_key_is_x else (ye[0], ye[-1])
        t = np.geomspace(lo, hi, 400) if (xlog if t_key_is_x else ylog) else np.linspace(lo, hi, 400)
        d = delta_c(t)
        geo = scene["geometry"]
        label = (f"pitchfork δ_c = L0 T/(K_rod R0² + T), L0 = {geo['L0']:g}, R0 = {geo['R0']:g}, "
                 f"K_rod = {scene['moduli']['K_rod']:g}")
        (line,) = ax.plot(*((t, d) if t_key_is_x else (d, t)), color="crimson", linewidth=2,
                          label=label)
        handles.append(line)

    ax.set_xlim(xe[0], xe[-1])
    ax.set_ylim(ye[0], ye[-1])
    if xlog:
        ax.set_xscale("log")
    if ylog:
        ax.set_yscale("log")
    ax.set_xticks(xs, [f"{v:g}" for v in xs])
    ax.set_yticks(ys, [f"{v:g}" for v in ys])
    ax.minorticks_off()
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    name = scene.get("name", "") if scene else ""
    ax.set_title(f"{job} sweep{' of ' + repr(name) if name else ''}: {quantity}, "
                 f"{len(xs)} × {len(ys)} points", fontsize=10)
    if handles:
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.11), fontsize=8,
                  frameon=False)
    out = Path(args.output) if args.output else Path(args.file).with_suffix(".png")
    fig.savefig(out, dpi=100, bbox_inches="tight")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
