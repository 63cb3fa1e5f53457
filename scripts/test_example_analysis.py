"""scripts/example_analysis.py end to end on a small neb sweep the binary runs
here (2 x 2 points of the default scene at n = 8, one of them below the
pitchfork, where it fails): it picks the done point of the lowest forward
barrier, names it and its saddle image, and draws the PNG.

The binary is taken from $PELLICLE_BIN (default: target/release/pellicle).
Run with:  python -m pytest -q scripts
"""
import re
import subprocess
import sys
import tomllib

import h5py
import numpy as np
import pytest

from testsupport import REPO, pellicle_bin

SCRIPT = REPO / "scripts" / "example_analysis.py"


@pytest.fixture(scope="module")
def summary(tmp_path_factory):
    folder = tmp_path_factory.mktemp("example")
    scene = (REPO / "configs" / "default.toml").read_text()
    (folder / "scene.toml").write_text(scene.replace("n = 16", "n = 8"))
    (folder / "map.toml").write_text('scene = "scene.toml"\njob = "neb"\noutput = "map"\n[axes]\n'
                                     '"moduli.T" = [0.5, 2.0]\n"boundary.delta" = [0.03, 0.3]\n')
    run = subprocess.run([str(pellicle_bin()), "sweep", str(folder / "map.toml"), "--jobs", "2"],
                         cwd=folder, capture_output=True, text=True, timeout=120)
    assert run.returncode == 2, run.stdout + run.stderr  # the point below the pitchfork fails
    return folder / "map" / "summary.h5"


def test_it_picks_the_lowest_barrier_and_draws_its_strains(summary, tmp_path):
    out = tmp_path / "strains.png"
    run = subprocess.run([sys.executable, str(SCRIPT), str(summary), "-o", str(out)],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with h5py.File(summary) as f:
        done = f["done"][()] == 1
        barrier = np.where(done, f["forward_barrier"][()], np.inf)
        best = int(np.argmin(barrier))
        name = f["file"].asstr()[best]
        assert done.sum() == 3
    assert f"lowest forward barrier of 3 done points: point {best} " in run.stdout
    assert f"{barrier[best]:.6g}" in run.stdout and name in run.stdout
    with h5py.File(summary.parent / name) as f:
        image = int(f["saddle"].attrs["image"])
        assert f"saddle: image {image} of {len(f['path/energy'])}," in run.stdout
    assert re.search(rf"wrote {re.escape(str(out))}$", run.stdout.strip())


def test_the_picture_shows_the_lowest_barriers_saddle_against_its_twin_endpoints(
        summary, tmp_path, monkeypatch):
    """What the example draws, read from the figure's objects: one panel per
    strain of MODEL.md section 2; in each, three lines over the same v, the
    band's first image, its highest-energy image (the saddle: the maximum of
    the path file's `path/energy`, recomputed here) and its last image, of
    the done point of the lowest forward barrier (chosen here from the
    summary read by h5py), whose barrier the title names. The endpoints are
    mirror twins (twist:2, twist:-2): their stretches and normal curvatures
    are drawn equal, their geodesic curvatures and twists opposite; the
    saddle's strains are other than an endpoint's. And each line is its
    image's: the energy density of MODEL.md section 3 made from the six drawn
    strains (the scene's moduli, the default spontaneous strains) integrates
    to the image's energy in `path/energy`."""
    import example_analysis
    from testsupport import drawn_figure

    fig = drawn_figure(monkeypatch, example_analysis, [summary, "-o", tmp_path / "s.png"])
    with h5py.File(summary) as f:
        done = f["done"][()] == 1
        barrier = np.where(done, f["forward_barrier"][()], np.inf)
        best = int(np.argmin(barrier))
        name = f["file"].asstr()[best]
    with h5py.File(summary.parent / name) as f:
        energy = f["path/energy"][()]
        scene = tomllib.loads(f.attrs["scene"])
    saddle, last = int(np.argmax(energy)), len(energy) - 1
    assert f"forward barrier {barrier[best]:.5g}" in fig.get_suptitle()
    panels = fig.axes
    assert [a.get_title().split(" [")[0] for a in panels] == example_analysis.STRAINS
    for ax, strain in zip(panels, example_analysis.STRAINS):
        lines = ax.get_lines()
        assert [ln.get_label() for ln in lines] == [
            "start (image 0)", f"saddle (image {saddle})", f"end (image {last})"]
        start, mid, end = (np.asarray(ln.get_ydata()) for ln in lines)
        v = lines[0].get_xdata()
        assert all(np.array_equal(ln.get_xdata(), v) for ln in lines)
        assert v[0] == 0 and np.all(np.diff(v) > 0)
        scale = np.abs(start).max() + 1e-300
        mirrored = strain in ("kappa1", "tau")
        assert np.allclose(end, -start if mirrored else start, rtol=0, atol=1e-8 * scale), strain
        assert np.abs(mid - start).max() > 1e-3 * scale, strain
    # the energy of each drawn shape from its drawn strains
    m, r0 = scene["moduli"], scene["geometry"]["R0"]
    spontaneous = {"kappa1": 0.0, "kappa2": 0.0, "tau": 0.0, "kappa_con": -1.0 / r0}
    modulus = {"lambda_rod": m["K_rod"], "lambda_con": m["K_con"], "kappa1": m["B1"],
               "kappa2": m["B2"], "tau": m["T"], "kappa_con": m["B_con"]}
    for line, image in enumerate([0, saddle, last]):
        w = 0.0
        for ax, strain in zip(panels, example_analysis.STRAINS):
            y = np.asarray(ax.get_lines()[line].get_ydata())
            rest = 1.0 if strain.startswith("lambda") else spontaneous[strain]
            w = w + modulus[strain] / 2 * (y - rest) ** 2
        v = panels[0].get_lines()[line].get_xdata()
        h = v[1] - v[0]
        simpson = h / 3 * (w[0] + w[-1] + 4 * w[1:-1:2].sum() + 2 * w[2:-1:2].sum())
        drawn = m["rho"] * 2 * np.pi * r0 * simpson
        assert drawn == pytest.approx(energy[image], rel=1e-8), (image, drawn, energy[image])


def test_the_default_output_is_beside_the_summary(summary):
    run = subprocess.run([sys.executable, str(SCRIPT), str(summary)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert summary.with_name("lowest-barrier.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
