"""What the plot scripts share: reading a pellicle file through the package
(python/pellicle) with a one-line refusal, the colour scale of energy densities,
and drawing a (striped) surface by its quads."""
import sys

import numpy as np
from matplotlib import cm, colors
from mpl_toolkits.mplot3d.art3d import Poly3DCollection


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
