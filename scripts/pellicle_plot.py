"""What plot_shape.py and plot_path.py share: opening a pellicle HDF5 file of a
given format, the colour scale of energy densities, and drawing a striped surface
coloured by energy density."""
import sys

import h5py
from matplotlib import cm, colors


def open_file(path, expected, program):
    """Open `path` read-only; exit with status 1 and a message naming `program`
    unless it is HDF5 with the root attribute `format` equal to `expected`."""
    kind = expected.removeprefix("pellicle-")
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        sys.exit(f"{program}: error: cannot read {path} as HDF5: {e}")
    fmt = f.attrs.get("format")
    if isinstance(fmt, bytes):
        fmt = fmt.decode()
    if fmt != expected:
        f.close()
        sys.exit(
            f"{program}: error: {path} is not a pellicle {kind} file "
            f"(root attribute 'format' is {fmt!r}, expected {expected!r})"
        )
    return f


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
    ax.plot_surface(
        x[..., 0], x[..., 1], x[..., 2],
        facecolors=facecolors, rstride=1, cstride=1, linewidth=0, antialiased=False, shade=False,
    )
