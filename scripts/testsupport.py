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
