"""Checks of the HDF5 branch file written by `pellicle continue`, and of
plot_branch.py, on the file that `pellicle continue configs/default.toml --param
boundary.delta --from 0.01 --to 0.06` writes (a missing binary fails them).

The binary is taken from $PELLICLE_BIN (default: target/release/pellicle).
Run with:  python -m pytest -q scripts
"""
import math
import subprocess
import sys

import h5py
import numpy as np
import pytest

from testsupport import REPO, TERMS, pellicle_bin

PLOT = REPO / "scripts" / "plot_branch.py"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def branch_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("branch") / "b.h5"
    run = subprocess.run(
        [str(pellicle_bin()), "continue", "configs/default.toml", "--param", "boundary.delta",
         "--from", "0.01", "--to", "0.06", "-o", str(out)],
        cwd=REPO, capture_output=True, text=True,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    return out


def rows(f, k):
    """The rows of branch k in the stacked `branches` group (format 3)."""
    g = f["branches"]
    first, n = int(g["first_point"][k]), int(g["points"][k])
    return slice(first, first + n)


def test_the_file_holds_every_branch_with_consistent_rows(branch_file):
    with h5py.File(branch_file, "r") as f:
        assert f.attrs["format"] == "pellicle-branch" and f.attrs["format_version"] == 3
        assert f.attrs["parameter"] == "boundary.delta"
        b = f["branches"]
        nb = len(b["branch"])
        assert nb == f.attrs["branches"] >= 3
        n = len(b["parameter"])
        assert b["points"][()].sum() == n
        # the branches' rows follow each other, in order
        assert b["first_point"][()].tolist() == np.cumsum([0, *b["points"][:-1]]).tolist()
        of = b["branch_index"][()]
        for k in range(nb):
            assert np.all(of[rows(f, k)] == k)
        for ds in ["energy", "end_rotation", "gradient_norm", "unstable", "step", "slope",
                   "corrector_iterations"]:
            assert b[ds].shape == (n,), ds
            assert np.all(np.isfinite(b[ds][:])), ds
        assert sorted(b["terms"]) == sorted(TERMS)
        total = sum(b["terms"][t][:] for t in TERMS)
        assert np.allclose(total, b["energy"][:], rtol=1e-12, atol=0)
        assert b["lowest_eigenvalues"].shape[0] == n
        assert b["coefficients/psi"].shape == (n, 16)
        s = b["samples"]
        assert s["r"].shape == s["v"].shape == (n, 201)
        # the end rotation is the sampled psi at v = L0
        assert np.allclose(s["psi"][:, -1], b["end_rotation"][:], rtol=0, atol=1e-14)
        # the first branch starts at the start shape, reached by no step
        assert b["step"][0] == 0


def test_the_compressed_branch_has_the_closed_form_energy_and_one_branch_point(branch_file):
    with h5py.File(branch_file, "r") as f:
        b = f["branches"]
        first = rows(f, 0)
        delta = b["parameter"][first]
        # rho 2 pi R0 L0 K_rod/2 (delta/L0)^2 with R0 = 1, L0 = 4, K_rod = 100
        assert np.allclose(b["energy"][first], 25 * math.pi * delta**2, rtol=1e-12, atol=0)
        bif = b["bifurcations"]
        mine = bif["branch_index"][()] == 0
        assert list(bif["fold"][mine]) == [0]
        at = bif["parameter"][mine][0]
        assert abs(at - 4 / 101) < 1e-8
        assert b["parameter"][int(bif["point_index"][mine][0])] == at
        unstable = b["unstable"][first]
        assert np.all(unstable[delta < at - 1e-6] == 0) and np.all(unstable[delta > at + 1e-6] >= 1)
        # the side branches start there and twist with opposite handedness
        ends = [b["end_rotation"][rows(f, k)][-1] for k in (1, 2)]
        assert ends[0] > 0.1 and abs(ends[0] + ends[1]) < 1e-9


def test_plot_branch_writes_a_png(branch_file, tmp_path):
    out = tmp_path / "b.png"
    run = subprocess.run([sys.executable, str(PLOT), str(branch_file), "-o", str(out)],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert out.read_bytes()[:8] == PNG_MAGIC


def drawn_pieces(ax, colour):
    """The points of the lines of `ax` in `colour` that are drawn as lines
    (not markers): a list of (x, y, linestyle) per piece."""
    from matplotlib.colors import same_color

    return [(ln.get_xdata(), ln.get_ydata(), ln.get_linestyle()) for ln in ax.get_lines()
            if same_color(ln.get_color(), colour) and ln.get_linestyle() != "None"]


def test_plot_branch_draws_each_branch_its_stability_and_bifurcations(branch_file, tmp_path,
                                                                     monkeypatch):
    """What plot_branch.py draws, read from the figure's objects against the
    file (h5py): on the energy and end-rotation panels each branch is drawn
    through every one of its points, in pieces solid exactly where the point
    is a minimum (`unstable` = 0, recomputed from the file) and dashed
    elsewhere; each bifurcation is a marker at its point (a circle for a
    branch point, a triangle for a fold); one shape is drawn per branch
    start, bifurcation and branch end, titled with its branch."""
    import matplotlib.pyplot as plt
    import plot_branch
    from testsupport import drawn_figure

    fig = drawn_figure(monkeypatch, plot_branch, [branch_file, "-o", tmp_path / "b.png"])
    ax_e, ax_rel, ax_psi = fig.axes[:3]
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    with h5py.File(branch_file, "r") as f:
        g = f["branches"]
        names = [f"{k:03d}" for k in range(len(g["branch"]))]
        for k, name in enumerate(names):
            at_rows = rows(f, k)
            p, e, psi = g["parameter"][at_rows], g["energy"][at_rows], g["end_rotation"][at_rows]
            stable = g["unstable"][at_rows] == 0
            for ax, y in ((ax_e, e), (ax_psi, psi)):
                pieces = drawn_pieces(ax, colours[k % len(colours)])
                assert pieces, name
                covered = np.zeros(len(p), dtype=bool)
                for x, yy, style in pieces:
                    at = [int(np.flatnonzero(p == xi)[0]) for xi in x]
                    assert np.array_equal(yy, y[at]), name
                    covered[at] = True
                    # solid exactly on a run of minima (the run's last point
                    # joins the next run)
                    assert style == ("-" if stable[at[0]] else "--"), (name, at)
                    assert np.all(stable[at[:-1]] == stable[at[0]]), (name, at)
                assert covered.all(), name
            if "bifurcations" in g:
                mine = g["bifurcations/branch_index"][()] == k
                local = g["bifurcations/point_index"][mine] - g["first_point"][k]
                for i, fold in zip(local, g["bifurcations/fold"][mine]):
                    marker = "v" if fold else "o"
                    hits = [ln for ln in ax_e.get_lines() if ln.get_marker() == marker
                            and len(ln.get_xdata()) == 1 and ln.get_xdata()[0] == p[int(i)]
                            and ln.get_ydata()[0] == e[int(i)]]
                    assert hits, (name, int(i))
        titles = [a.get_title() for a in fig.axes[3:] if a.name == "3d"]
        assert titles and all(t.startswith("branch ") for t in titles)
        assert {t.split(",")[0] for t in titles} == {f"branch {n}" for n in names}


def test_plot_branch_refuses_another_file(tmp_path):
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f.attrs["format"] = "pellicle-path"
    run = subprocess.run([sys.executable, str(PLOT), str(other)], capture_output=True, text=True)
    assert run.returncode == 1 and "not a pellicle branch file" in run.stderr


@pytest.fixture(scope="module")
def snap_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("snap") / "a.h5"
    run = subprocess.run(
        [str(pellicle_bin()), "continue", "configs/thesis/radius-1-2-1.toml", "--param",
         "boundary.R_base", "--to", "2.3", "-o", str(out)],
        cwd=REPO, capture_output=True, text=True,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert "snap-through at fold 0 of branch 1" in run.stdout
    return out


def test_the_snap_throughs_and_their_barriers_are_stored(snap_file, tmp_path):
    with h5py.File(snap_file, "r") as f:
        j = f["jumps"]
        assert len(j["fold"]) == 2
        bif = f["branches/bifurcations"]
        barriers = f["jumps/barriers"]
        for i in range(2):
            k, b = int(j["branch"][i]), int(j["bifurcation"][i])
            # the jump's fold is the b-th bifurcation of its branch
            at = np.flatnonzero(bif["branch_index"][()] == k)[b]
            assert bif["fold"][at] == 1
            assert bif["parameter"][at] == j["fold"][i] < j["past"][i]
            assert j["energy"][i] < j["fold_energy"][i]
            mine = barriers["jump_index"][()] == i
            forward = barriers["forward"][mine]
            assert len(forward) >= 3 and np.all(np.diff(forward) > 0)
            assert np.all(barriers["first_order"][mine] == 1)
        assert j["coefficients/psi"].shape == (2, 16)
    out = tmp_path / "a.png"
    run = subprocess.run([sys.executable, str(PLOT), str(snap_file), "-o", str(out)],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert out.read_bytes()[:8] == PNG_MAGIC
