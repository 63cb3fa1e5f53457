"""What the pytest checks in scripts/ share: the repository root, the binary
under test and the names of the energy terms in the files."""
import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
TERMS = [
    "rod_stretch", "connector_stretch", "geodesic_bending",
    "normal_bending", "twist", "connector_bending",
]


def binary_path():
    """The binary from $PELLICLE_BIN, default target/release/pellicle (not built here)."""
    env = os.environ.get("PELLICLE_BIN")
    return Path(env).resolve() if env else REPO / "target" / "release" / "pellicle"


def pellicle_bin():
    """The binary, failing the calling test if it does not exist."""
    path = binary_path()
    if not path.is_file():
        pytest.fail(f"pellicle binary not found at {path} (set PELLICLE_BIN)")
    return path


def drawn_figure(monkeypatch, script, argv):
    """Runs the plot script `script` (its module, imported from scripts/) as
    `script.py ARGV...` in this process and returns the matplotlib Figure it
    saved, so that a test can check what the picture shows through the
    figure's own objects (its axes, lines, collections, texts)."""
    import sys

    import matplotlib.figure

    saved = []
    save = matplotlib.figure.Figure.savefig

    def keep(self, *args, **kwargs):
        saved.append(self)
        return save(self, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    monkeypatch.setattr(sys, "argv", [f"{script.__name__}.py", *map(str, argv)])
    script.main()
    assert len(saved) == 1, f"{script.__name__} saved {len(saved)} figures"
    return saved[0]
