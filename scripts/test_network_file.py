"""Checks of the network file `pellicle minima` writes (its disconnectivity
tree against its own edges, recomputed here) and of plot_network.py (the
picture's lines are the tree's joins and the minima's energies).

The binary is taken from $PELLICLE_BIN (default: target/release/pellicle).
Run with:  python -m pytest -q scripts
"""
import importlib.util
import subprocess
import sys

import matplotlib
import numpy as np
import pytest

import pellicle
from testsupport import REPO, pellicle_bin

matplotlib.use("Agg")
PLOT = REPO / "scripts" / "plot_network.py"


@pytest.fixture(scope="module")
def network_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("network") / "n.h5"
    run = subprocess.run([str(pellicle_bin()), "minima", "configs/default.toml", "--neighbours", "1",
                          "-o", str(out)], cwd=REPO, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    return out


@pytest.fixture(scope="module")
def surface_network_file(tmp_path_factory):
    """A network of the default scene on the surface model (n = n_u = 8):
    the twisted twins and the band between them."""
    d = tmp_path_factory.mktemp("surface-network")
    scene = d / "around.toml"
    scene.write_text((REPO / "configs/default.toml").read_text().replace("n = 16", "n = 8\nn_u = 8")
                     .replace("images = 15", "images = 5").replace("samples_v = 201", "samples_v = 21")
                     .replace("samples_u = 65", "samples_u = 9"))
    out = d / "n.h5"
    run = subprocess.run([str(pellicle_bin()), "minima", str(scene), "--guesses", "twist:2,twist:-2",
                          "--rounds", "1", "--quiet", "1", "-o", str(out)], cwd=REPO, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    return out


def kruskal(k, edges):
    """The single-linkage joins of k minima by the edges `(a, b, top)`,
    lowest first: the brute-force tree."""
    sets = [{i} for i in range(k)]
    joins = []
    for a, b, top in sorted(edges, key=lambda e: e[2]):
        sa = next(s for s in sets if a in s)
        sb = next(s for s in sets if b in s)
        if sa is not sb:
            sets.remove(sa)
            sets.remove(sb)
            sets.append(sa | sb)
            joins.append((top, frozenset(sa), frozenset(sb)))
    return joins


def members(tree, k, s):
    """The minima of set s of the file's tree."""
    if s < k:
        return {s}
    j = s - k
    return members(tree, k, int(tree["left"][j])) | members(tree, k, int(tree["right"][j]))


@pytest.fixture(params=["axisymmetric", "surface"])
def any_network_file(request, network_file, surface_network_file):
    return network_file if request.param == "axisymmetric" else surface_network_file


def test_the_tree_is_the_single_linkage_of_the_edges(network_file):
    n = pellicle.open_network(network_file)
    assert n.attrs["format_version"] == 3
    k = n.minima.sizes["minimum"]
    e = n.edges
    edges = list(zip(e["from"].values.astype(int), e["to"].values.astype(int), e["saddle_energy"].values))
    expected = kruskal(k, edges)
    tree = n.tree
    assert tree.sizes["join"] == len(expected) >= 1
    for j, (top, a, b) in enumerate(expected):
        assert tree["energy"].values[j] == top
        got = {frozenset(members(tree, k, int(tree["left"][j]))), frozenset(members(tree, k, int(tree["right"][j])))}
        assert got == {a, b}
        assert e["saddle_energy"].values[int(tree["edge"][j])] == top
    assert n.search["settled"] == 1 and n.search["guesses"] >= 100


def test_the_picture_draws_the_tree(any_network_file, tmp_path):
    network_file = any_network_file
    spec = importlib.util.spec_from_file_location("plot_network", PLOT)
    plot = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(REPO / "scripts"))
    spec.loader.exec_module(plot)
    n = pellicle.open_network(network_file)
    fig, ax = matplotlib.pyplot.subplots()
    plot.draw(ax, n)
    segments = [ln.get_xydata() for ln in ax.lines]
    bars = sorted(s[0, 1] for s in segments if s[0, 1] == s[1, 1])
    assert bars == sorted(n.tree["energy"].values)
    k = n.minima.sizes["minimum"]
    x, verticals, _ = plot.lines(n)
    # every minimum's line rises from its energy at its own place
    assert sorted(x) == list(range(k))
    for i in range(k):
        assert any(s[0, 0] == x[i] == s[1, 0] and s[0, 1] == n.minima["energy"].values[i] for s in segments)
    # no two lines cross: the minima of each join sit side by side
    for j in range(n.tree.sizes["join"]):
        xs = sorted(x[m] for m in members(n.tree, k, k + j))
        assert xs == list(range(int(xs[0]), int(xs[0]) + len(xs)))
    out = tmp_path / "n.png"
    run = subprocess.run([sys.executable, str(PLOT), str(network_file), "-o", str(out)], capture_output=True,
                         text=True)
    assert run.returncode == 0, run.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_surface_network_has_the_twins_end_rotations(surface_network_file):
    """The 2-D network's end rotations are the u-average of psi's last ring
    of coefficients (the end's values, v clamped), opposite for the mirror
    twins."""
    n = pellicle.open_network(surface_network_file)
    psi = n.coefficients["psi"].values
    np.testing.assert_allclose(n.minima["end_rotation"].values, psi[:, -1, :].mean(axis=1), rtol=1e-14, atol=0)
    rot = n.minima["end_rotation"].values
    assert len(rot) == 2 and abs(rot[0] + rot[1]) < 1e-9 * abs(rot[0]) and abs(rot[0]) > 1
