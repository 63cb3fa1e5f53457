"""plot_convergence.py on a study written by `pellicle converge`."""
import subprocess
import sys

import h5py

from testsupport import REPO, pellicle_bin

PLOT = REPO / "scripts" / "plot_convergence.py"


def test_study_and_plot(tmp_path):
    stem = tmp_path / "study"
    run = subprocess.run([pellicle_bin(), "converge", REPO / "configs" / "default.toml", "--knobs", "n,q", "-o", stem],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    with h5py.File(stem.with_suffix(".h5"), "r") as f:
        assert f.attrs["format"] == "pellicle-convergence"
        n = f["n"]
        assert n.attrs["reference_kind"] == "richardson"
        assert abs(n.attrs["observed_order"] - 4.0) < 0.5
        err = n["error"][()]
        assert all(b < a for a, b in zip(err, err[1:]))
    out = tmp_path / "study.png"
    run = subprocess.run([sys.executable, PLOT, stem.with_suffix(".h5"), "-o", out], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_refuses_other_files(tmp_path):
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f.attrs["format"] = "something-else"
    run = subprocess.run([sys.executable, PLOT, other], capture_output=True, text=True)
    assert run.returncode == 1 and "not a pellicle convergence file" in run.stderr
