"""Checks of the HDF5 path file written by `pellicle neb`, and of plot_path.py.

The checks of the file's content run on the file that `pellicle neb
configs/reduced-switch.toml` writes: a missing binary fails them, it does not
skip them. plot_path.py is also run on synthetic path files built here with h5py
(any number of images, asymmetric profiles), which test the plot, not the
program's output.

The binary is taken from $PELLICLE_BIN (default: target/release/pellicle in
the repository root, the parent of scripts/); it is not built here.
Run with:  python -m pytest -q scripts
"""
import importlib.util
import subprocess
import sys

import h5py
import numpy as np
import pytest
import pellicle

from testsupport import REPO, TERMS, binary_path

NEB_CONFIG = REPO / "configs" / "reduced-switch.toml"
PLOT = REPO / "scripts" / "plot_path.py"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
PATH_DATASETS = ["arclength", "energy", "tangential_force", "perpendicular_force"]


# ---------------------------------------------------------------- synthetic file

def _dataset(group, name, data, units, description):
    ds = group.create_dataset(name, data=data)
    ds.attrs["units"] = units
    ds.attrs["description"] = description
    return ds


def _write_image(g, t, energy, n_v, n_u, L0=4.0, R0=1.0):
    """One image's shape-file content: a cylinder that bulges and twists with t."""
    g.attrs["energy"] = energy
    e = g.create_group("energy")
    for i, term in enumerate(TERMS):
        e.attrs[term] = energy * (i + 1) / 21.0  # 1 + 2 + ... + 6 = 21
    e.attrs["total"] = energy
    e.attrs["units"] = "energy"
    n = 8
    vc = np.linspace(0.0, L0, n)
    for name in ("coefficients", "fixed"):
        g.create_group(name)
    bulge = 0.4 * np.sin(np.pi * t)
    coeffs = {
        "r": R0 * (1 + bulge * np.sin(np.pi * vc / L0)),
        "psi": 2.0 * t * vc / L0,
        "z": vc * (1 - 0.125 * t),
    }
    for field, c in coeffs.items():
        _dataset(g["coefficients"], field, c, "length" if field != "psi" else "rad",
                 f"B-spline coefficients of {field}")
        fixed = np.zeros(n, dtype=np.uint8)
        fixed[[0, -1]] = 1
        _dataset(g["fixed"], field, fixed, "1", "1 where fixed")

    v = np.linspace(0.0, L0, n_v)
    r = R0 * (1 + bulge * np.sin(np.pi * v / L0))
    psi = 2.0 * t * v / L0
    z = v * (1 - 0.125 * t)
    s = g.create_group("samples")
    fields = {
        "v": (v, "length"),
        "r": (r, "length"),
        "psi": (psi, "rad"),
        "z": (z, "length"),
        "lambda_rod": (np.sqrt((1 - 0.125 * t) ** 2 + (r * 2 * t / L0) ** 2), "1"),
        "lambda_con": (r / R0, "1"),
        "kappa1": (0.1 * t * np.cos(np.pi * v / L0), "1/length"),
        "kappa2": (bulge * (np.pi / L0) ** 2 * np.sin(np.pi * v / L0), "1/length"),
        "tau": (np.full(n_v, 2 * t / L0), "1/length"),
        "kappa_con": (1 / r, "1/length"),
        "energy_density": (energy / (2 * np.pi * R0 * L0) * (1 + 0.5 * np.sin(np.pi * v / L0)),
                           "energy/length^2"),
    }
    for name, (data, u) in fields.items():
        _dataset(s, name, data, u, f"sampled {name}")
    sf = g.create_group("surface")
    u = np.linspace(0.0, 2 * np.pi * R0, n_u)
    theta = u[None, :] / R0 + psi[:, None]
    x = np.stack([r[:, None] * np.cos(theta), r[:, None] * np.sin(theta),
                  np.broadcast_to(z[:, None], theta.shape)], axis=-1)
    _dataset(sf, "u", u, "length", "circumferential coordinate")
    _dataset(sf, "v", v, "length", "the v grid of the rows")
    _dataset(sf, "x", x, "length", "surface points, shape [n_v, n_u, 3]")


def write_synthetic_path(path, n_images=3, n_v=11, n_u=9, asymmetry=0.0, climbing=True,
                         history=True):
    """A small path file following the layout of `pellicle neb`, with the fake barrier
    E(t) = E0 + B sin^2(pi t) + asymmetry * t (symmetric for asymmetry = 0)."""
    E0, B = 4.6, 0.8
    m = n_images + 2
    t = np.linspace(0.0, 1.0, m)
    energy = E0 + B * np.sin(np.pi * t) ** 2 + asymmetry * t
    length = 3.0
    s = length * t
    ps = np.linspace(0.0, length, 101)
    pe = E0 + B * np.sin(np.pi * ps / length) ** 2 + asymmetry * ps / length
    top = int(np.argmax(pe))
    i_max = int(np.argmax(energy))
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "pellicle-path"
        f.attrs["format_version"] = 1
        f.attrs["scene"] = 'name = "synthetic"\n'
        f.attrs["scene_name"] = "synthetic"
        f.attrs["model"] = "full"
        f.attrs["converged"] = np.uint8(1)
        f.attrs["status"] = "converged"
        f.attrs["iterations"] = 42
        f.attrs["images"] = n_images
        f.attrs["optimizer"] = "fire"
        f.attrs["metric"] = "euclidean"
        f.attrs["forward_barrier"] = pe.max() - energy[0]
        f.attrs["backward_barrier"] = pe.max() - energy[-1]
        f.attrs["saddle_energy"] = pe[top]
        f.attrs["saddle_arclength"] = ps[top]
        f.attrs["image_max_energy"] = energy[i_max]
        f.attrs["image_max_index"] = i_max
        f.attrs["climbing_image"] = i_max if climbing else -1

        p = f.create_group("path")
        _dataset(p, "arclength", s, "length", "arclength of the band at the images")
        _dataset(p, "energy", energy, "energy", "energy of the images")
        tang = np.gradient(-energy, s)
        tang[[0, -1]] = 0.0
        perp = 1e-7 * np.sin(np.pi * t)
        _dataset(p, "tangential_force", tang, "energy/length", "-grad E . tau")
        _dataset(p, "perpendicular_force", perp, "energy/length", "|F_perp|")
        _dataset(p, "profile_s", ps, "length", "arclength of the interpolated profile")
        _dataset(p, "profile_energy", pe, "energy", "interpolated energy profile")

        images = f.create_group("images")
        for k in range(m):
            _write_image(images.create_group(f"{k:03d}"), t[k], energy[k], n_v, n_u)

        sd = f.create_group("saddle")
        sd.attrs["image"] = i_max
        sd.attrs["energy"] = energy[i_max]
        sd.attrs["gradient_norm"] = 3e-8
        sd.attrs["negative_eigenvalues"] = 1
        sd.attrs["is_first_order"] = np.uint8(1)
        _dataset(sd, "eigenvalues", np.array([-0.7, 0.3, 1.1, 2.5]), "energy", "lowest eigenvalues")
        _dataset(sd, "unstable_mode", np.linspace(-1, 1, 24) / 4, "1", "unstable mode")

        h = f.create_group("history")
        n_hist = 43 if history else 0
        it = np.arange(n_hist)
        _dataset(h, "iteration", it, "1", "iteration")
        _dataset(h, "max_force", 10.0 ** (-0.2 * it), "energy/length", "largest force")
        _dataset(h, "max_energy", E0 + B + 0.5 * np.exp(-0.1 * it), "energy", "highest image")
        _dataset(h, "seconds", 0.01 * it, "s", "wall time")


# ---------------------------------------------------------------- the binary

def neb_unavailable():
    """Why the real NEB run cannot be done, or None if it can (the tests that
    need it fail with the reason)."""
    binary = binary_path()
    if not binary.is_file():
        return f"pellicle binary not found at {binary} (set PELLICLE_BIN)"
    run = subprocess.run([binary, "neb", "--help"], capture_output=True, text=True)
    if run.returncode != 0:
        return f"`{binary.name} neb --help` fails: the binary has no neb command yet"
    if not NEB_CONFIG.is_file():
        return f"{NEB_CONFIG.relative_to(REPO)} does not exist yet"
    return None


@pytest.fixture(scope="module")
def neb_run(tmp_path_factory):
    """Run `pellicle neb configs/reduced-switch.toml` once for all tests."""
    reason = neb_unavailable()
    if reason:
        pytest.fail(reason)
    out = tmp_path_factory.mktemp("neb") / "path.h5"
    run = subprocess.run(
        [binary_path(), "neb", NEB_CONFIG, "-o", out],
        cwd=REPO, capture_output=True, text=True, timeout=3600,
    )
    return run, out


@pytest.fixture(scope="module")
def synthetic_path(tmp_path_factory):
    out = tmp_path_factory.mktemp("synthetic") / "path.h5"
    write_synthetic_path(out)
    return out


@pytest.fixture(scope="module")
def path_file(neb_run):
    """The path file the binary wrote: every content check runs on it."""
    run, out = neb_run
    assert run.returncode == 0, f"pellicle neb failed:\n{run.stdout}\n{run.stderr}"
    return out


@pytest.fixture
def pf(path_file):
    with h5py.File(path_file, "r") as f:
        yield f


def run_plot(*args):
    return subprocess.run([sys.executable, PLOT, *map(str, args)], capture_output=True, text=True)


# ---------------------------------------------------------------- content checks

def test_neb_exit_code(neb_run):
    run, out = neb_run
    assert run.returncode == 0, f"pellicle neb failed:\n{run.stdout}\n{run.stderr}"
    assert out.is_file()


def test_format(pf):
    assert pf.attrs["format"] == "pellicle-path"
    assert pf.attrs["format_version"] == 5


def test_single_band_chain_group(neb_run):
    """A band without intermediate minima is a chain of one segment: its minima are
    the endpoints, its saddle the file's saddle."""
    run, out = neb_run
    assert run.returncode == 0, run.stderr
    with h5py.File(out, "r") as f:
        assert f.attrs["format_version"] == 5
        c = f["chain"]
        n = len(f["path/energy"])
        assert c.attrs["segments"] == 1 and c.attrs["split_iterations"] == 0
        assert c["minimum_images"][()].tolist() == [0, n - 1]
        assert c["saddle_images"][()].tolist() == [f["saddle"].attrs["image"]]
        assert c["saddle_energies"][0] == f["saddle"].attrs["energy"]
        assert c["forward_barriers"][0] == pytest.approx(f.attrs["forward_barrier"], rel=1e-12)
        assert c["backward_barriers"][0] == pytest.approx(f.attrs["backward_barrier"], rel=1e-12)
        minima = [k for k in range(n) if f["images/is_minimum"][k]]
        assert minima == [0, n - 1]
        # the endpoints' relaxations: converged to a minimum, recomputed from their numbers
        s = f["chain/solver"]
        assert np.all(s["gradient_norm"][()] <= s["gradient_tol"][()])
        assert np.all(s["min_hessian_eigenvalue"][()] > 0)


@pytest.fixture(scope="module")
def chain_file(tmp_path_factory):
    """The path file of configs/chiral-1-1-100-chain.toml: a band through an
    intermediate minimum."""
    reason = neb_unavailable()
    if reason:
        pytest.fail(reason)
    out = tmp_path_factory.mktemp("chain") / "chain.h5"
    run = subprocess.run(
        [binary_path(), "neb", REPO / "configs" / "chiral-1-1-100-chain.toml", "-o", out],
        cwd=REPO, capture_output=True, text=True, timeout=3600,
    )
    # exit 3: the chain is a path among axisymmetric shapes, but its start
    # (twist:0.8) and its highest saddle are unstable in mode 1
    assert run.returncode == 3, f"pellicle neb:\n{run.stdout}\n{run.stderr}"
    assert "not a transition path in three dimensions" in run.stderr
    assert "passes 1 intermediate minimum" in run.stdout
    return out


def test_chain_stability(chain_file):
    """The file's stability group says what the exit status said: the start and
    the saddle unstable in mode 1, the end stable in every mode; each state's
    count of unstable directions per mode is the count of negative values among
    its stored lowest eigenvalues, and every unstable direction has its vector."""
    s = pellicle.open_path(chain_file).stability
    assert list(s["state"].values) == ["start", "end", "saddle"]
    assert list(s["mode"].values) == [1, 2, 3, 4]
    negative = s["negative"].values
    lowest = s["lowest_eigenvalues"].values
    assert np.array_equal(negative, (lowest < 0).sum(axis=-1))
    assert negative[0, 0] > 0 and negative[2, 0] > 0 and negative[1].sum() == 0
    assert negative[:, 1:].sum() == 0
    assert s["stable"].values.tolist() == [0, 1, 0]
    assert s.sizes["vector"] == negative.sum()
    assert set(s["m"].values) == {1}
    np.testing.assert_array_equal(np.sort(s["lambda"].values), np.sort(lowest[lowest < 0]))


def test_chain_of_minima_and_saddles(chain_file):
    """Two segments: minimum, saddle, minimum, saddle, minimum along the joined band;
    each barrier is its saddle's energy minus its minima's; the intermediate minimum is
    an image marked `is_minimum`, below its neighbours and both saddles."""
    with h5py.File(chain_file, "r") as f:
        c = f["chain"]
        e = f["path/energy"][()]
        assert c.attrs["segments"] == 2 and c.attrs["split_iterations"] > 0
        mins = c["minimum_images"][()].astype(int)
        sads = c["saddle_images"][()].astype(int)
        assert mins[0] == 0 and mins[-1] == len(e) - 1
        assert mins[0] < sads[0] < mins[1] < sads[1] < mins[2]
        assert np.allclose(c["minimum_energies"][()], e[mins], rtol=1e-12)
        assert np.allclose(c["saddle_energies"][()], e[sads], rtol=1e-12)
        fwd, bwd = c["forward_barriers"][()], c["backward_barriers"][()]
        assert np.allclose(fwd, e[sads] - e[mins[:-1]], rtol=1e-12)
        assert np.allclose(bwd, e[sads] - e[mins[1:]], rtol=1e-12)
        assert np.all(fwd > 0) and np.all(bwd > 0)
        assert c["first_order"][()].tolist() == [1.0, 1.0]
        assert c["converged"][()].tolist() == [1.0, 1.0]
        m = mins[1]
        assert e[m] < min(e[m - 1], e[m + 1], *e[sads])
        flags = f["images/is_minimum"][()].astype(bool)
        assert [k for k, x in enumerate(flags) if x] == mins.tolist()
        origins = f["images/origin"].asstr()[()]
        assert [k for k, o in enumerate(origins) if o] == mins.tolist()
        # the intermediate minimum: relaxed from the straight band's image, or
        # the network's minimum on the lowest path through the minima it met
        assert origins[m].startswith("relaxed from an interior band image") or \
            origins[m].endswith("of the network"), origins[m]
        assert list(f["chain/minimum_origins"].asstr()[()]) == [origins[k] for k in mins]
        # every minimum along the chain was relaxed to a minimum: its gradient
        # below the tolerance and its lowest eigenvalue positive
        s = f["chain/solver"]
        assert s["gradient_norm"].shape == (3,)
        assert np.all(s["gradient_norm"][()] <= s["gradient_tol"][()])
        assert np.all(s["min_hessian_eigenvalue"][()] > 0)
        # the file's barrier is the highest saddle's
        top = c["saddle_energies"][()].max()
        assert f.attrs["forward_barrier"] == pytest.approx(top - e[0], rel=1e-12)


def test_plot_draws_a_chain(chain_file, tmp_path):
    out = tmp_path / "chain.png"
    run = run_plot(chain_file, "-o", out)
    assert run.returncode == 0, run.stderr
    assert out.read_bytes()[:8] == PNG_MAGIC


def test_converged(pf):
    assert pf.attrs["converged"] == 1, pf.attrs["status"]


def test_barriers_from_profile(pf):
    """The barriers are the interpolated maximum `saddle_energy` minus the end energies
    (exactly), and that maximum is the top of the dense profile `profile_energy` (which
    samples the same interpolant, so it may fall short of it by a sampling error)."""
    e = pf["path/energy"][()]
    saddle = pf.attrs["saddle_energy"]
    assert pf.attrs["forward_barrier"] == pytest.approx(saddle - e[0], rel=1e-12)
    assert pf.attrs["backward_barrier"] == pytest.approx(saddle - e[-1], rel=1e-12)
    profile = pf["path/profile_energy"][()]
    top = profile.max()
    assert top <= saddle + 1e-12 * abs(saddle)
    barrier = pf.attrs["forward_barrier"]
    assert top - e[0] == pytest.approx(barrier, rel=1e-4), "max(profile_energy) - E_start"
    assert top - e[-1] == pytest.approx(pf.attrs["backward_barrier"], rel=1e-4)
    s_top = pf["path/profile_s"][int(np.argmax(profile))]
    spacing = np.max(np.diff(pf["path/profile_s"][()]))
    assert abs(s_top - pf.attrs["saddle_arclength"]) <= 2 * spacing


def test_image_max_and_saddle_energy(pf):
    e = pf["path/energy"][()]
    assert pf.attrs["image_max_energy"] == pytest.approx(e.max(), rel=1e-12)
    assert pf.attrs["saddle_energy"] >= pf.attrs["image_max_energy"] - 1e-12


def test_endpoints_lowest_at_their_ends(pf):
    """Each endpoint is below its neighbouring image, and the band climbs from it to
    the saddle: the start is below the highest image and the one before it, the end
    below the highest image and the one after it."""
    e = pf["path/energy"][()]
    m = len(e)
    assert m >= 3
    top = 1 + int(np.argmax(e[1:-1]))
    assert e[0] < e[1] and e[-1] < e[-2], e
    assert e[0] < e[top] and e[-1] < e[top], e
    if top - 1 >= 1:
        assert e[0] < e[top - 1], e
    if top + 1 <= m - 2:
        assert e[-1] < e[top + 1], e


def test_stacked_images(pf):
    """Format 5: every per-image array in `images` has `image` as its first
    dimension with one row per image of the band, the energies are the path's,
    what all images share is stored once, and no surface unless the scene asks."""
    m = int(pf.attrs["images"]) + 2
    g = pf["images"]
    assert g["image"][()].tolist() == list(range(m))
    nv, nu = len(g["v"]), len(g["u"])
    for name, ds in g.items():
        if not isinstance(ds, h5py.Dataset) or name in ("image", "v", "u", "coefficient"):
            continue
        assert ds.shape in ((m,), (m, nv)), name
    np.testing.assert_allclose(g["energy"][()], pf["path/energy"][()], rtol=0, atol=0)
    terms = [t for t in TERMS if t in g]
    np.testing.assert_allclose(sum(g[t][()] for t in terms), g["energy"][()], rtol=1e-12)
    assert g["is_endpoint"][()].tolist() == [1] + [0] * (m - 2) + [1]
    n = len(pf["spline/knots"]) - pf["spline"].attrs["degree"] - 1
    assert g["coefficients/gamma"].shape == (m, n) and g["fixed/gamma"].shape == (n,)
    assert "surface" not in g and not any(isinstance(v, h5py.Group) and k.isdigit() for k, v in g.items())


def test_path_dataset_lengths(pf):
    n = int(pf.attrs["images"])
    for name in PATH_DATASETS:
        assert pf["path"][name].shape == (n + 2,), name
    assert pf["path/profile_s"].shape == pf["path/profile_energy"].shape
    assert pf["path/profile_s"].shape[0] >= 2


def test_arclength_increases(pf):
    s = pf["path/arclength"][()]
    assert s[0] == 0.0
    assert np.all(np.diff(s) > 0), s


def test_saddle_is_first_order(pf):
    sd = pf["saddle"].attrs
    assert sd["negative_eigenvalues"] == 1
    assert sd["is_first_order"] == 1


def test_history_lengths(pf):
    h = pf["history"]
    lengths = {name: h[name].shape for name in ("iteration", "max_force", "max_energy", "seconds")}
    assert len(set(lengths.values())) == 1, lengths


def dataset_names(f):
    names = []
    f.visititems(lambda name, obj: names.append(name) if isinstance(obj, h5py.Dataset) else None)
    return names


def test_no_nan(pf):
    names = dataset_names(pf)
    assert len(names) > 20
    for name in names:
        data = pf[name][()]
        if np.issubdtype(np.asarray(data).dtype, np.number):
            assert not np.any(np.isnan(data)), name


def test_units_and_description(pf):
    """Every dataset is described and has units, except the 0/1 masks (`fixed/*`,
    `is_endpoint`, ...), which (as in shape files) carry a description only, and the
    dimension scales without numbers (a dimension without coordinate values,
    the `xyz` labels)."""
    for name in dataset_names(pf):
        attrs = pf[name].attrs
        assert "description" in attrs, name
        marker = bytes(attrs.get("NAME", b"")).startswith(b"This is a netCDF dimension")
        numbers = pf[name].dtype.kind in "fiu" and not marker
        mask = pf[name].dtype == np.uint8
        if not mask and numbers:
            assert "units" in attrs, name


# ---------------------------------------------------------------- plot_path.py

@pytest.mark.parametrize("which", ["path_file", "synthetic_path"])
def test_plot_writes_png(which, request, tmp_path):
    out = tmp_path / "path.png"
    run = run_plot(request.getfixturevalue(which), "-o", out)
    assert run.returncode == 0, run.stderr
    assert out.stat().st_size > 0
    assert out.read_bytes()[:8] == PNG_MAGIC


def test_plot_default_output_name(tmp_path):
    path = tmp_path / "band.h5"
    write_synthetic_path(path)
    run = run_plot(path)
    assert run.returncode == 0, run.stderr
    assert path.with_suffix(".png").read_bytes()[:8] == PNG_MAGIC


def test_plot_many_images_asymmetric_no_climber(tmp_path):
    """More images than the strip shows, an asymmetric barrier, no climbing image and
    an empty history."""
    path = tmp_path / "long.h5"
    write_synthetic_path(path, n_images=12, n_v=31, n_u=17, asymmetry=-0.3,
                         climbing=False, history=False)
    out = tmp_path / "long.png"
    run = run_plot(path, "-o", out)
    assert run.returncode == 0, run.stderr
    assert out.read_bytes()[:8] == PNG_MAGIC


def test_plot_rejects_foreign_hdf5(tmp_path):
    path = tmp_path / "other.h5"
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "pellicle-shape"
        f["data"] = np.arange(3.0)
    run = run_plot(path)
    assert run.returncode == 1
    assert "not a pellicle path file" in run.stderr
    assert not path.with_suffix(".png").exists()


def test_plot_rejects_non_hdf5(tmp_path):
    path = tmp_path / "notes.h5"
    path.write_text("not HDF5\n")
    run = run_plot(path)
    assert run.returncode == 1
    assert "cannot read" in run.stderr
    assert not path.with_suffix(".png").exists()


def test_choose_images():
    spec = importlib.util.spec_from_file_location("plot_path", PLOT)
    plot_path = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(plot_path)
    assert plot_path.choose_images(5, 2) == [0, 1, 2, 3, 4]
    for n_total in range(8, 40):
        for highest in range(1, n_total - 1):
            picks = plot_path.choose_images(n_total, highest)
            assert picks == sorted(set(picks))
            assert picks[0] == 0 and picks[-1] == n_total - 1 and highest in picks
            assert 5 <= len(picks) <= plot_path.MAX_SHAPES


# ---------------------------------------------------------------- a band without axial symmetry

@pytest.fixture(scope="module")
def bent_band(tmp_path_factory):
    """A small band of configs/surface/bent.toml (n = 8, n_u = 8, 5 movable
    images, 21 x 17 samples on (v, u)) between the bent twisted minimum and its
    mirror twin: a path file with the group `around` (`neb` exits 3: the mesh
    around the cell does not resolve the snapped minima it passes)."""
    from testsupport import pellicle_bin

    folder = tmp_path_factory.mktemp("bent-band")
    scene = folder / "small.toml"
    text = (REPO / "configs" / "surface" / "bent.toml").read_text()
    for old, new in [("n = 16", "n = 8"), ("n_u = 16", "n_u = 8"), ("images = 15", "images = 5"),
                     ("samples_v = 101", "samples_v = 21"), ("samples_u = 65", "samples_u = 17")]:
        assert f"\n{old}\n" in text, old
        text = text.replace(f"\n{old}\n", f"\n{new}\n")
    scene.write_text(text)
    out = folder / "band.h5"
    run = subprocess.run([pellicle_bin(), "neb", scene, "-o", out], cwd=REPO, capture_output=True,
                         text=True, timeout=3600)
    # exit 3 for the one reason that the mesh around the cell (n_u = 8) does not
    # resolve the minima the band passes (docs/surface.md); the file is written
    assert run.returncode == 3 and run.stderr.count("warning:") == 1, f"pellicle neb:\n{run.stdout}\n{run.stderr}"
    assert "not resolved by the mesh around the cell" in run.stderr, run.stderr
    return out


def test_plot_draws_a_band_without_axial_symmetry_from_around(bent_band, tmp_path, monkeypatch):
    """plot_path.py on a band of shapes without axial symmetry: each shape of
    the strip is the image's 2-D surface (`around`), its faces in the colours of
    the image's own density w(u, v) at their corners on the strip's common
    scale (from the least to the largest w of the images shown: the colour
    bar's), with its 16 rods drawn on its front; the u-averages' densities,
    which the strip drew before, span another range and do not vary around
    the cell, the 2-D ones do."""
    import plot_path
    from matplotlib import cm, colors
    from testsupport import check_rods, drawn_figure, sorted_channels

    fig = drawn_figure(monkeypatch, plot_path, [bent_band, "-o", tmp_path / "band.png"])
    band = pellicle.open_path(bent_band)
    around = band.around
    assert around is not None
    energy = band.path["energy"].values
    picks = plot_path.choose_images(len(energy), plot_path.highest_image(energy))
    w = around.samples["energy_density"].values[picks]
    x = around.surface_points()[picks]
    assert w.shape == x.shape[:3] == (len(picks), 21, 17)
    _, bottom = fig.subfigs
    strip = [ax for ax in bottom.axes if ax.name == "3d"]
    (colour_bar,) = [ax for ax in bottom.axes if ax.name != "3d"]
    assert len(strip) == len(picks) == plot_path.MAX_SHAPES
    assert np.allclose(colour_bar.get_ylim(), (w.min(), w.max()), rtol=1e-12)
    average = band.stacked["energy_density"].values[picks]
    assert not np.allclose((average.min(), average.max()), (w.min(), w.max()), rtol=1e-2)
    norm = colors.Normalize(w.min(), w.max())
    for ax, k, wk, xk in zip(strip, picks, w, x):
        assert ax.get_title().startswith(f"image {k}")
        (surface,) = ax.collections
        expected = cm.viridis(norm(wk[:-1, :-1]))
        np.testing.assert_allclose(sorted_channels(surface.get_facecolors()), sorted_channels(expected),
                                   rtol=0, atol=1e-12)
        check_rods(ax, xk, 16)
    # the highest image's density varies around the cell over most of the scale
    assert np.ptp(w[picks.index(plot_path.highest_image(energy))], axis=1).max() > 0.3 * np.ptp(w)
