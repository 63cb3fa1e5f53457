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


def test_the_default_output_is_beside_the_summary(summary):
    run = subprocess.run([sys.executable, str(SCRIPT), str(summary)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert summary.with_name("lowest-barrier.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
