"""Named dimensions in every file the binary writes (issue 17): every group of
a shape, path, branch, network, convergence and sweep-summary file opens with
`xarray.open_dataset(FILE, engine="h5netcdf", group=G)` with no phony
dimension, its variables equal the h5py reading, its coordinates have the
right lengths and order. (Files of the versions before: test_old_files.py.)"""
import concurrent.futures
import os
import subprocess
import warnings

import h5py
import numpy as np
import pytest
import xarray as xr

import pellicle

from testsupport import REPO, pellicle_bin

MARKER = b"This is a netCDF dimension but not a netCDF variable."


def run(*args, cwd=REPO):
    done = subprocess.run([str(pellicle_bin()), *map(str, args)], cwd=cwd,
                          capture_output=True, text=True)
    assert done.returncode in (0, 2, 3), done.stderr
    return done


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """One file of every kind, written by the binary (small samples)."""
    d = tmp_path_factory.mktemp("dims")
    scene = d / "small.toml"
    scene.write_text((REPO / "configs/default.toml").read_text()
                     .replace("samples_v = 201", "samples_v = 21")
                     .replace("samples_u = 65", "samples_u = 9")
                     .replace("images = 15", "images = 7"))
    out = {k: d / f"{k}.h5" for k in ["shape", "path", "branch", "network", "surface", "surface_path", "surface_branch",
                                        "surface_network", "surface_adapted", "surface_adapted_path"]}
    bent = d / "bent.toml"
    bent.write_text((REPO / "configs/surface/bent.toml").read_text()
                    .replace("samples_v = 101", "samples_v = 21")
                    .replace("samples_u = 65", "samples_u = 9"))
    # a small 2-D band (n = n_u = 8, 5 images: about 6 s), its surfaces stored
    bent_band = d / "bent_band.toml"
    bent_band.write_text(bent.read_text().replace("n = 16", "n = 8").replace("n_u = 16", "n_u = 8")
                         .replace("images = 15", "images = 5")
                         .replace("samples_u = 9", "samples_u = 9\nsurfaces = true"))
    # the turned twins at n = n_u = 8: `neb --adapt 1e-2` runs two bands (about 9 s)
    turned = d / "turned.toml"
    turned.write_text((REPO / "configs/surface/turned.toml").read_text()
                      .replace("\nn = 16\n", "\nn = 8\n").replace("\nn_u = 12\n", "\nn_u = 8\n")
                      .replace("samples_v = 41", "samples_v = 21").replace("samples_u = 49", "samples_u = 9"))
    sweep = d / "sweep.toml"
    sweep.write_text(f'scene = "{scene}"\njob = "neb"\noutput = "out"\ngrid = "product"\n'
                     '[axes]\n"moduli.T" = [4.0, 8.0]\n"boundary.delta" = [0.4]\n')
    jobs = [
        ("relax", scene, "--guess", "twist:1", "-o", out["shape"]),
        ("relax", bent, "--guess", "twist:2", "-o", out["surface"]),
        ("relax", bent_band, "--guess", "twist:2", "--adapt", "1e-4", "-o", out["surface_adapted"]),
        ("neb", scene, "--no-estimate", "-o", out["path"]),
        ("neb", bent_band, "-o", out["surface_path"]),
        ("neb", turned, "--adapt", "1e-2", "-o", out["surface_adapted_path"]),
        ("continue", bent_band, "--param", "spontaneous.around.0.cos", "--from", "0.05", "--to", "0.4",
         "--guess", "twist:2", "-o", out["surface_branch"]),
        ("continue", "configs/thesis/radius-1-2-1.toml", "--param", "boundary.R_base", "--to", "2.3",
         "-o", out["branch"]),
        ("minima", scene, "-o", out["network"]),
        ("minima", bent_band, "--neighbours", "0", "--rounds", "1", "--quiet", "1", "-o", out["surface_network"]),
        ("converge", scene, "--knobs", "n", "-o", d / "converge"),
        ("converge", bent_band, "--knobs", "q", "-o", d / "surface_converge"),
        ("sweep", sweep, "--jobs", "2"),
    ]
    # independent runs: as many at once as the machine has cores
    with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        list(pool.map(lambda job: run(*job), jobs))
    out["converge"] = d / "converge.h5"
    out["surface_converge"] = d / "surface_converge.h5"
    out["summary"] = d / "out" / "summary.h5"
    return out


def groups(path):
    names = ["/"]
    with h5py.File(path) as f:
        f.visititems(lambda n, o: names.append("/" + n) if isinstance(o, h5py.Group) else None)
    return names


def datasets(group):
    return [k for k, v in group.items() if isinstance(v, h5py.Dataset)
            and not bytes(v.attrs.get("NAME", b"")).startswith(MARKER)]


KINDS = ["shape", "path", "branch", "network", "converge", "summary", "surface", "surface_path", "surface_branch",
         "surface_converge", "surface_network", "surface_adapted", "surface_adapted_path"]


@pytest.mark.parametrize("kind", KINDS)
def test_every_group_opens_with_named_dimensions_and_the_h5py_values(files, kind):
    path = files[kind]
    opened = 0
    with h5py.File(path) as f:
        for g in groups(path):
            with warnings.catch_warnings():
                warnings.simplefilter("error")  # xarray warns before it invents phony dims
                ds = xr.open_dataset(path, engine="h5netcdf", group=g)
            with ds:
                assert not [d for d in ds.dims if str(d).startswith("phony")], (kind, g)
                for name in datasets(f[g]):
                    raw = f[g][name]
                    var = ds[name]
                    assert var.shape == raw.shape, (kind, g, name)
                    if raw.dtype.kind in "fiu":
                        np.testing.assert_array_equal(var.values, raw[()], err_msg=f"{g}/{name}")
                        if name not in ds.dims:
                            assert "long_name" in var.attrs, (kind, g, name)
            opened += 1
    assert opened >= 2


def test_shape_coordinates(files):
    with h5py.File(files["shape"]) as f:
        nv, nu = len(f["samples/v"]), len(f["surface/u"])
    s = xr.open_dataset(files["shape"], engine="h5netcdf", group="samples")
    assert s.sizes["v"] == nv == 21 and s["tau"].dims == ("v",)
    assert np.all(np.diff(s["v"].values) > 0) and s["v"].attrs["units"] == "length"
    surf = xr.open_dataset(files["shape"], engine="h5netcdf", group="surface")
    assert surf["x"].dims == ("v", "u", "xyz") and surf.sizes["u"] == nu == 9
    assert list(surf["xyz"].values) == ["x", "y", "z"]
    assert np.all(np.diff(surf["u"].values) > 0)
    # x = r cos(u/R0 + psi): the surface's first column is the profile
    r = s["r"].values
    np.testing.assert_allclose(np.hypot(surf["x"].sel(xyz="x"), surf["x"].sel(xyz="y"))[:, 0], r,
                               rtol=1e-12)
    c = xr.open_dataset(files["shape"], engine="h5netcdf", group="coefficients")
    assert set(c.data_vars) == {"r", "psi", "z"} and c["r"].dims == ("coefficient",)


def test_surface_shape_coordinates(files):
    """A shape without axial symmetry: its 2-D coefficients on
    (coefficient_v, coefficient_u), its samples on (v, u)."""
    c = xr.open_dataset(files["surface"], engine="h5netcdf", group="around/coefficients")
    assert c["r"].dims == ("coefficient_v", "coefficient_u") and c.sizes == {"coefficient_v": 16, "coefficient_u": 16}
    s = xr.open_dataset(files["surface"], engine="h5netcdf", group="around/samples")
    assert s["tau"].dims == ("v", "u") and s.sizes == {"v": 21, "u": 9}
    assert np.all(np.diff(s["u"].values) > 0) and s["u"].values[-1] == pytest.approx(2 * np.pi)


def test_convergence_finer_rule(files):
    """A study of a 2-D scene stores each level's finer rule on `level`; one
    of an axisymmetric scene has no such dataset (its readers see what they
    saw before)."""
    with xr.open_dataset(files["surface_converge"], engine="h5netcdf", group="q") as q:
        rule = q["finer_rule_relative_difference"]
        assert rule.dims == ("level",) and q.sizes["level"] == 4
        assert np.all((rule.values > 0) & (rule.values < 1e-3))
    with h5py.File(files["converge"]) as f:
        assert "finer_rule_relative_difference" not in f["n"]
    c = pellicle.open_convergence(files["surface_converge"])
    assert "finer_rule_relative_difference" in c.knobs["q"]


def test_path_coordinates(files):
    p = xr.open_dataset(files["path"], engine="h5netcdf", group="path")
    assert list(p["image"].values) == list(range(9))  # 7 movable and the 2 endpoints
    assert p["energy"].dims == ("image",) and p["profile_energy"].dims == ("profile_s",)
    assert np.all(np.diff(p["arclength"].values) > 0)
    assert np.all(np.diff(p["profile_s"].values) >= 0) and p.sizes["profile_s"] == 20 * 8 + 1
    h = xr.open_dataset(files["path"], engine="h5netcdf", group="history")
    assert h["max_force"].dims == ("iteration",) and "iteration" in h.coords
    img = xr.open_dataset(files["path"], engine="h5netcdf", group="images")
    assert img["tau"].dims == ("image", "v") and img.sizes == {"image": 9, "v": 21, "u": 9}
    assert list(img["image"].values) == list(range(9)) and img["energy"].dims == ("image",)
    np.testing.assert_array_equal(img["energy"].values, p["energy"].values)
    assert "surface" not in img, "surfaces are stored only where the scene asks"
    c = xr.open_dataset(files["path"], engine="h5netcdf", group="images/coefficients")
    assert c["r"].dims == ("image", "coefficient") and c.sizes == {"image": 9, "coefficient": 16}


def test_branch_coordinates(files):
    with h5py.File(files["branch"]) as f:
        n = int(f["branches/points"][()].sum())
        nb = int(f.attrs["branches"])
        assert "jumps" in f, "the radius kinematics snaps through"
    b = xr.open_dataset(files["branch"], engine="h5netcdf", group="branches")
    assert list(b["point"].values) == list(range(n)) and list(b["branch"].values) == list(range(nb))
    assert b["lowest_eigenvalues"].dims == ("point", "eigenvalue")
    assert b["origin"].dims == b["first_point"].dims == ("branch",)
    c = xr.open_dataset(files["branch"], engine="h5netcdf", group="branches/coefficients")
    assert set(c.data_vars) == {"r", "psi", "z"} and c["r"].dims == ("point", "coefficient")
    t = xr.open_dataset(files["branch"], engine="h5netcdf", group="branches/terms")
    assert all(t[k].dims == ("point",) for k in t.data_vars)
    j = xr.open_dataset(files["branch"], engine="h5netcdf", group="jumps")
    assert j["fold"].dims == ("jump",)
    r = xr.open_dataset(files["branch"], engine="h5netcdf", group="jumps/barriers")
    assert r["forward"].dims == r["jump_index"].dims == ("band",)


def test_sweep_summary_coordinates(files):
    s = xr.open_dataset(files["summary"], engine="h5netcdf")
    assert list(s["point"].values) == [0, 1]
    np.testing.assert_array_equal(s["index"].values, [0, 1])
    a = xr.open_dataset(files["summary"], engine="h5netcdf", group="axes")
    assert set(a.data_vars) == {"moduli.T", "boundary.delta"}
    assert a["moduli.T"].dims == ("point",)


def test_surface_path_coordinates(files):
    """A band of shapes without axial symmetry: each image's 2-D coefficients
    on (image, coefficient_v, coefficient_u), its samples on (image, v, u),
    its finer rule on image; its stored surfaces equal the package's computed
    ones to 1e-14, and the images' u-averages are the `images` group's."""
    import pellicle
    img = xr.open_dataset(files["surface_path"], engine="h5netcdf", group="images")
    m = img.sizes["image"]
    assert m >= 7 and img["tau"].dims == ("image", "v")
    c = xr.open_dataset(files["surface_path"], engine="h5netcdf", group="around/coefficients")
    assert c["r"].dims == ("image", "coefficient_v", "coefficient_u")
    assert c.sizes == {"image": m, "coefficient_v": 8, "coefficient_u": 8}
    s = xr.open_dataset(files["surface_path"], engine="h5netcdf", group="around/samples")
    assert s["tau"].dims == ("image", "v", "u") and s.sizes == {"image": m, "v": 21, "u": 9}
    a = xr.open_dataset(files["surface_path"], engine="h5netcdf", group="around")
    assert a["finer_rule_relative_difference"].dims == ("image",)
    assert a["surface"].dims == ("image", "v", "u", "xyz")
    p = pellicle.open_path(files["surface_path"])
    np.testing.assert_allclose(p.around.surface_points(), a["surface"].values, rtol=0, atol=1e-14)
    # the images' u-averages: the mean over one period of the 2-D coefficients
    np.testing.assert_allclose(p.coefficients["r"].values, c["r"].values.mean(axis=2), rtol=1e-14, atol=1e-14)


def test_surface_turned_checks(files):
    """The turn check of every 2-D state (docs/surface.md) on its axis: a
    path's images on `image`, a branch's points on `point` and its snapped
    minima on `jump`, as the package reads them; relative differences equal
    |turned - energy| / |energy| of the stored energies (1e-12), and the
    band's ends (the bent twins) are resolved, some image between them not
    (n_u = 8)."""
    import pellicle
    p = pellicle.open_path(files["surface_path"])
    r = p.around.rules
    assert r["turned_energy"].dims == r["turned_relative_difference"].dims == ("image",)
    e = p.stacked["energy"].values
    np.testing.assert_allclose(r["turned_relative_difference"].values,
                               np.abs(r["turned_energy"].values - e) / np.abs(e), rtol=1e-12, atol=0)
    d = r["turned_relative_difference"].values
    assert d[0] < 1e-3 and d[-1] < 1e-3 and d.max() > 1e-3, d
    b = pellicle.open_branch(files["surface_branch"])
    assert b.around.rules["turned_relative_difference"].dims == ("point",)
    j = b.around.jumps
    assert j["turned_relative_difference"].dims == ("jump",) and j.sizes["jump"] >= 1
    assert (j["turned_relative_difference"].values > 1e-3).all(), "the snapped minimum at n_u = 8 is not resolved"


def test_surface_network(files):
    """A 2-D network file as the package reads it: the minima's coefficients
    on (minimum, coefficient_v, coefficient_u) equal to h5py's, each minimum
    resolved (finer rule and turned within 1e-3), the basis in u as
    attributes (n_u = 8)."""
    n = pellicle.open_network(files["surface_network"])
    c = n.coefficients
    assert c["r"].dims == ("minimum", "coefficient_v", "coefficient_u")
    with h5py.File(files["surface_network"]) as f:
        np.testing.assert_array_equal(c["psi"].values, f["minima/coefficients/psi"][()])
    assert c.sizes["coefficient_u"] == n.minima.attrs["n_u"] == 8
    m = n.minima
    assert m.sizes["minimum"] >= 1 and (m["turned_relative_difference"].values <= 1e-3).all()
    assert (m["finer_rule_relative_difference"].values <= 1e-3).all()
    assert m["knots_u"].dims == ("knot_u",)


def test_an_adapted_2d_band_reads_its_levels(files):
    """`neb --adapt` on a 2-D scene: `open_path(...).adapt` holds the bands'
    levels as the file does, its last estimate the root's."""
    p = pellicle.open_path(files["surface_adapted_path"])
    with h5py.File(files["surface_adapted_path"]) as f:
        for name in ("n", "n_u", "forward_barrier", "estimate", "refined_u", "refined_v"):
            np.testing.assert_array_equal(p.adapt[name].values, f["adapt"][name][()], err_msg=name)
        assert p.adapt.attrs["converged"] == 1
        assert p.adapt["estimate"].values[-1] <= p.adapt.attrs["tolerance"] < p.adapt["estimate"].values[0]
        np.testing.assert_array_equal(p.adapt["estimate"].values[-1], f.attrs["barrier_error_estimate"])
