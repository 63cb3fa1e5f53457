#!/usr/bin/env python3
"""Plot a pellicle path file (HDF5 written by `pellicle neb SCENE.toml -o FILE.h5`).

Usage: plot_path.py FILE.h5 [-o OUT.png]

Draws to one PNG (default: FILE with a .png suffix):
  * the barrier profile: the images' energies `path/energy` (markers) against
    the arclength `path/arclength` and the interpolated profile
    `path/profile_s`, `path/profile_energy` (curve), all relative to the start
    energy, with the saddle (star: refined on the exact Hessian where
    `saddle/refined`, else the interpolated maximum), the climbing image (ring)
    and the forward and backward barriers (arrows, and in the title);
  * the optimization history: the largest force against the iteration (log scale);
  * a strip of shapes along the path: up to 7 images chosen evenly, always
    including both endpoints and the highest image, each drawn in 3D (the
    file's surfaces where it stores them, else computed from the sampled r, psi,
    z by the package) with common axes, coloured by the energy density on
    one common scale, every fourth strip of faces along u darkened so that the
    rods' twist shows; each titled with its index and energy. For a band of
    shapes without axial symmetry (group `around`) each image's own 2-D
    surface (`around/surface` where stored, else from `around/samples`),
    coloured by its density `around/samples/energy_density` on (v, u) on one
    common scale, with 16 of its rods (u = const lines,
    pellicle_plot.rod_columns) drawn where they face the viewer.

  * for a path through intermediate minima (group `chain` with more than one
    segment), the intermediate minima (diamonds) and the saddle of every segment
    (small stars, labelled with its forward / backward barriers).

`climbing_image` and `image_max_index` index all images, endpoints included
(the same index as the `path` datasets and the images' `image` axis).

Exits with status 1 and a message if FILE is not a pellicle path file.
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

MAX_SHAPES = 7  # shapes in the strip, at most
MAX_ROWS = 80  # surface rows (v) drawn per shape; more are thinned out for speed


def units(da):
    return da.attrs.get("units", "")


def highest_image(energy):
    """Index of the highest movable image (endpoints excluded unless there are none)."""
    if len(energy) > 2:
        return 1 + int(np.argmax(energy[1:-1]))
    return int(np.argmax(energy))


def climbing_index(band, n_total):
    """The climbing image's index, or None if there is none (or it is out of range)."""
    c = int(band.attrs.get("climbing_image", -1))
    return c if 0 <= c < n_total else None


def choose_images(n_total, highest, count=MAX_SHAPES):
    """Up to `count` image indices, evenly spread, with both endpoints and `highest`."""
    if n_total <= count:
        return list(range(n_total))
    picks = sorted(set(np.round(np.linspace(0, n_total - 1, count)).astype(int).tolist()))
    if highest not in picks:
        # replace the nearest interior pick by the highest image
        interior = [k for k in picks if 0 < k < n_total - 1]
        nearest = min(interior, key=lambda k: abs(k - highest))
        picks = sorted(set(picks) - {nearest} | {highest})
    return picks


def plot_chain(ax, band, s, de):
    """A path through intermediate minima (group `chain` with more than one
    segment): the intermediate minima (diamonds) and every segment's saddle (small
    stars) with its forward/backward barriers, on the profile `de` against `s`."""
    chain = band.chain
    if chain is None or int(chain.attrs.get("segments", 1)) < 2:
        return
    minima = chain["minimum_images"].values.astype(int)[1:-1]
    saddles = chain["saddle_images"].values.astype(int)
    fwd, bwd = chain["forward_barriers"].values, chain["backward_barriers"].values
    ax.plot(s[minima], de[minima], "D", color="tab:green", mec="black", ms=9, zorder=4,
            label="intermediate minima")
    ax.plot(s[saddles], de[saddles], "*", color="gold", mec="black", ms=12, zorder=4,
            label="saddle of each segment (barriers forward/backward)")
    for k, j in enumerate(saddles):
        ax.annotate(f"{fwd[k]:.3g} / {bwd[k]:.3g}", (s[j], de[j]), textcoords="offset points",
                    xytext=(0, 12), ha="center", fontsize="x-small", color="darkgoldenrod")


def plot_profile(ax, band):
    """Energy against arclength: images, interpolated profile, saddle, barriers."""
    s_da, e_da = band.path["arclength"], band.path["energy"]
    s, e = s_da.values, e_da.values
    e0 = e[0]
    n_total = len(e)
    highest = highest_image(e)
    climber = climbing_index(band, n_total)
    eu = units(e_da)

    ps, pe = band.profile["profile_s"].values, band.profile["profile_energy"].values
    if len(ps):
        ax.plot(ps, pe - e0, "-", color="tab:blue", lw=1.5, label="interpolated profile")
    interior = np.arange(1, n_total - 1)
    ax.plot(s[interior], e[interior] - e0, "o", color="tab:blue", ms=6, label="images")
    ax.plot(s[[0, -1]], e[[0, -1]] - e0, "s", color="black", ms=7, label="endpoints (fixed)")
    if climber is not None:
        ax.plot(s[climber], e[climber] - e0, "o", mfc="none", mec="tab:red", mew=2.2, ms=14,
                label=f"climbing image {climber}")

    plot_chain(ax, band, s, e - e0)

    fwd, bwd = band.attrs.get("forward_barrier"), band.attrs.get("backward_barrier")
    s_sad, e_sad = band.attrs.get("saddle_arclength"), band.attrs.get("saddle_energy")
    if s_sad is not None and e_sad is not None:
        refined = band.saddle is not None and bool(band.saddle.attrs.get("refined", False))
        how = "refined on the exact Hessian" if refined else "interpolated"
        ax.plot(s_sad, e_sad - e0, "*", color="tab:orange", mec="black", ms=16, zorder=5,
                label=f"saddle ({how}) at s = {s_sad:.4g}")
        # the two barriers as vertical arrows next to their endpoints
        span = s[-1] - s[0] if s[-1] > s[0] else 1.0
        for x, base, barrier, name, ha in [
            (s[0] + 0.02 * span, 0.0, fwd, "forward", "left"),
            (s[-1] - 0.02 * span, e[-1] - e0, bwd, "backward", "right"),
        ]:
            if barrier is None:
                continue
            ax.annotate("", xy=(x, e_sad - e0), xytext=(x, base),
                        arrowprops=dict(arrowstyle="<->", color="tab:gray", lw=1.2))
            ax.text(x + (0.01 if ha == "left" else -0.01) * span, base + 0.5 * (e_sad - e0 - base),
                    f"{name}\n{barrier:.4g}", ha=ha, va="center", fontsize="small", color="dimgray")
        ax.axhline(e_sad - e0, color="tab:orange", lw=0.8, ls=":")
    ax.axhline(0.0, color="black", lw=0.6, ls=":")
    if n_total > 2:
        ax.axhline(e[-1] - e0, color="black", lw=0.6, ls=":")

    # label the images that the strip below shows
    for k in choose_images(n_total, highest):
        ax.annotate(str(k), (s[k], e[k] - e0), textcoords="offset points", xytext=(0, 8),
                    ha="center", fontsize="x-small")

    ax.margins(y=0.12)
    ax.set_xlabel(f"arclength s [{units(s_da)}]")
    ax.set_ylabel(f"E - E_start [{eu}]\n(E_start = {e0:.8g})")
    title = "barrier profile"
    if fwd is not None and bwd is not None:
        title += f": forward barrier {fwd:.5g}, backward barrier {bwd:.5g}"
    ax.set_title(title, fontsize="medium")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small", loc="best")


def plot_history(ax, band):
    """Largest force against iteration, log scale."""
    history = band.history
    if "max_force" not in history or len(history["max_force"]) == 0:
        ax.text(0.5, 0.5, "no history", ha="center", va="center", transform=ax.transAxes)
        ax.set_axis_off()
        return
    it = history["iteration"].values
    force_da = history["max_force"]
    force = force_da.values
    positive = force > 0
    ax.semilogy(it[positive], force[positive], "-", color="tab:purple", lw=1.2)
    ax.set_xlabel("iteration")
    ax.set_ylabel(f"largest force [{units(force_da)}]")
    title = "optimization history"
    if "seconds" in history and len(history["seconds"]):
        title += f" ({float(history['seconds'][-1]):.3g} s)"
    ax.set_title(title, fontsize="medium")
    ax.grid(alpha=0.3, which="major")
    ax.grid(alpha=0.1, which="minor")


def thinned_rows(n_rows):
    """Indices of at most MAX_ROWS of `n_rows` surface rows, first and last kept."""
    return np.unique(np.round(np.linspace(0, n_rows - 1, min(n_rows, MAX_ROWS))).astype(int))


def plot_strip(fig, band):
    """3D small multiples of the chosen images with common axes and colour scale."""
    e = band.path["energy"].values
    n_total = len(e)
    highest = highest_image(e)
    climber = climbing_index(band, n_total)
    picks = choose_images(n_total, highest)

    around = band.around
    if around is not None:
        stored = around.rules is not None and "surface" in around.rules
        xs_all = around.rules["surface"].values if stored else around.surface_points()
        ws_all = around.samples["energy_density"].values
    shapes = []
    for k in picks:
        image = band.images[k]
        energy = image.attrs.get("energy", e[k])
        if around is not None:
            shapes.append((k, xs_all[k], ws_all[k], float(energy)))
            continue
        x = pellicle.surface(image)
        w = image.samples["energy_density"].values if "energy_density" in image.samples else None
        rows = x.shape[0]
        if w is not None and len(w) != rows:
            w = np.interp(np.linspace(0, 1, rows), np.linspace(0, 1, len(w)), w)
        shapes.append((k, x, w, float(energy)))

    pts = np.concatenate([x.reshape(-1, 3) for _, x, _, _ in shapes])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    ptp = np.maximum(hi - lo, 1e-9 * max(1.0, float(np.max(hi - lo))))
    ws = [w for _, _, w, _ in shapes if w is not None]
    wmin = min(float(w.min()) for w in ws) if ws else 0.0
    wmax = max(float(w.max()) for w in ws) if ws else 1.0
    norm = density_norm(wmin, wmax)

    axes = [fig.add_subplot(1, len(shapes), i + 1, projection="3d") for i in range(len(shapes))]
    for ax, (k, x, w, energy) in zip(axes, shapes):
        keep = thinned_rows(x.shape[0])
        xs = x[keep]
        wv = w[keep] if w is not None else np.full(len(keep), 0.5 * (norm.vmin + norm.vmax))
        if around is not None:
            density_surface(ax, xs, wv, norm)
        else:
            striped_surface(ax, xs, wv, norm)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(ptp, zoom=1.1)
        ax.view_init(elev=12, azim=-60)
        if around is not None:
            draw_rods(ax, xs)
        ax.tick_params(labelsize="x-small", pad=0)
        ax.set_xticklabels([])
        ax.set_yticklabels([])
        tags = []
        if k == 0:
            tags.append("start")
        if k == n_total - 1:
            tags.append("end")
        if k == highest:
            tags.append("highest")
        if k == climber:
            tags.append("climbing")
        title = f"image {k}" + (f" ({', '.join(tags)})" if tags else "")
        ax.set_title(f"{title}\nE = {energy:.6g}", fontsize="small",
                     color="tab:red" if k == climber or k == highest else "black")
    w_units = ""
    samples = around.samples if around is not None else band.images[picks[0]].samples
    if "energy_density" in samples:
        w_units = units(samples["energy_density"])
    bar = fig.colorbar(cm.ScalarMappable(norm, "viridis"), ax=axes, shrink=0.7, pad=0.02)
    bar.set_label(f"energy density {'w(u, v)' if around is not None else 'w'} [{w_units}]")


def suptitle(band):
    a = band.attrs
    n = a.get("images", len(band.path["energy"]) - 2)
    conv = "converged" if a.get("converged", 0) else "NOT converged"
    line1 = (
        f"{a.get('scene_name', '?')} ({a.get('model', '?')} model): NEB with {n} images, "
        f"{a.get('optimizer', '?')} / {a.get('metric', '?')} metric, "
        f"{conv} after {a.get('iterations', '?')} iterations ({a.get('status', '?')})"
    )
    if band.saddle is None:
        return line1
    sa = band.saddle.attrs
    order = "first-order saddle" if sa.get("is_first_order", 0) else "NOT a first-order saddle"
    line2 = (
        f"saddle check at image {sa.get('image', '?')}: E = {sa.get('energy', float('nan')):.8g}, "
        f"|grad E| = {sa.get('gradient_norm', float('nan')):.2e}, "
        f"{sa.get('negative_eigenvalues', '?')} negative eigenvalue(s): {order}"
    )
    return line1 + "\n" + line2


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("file", type=Path, help="pellicle path file (.h5)")
    parser.add_argument("-o", "--output", type=Path, help="PNG to write (default: FILE.png)")
    args = parser.parse_args(argv)
    out = args.output or args.file.with_suffix(".png")

    band = load(pellicle.open_path, args.file, "plot_path.py")
    fig = plt.figure(figsize=(16, 9.5), layout="constrained")
    top, bottom = fig.subfigures(2, 1, height_ratios=[1, 1.1])
    ax_profile, ax_history = top.subplots(1, 2, width_ratios=[2.3, 1])
    plot_profile(ax_profile, band)
    plot_history(ax_history, band)
    plot_strip(bottom, band)
    fig.suptitle(suptitle(band))
    fig.savefig(out, dpi=110)
    plt.close(fig)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
