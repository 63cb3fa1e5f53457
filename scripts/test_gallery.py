"""`make gallery` (scripts/gallery.py) on the binary: every figure is written,
and the summary says what the README's gallery paragraph quotes: the (1, 2, 1)
radius sequence snaps through at a fold, the (100, 1, 1) one does not, and
family b's (1, 2, 1) cell is the minimum relax reaches from twist:2; the bent
cell is a certified minimum without axial symmetry, and the band between
shapes of different symmetry converged to a first-order saddle between an
axisymmetric start that is a minimum in every mode checked and a 2-D end
with no negative eigenvalue, which the mesh around the cell resolves (turned
half a knot spacing, its energy changes by less than 1e-3), its
discretization error estimated.

The binary is taken from $PELLICLE_BIN (default: target/release/pellicle).
Run with:  python -m pytest -q scripts
"""
import subprocess
import sys

import h5py

from testsupport import REPO, pellicle_bin

FIGURES = ["fig4.1.png", "fig4.3.png", "surface-bent.png", "band-symmetry.png"] + [
    f"fig4.2-{seq}-{s}.png" for seq in ("radius", "compress") for s in ("100-1-1", "1-2-1")
]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_the_gallery_draws_every_figure(tmp_path):
    run = subprocess.run(
        [sys.executable, str(REPO / "scripts" / "gallery.py"), "--bin", str(pellicle_bin()), "-o", str(tmp_path)],
        capture_output=True, text=True,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    for name in FIGURES:
        assert (tmp_path / name).read_bytes()[:8] == PNG_MAGIC, name
    summary = (tmp_path / "summary.txt").read_text().splitlines()
    assert any(l.startswith("fig4.2 radius 1-2-1: snap-through") for l in summary)
    assert not any(l.startswith("fig4.2 radius 100-1-1") and ("snap-through" in l or "fold" in l) for l in summary)
    # family b's (1, 2, 1) cell is the minimum relax reaches from twist:2
    shape = tmp_path / "b.h5"
    r = subprocess.run([str(pellicle_bin()), "relax", str(REPO / "configs/thesis/fig4.1-b-1-2-1.toml"),
                        "--guess", "twist:2", "--no-estimate", "-o", str(shape)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    with h5py.File(shape, "r") as f:
        energy = float(f.attrs["energy"])
    assert any(l.startswith(f"fig4.1 b 1-2-1: E = {energy:.10g}") for l in summary), (energy, summary)
    assert sum(l.startswith("fig4.1 ") for l in summary) == 16
    # the shapes without axial symmetry
    assert "surface bent: around the cell: n_u = 16, p_u = 3, q_u = 4; 0 negative eigenvalues" in " ".join(summary)
    assert any(l.startswith("band start: non-axisymmetric modes") and "a minimum among all shapes" in l
               for l in summary)
    assert any(l.startswith("band end: around the cell") and "; 0 negative eigenvalues" in l for l in summary)
    assert any(l.startswith("band: endpoints:") and l.endswith("both minima") for l in summary)
    assert any(l.startswith("band: band: converged") for l in summary)
    assert any(l.startswith("band: saddle check") and l.endswith("a first-order saddle") for l in summary)
    # the buckled end is resolved by the mesh around the cell, and the summary says so
    turned = [l for l in summary if l.startswith("band end: turned half a knot spacing about the axis")]
    assert len(turned) == 1 and float(turned[0].split("relative difference ")[1].split()[0]) < 1e-3, turned
    assert any(l.startswith("band end: discretization error: estimated") for l in summary)
    assert any(l.startswith("band end, n_u = 64: total") for l in summary)
