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


def test_solver_converged_to_minimum(shape, scene):
    """The flags recomputed from the file's numbers: converged means the
    gradient within its tolerance (or within 100 times its rounding floor,
    the solver's own criterion); a minimum means converged with the smallest
    Hessian eigenvalue positive. The energy is the integral of the sampled
    density, rho * 2 pi R0 * int w dv (Simpson's rule on the samples: to
    1e-5, the density having kinks at the knots, where the splines' second
    derivatives do), and the
    shape is a left-handed or right-handed twist (the guess twist:2): its end
    rotation psi(L0) away from 0."""
    solver = shape["solver"].attrs
    g, tol, floor = solver["gradient_norm"], solver["gradient_tol"], solver["rounding_floor"]
    converged = g <= tol or g <= 100 * floor
    is_minimum = converged and solver["min_hessian_eigenvalue"] > 0
    assert converged and is_minimum
    assert solver["converged"] == int(converged)
    assert solver["is_minimum"] == int(is_minimum)
    v, w = shape["samples/v"][()], shape["samples/energy_density"][()]
    h = v[1] - v[0]
    assert np.allclose(np.diff(v), h, rtol=1e-12) and len(v) % 2 == 1
    simpson = h / 3 * (w[0] + w[-1] + 4 * w[1:-1:2].sum() + 2 * w[2:-1:2].sum())
    rho, r0 = scene["moduli"]["rho"], scene["geometry"]["R0"]
    assert rho * 2 * math.pi * r0 * simpson == pytest.approx(shape.attrs["energy"], rel=1e-5)
    assert abs(shape["samples/psi"][-1]) > 0.5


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


def test_plot_shows_the_files_profiles_surface_and_energy(shape_path, tmp_path, monkeypatch):
    """What plot_shape.py draws, read from the figure's objects against the
    file (h5py): each profile panel's lines are the sampled fields against v,
    labelled with their units; the surface has one face per pair of adjacent
    samples, coloured on a scale from the least to the largest energy
    density; the title names the file's energy and solver status."""
    import plot_shape
    from testsupport import drawn_figure

    fig = drawn_figure(monkeypatch, plot_shape, [shape_path, "-o", tmp_path / "s.png"])
    with h5py.File(shape_path, "r") as f:
        v = f["samples/v"][()]
        samples = {k: f["samples"][k] for k in f["samples"]}
        units = {k: d.attrs["units"] for k, d in samples.items()}
        values = {k: d[()] for k, d in samples.items()}
        energy, status = f.attrs["energy"], f["solver"].attrs["status"]
        x = f["surface/x"][()]
    left, right = fig.subfigs
    panels = right.axes
    assert [a.get_title() for a in panels] == [t for t, _ in plot_shape.PANELS]
    for ax, (_, names) in zip(panels, plot_shape.PANELS):
        lines = ax.get_lines()
        assert [ln.get_label() for ln in lines] == [f"{n} [{units[n]}]" for n in names]
        for line, name in zip(lines, names):
            assert np.array_equal(line.get_xdata(), v)
            assert np.array_equal(line.get_ydata(), values[name]), name
    surface_ax = left.axes[0]
    (surface,) = surface_ax.collections
    assert len(surface.get_facecolors()) == (x.shape[0] - 1) * (x.shape[1] - 1)
    w = values["energy_density"]
    colour_bar = left.axes[1]
    assert np.allclose(colour_bar.get_ylim(), (w.min(), w.max()), rtol=1e-12)
    assert f"energy {energy:.6g}" in fig.get_suptitle() and str(status) in fig.get_suptitle()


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


def _bspline_basis(knots, degree, x):
    """Every B-spline of the knot vector `knots` at the points `x` by the
    Cox–de Boor recursion: `[len(x), len(knots) - degree - 1]` (the last
    knot span closed at its right end)."""
    knots = np.asarray(knots, dtype=float)
    x = np.asarray(x, dtype=float)
    last = np.flatnonzero(knots < knots[-1])[-1]
    b = np.zeros((len(x), len(knots) - 1))
    for i in range(len(knots) - 1):
        b[:, i] = (knots[i] <= x) & (x < knots[i + 1])
    b[x == knots[-1], last] = 1.0
    for k in range(1, degree + 1):
        nb = np.zeros((len(x), len(knots) - 1 - k))
        for i in range(len(knots) - 1 - k):
            left = knots[i + k] - knots[i]
            right = knots[i + k + 1] - knots[i + 1]
            if left > 0:
                nb[:, i] += (x - knots[i]) / left * b[:, i]
            if right > 0:
                nb[:, i] += (knots[i + k + 1] - x) / right * b[:, i + 1]
        b = nb
    return b


def test_surface_shape_file_round_trips_through_the_package(tmp_path):
    """A shape without axial symmetry (configs/surface/bent.toml): the package
    reads its `around` group; the 2-D coefficients evaluated here as tensor
    products (clamped B-splines on the file's knots in v, periodic uniform
    ones in u, function i supported on [i h, (i + 4) h]) give the sampled
    r, psi, z to 1e-12; the surface computed from the samples is the stored
    one; the root's coefficients are the rings' means; the certificate and the
    finer rule are there."""
    import pellicle

    out = tmp_path / "bent.h5"
    scene = tmp_path / "bent.toml"
    scene.write_text((REPO / "configs" / "surface" / "bent.toml").read_text()
                     .replace("samples_v = 101", "samples_v = 41").replace("samples_u = 65", "samples_u = 33"))
    run = subprocess.run([pellicle_bin(), "relax", scene, "--guess", "twist:2", "-o", out],
                         cwd=REPO, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    s = pellicle.open_shape(out)
    a = s.around
    assert a is not None and a.attrs["n_u"] == 16 and a.attrs["is_minimum"] == 1
    assert a.attrs["negative_eigenvalues"] == 0 and a.attrs["finer_rule_relative_difference"] < 1e-8
    assert a.coefficients["r"].dims == ("coefficient_v", "coefficient_u")
    assert a.samples["tau"].dims == ("v", "u") and a.samples.sizes == {"v": 41, "u": 33}
    v, u = a.samples["v"].values, a.samples["u"].values
    mv = _bspline_basis(s.spline["knots"].values, int(s.spline.attrs["degree"]), v)
    period, n_u = a.attrs["period"], a.attrs["n_u"]
    h = period / n_u
    cardinal = np.arange(5.0)
    nu = np.stack([_bspline_basis(cardinal, 3, np.mod(u - i * h, period) / h)[:, 0] for i in range(n_u)], axis=1)
    for f in ("r", "psi", "z"):
        c = a.coefficients[f].values
        np.testing.assert_allclose(mv @ c @ nu.T, a.samples[f].values, rtol=0, atol=1e-12)
        np.testing.assert_allclose(c.mean(axis=1), s.coefficients[f].values, rtol=0, atol=1e-13)
    np.testing.assert_allclose(a.surface_points(), s.stored_surface["x"].values, rtol=0, atol=1e-14)
    assert abs(sum(s.energy[t] for t in TERMS) - s.energy["total"]) < 1e-12 * s.energy["total"]
    assert np.ptp(a.samples["r"].values, axis=1).max() > 1e-3, "the cell is bent"
    assert pellicle.open_shape(REPO / "tests" / "data" / "format-v4" / "shape.h5").around is None


@pytest.fixture(scope="module")
def bent_shape_path(tmp_path_factory):
    """The bent twisted minimum of configs/surface/bent.toml (a shape without
    axial symmetry: 101 x 65 samples on (v, u)), relaxed once."""
    out = tmp_path_factory.mktemp("bent") / "bent.h5"
    run = subprocess.run([pellicle_bin(), "relax", REPO / "configs" / "surface" / "bent.toml",
                          "--guess", "twist:2", "-o", out], cwd=REPO, capture_output=True, text=True)
    assert run.returncode == 0, f"pellicle relax failed:\n{run.stdout}\n{run.stderr}"
    return out


def test_plot_colours_a_shape_without_axial_symmetry_by_its_2d_density(bent_shape_path, tmp_path, monkeypatch):
    """plot_shape.py on the bent cell: the surface's faces take the colours of
    the 2-D density w(u, v) (`around/samples/energy_density`) at their
    corners, on the colour bar's scale from its least to its largest value;
    they vary around the cell, which the u-average's density (a colour per
    hoop, on a narrower range) cannot; 16 rods are drawn on the surface's
    front."""
    import pellicle
    import plot_shape
    from matplotlib import cm, colors
    from testsupport import check_rods, drawn_figure, sorted_channels

    fig = drawn_figure(monkeypatch, plot_shape, [bent_shape_path, "-o", tmp_path / "bent.png"])
    shape = pellicle.open_shape(bent_shape_path)
    w = shape.around.samples["energy_density"].values
    average = shape.samples["energy_density"].values
    x = shape.stored_surface["x"].values
    assert w.shape == x.shape[:2] == (101, 65)
    left, _ = fig.subfigs
    surface_ax, colour_bar = left.axes
    (surface,) = surface_ax.collections
    faces = surface.get_facecolors()
    assert len(faces) == 100 * 64
    # the scale is the 2-D density's, not the u-average's
    assert np.allclose(colour_bar.get_ylim(), (w.min(), w.max()), rtol=1e-12)
    assert w.max() - w.min() > 2 * (average.max() - average.min())
    expected = cm.viridis(colors.Normalize(w.min(), w.max())(w[:-1, :-1]))
    np.testing.assert_allclose(sorted_channels(faces), sorted_channels(expected), rtol=0, atol=1e-12)
    # the colours vary around the cell: w does, over most of the colour range
    assert np.ptp(w, axis=1).max() > 0.5 * np.ptp(w)
    check_rods(surface_ax, x, 16)
    assert "n_u = 16" in fig.get_suptitle()
