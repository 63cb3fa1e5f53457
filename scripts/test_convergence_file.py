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
        err, noise, floor = n["error"][()], n["noise"][()], n["at_floor"][()]
        resolved = err[floor == 0]
        assert all(b < a for a, b in zip(resolved, resolved[1:]))
        # n goes to 1024 spans; its finest level is at the rounding floor
        assert n["value"][-1] == 1027 and floor[-1] == 1
        assert all(0 < x < 1e-10 for x in noise)
        assert all(e <= 10 * x for e, x in zip(err[floor == 1], noise[floor == 1]))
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
