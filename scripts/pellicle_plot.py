"""What the plot scripts share: reading a pellicle file through the package
(python/pellicle) with a one-line refusal, the colour scale of energy densities,
drawing a (striped) surface by its quads, and a shape without axial symmetry:
its surface coloured by the density on (v, u) with its rods (u = const lines)."""
import sys

import numpy as np
from matplotlib import cm, colors
from mpl_toolkits.mplot3d import proj3d
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

RODS = 16  # rods (u = const lines) drawn around a surface without axial symmetry (see rod_columns)


def load(reader, path, program):
    """`reader(path)` (one of the package's `pellicle.open_*`); exits with status
    1 and a message naming `program` if the file cannot be read as HDF5 or is
    not of the reader's kind (root attribute `format`)."""
    try:
        return reader(path)
    except (OSError, ValueError) as e:
        sys.exit(f"{program}: error: {e}")


def density_norm(wmin, wmax):
    """The colour scale of energy densities in [wmin, wmax]; a range within
    rounding of a constant (below 1e-9 of its size) is widened to ±1e-6 of it, so
    that rounding noise is not drawn as structure."""
    scale = max(abs(wmin), abs(wmax), 1e-300)
    if wmax - wmin < 1e-9 * scale:
        mid = 0.5 * (wmin + wmax)
        return colors.Normalize(mid - 1e-6 * scale, mid + 1e-6 * scale)
    return colors.Normalize(wmin, wmax)


def striped_surface(ax, x, w, norm):
    """Draw the surface `x[v, u, xyz]` on the 3D axes `ax`, each hoop coloured by
    the energy density `w[v]` through `norm` (viridis), with every fourth strip of
    faces along u darkened: the rods' stripes show the twist."""
    facecolors = cm.viridis(norm(w[:, None].repeat(x.shape[1], axis=1)))
    facecolors[:, ::4, :3] *= 0.45
    quad_surface(ax, x, facecolors)


def quad_surface(ax, x, facecolors):
    """Draw the surface `x[v, u, xyz]` on the 3D axes `ax` as one collection of
    its quads, the quad with corner `(i, j)` in the colour `facecolors[i, j]`
    (RGBA): what `ax.plot_surface(..., facecolors=, rstride=1, cstride=1,
    shade=False, linewidth=0)` draws, with the colours handed over as one array
    (plot_surface converts them one at a time, most of a gallery's run)."""
    had_data = ax.has_data()
    quads = np.stack([x[:-1, :-1], x[1:, :-1], x[1:, 1:], x[:-1, 1:]], axis=2).reshape(-1, 4, 3)
    faces = np.ascontiguousarray(facecolors[:-1, :-1]).reshape(-1, 4)
    ax.add_collection3d(Poly3DCollection(quads, facecolors=faces, linewidths=0, antialiased=False))
    ax.auto_scale_xyz(x[..., 0], x[..., 1], x[..., 2], had_data)


def density_surface(ax, x, w, norm):
    """Draw the surface `x[v, u, xyz]` of a shape without axial symmetry on the
    3D axes `ax`, the quad with corner `(i, j)` coloured by the energy density
    `w[i, j]` (on the same (v, u) grid) through `norm` (viridis): no stripes,
    the rods are drawn as lines by `draw_rods` once the view is set."""
    quad_surface(ax, x, cm.viridis(norm(np.asarray(w))))


def rod_columns(n_u, count=RODS):
    """The `u` indices of the rods drawn on a surface of `n_u` samples around
    the cell (both ends of the closed grid): `count` of the `n_u - 1` distinct
    ones from u = 0, evenly spread (the nearest samples to `k (n_u - 1)/count`:
    every fourth of 65), or every one where there are no more than `count`."""
    distinct = n_u - 1
    if distinct <= count:
        return np.arange(distinct)
    return np.unique(np.round(np.arange(count) * distinct / count).astype(int))


def facing_viewer(ax, x):
    """`mask[v, u]`: where the surface `x[v, u, xyz]` (closed grid in u, u along
    the rods' circle and v along them) turns its outer side to the viewer of
    the 3D axes `ax` in their current view, limits and box aspect: the sign of
    the projected tangents' cross product `x_u × x_v` (the outward normal
    where θ = u/R0 + ψ grows with u and z with v, as on a cell)."""
    n_v, n_u = x.shape[:2]
    px, py, _ = proj3d.proj_transform(x[..., 0].ravel(), x[..., 1].ravel(), x[..., 2].ravel(),
                                      ax.get_proj())
    p = np.stack([px, py], axis=-1).reshape(n_v, n_u, 2)[:, :-1]
    du = np.roll(p, -1, axis=1) - np.roll(p, 1, axis=1)
    dv = np.gradient(p, axis=0) if n_v > 1 else np.zeros_like(p)
    front = du[..., 0] * dv[..., 1] - du[..., 1] * dv[..., 0] > 0
    return np.concatenate([front, front[:, :1]], axis=1)


def draw_rods(ax, x, count=RODS, color="black", linewidth=0.6):
    """Draw the rods of the surface `x[v, u, xyz]` on the 3D axes `ax`: the
    lines `u = const` at `rod_columns`, each where the surface faces the
    viewer (`facing_viewer`; NaN elsewhere, so that a rod behind the cell is
    not drawn through it), over the surface (the axes' computed z-order off:
    artists drawn in the order added). Call after the view, the limits and
    the box aspect are set. Returns the lines (gid "rod"); rod `j`'s points
    are `x[:, j]` where drawn."""
    ax.computed_zorder = False
    front = facing_viewer(ax, x)
    lines = []
    for j in rod_columns(x.shape[1], count):
        xs = np.where(front[:, j, None], x[:, j], np.nan)
        (line,) = ax.plot(xs[:, 0], xs[:, 1], xs[:, 2], color=color, linewidth=linewidth,
                          alpha=0.8, gid="rod")
        lines.append(line)
    return lines
