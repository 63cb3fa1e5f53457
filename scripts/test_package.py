"""Checks of the reader package (python/pellicle) on files the binary writes:
every dataset of every kind of file is in the package's Datasets with the
values, units and descriptions h5py reads, on the named dimensions of the
files' dimension scales (README), with coordinates of the right length and
monotone where they should be; the Datasets are those `xarray.open_dataset`
reads from each group (but for the coordinates the package adds), and those
of a copy written as the files were before the dimension scales; files of
other kinds are refused; the scripts read files through the package only.

The binary is taken from $PELLICLE_BIN (default: target/release/pellicle).
Run with:  python -m pytest -q scripts
"""
import dataclasses
import subprocess

import h5py
import numpy as np
import pytest
import xarray as xr

import pellicle
from testsupport import REPO, pellicle_bin

BARE = b"This is a netCDF dimension but not a netCDF variable."
SCRIPTS = ["pellicle_plot.py", "plot_shape.py", "plot_path.py", "plot_branch.py", "plot_convergence.py", "plot_network.py",
           "plot_end_layer.py", "plot_sweep.py", "gallery.py", "example_analysis.py"]


def run(*args, cwd=REPO):
    done = subprocess.run([str(pellicle_bin()), *map(str, args)], cwd=cwd, capture_output=True, text=True)
    assert done.returncode in (0, 2), done.stdout + done.stderr
    return done


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """One file of every kind, written by the binary."""
    d = tmp_path_factory.mktemp("package")
    out = {k: d / f"{k}.h5" for k in ("shape", "reduced", "path", "branch", "network")}
    run("relax", "configs/default.toml", "--guess", "twist:2", "--adapt", "1e-4", "-o", out["shape"])
    run("relax", "configs/cone.toml", "-o", out["reduced"])
    run("neb", "configs/reduced-switch.toml", "-o", out["path"])
    run("continue", "configs/thesis/radius-1-2-1.toml", "--param", "boundary.R_base", "--to", "2.3",
        "-o", out["branch"])
    run("minima", "configs/reduced-switch.toml", "-o", out["network"])
    run("converge", "configs/default.toml", "--knobs", "q", "-o", d / "convergence")
    out["convergence"] = d / "convergence.h5"
    (d / "scene.toml").write_text((REPO / "configs" / "default.toml").read_text().replace("n = 16", "n = 8"))
    (d / "sweep.toml").write_text('scene = "scene.toml"\njob = "neb"\noutput = "sweep"\n[axes]\n'
                                  '"moduli.T" = [0.5, 2.0]\n"boundary.delta" = [0.03, 0.3]\n')
    run("sweep", d / "sweep.toml", cwd=d)
    out["sweep"] = d / "sweep" / "summary.h5"
    return out


# ---------------------------------------------------------------- the h5py reading

def is_bare(ds):
    """A dimension scale without coordinate values (netCDF's bare dimension)."""
    return ds.is_scale and bytes(ds.attrs.get("NAME", b"")).startswith(BARE)


def same(ds, g):
    """Every dataset of the group `g` (bare dimensions left out) is the variable
    of its name in `ds`, with equal values, units, long_name and description;
    `ds` has no data variable `g` has not; the group's attributes are the
    Dataset's."""
    names = [n for n, d in g.items() if isinstance(d, h5py.Dataset) and not is_bare(d)]
    assert names, g.name
    for name in names:
        d, v = g[name], ds[name]
        expected = d.asstr()[()] if h5py.check_string_dtype(d.dtype) else d[()]
        np.testing.assert_array_equal(v.values, expected, err_msg=d.name)
        assert v.shape == d.shape, d.name
        for a in ("units", "long_name", "description"):
            assert v.attrs.get(a) == d.attrs.get(a), (d.name, a)
    assert set(ds.data_vars) <= set(names), g.name
    assert_attrs(ds.attrs, g)


def assert_attrs(attrs, g):
    assert set(attrs) == set(g.attrs), g.name
    for k, v in g.attrs.items():
        assert np.all(attrs[k] == v), (g.name, k)


def groups_with_data(f):
    """The names of the file's groups that hold datasets other than bare dimensions."""
    out = set()
    f.visititems(lambda name, obj: out.add(obj.parent.name.lstrip("/"))
                 if isinstance(obj, h5py.Dataset) and not is_bare(obj) else None)
    return out


def check_all(f, mapping):
    """`same` for every group of `mapping` (name: Dataset, or None for a group
    the caller compares otherwise), which covers every group of the file with
    data."""
    assert groups_with_data(f) <= set(mapping)
    for name, ds in mapping.items():
        if ds is not None:
            same(ds, f[name] if name else f)


def shape_groups(s, prefix=""):
    """The groups of a shape (named under `prefix`) and their Datasets, the spline not."""
    return {prefix + k: getattr(s, k) for k in ("coefficients", "fixed", "samples", "surface", "adapt")
            if getattr(s, k) is not None} | stability_groups(s.stability, prefix + "stability")


def stability_groups(ds, name):
    """The `stability` group `name` and its `vectors` subgroup, split from the
    one Dataset the package reads them into (nothing where there is no check)."""
    if ds is None:
        return {}
    vectors = [k for k, v in ds.data_vars.items() if "vector" in v.dims]
    out = {name: ds.drop_vars(vectors + [c for c in ds.coords if "vector" in ds[c].dims])}
    if vectors:
        out[name + "/vectors"] = xr.Dataset({k: ds[k] for k in vectors})
    return out


def increasing(values):
    return len(values) < 2 or bool(np.all(np.diff(values) > 0))


# ---------------------------------------------------------------- shape files

@pytest.mark.parametrize("kind", ["shape", "reduced"])
def test_shape_round_trip(files, kind):
    s = pellicle.open_shape(files[kind])
    with h5py.File(files[kind]) as f:
        check_all(f, {**shape_groups(s), "spline": s.spline})
        assert_attrs(s.attrs, f)
        assert_attrs({**s.energy, "units": f["energy"].attrs["units"]}, f["energy"])
        assert_attrs(s.solver, f["solver"])
        np.testing.assert_array_equal(pellicle.surface(files[kind]), f["surface/x"][()])
        np.testing.assert_array_equal(pellicle.surface(s), f["surface/x"][()])
    fields = ["gamma"] if kind == "reduced" else ["r", "psi", "z"]
    assert sorted(s.coefficients.data_vars) == sorted(s.fixed.data_vars) == sorted(fields)
    n = s.spline.attrs["n"]
    for ds in (s.coefficients, s.fixed):
        assert dict(ds.sizes) == {"coefficient": n}
    assert s.spline["knots"].dims == ("knot",) and s.spline.sizes["knot"] == n + s.spline.attrs["degree"] + 1
    assert all(v.dims == ("v",) for v in s.samples.data_vars.values())
    assert s.surface["x"].dims == ("v", "u", "xyz") and list(s.surface["xyz"].values) == ["x", "y", "z"]
    assert increasing(s.samples["v"]) and s.samples["v"][0] == 0
    assert increasing(s.surface["u"]) and increasing(s.surface["v"])
    np.testing.assert_array_equal(s.surface["v"], s.samples["v"])
    assert s.energy["total"] == s.attrs["energy"]
    assert (s.adapt is None) == (kind == "reduced")


def test_shape_adapt_levels(files):
    a = pellicle.open_shape(files["shape"]).adapt
    assert a["n"].dims == ("level",) and a["indicators"].dims == ("span",)
    assert a.sizes["level"] >= 1 and increasing(a["n"])


# ---------------------------------------------------------------- path files

def test_path_round_trip(files):
    p = pellicle.open_path(files["path"])
    with h5py.File(files["path"]) as f:
        mapping = {"path": xr.merge([p.path, p.profile]), "history": p.history, "saddle": p.saddle,
                   "chain": p.chain, "chain/solver": p.solvers, "spline": p.spline, "images": p.stacked,
                   "images/coefficients": p.coefficients, "images/fixed": p.fixed}
        check_all(f, mapping)
        assert_attrs(p.attrs, f)
        assert f.attrs["format_version"] == 5
        # each image's Shape is its row of the stacked arrays
        for k, image in enumerate(p.images):
            assert image.attrs["energy"] == f["images/energy"][k] == f["path/energy"][k]
            for name, v in image.samples.data_vars.items():
                np.testing.assert_array_equal(v.values, f["images"][name][k], err_msg=name)
            for name, v in image.coefficients.data_vars.items():
                np.testing.assert_array_equal(v.values, f["images/coefficients"][name][k], err_msg=name)
            minimum = k in f["chain/minimum_images"][()].astype(int)
            assert bool(image.attrs["is_minimum"]) == minimum == bool(image.solver)
        m = list(f["chain/minimum_images"][()].astype(int)).index(0)
        assert p.images[0].solver["status"] == f["chain/solver/status"].asstr()[m]
    assert p.stiffening is None


def test_path_coordinates(files):
    p = pellicle.open_path(files["path"])
    n = p.attrs["images"] + 2
    assert dict(p.path.sizes) == {"image": n} and list(p.path["image"].values) == list(range(n))
    assert all(v.dims == ("image",) for v in p.path.variables.values())
    s = p.path["arclength"].values
    assert s[0] == 0 and np.all(np.diff(s) > 0)
    assert p.profile.sizes["profile_s"] == 20 * (n - 1) + 1 and increasing(p.profile["profile_s"])
    assert p.profile["profile_s"][-1] == pytest.approx(s[-1], rel=1e-12)
    assert np.all(np.diff(p.history["iteration"]) >= 0)  # a chain's segments follow each other
    assert p.saddle["eigenvalues"].dims == ("eigenvalue",) and increasing(p.saddle["eigenvalues"])
    assert p.saddle["unstable_mode"].dims == ("free_coefficient",)
    assert p.saddle["refinement_gradient_norms"].dims == ("refinement_step",)
    assert dict(p.chain.sizes) == {"segment": 1, "minimum": 2}
    assert len(p.images) == n
    assert [i.attrs["energy"] for i in p.images] == list(p.path["energy"].values)
    assert all(i.spline is p.spline for i in p.images)


def test_profile(files):
    profile = pellicle.profile(files["path"])
    with h5py.File(files["path"]) as f:
        np.testing.assert_array_equal(profile.values, f["path/profile_energy"][()])
        np.testing.assert_array_equal(profile["profile_s"].values, f["path/profile_s"][()])
    xr.testing.assert_identical(profile, pellicle.profile(pellicle.open_path(files["path"])))
    assert profile.attrs["units"] == "energy"


# ---------------------------------------------------------------- branch and network files

def test_branch_round_trip(files):
    c = pellicle.open_branch(files["branch"])
    with h5py.File(files["branch"]) as f:
        s = c.stacked
        mapping = {"jumps": c.jumps, "jumps/coefficients": c.jump_coefficients,
                   "branches": s, "branches/terms": xr.Dataset(
                       {k: v for k, v in xr.concat([b.terms.drop_vars("point") for b in c.branches],
                                                   "point").data_vars.items()}),
                   "branches/coefficients": xr.concat([b.coefficients.drop_vars("point") for b in c.branches],
                                                      "point"),
                   "branches/samples": xr.concat([b.samples.drop_vars("point") for b in c.branches], "point")}
        check_all(f, {k: v for k, v in mapping.items()} | mode_groups(c) | {
            "branches/bifurcations": None, "branches/bifurcations/mode": None, "jumps/barriers": None})
        assert_attrs(c.attrs, f)
        assert f.attrs["format_version"] == 3
        assert [b.name for b in c.branches] == [f"{k:03d}" for k in range(len(f["branches/branch"]))]
        for k, b in enumerate(c.branches):
            assert b.attrs["stop"] == f["branches/stop"].asstr()[k]
            first = int(f["branches/first_point"][k])
            rows = slice(first, first + b.attrs["points"])
            np.testing.assert_array_equal(b.points["energy"].values, f["branches/energy"][rows])
            np.testing.assert_array_equal(b.coefficients["psi"].values, f["branches/coefficients/psi"][rows])
            if b.bifurcations is not None:
                mine = f["branches/bifurcations/branch_index"][()] == k
                np.testing.assert_array_equal(b.bifurcations["point"].values + first,
                                              f["branches/bifurcations/point_index"][mine])
                np.testing.assert_array_equal(b.modes["r"].values, f["branches/bifurcations/mode/r"][mine])
        of = f["jumps/barriers/jump_index"][()]
        for k, b in enumerate(c.barriers):
            np.testing.assert_array_equal(b["forward"].values, f["jumps/barriers/forward"][of == k])
            assert b.attrs["stop"] == f["jumps/barriers_stop"].asstr()[k]


def mode_groups(c):
    """The branch file's groups of the non-axisymmetric modes, split from the
    Datasets the package reads them into."""
    out = {} if c.modes is None else {"branches/modes": c.modes}
    b = c.mode_bifurcations
    if b is not None:
        vector = [k for k in b.data_vars if k[:2] in ("a_", "b_")]
        fields = [k for k, v in b.data_vars.items() if "coefficient" in v.dims and k not in vector]
        out |= {"branches/mode_bifurcations": b.drop_vars(vector + fields),
                "branches/mode_bifurcations/coefficients": xr.Dataset({k: b[k] for k in fields}),
                "branches/mode_bifurcations/vector": xr.Dataset({k: b[k] for k in vector})}
    return out


def test_branch_modes(files):
    """The branch's check against the non-axisymmetric modes: a row per point
    and mode, the counts even (the pairs of m >= 1); each located change lies
    between the two points whose counts differ, with those counts."""
    c = pellicle.open_branch(files["branch"])
    m = c.modes
    assert m is not None and dict(m.sizes) == {"point": c.stacked.sizes["point"], "mode": m.attrs["max_mode"]}
    assert np.all(m["negative"].values % 2 == 0)
    np.testing.assert_array_equal(m["negative"].values > 0, m["lowest_eigenvalue"].values < 0)
    b = c.mode_bifurcations
    for k in range(0 if b is None else b.sizes["mode_bifurcation"]):
        row = b.isel(mode_bifurcation=k)
        i, mode = int(row["point_index"]), int(row["mode"]) - 1
        before, after = m["negative"].values[i, mode], m["negative"].values[i + 1, mode]
        assert (before, after) == (row["negative_before"], row["negative_after"])
        lo, hi = sorted(c.stacked["parameter"].values[i:i + 2])
        assert lo <= row["parameter"] <= hi


def test_branch_dimensions(files):
    c = pellicle.open_branch(files["branch"])
    assert len(c.branches) == c.attrs["branches"] and len(c.barriers) == c.jumps.sizes["jump"] == 2
    for b in c.branches:
        n = b.attrs["points"]
        for ds in (b.points, b.terms, b.coefficients, b.samples):
            assert list(ds["point"].values) == list(range(n))
        assert set(b.points.sizes) == {"point", "eigenvalue"}
        assert b.points["lowest_eigenvalues"].dims == ("point", "eigenvalue")
        assert all(v.dims == ("point",) for v in b.terms.data_vars.values())
        assert all(v.dims == ("point", "coefficient") for v in b.coefficients.data_vars.values())
        assert all(v.dims == ("point", "sample") for v in b.samples.data_vars.values())
        np.testing.assert_allclose(sum(b.terms.data_vars.values()), b.points["energy"], rtol=1e-12)
        if b.bifurcations is not None:
            assert set(b.bifurcations.sizes) == {"bifurcation"}
            assert set(b.modes.sizes) == {"bifurcation", "coefficient"}
    assert c.jump_coefficients["psi"].dims == ("jump", "coefficient")
    assert all(set(b.sizes) == {"band"} for b in c.barriers)


def test_network_round_trip(files):
    n = pellicle.open_network(files["network"])
    with h5py.File(files["network"]) as f:
        check_all(f, {"minima": n.minima, "minima/coefficients": n.coefficients, "saddles": n.saddles,
                      "edges": n.edges, "tree": n.tree})
        assert n.search == dict(f["search"].attrs)
        assert_attrs(n.attrs, f)
    assert set(n.minima.sizes) == {"minimum"} and n.minima.sizes["minimum"] == n.minima.attrs["count"]
    assert np.all(np.diff(n.minima["energy"]) >= 0)  # ascending (mirror twins: equal)
    assert n.coefficients["gamma"].dims == ("minimum", "coefficient")
    assert set(n.saddles.sizes) == {"saddle"} and set(n.edges.sizes) == {"edge", "image", "free_coefficient"}
    assert n.edges["band"].dims == ("edge", "image", "free_coefficient")


def test_convergence_round_trip(files):
    c = pellicle.open_convergence(files["convergence"])
    with h5py.File(files["convergence"]) as f:
        check_all(f, c.knobs)
        assert_attrs(c.attrs, f)
    assert list(c.knobs) == ["q"] and set(c.knobs["q"].sizes) == {"level"}


# ---------------------------------------------------------------- sweep summaries

def test_sweep_round_trip(files):
    sweep = pellicle.open_sweep(files["sweep"])
    with h5py.File(files["sweep"]) as f:
        axes = sorted(k for k in f["axes"] if not is_bare(f["axes"][k]))
        check_all(f, {"": sweep, "axes": xr.Dataset({k: sweep[k].variable for k in axes})})
        assert sorted(k for k in sweep.coords if k != "point") == axes
    assert list(sweep["point"].values) == list(sweep["index"].values) == list(range(4))
    assert sweep["point"].dtype.kind == "i"
    assert all(v.dims == ("point",) for v in sweep.variables.values())
    table = sweep.to_dataframe()
    assert table.index.name == "point" and len(table) == 4
    assert {"moduli.T", "boundary.delta", "done", "forward_barrier", "file", "reason"} <= set(table.columns)
    assert table.loc[table.done == 1, "file"].str.endswith(".h5").all()


# ---------------------------------------------------------------- the package and xarray.open_dataset

def agrees(path, group, ds):
    """`ds` is `xarray.open_dataset` of `group` of the file at `path` (h5netcdf)."""
    with xr.open_dataset(path, engine="h5netcdf", group=group or None) as opened:
        xr.testing.assert_identical(ds, opened.load())


def test_the_package_agrees_with_xarray_open_dataset(files):
    """Every group as xarray reads it from the dimension scales, but where the
    package adds coordinates: `arclength` on `image`, a branch's `point` in its
    subgroups, the sweep's axes."""
    s = pellicle.open_shape(files["shape"])
    for name, ds in {**shape_groups(s), "spline": s.spline}.items():
        agrees(files["shape"], name, ds)
    p = pellicle.open_path(files["path"])
    agrees(files["path"], "path", xr.merge([p.path, p.profile]).reset_coords("arclength"))
    for name in ("history", "saddle", "chain", "spline"):
        agrees(files["path"], name, getattr(p, name))
    agrees(files["path"], "images", p.stacked)
    agrees(files["path"], "images/coefficients", p.coefficients.drop_vars("image"))
    agrees(files["path"], "images/fixed", p.fixed)
    agrees(files["path"], "chain/solver", p.solvers)
    c = pellicle.open_branch(files["branch"])
    agrees(files["branch"], "branches", c.stacked)
    agrees(files["branch"], "jumps", c.jumps)
    agrees(files["branch"], "jumps/coefficients", c.jump_coefficients)
    n = pellicle.open_network(files["network"])
    for name, ds in (("minima", n.minima), ("minima/coefficients", n.coefficients), ("saddles", n.saddles),
                     ("edges", n.edges), ("tree", n.tree)):
        agrees(files["network"], name, ds)
    agrees(files["convergence"], "q", pellicle.open_convergence(files["convergence"]).knobs["q"])
    sweep = pellicle.open_sweep(files["sweep"])
    axes = [k for k in sweep.coords if k != "point"]
    agrees(files["sweep"], "", sweep.drop_vars(axes))
    agrees(files["sweep"], "axes", xr.Dataset({k: sweep[k].variable for k in axes}))


# ---------------------------------------------------------------- files before the dimension scales

def dataset_names(f):
    names = []
    f.visititems(lambda name, obj: names.append(name) if isinstance(obj, h5py.Dataset) else None)
    return names


MADE = ("image", "point", "xyz")  # the coordinates the package makes for files without them


def without_scales(src, dst):
    """A copy of `src` as the files before the dimension scales were written:
    no dimension scales without values, no integer or `xyz` coordinates, no
    `long_name`, the other datasets and every attribute as they are."""
    scale_attrs = {"CLASS", "NAME", "REFERENCE_LIST", "DIMENSION_LIST", "long_name"}

    def copy(name, obj):
        if isinstance(obj, h5py.Group):
            out = g.require_group(name)
        elif is_bare(obj) or (obj.is_scale and name.split("/")[-1] in MADE):
            return
        else:
            out = g.create_dataset(name, data=obj[()], dtype=obj.dtype)
        for k, v in obj.attrs.items():
            if k not in scale_attrs:
                out.attrs[k] = v

    with h5py.File(src) as f, h5py.File(dst, "w") as g:
        g.attrs.update(f.attrs)
        f.visititems(copy)


def parts(obj):
    """The Datasets and the other values of a package object, in order."""
    if dataclasses.is_dataclass(obj):
        return [p for field in dataclasses.fields(obj) for p in parts(getattr(obj, field.name))]
    if isinstance(obj, list):
        return [p for o in obj for p in parts(o)]
    if isinstance(obj, dict) and any(isinstance(v, xr.Dataset) for v in obj.values()):
        return [p for o in obj.values() for p in parts(o)]
    return [obj]


def plain(ds):
    """`ds` without `long_name` attributes, and without the attributes of the
    coordinates MADE (the package's own for older files)."""
    ds = ds.copy()
    for name, v in ds.variables.items():
        v.attrs.pop("long_name", None)
        if name in MADE:
            v.attrs.clear()
    return ds


# the reader of each kind of file; `pellicle-KIND` is its format (but "reduced")
OPEN = {"shape": pellicle.open_shape, "reduced": pellicle.open_shape, "path": pellicle.open_path,
        "branch": pellicle.open_branch, "network": pellicle.open_network, "sweep": pellicle.open_sweep,
        "convergence": pellicle.open_convergence}


@pytest.mark.parametrize("kind", [k for k in OPEN if k not in ("path", "branch")])  # test_old_files.py
def test_files_without_dimension_scales_read_the_same(files, tmp_path, kind):
    old = tmp_path / "old.h5"
    without_scales(files[kind], old)
    with h5py.File(old) as f:
        assert not any(f[n].is_scale for n in dataset_names(f))
    for a, b in zip(parts(OPEN[kind](files[kind])), parts(OPEN[kind](old)), strict=True):
        if isinstance(a, xr.Dataset):
            xr.testing.assert_identical(plain(a), plain(b))
        else:
            assert a == b


# ---------------------------------------------------------------- refusals

@pytest.mark.parametrize("kind", [k for k in OPEN if k != "reduced"])
def test_a_file_of_another_kind_is_refused_by_name(tmp_path, kind):
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f.attrs["format"] = "something-else"
    with pytest.raises(ValueError, match=rf"{other} is not a pellicle {kind} file \(root attribute "
                                         rf"'format' is 'something-else', expected 'pellicle-{kind}'\)"):
        OPEN[kind](other)


def test_the_format_is_checked_between_kinds(files):
    with pytest.raises(ValueError, match="'format' is 'pellicle-path', expected 'pellicle-shape'"):
        pellicle.open_shape(files["path"])
    with pytest.raises(ValueError, match="'format' is 'pellicle-shape', expected 'pellicle-path'"):
        pellicle.profile(files["shape"])
    with pytest.raises(ValueError, match="'format' is 'pellicle-shape', expected 'pellicle-sweep'"):
        pellicle.open_sweep(files["shape"])


def test_not_hdf5_and_missing_files(tmp_path):
    text = tmp_path / "notes.h5"
    text.write_text("not HDF5\n")
    with pytest.raises(ValueError, match=f"cannot read {text} as HDF5"):
        pellicle.open_path(text)
    with pytest.raises(FileNotFoundError):
        pellicle.open_shape(tmp_path / "missing.h5")


def test_the_scripts_read_files_through_the_package():
    for name in SCRIPTS:
        source = (REPO / "scripts" / name).read_text()
        assert "import h5py" not in source, name
