"""The package reads files of the formats before stacked images
(tests/data/format-v4, written by an earlier binary and committed as it wrote
them) to the numbers they hold, read here with h5py from the old layout; a
format-5 path file of the same scene holds the same numbers image by image;
and the surfaces the package computes equal the ones the binary stores (with
`output.surfaces = true`) to 1e-14.

The binary is taken from $PELLICLE_BIN (default: target/release/pellicle).
Run with:  python -m pytest -q scripts
"""
import subprocess

import h5py
import numpy as np
import pytest

import pellicle
from testsupport import REPO, TERMS, pellicle_bin

OLD = REPO / "tests" / "data" / "format-v4"
PATHS = ["path.h5", "path-reduced.h5", "path-chain.h5"]


def run(*args, cwd=REPO):
    done = subprocess.run([str(pellicle_bin()), *map(str, args)], cwd=cwd, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    return done


def groups(f):
    return [f["images"][k] for k in sorted(f["images"])]


@pytest.mark.parametrize("name", PATHS)
def test_an_old_path_file_reads_to_its_numbers(name):
    band = pellicle.open_path(OLD / name)
    with h5py.File(OLD / name) as f:
        assert f.attrs["format_version"] == 4
        images = groups(f)
        assert len(band.images) == len(images) == band.stacked.sizes["image"] == band.path.sizes["image"]
        for k, (shape, g) in enumerate(zip(band.images, images)):
            assert shape.attrs["energy"] == g.attrs["energy"]
            assert shape.attrs["is_minimum"] == g.attrs["is_minimum"]
            for field, v in shape.samples.data_vars.items():
                np.testing.assert_array_equal(v.values, g["samples"][field][()], err_msg=f"{k} {field}")
                np.testing.assert_array_equal(band.stacked[field].values[k], g["samples"][field][()])
            for field in shape.coefficients.data_vars:
                np.testing.assert_array_equal(band.coefficients[field].values[k], g["coefficients"][field][()])
            np.testing.assert_array_equal(pellicle.surface(shape), g["surface/x"][()])
            if "solver" in g:
                assert shape.solver["gradient_norm"] == g["solver"].attrs["gradient_norm"]
            for t in TERMS:
                if t in g["energy"].attrs:
                    assert band.stacked[t].values[k] == g["energy"].attrs[t]
        # the package's computed surface of an old image equals the stored one
        shape = band.images[len(images) // 2]
        computed = pellicle.files.surface_points(shape.samples["r"].values, shape.samples["psi"].values,
                                                 shape.samples["z"].values, shape.grid.sizes["u"])
        np.testing.assert_allclose(computed, pellicle.surface(shape), rtol=0, atol=1e-14)
    if name == "path-chain.h5":
        assert band.chain.sizes["segment"] == 2 and int(band.stacked["is_minimum"].sum()) == 3


def test_old_shape_branch_and_network_files_read_to_their_numbers():
    s = pellicle.open_shape(OLD / "shape.h5")
    with h5py.File(OLD / "shape.h5") as f:
        assert f.attrs["format_version"] == 3
        np.testing.assert_array_equal(pellicle.surface(s), f["surface/x"][()])
        np.testing.assert_array_equal(s.samples["tau"].values, f["samples/tau"][()])
        assert s.solver["gradient_norm"] == f["solver"].attrs["gradient_norm"]
    for name in ("branch.h5", "branch-jumps.h5"):
        c = pellicle.open_branch(OLD / name)
        with h5py.File(OLD / name) as f:
            assert f.attrs["format_version"] == 2
            names = sorted(f["branches"])
            assert [b.name for b in c.branches] == names
            for b, k in zip(c.branches, names):
                g = f["branches"][k]
                np.testing.assert_array_equal(b.points["energy"].values, g["energy"][()])
                np.testing.assert_array_equal(b.coefficients["psi"].values, g["coefficients/psi"][()])
                np.testing.assert_array_equal(b.samples["r"].values, g["samples/r"][()])
                assert b.attrs["stop"] == g.attrs["stop"]
            if "jumps" in f:
                assert len(c.barriers) == len(f["jumps/barriers"]) == 2
                for bar, k in zip(c.barriers, sorted(f["jumps/barriers"])):
                    np.testing.assert_array_equal(bar["forward"].values, f["jumps/barriers"][k]["forward"][()])
    n = pellicle.open_network(OLD / "network.h5")
    with h5py.File(OLD / "network.h5") as f:
        np.testing.assert_array_equal(n.minima["energy"].values, f["minima/energy"][()])
        np.testing.assert_array_equal(n.edges["forward"].values, f["edges/forward"][()])


@pytest.fixture(scope="module")
def today(tmp_path_factory):
    """The path file of the old file's scene written by today's binary, with
    the surfaces stored, and the shape file of that scene without its surface
    and with it."""
    d = tmp_path_factory.mktemp("today")
    text = (OLD / "tiny.toml").read_text()
    (d / "with.toml").write_text(text.replace("[output]\n", "[output]\nsurfaces = true\n", 1))
    (d / "without.toml").write_text(text.replace("[output]\n", "[output]\nsurfaces = false\n", 1))
    run("neb", d / "with.toml", "-o", d / "path.h5")
    run("neb", OLD / "tiny.toml", "-o", d / "bare.h5")
    run("relax", d / "with.toml", "--guess", "twist:2", "--no-estimate", "-o", d / "shape.h5")
    run("relax", d / "without.toml", "--guess", "twist:2", "--no-estimate", "-o", d / "bare-shape.h5")
    return d


def test_a_format_5_file_holds_the_numbers_of_the_format_4_file(today):
    new, old = pellicle.open_path(today / "bare.h5"), pellicle.open_path(OLD / "path.h5")
    assert new.attrs["format_version"] == 5 and old.attrs["format_version"] == 4
    assert set(new.stacked.data_vars) == set(old.stacked.data_vars) - {"surface"}
    for name, v in new.stacked.data_vars.items():
        if v.dtype.kind == "f":
            np.testing.assert_allclose(v.values, old.stacked[name].values, rtol=1e-9, atol=1e-12, err_msg=name)
        else:
            np.testing.assert_array_equal(v.values, old.stacked[name].values, err_msg=name)
    for name, v in new.coefficients.data_vars.items():
        np.testing.assert_allclose(v.values, old.coefficients[name].values, rtol=1e-9, atol=1e-12)
    for a, b in zip(new.images, old.images, strict=True):
        assert a.solver.keys() == b.solver.keys()
        assert a.attrs.keys() == b.attrs.keys()
        np.testing.assert_allclose(pellicle.surface(a), pellicle.surface(b), rtol=0, atol=1e-12)


def test_the_computed_surfaces_equal_the_stored_ones(today):
    band = pellicle.open_path(today / "path.h5")
    with h5py.File(today / "path.h5") as f:
        stored = f["images/surface"][()]
        assert stored.shape == (len(band.images), f["images/v"].size, f["images/u"].size, 3)
        s = f["images"]
        computed = pellicle.files.surface_points(s["r"][()], s["psi"][()], s["z"][()], s["u"].size)
    np.testing.assert_allclose(computed, stored, rtol=0, atol=1e-14)
    for k, image in enumerate(band.images):
        np.testing.assert_array_equal(pellicle.surface(image), stored[k])
    bare = pellicle.open_path(today / "bare.h5")
    assert "surface" not in bare.stacked and all(i.stored_surface is None for i in bare.images)
    for a, b in zip(bare.images, band.images, strict=True):
        np.testing.assert_allclose(pellicle.surface(a), pellicle.surface(b), rtol=0, atol=1e-14)
    # a shape file keeps its surface unless the scene says otherwise
    with_surface, without = pellicle.open_shape(today / "shape.h5"), pellicle.open_shape(today / "bare-shape.h5")
    assert with_surface.stored_surface is not None and without.stored_surface is None
    np.testing.assert_allclose(pellicle.surface(without), pellicle.surface(with_surface), rtol=0, atol=1e-14)
    with h5py.File(today / "bare-shape.h5") as f:
        assert f.attrs["format_version"] == 4 and "x" not in f["surface"] and "u" in f["surface"]
