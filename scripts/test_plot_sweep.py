"""Checks of plot_sweep.py on the summary of a small neb sweep that the binary
runs here: 2 x 3 points over moduli.T and boundary.delta of the default scene
with n = 8 knots, one of them (T = 2, delta = 0.03) below the pitchfork
delta_c = 4T/(100 + T) = 0.078, so that it fails (its endpoints relax to one
minimum); and its refusals of files that are not 2-axis product sweeps (a
missing binary fails the tests that need it).

The binary is taken from $PELLICLE_BIN (default: target/release/pellicle).
Run with:  python -m pytest -q scripts
"""
import subprocess
import sys

import h5py
import numpy as np
import pytest

import plot_sweep  # scripts/ is on the path as for testsupport
from testsupport import REPO, pellicle_bin

PLOT = REPO / "scripts" / "plot_sweep.py"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
T_VALUES = [0.5, 2.0]
DELTA_VALUES = [0.03, 0.3, 0.5]


@pytest.fixture(scope="module")
def summary_path(tmp_path_factory):
    """Run the sweep once for all tests; the summary's path."""
    folder = tmp_path_factory.mktemp("sweep")
    scene = (REPO / "configs" / "default.toml").read_text()
    assert "n = 16" in scene
    (folder / "scene.toml").write_text(scene.replace("n = 16", "n = 8"))
    (folder / "map.toml").write_text(
        'scene = "scene.toml"\njob = "neb"\noutput = "map"\n[axes]\n'
        f'"moduli.T" = {T_VALUES}\n"boundary.delta" = {DELTA_VALUES}\n'
    )
    run = subprocess.run([str(pellicle_bin()), "sweep", str(folder / "map.toml"), "--jobs", "2"],
                         cwd=folder, capture_output=True, text=True, timeout=120)
    # 2: some point failed (the one below the pitchfork), the summary records it
    assert run.returncode == 2, run.stdout + run.stderr
    out = folder / "map" / "summary.h5"
    assert out.is_file(), run.stdout + run.stderr
    return out


@pytest.fixture
def summary(summary_path):
    with h5py.File(summary_path, "r") as f:
        yield f


def test_the_sweep_fails_exactly_below_the_pitchfork(summary):
    t, d = summary["axes/moduli.T"][()], summary["axes/boundary.delta"][()]
    done = summary["done"][()]
    assert len(done) == len(T_VALUES) * len(DELTA_VALUES)
    assert np.array_equal(done == 0, d < 4 * t / (100 + t))
    assert done.sum() == len(done) - 1
    for reason, ok in zip(summary["reason"].asstr()[()], done):
        assert (plot_sweep.SAME_MINIMUM in reason) == (ok == 0)


def test_the_grid_masks_exactly_the_points_not_done_and_places_the_rest(summary):
    xs, ys, z = plot_sweep.grid(summary)
    # T varies fastest over the index, so it is x
    assert list(xs) == T_VALUES and list(ys) == DELTA_VALUES
    assert z.shape == (len(DELTA_VALUES), len(T_VALUES))
    mask = np.ma.getmaskarray(z)
    t, d = summary["axes/moduli.T"][()], summary["axes/boundary.delta"][()]
    done, barrier = summary["done"][()], summary["forward_barrier"][()]
    assert mask.sum() == np.count_nonzero(done == 0)
    for k in range(len(done)):
        i, j = DELTA_VALUES.index(d[k]), T_VALUES.index(t[k])
        assert mask[i, j] == (done[k] == 0)
        if done[k]:
            assert z[i, j] == barrier[k] > 0


def test_the_grid_takes_other_quantities_and_axes(summary):
    xs, ys, z = plot_sweep.grid(summary, "iterations", x="boundary.delta", y="moduli.T")
    assert list(xs) == DELTA_VALUES and list(ys) == T_VALUES
    t, d = summary["axes/moduli.T"][()], summary["axes/boundary.delta"][()]
    for k, its in enumerate(summary["iterations"][()]):
        i, j = T_VALUES.index(t[k]), DELTA_VALUES.index(d[k])
        assert z.mask[i, j] == (summary["done"][k] == 0)
        if not z.mask[i, j]:
            assert z[i, j] == its
    with pytest.raises(ValueError, match="no quantity 'energy'"):
        plot_sweep.grid(summary, "energy")


def test_plot_sweep_writes_a_png(summary_path, tmp_path):
    out = tmp_path / "map.png"
    run = subprocess.run([sys.executable, str(PLOT), str(summary_path), "-o", str(out)],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    data = out.read_bytes()
    assert len(data) > 1000 and data[:8] == PNG_MAGIC


def test_plot_sweep_draws_the_summarys_barriers_and_the_pitchfork(summary_path, tmp_path,
                                                                   monkeypatch):
    """What plot_sweep.py draws, read from the figure's objects against the
    summary (h5py): one cell per point at its axis values (T along x), the
    cell's colour value the point's forward barrier and masked where the
    point is not done; a hatched patch over exactly the cells not done; each
    done cell labelled with its barrier; the colour scale from the least to
    the largest barrier; the pitchfork 4T/(100 + T) of the default scene."""
    from matplotlib.patches import Rectangle
    from testsupport import drawn_figure

    fig = drawn_figure(monkeypatch, plot_sweep, [summary_path, "-o", tmp_path / "m.png"])
    ax = fig.axes[0]
    (mesh,) = ax.collections
    z = mesh.get_array().reshape(len(DELTA_VALUES), len(T_VALUES))
    with h5py.File(summary_path, "r") as f:
        t, d = f["axes/moduli.T"][()], f["axes/boundary.delta"][()]
        done, barrier = f["done"][()], f["forward_barrier"][()]
    expected = np.ma.masked_all(z.shape)
    for k in range(len(done)):
        i, j = DELTA_VALUES.index(d[k]), T_VALUES.index(t[k])
        if done[k]:
            expected[i, j] = barrier[k]
    assert np.array_equal(np.ma.getmaskarray(z), np.ma.getmaskarray(expected))
    assert np.array_equal(z.compressed(), expected.compressed())
    hatched = [p for p in ax.patches if isinstance(p, Rectangle) and p.get_hatch() == "//"]
    assert len(hatched) == np.count_nonzero(done == 0)
    for k in np.flatnonzero(done == 0):
        over = [p for p in hatched if p.get_x() < t[k] < p.get_x() + p.get_width()
                and p.get_y() < d[k] < p.get_y() + p.get_height()]
        assert len(over) == 1, (t[k], d[k])
    labels = sorted(txt.get_text() for txt in ax.texts)
    assert labels == sorted(f"{b:.3g}" for b in barrier[done == 1])
    shown = barrier[done == 1]
    assert (mesh.norm.vmin, mesh.norm.vmax) == (shown.min(), shown.max())
    (pitchfork,) = [ln for ln in ax.get_lines() if ln.get_label().startswith("pitchfork")]
    x, y = pitchfork.get_xdata(), pitchfork.get_ydata()
    assert np.allclose(y, 4 * x / (100 + x), rtol=1e-12)
    assert x[0] <= min(T_VALUES) and x[-1] >= max(T_VALUES)


def refused(path, *extra):
    run = subprocess.run([sys.executable, str(PLOT), str(path), "-o", str(path.with_suffix(".png")),
                          *extra], capture_output=True, text=True)
    assert run.returncode == 1, run.stdout + run.stderr
    assert not path.with_suffix(".png").exists()
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("plot_sweep.py: error:"), run.stderr
    return lines[0]


def test_plot_sweep_refuses_another_file(tmp_path):
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f.attrs["format"] = "pellicle-path"
    message = refused(other)
    assert "not a pellicle sweep file" in message and "'pellicle-path'" in message


def fake_summary(path, axes):
    """A summary with the given axes (name: values), every point done."""
    n = len(next(iter(axes.values())))
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "pellicle-sweep"
        f.attrs["job"] = "neb"
        f["index"] = np.arange(n, dtype=float)
        for k, v in axes.items():
            f[f"axes/{k}"] = np.asarray(v, dtype=float)
        f["done"] = np.ones(n, dtype=np.uint8)
        f["status"] = np.zeros(n)
        f["forward_barrier"] = np.arange(1.0, n + 1)
        f["reason"] = np.array([""] * n, dtype=h5py.string_dtype())
        f["file"] = np.array([""] * n, dtype=h5py.string_dtype())


def test_plot_sweep_refuses_sweeps_that_are_not_2_axis_product_grids(tmp_path):
    one = tmp_path / "one.h5"
    fake_summary(one, {"moduli.T": [1.0, 2.0]})
    assert "needs a sweep of 2 axes, this one has 1" in refused(one)
    three = tmp_path / "three.h5"
    fake_summary(three, {"moduli.T": [1.0, 2.0], "boundary.delta": [0.3, 0.3],
                         "moduli.B1": [1.0, 1.0]})
    assert "needs a sweep of 2 axes, this one has 3" in refused(three)
    zipped = tmp_path / "zip.h5"
    fake_summary(zipped, {"moduli.T": [1.0, 2.0, 3.0], "boundary.delta": [0.3, 0.4, 0.5]})
    assert "not a product grid over" in refused(zipped)
    assert "no axis 'moduli.B2'" in refused(zipped, "--x", "moduli.T", "--y", "moduli.B2")
