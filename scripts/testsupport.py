"""What the pytest checks in scripts/ share: the repository root, the binary
under test, the names of the energy terms in the files, running a plot script
in this process, and reading a drawn surface's colours and rods."""
import os
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent
TERMS = [
    "rod_stretch", "connector_stretch", "geodesic_bending",
    "normal_bending", "twist", "connector_bending",
]


def binary_path():
    """The binary from $PELLICLE_BIN, default target/release/pellicle (not built here)."""
    env = os.environ.get("PELLICLE_BIN")
    return Path(env).resolve() if env else REPO / "target" / "release" / "pellicle"


def pellicle_bin():
    """The binary, failing the calling test if it does not exist."""
    path = binary_path()
    if not path.is_file():
        pytest.fail(f"pellicle binary not found at {path} (set PELLICLE_BIN)")
    return path


def drawn_figure(monkeypatch, script, argv):
    """Runs the plot script `script` (its module, imported from scripts/) as
    `script.py ARGV...` in this process and returns the matplotlib Figure it
    saved, so that a test can check what the picture shows through the
    figure's own objects (its axes, lines, collections, texts)."""
    import sys

    import matplotlib.figure

    saved = []
    save = matplotlib.figure.Figure.savefig

    def keep(self, *args, **kwargs):
        saved.append(self)
        return save(self, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    monkeypatch.setattr(sys, "argv", [f"{script.__name__}.py", *map(str, argv)])
    script.main()
    assert len(saved) == 1, f"{script.__name__} saved {len(saved)} figures"
    return saved[0]


def sorted_channels(rgba):
    """The colours `rgba[..., 4]` as a multiset: each channel sorted (a 3D
    collection holds its faces in drawing order, sorted by depth)."""
    return np.sort(np.asarray(rgba).reshape(-1, 4), axis=0)


def outward_normals(x):
    """`x_u × x_v` of the surface `x[v, u, xyz]` (closed grid in u) by central
    differences in u (periodic) and numpy's gradient in v, unit length."""
    open_x = x[:, :-1]
    du = np.roll(open_x, -1, axis=1) - np.roll(open_x, 1, axis=1)
    n = np.cross(du, np.gradient(open_x, axis=0))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return np.concatenate([n, n[:, :1]], axis=1)


def check_rods(ax, x, n_rods):
    """The rods `draw_rods` drew on the 3D axes `ax` over the surface
    `x[v, u, xyz]`: `n_rods` lines, each the column `x[:, j]` of one of
    `rod_columns` (NaN where not drawn); a point is drawn where the surface
    faces the eye of the axes' view (checked against the 3-D normals, away
    from the silhouette: the projection is a perspective one), and about half
    of the points around the cell are."""
    from pellicle_plot import rod_columns

    rods = [line for line in ax.get_lines() if line.get_gid() == "rod"]
    columns = rod_columns(x.shape[1])
    assert len(rods) == len(columns) == n_rods
    elev, azim = np.radians(ax.elev), np.radians(ax.azim)
    eye = np.array([np.cos(elev) * np.cos(azim), np.cos(elev) * np.sin(azim), np.sin(elev)])
    facing = outward_normals(x) @ eye
    drawn_points = 0
    for line, j in zip(rods, columns):
        points = np.stack(line.get_data_3d(), axis=-1)
        drawn = np.isfinite(points).all(axis=1)
        np.testing.assert_array_equal(points[drawn], x[drawn, j])
        assert drawn[facing[:, j] > 0.2].all() and not drawn[facing[:, j] < -0.2].any(), j
        drawn_points += drawn.sum()
    assert 0.3 < drawn_points / (len(columns) * x.shape[0]) < 0.7
    # drawn over the surface: in the order added, the surface first
    assert not ax.computed_zorder and ax.collections[0].get_zorder() < rods[0].get_zorder()
