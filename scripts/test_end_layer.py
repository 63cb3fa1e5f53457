"""Checks of plot_end_layer.py on a shape written by `pellicle relax`: its
spline evaluation against the file's own samples, the PNG, and refusals.

Run with:  python -m pytest -q scripts
"""
import re
import subprocess
import sys

import h5py
import pytest

from testsupport import REPO, pellicle_bin

PLOT = REPO / "scripts" / "plot_end_layer.py"


@pytest.fixture(scope="module")
def shape_path(tmp_path_factory):
    out = tmp_path_factory.mktemp("end-layer") / "shape.h5"
    run = subprocess.run(
        [pellicle_bin(), "relax", REPO / "configs" / "default.toml", "--guess", "twist:2",
         "--no-estimate", "-o", out],
        cwd=REPO, capture_output=True, text=True,
    )
    assert run.returncode == 0, run.stderr
    return out


@pytest.mark.parametrize("end,index", [("base", 0), ("top", -1)])
def test_slope_at_the_end_matches_the_samples(shape_path, tmp_path, end, index):
    out = tmp_path / "layer.png"
    run = subprocess.run([sys.executable, PLOT, shape_path, "--end", end, "-o", out],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    slope = float(re.search(r"r'\(\w+\) = (-?[0-9.]+)", run.stdout).group(1))
    with h5py.File(shape_path, "r") as f:
        assert slope == pytest.approx(f["samples/dr"][index], abs=2e-6)
    share = float(re.search(r"of the \w+: ([0-9.]+) %", run.stdout).group(1))
    assert 0.0 <= share <= 100.0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_reduced_shape_is_refused(tmp_path):
    out = tmp_path / "cone.h5"
    run = subprocess.run([pellicle_bin(), "relax", REPO / "configs" / "cone.toml", "-o", out],
                         cwd=REPO, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    run = subprocess.run([sys.executable, PLOT, out, "-o", tmp_path / "x.png"],
                         capture_output=True, text=True)
    assert run.returncode == 1
    assert "no stretching" in run.stderr
