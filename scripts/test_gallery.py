"""`make gallery` (scripts/gallery.py) on the binary: every figure is written,
and the summary says what the README's gallery paragraph quotes: the (1, 2, 1)
radius sequence snaps through at a fold, the (100, 1, 1) one does not, and the
default scene's family-b minimum is the relax minimum (4.607877938).

The binary is taken from $PELLICLE_BIN (default: target/release/pellicle).
Run with:  python -m pytest -q scripts
"""
import subprocess
import sys

from testsupport import REPO, pellicle_bin

FIGURES = ["fig4.1.png", "fig4.3.png"] + [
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
    assert any(l.startswith("fig4.1 b 1-2-1: E = 4.607877938") for l in summary)
    assert sum(l.startswith("fig4.1 ") for l in summary) == 16
