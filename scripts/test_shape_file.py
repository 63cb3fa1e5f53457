"""Checks of the HDF5 shape file written by `pellicle relax`, and of plot_shape.py.

The binary is taken from $PELLICLE_BIN (default: target/release/pellicle in
the repository root, the parent of scripts/); it is not built here.
Run with:  python -m pytest -q scripts
"""
import math
import subprocess
import sys
import tomllib

import h5py
import numpy as np
import pytest

from testsupport import REPO, TERMS, pellicle_bin

CONFIG = REPO / "configs" / "default.toml"
PLOT = REPO / "scripts" / "plot_shape.py"


@pytest.fixture(scope="module")
def shape_path(tmp_path_factory):
    """Relax the default scene from the twist:2 guess once for all tests."""
    out = tmp_path_factory.mktemp("relax") / "shape.h5"
    run = subprocess.run(
        [pellicle_bin(), "relax", CONFIG, "--guess", "twist:2", "-o", out],
        cwd=REPO, capture_output=True, text=True,
    )
    assert run.returncode == 0, f"pellicle relax failed:\n{run.stdout}\n{run.stderr}"
    return out


@pytest.fixture
def shape(shape_path):
    with h5py.File(shape_path, "r") as f:
        yield f


@pytest.fixture(scope="module")
def scene():
    with open(CONFIG, "rb") as fh:
        return tomllib.load(fh)


def test_format(shape):
    assert shape.attrs["format"] == "pellicle-shape"


def test_energy_is_sum_of_terms(shape):
    terms = shape["energy"].attrs
    total = math.fsum(terms[t] for t in TERMS)
    assert shape.attrs["energy"] == pytest.approx(total, rel=1e-12)
    assert shape.attrs["energy"] == pytest.approx(terms["total"], rel=1e-12)


def test_sample_shapes(shape, scene):
    n_v = scene["output"]["samples_v"]
    assert shape["samples/v"].shape == (n_v,)
    for name, ds in shape["samples"].items():
        assert ds.shape == (n_v,), name


def test_surface_shape(shape, scene):
    n_u = len(shape["surface/u"])
    assert n_u == scene["output"]["samples_u"]
    assert shape["surface/x"].shape == (len(shape["surface/v"]), n_u, 3)
    assert len(shape["surface/v"]) == len(shape["samples/v"])


def test_spline_shapes(shape):
    n = int(shape["spline"].attrs["n"])
    degree = int(shape["spline"].attrs["degree"])
    for field in ("r", "psi", "z"):
        assert shape["coefficients"][field].shape == (n,), field
        assert shape["fixed"][field].shape == (n,), field
    assert shape["spline/knots"].shape == (n + degree + 1,)


def test_fixed_masks(shape):
    for field, mask in shape["fixed"].items():
        assert set(np.unique(mask[()])) <= {0, 1}, field
    r = shape["fixed/r"][()]
    assert r[0] == 1 and r[-1] == 1


def test_all_finite(shape):
    names = []
    shape.visititems(lambda name, obj: names.append(name) if isinstance(obj, h5py.Dataset) else None)
    assert len(names) > 20
    for name in names:
        if shape[name].dtype.kind == "f":  # not the `xyz` labels
            assert np.all(np.isfinite(shape[name][()])), name


def test_solver_converged_to_minimum(shape):
    solver = shape["solver"].attrs
    assert solver["converged"] == 1
    assert solver["is_minimum"] == 1


def test_clamped_spline_starts_at_first_coefficient(shape):
    assert shape["samples/v"][0] == 0.0
    assert shape["samples/r"][0] == pytest.approx(shape["coefficients/r"][0], rel=1e-12)


def test_plot_writes_png(shape_path, tmp_path):
    out = tmp_path / "shape.png"
    run = subprocess.run(
        [sys.executable, PLOT, shape_path, "-o", out], capture_output=True, text=True
    )
    assert run.returncode == 0, run.stderr
    assert out.stat().st_size > 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_rejects_foreign_hdf5(tmp_path):
    path = tmp_path / "other.h5"
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "something-else"
        f["data"] = np.arange(3.0)
    run = subprocess.run([sys.executable, PLOT, path], capture_output=True, text=True)
    assert run.returncode == 1
    assert "not a pellicle shape file" in run.stderr
    assert not path.with_suffix(".png").exists()


def test_reduced_shape_file(tmp_path):
    """A reduced scene's file has the same surface, fields and strains plus gamma,
    and no stretching terms (the reduced model does not have them)."""
    out = tmp_path / "cone.h5"
    run = subprocess.run(
        [pellicle_bin(), "relax", REPO / "configs" / "cone.toml", "-o", out],
        cwd=REPO, capture_output=True, text=True,
    )
    assert run.returncode == 0, run.stderr
    with h5py.File(out, "r") as f:
        assert f.attrs["model"] == "reduced"
        terms = dict(f["energy"].attrs)
        assert "rod_stretch" not in terms and "connector_stretch" not in terms
        parts = sum(terms[t] for t in TERMS[2:])
        assert math.isclose(f.attrs["energy"], parts, rel_tol=1e-12)
        n = int(f["spline"].attrs["n"])
        assert f["coefficients/gamma"].shape == (n,)
        assert list(f["fixed/gamma"][()][[0, -1]]) == [1, 1]
        nv = f["samples/v"].shape[0]
        for name in ["r", "psi", "z", "gamma", "dgamma", "lambda_rod", "kappa_con"]:
            assert f["samples"][name].shape == (nv,)
        # inextensible: both stretches are 1, and r = R0 sqrt(1 + gamma^2)
        assert np.allclose(f["samples/lambda_rod"][()], 1.0, atol=1e-12)
        assert np.allclose(f["samples/r"][()], np.sqrt(1 + f["samples/gamma"][()] ** 2), rtol=1e-12)
        # the surface starts at z = 0 and its rows follow the sampled fields
        x = f["surface/x"][()]
        assert np.allclose(x[:, 0, 2], f["samples/z"][()])
        assert x[0, 0, 2] == 0.0
