"""The readers: each opens one kind of file, checks its root attribute `format`
and reads it with h5py into xarray Datasets with named dimensions.

The dimension names are those of the files' HDF5 dimension scales (docs/files.md, the
file sections), but every Dataset is built here from the datasets' names and
shapes, so files written before the dimension scales existed read the same way:
their integer coordinates (`image`, `point`) and `xyz` are made here as the
newer files store them. The dimensions without coordinate values (e.g.
`coefficient`) are not variables. Every variable keeps the `units`,
`long_name` and `description` attributes its dataset has.
"""
from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import h5py
import numpy as np
import xarray as xr

FileName = str | os.PathLike
VARIABLE_ATTRS = ("units", "long_name", "description")


def _value(value: object) -> object:
    """An HDF5 attribute as a plain Python value (str, int, float; arrays stay)."""
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item()
    return value


def _attrs(obj: h5py.HLObject) -> dict:
    """The attributes of a group or file as a dict of plain values."""
    return {k: _value(v) for k, v in obj.attrs.items()}


def _variable(ds: h5py.Dataset, dims: tuple[str, ...]) -> xr.Variable:
    """The dataset `ds` on the dimensions `dims` (strings as str)."""
    data = ds.asstr()[()] if h5py.check_string_dtype(ds.dtype) else ds[()]
    return xr.Variable(dims, data, {k: _value(ds.attrs[k]) for k in VARIABLE_ATTRS if k in ds.attrs})


def _dataset(g: h5py.Group, dims: tuple[str, ...], coords: tuple[str, ...] = (),
             **special: tuple[str, ...]) -> xr.Dataset:
    """The datasets of the group `g` (not its subgroups) as one Dataset with the
    group's attributes: each on `dims`, or on `special[name]`; those named in
    `coords` are coordinates on the dimension of their own name. Dimension
    scales that are not coordinates (dimensions without values) are left out."""
    data, coordinates = {}, {}
    for name, ds in g.items():
        if not isinstance(ds, h5py.Dataset):
            continue
        if name in coords:
            coordinates[name] = _variable(ds, (name,))
        elif not ds.is_scale:
            data[name] = _variable(ds, special.get(name, dims))
    return xr.Dataset(data, coordinates, _attrs(g))


def _coordinate(ds: xr.Dataset, dim: str, values: np.ndarray, **attrs: str) -> xr.Dataset:
    """`ds` with the coordinate `dim` = `values` (with `attrs`) where it has
    none (a file written before the dimension scales)."""
    return ds if dim in ds.coords else ds.assign_coords({dim: (dim, values, attrs)})


def _index(ds: xr.Dataset, dim: str, long_name: str) -> xr.Dataset:
    """`ds` with the integer coordinate 0, 1, ... on `dim` where it has none."""
    return _coordinate(ds, dim, np.arange(ds.sizes[dim]), units="1", long_name=long_name)


def _open(path: FileName, expected: str) -> h5py.File:
    """The file at `path` opened read-only, if it is HDF5 with the root attribute
    `format` equal to `expected`; else ValueError naming the file and what is
    wrong (FileNotFoundError where there is no file)."""
    try:
        f = h5py.File(path, "r")
    except FileNotFoundError:
        raise
    except OSError as e:
        raise ValueError(f"cannot read {path} as HDF5: {e}") from e
    found = _value(f.attrs.get("format"))
    if found != expected:
        f.close()
        raise ValueError(f"{path} is not a {expected.replace('-', ' ', 1)} file "
                         f"(root attribute 'format' is {found!r}, expected {expected!r})")
    return f


def _optional(g: h5py.Group, name: str, read: Callable[[h5py.Group], xr.Dataset]) -> xr.Dataset | None:
    """`read(g[name])`, or None where `g` has no `name`."""
    return read(g[name]) if name in g else None


@dataclass(frozen=True)
class Around:
    """A shape without axial symmetry (a scene with `discretization.n_u`): the
    group `around` of its shape file, or of a path file every image's
    (docs/files.md, "Shapes without axial symmetry", "Paths without axial
    symmetry"). In a path file every array but the shared ones (`knots_u`,
    `fixed`, the grids) has `image` as its first dimension.

    attrs: `n_u`, `degree_u`, `q_u`, `period` (2π R0), `R0`, `finer_rule_q_u`,
        `finer_rule_q_v`, `rule_tolerance`, `resolved`; a path's also
        `saddle_negative_along_turn` (the saddle's negative direction along
        the turn, not counted in its order where every turn is a symmetry);
        a shape's also
        `negative_eigenvalues` (of the 2-D Hessian, by its inertia),
        `is_minimum` (the certificate), `finer_rule_energy`,
        `finer_rule_relative_difference`, `finer_rule_gradient_norm`, and
        the state turned half a knot spacing about the axis: `turned_energy`,
        `turned_relative_difference` (docs/surface.md).
    coefficients: `r`, `psi`, `z` on ([`image`,] `coefficient_v`,
        `coefficient_u`): the tensor-product B-spline coefficients, fixed
        ones included, with `knots_u` (uniform, periodic) on `knot_u`.
    fixed: 1 where the ends fix the ring of coefficients at a `v` index, on
        `coefficient_v`.
    samples: `r`, `psi`, `z`, the six strains and `energy_density` on
        ([`image`,] `v`, `u`), coordinates `v` and `u` (both ends of `u`
        included).
    rules: a path's re-evaluation of each image on the finer rule
        (`finer_rule_energy`, `finer_rule_relative_difference`,
        `finer_rule_gradient_norm`, `resolved` on `image`) and turned half a
        knot spacing about the axis (`turned_energy`,
        `turned_relative_difference` on `image`), and its stored
        surfaces (`surface` on `image`, `v`, `u`, `xyz`) where the scene
        asked; a branch's of each point (on `point`); None for a shape.
    jumps: a branch file's snapped minima, `r`, `psi`, `z` on (`jump`,
        `coefficient_v`, `coefficient_u`), with `turned_energy` and
        `turned_relative_difference` on `jump` where the file has them, else
        None.
    modes: a branch file's 2-D critical eigenvectors of its bifurcations,
        `r`, `psi`, `z` on (`bifurcation`, `coefficient_v`,
        `coefficient_u`), else None (`branches/bifurcations/mode` holds
        their `u`-averages).

    In a branch file (`Continuation.around`) the arrays are on `point`, and
    no samples are stored (`samples` is empty: a point's fields are its
    coefficients' tensor products).
    """

    attrs: dict
    coefficients: xr.Dataset
    fixed: xr.Dataset
    samples: xr.Dataset
    rules: xr.Dataset | None = None
    jumps: xr.Dataset | None = None
    modes: xr.Dataset | None = None

    def surface_points(self) -> np.ndarray:
        """The surface `x[..., v, u, xyz]` from the sampled fields, `(r cos θ,
        r sin θ, z)` with `θ = u/R0 + ψ(u, v)`, as the program computes it
        (a path's on `image` first)."""
        s = self.samples
        theta = s["u"].values / self.attrs["R0"] + s["psi"].values
        r = s["r"].values
        return np.stack([r * np.cos(theta), r * np.sin(theta), s["z"].values], axis=-1)


def _branch_around(g: h5py.Group) -> Around:
    """The group `around` of a branch file."""
    coefficients = _dataset(g["coefficients"], ("point", "coefficient_v", "coefficient_u"))
    return Around(
        attrs=_attrs(g),
        coefficients=coefficients.assign(knots_u=_variable(g["knots_u"], ("knot_u",))),
        fixed=_dataset(g["fixed"], ("coefficient_v",)),
        samples=xr.Dataset(),
        rules=_dataset(g, ("point",), coords=("point",), knots_u=("knot_u",)).drop_vars("knots_u"),
        jumps=_optional(g, "jumps", _jumps),
        modes=_optional(g, "bifurcations/mode",
                        lambda c: _dataset(c, ("bifurcation", "coefficient_v", "coefficient_u"))),
    )


def _jumps(g: h5py.Group) -> xr.Dataset:
    """The group `around/jumps` of a branch file: the snapped minima's
    coefficients, and their turned energies where stored."""
    jumps = _dataset(g["coefficients"], ("jump", "coefficient_v", "coefficient_u"))
    turned = {name: _variable(g[name], ("jump",))
              for name in ("turned_energy", "turned_relative_difference") if name in g}
    return jumps.assign(turned)


def _around(g: h5py.Group) -> Around:
    """The group `around` of a shape file, or (with the dimension `image`) of
    a path file."""
    lead = ("image",) if "image" in g else ()
    coefficients = _dataset(g["coefficients"], lead + ("coefficient_v", "coefficient_u"))
    coefficients = coefficients.assign(knots_u=_variable(g["knots_u"], ("knot_u",)))
    rules = None
    if lead:
        rules = _dataset(g, ("image",), coords=("image", "xyz"), knots_u=("knot_u",),
                         surface=("image", "v", "u", "xyz")).drop_vars("knots_u")
    return Around(
        attrs=_attrs(g),
        coefficients=coefficients,
        fixed=_dataset(g["fixed"], ("coefficient_v",)),
        samples=_dataset(g["samples"], lead + ("v", "u"), coords=("v", "u")),
        rules=rules,
    )


@dataclass(frozen=True)
class Shape:
    """One shape: a shape file (`pellicle relax`) or one image of a path file.

    Units: lengths (v, u, r, z, x, knots) in the scene's length unit (that of R0
    and L0), angles (psi) in rad, stretches in 1, curvatures and twist in
    1/length, energies in modulus × length, the energy density w in
    energy/length² (each variable's `units` attribute says which).

    attrs: the root attributes of a shape file (`energy` the total, `scene` the
        scene's TOML text, `scene_name`, `model`, `guess`, `format_version`, ...),
        of an image `energy`, `is_endpoint`, `is_minimum` and, for a minimum,
        `origin`.
    energy: the energy terms (`rod_stretch`, ..., `connector_bending`) and `total`.
    solver: the endpoint finder's report (status, gradient norm, lowest
        eigenvalue, ...); empty for an image that is not a minimum.
    spline: `knots` on `knot`, attributes `degree`, `n`, `q` (an image: the
        path file's spline; None where the file has none).
    coefficients: the B-spline coefficients `r`, `psi`, `z` (reduced model:
        `gamma`) on `coefficient`, fixed ones included.
    fixed: 1 where the boundary conditions fix a coefficient, same names and dims.
    samples: the fields, their derivatives, the strains and `energy_density` on
        the coordinate `v` (evenly spaced in [0, L0]).
    grid: the surface's grid: the coordinate `u` (in [0, 2π R0], both ends).
    stored_surface: the surface the file stores (`x` on `v`, `u`, `xyz`), or
        None where it stores none (path files unless the scene set
        `output.surfaces = true`; shape files where it set false).
    adapt: the levels of `relax --adapt` (`n`, `energy`, `fine_energy`,
        `estimate`, `seconds` on `level`; `indicators` on `span`), else None.
    stability: the check against non-axisymmetric modes (`negative`,
        `lowest_eigenvalues` on (`state`, `mode`, ...), `verdict`, `stable`,
        the unstable eigenvectors on `vector`), else None.
    around: a shape without axial symmetry (Around: its 2-D coefficients and
        samples on (`v`, `u`)), else None; `coefficients` and `samples` then
        hold its `u`-average, `energy` and `solver` the 2-D shape's own.
    surface: `x` on (`v`, `u`, `xyz`): the points (r cos θ, r sin θ, z),
        θ = u/R0 + ψ, with the coordinates `v`, `u` and `xyz` = x, y, z: the
        stored surface, else computed from the sampled r, ψ, z as the program
        computes it (equal to its stored surface to rounding; for a shape
        without axial symmetry from `around.samples`).
    """

    attrs: dict
    energy: dict[str, float]
    solver: dict
    spline: xr.Dataset | None
    coefficients: xr.Dataset
    fixed: xr.Dataset
    samples: xr.Dataset
    grid: xr.Dataset
    stored_surface: xr.Dataset | None
    adapt: xr.Dataset | None
    stability: xr.Dataset | None = None
    around: Around | None = None

    @cached_property
    def surface(self) -> xr.Dataset:
        if self.stored_surface is not None:
            return self.stored_surface
        if self.around is not None:
            x = self.around.surface_points()
        else:
            x = surface_points(self.samples["r"].values, self.samples["psi"].values,
                               self.samples["z"].values, self.grid.sizes["u"])
        return xr.Dataset(
            {"x": (("v", "u", "xyz"), x, {"units": "length", "long_name": SURFACE_DESCRIPTION,
                                           "description": SURFACE_DESCRIPTION})},
            coords={"v": self.samples["v"], "u": self.grid["u"],
                    "xyz": ("xyz", np.array(["x", "y", "z"], dtype=object),
                            {"long_name": "Cartesian component"})})


SURFACE_DESCRIPTION = ("surface points x(u_j, v_i) = (r cos t, r sin t, z), t = u/R0 + psi, "
                       "from the sampled r, psi, z")


def surface_points(r: np.ndarray, psi: np.ndarray, z: np.ndarray, n_u: int) -> np.ndarray:
    """The surface points `x[v, u, xyz]` (length units) of the sampled fields
    `r`, `psi`, `z` (on the `v` grid, last axis) at the `n_u` points
    `u_j = 2π R0 j/(n_u − 1)` (both ends: the grid closes), as the program
    computes them: `θ = u_j/R0 + ψ` by the angle sum, so that the result
    equals a stored surface to rounding. Leading axes of the fields (e.g.
    `image`) are kept."""
    t = 2.0 * np.pi * np.arange(n_u) / (n_u - 1)
    sin_u, cos_u = np.sin(t), np.cos(t)
    sin_p, cos_p = np.sin(psi)[..., None], np.cos(psi)[..., None]
    c = cos_u * cos_p - sin_u * sin_p
    s = sin_u * cos_p + cos_u * sin_p
    r = np.asarray(r)[..., None]
    zz = np.broadcast_to(np.asarray(z)[..., None], c.shape)
    return np.stack([r * c, r * s, zz], axis=-1)


def _spline(g: h5py.Group) -> xr.Dataset:
    return _dataset(g, ("knot",))


def _stability(g: h5py.Group) -> xr.Dataset:
    """A `stability` group: per state and mode the unstable directions and the
    lowest eigenvalues, each state's verdict, and the unstable eigenvectors
    (`state_index`, `m`, `lambda` on `vector`; `a_r`, ..., `b_z` on
    (`vector`, `coefficient`)) where there are any."""
    ds = _dataset(g, ("state",), coords=("state", "mode"), negative=("state", "mode"),
                  lowest_eigenvalues=("state", "mode", "eigenvalue"))
    if "vectors" in g:
        v = g["vectors"]
        vectors = _dataset(v, ("vector",), **{k: ("vector", "coefficient") for k in v
                                            if k[:2] in ("a_", "b_")})
        ds = ds.assign(vectors.data_vars)
    return ds


def _shape(g: h5py.Group, spline: xr.Dataset | None) -> Shape:
    """A shape file's root or an image group of a path file of format 4 or before."""
    s = g["surface"]
    stored = None
    if "x" in s:
        stored = _coordinate(_dataset(s, ("v", "u", "xyz"), coords=("v", "u", "xyz")), "xyz",
                             np.array(["x", "y", "z"], dtype=object), long_name="Cartesian component")
    energy = {k: v for k, v in _attrs(g["energy"]).items() if k != "units"}
    return Shape(
        attrs=_attrs(g),
        energy=energy,
        solver=_attrs(g["solver"]) if "solver" in g else {},
        spline=spline,
        coefficients=_dataset(g["coefficients"], ("coefficient",)),
        fixed=_dataset(g["fixed"], ("coefficient",)),
        samples=_dataset(g["samples"], ("v",), coords=("v",)),
        grid=xr.Dataset(coords={"u": _variable(s["u"], ("u",))}),
        stored_surface=stored,
        adapt=_optional(g, "adapt", lambda a: _dataset(a, ("level",), indicators=("span",))),
        stability=_optional(g, "stability", _stability),
        around=_around(g["around"]) if "around" in g else None,
    )


def open_shape(path: FileName) -> Shape:
    """The shape file at `path` (format `pellicle-shape`, written by `pellicle
    relax`). Raises ValueError for a file of another kind."""
    with _open(path, "pellicle-shape") as f:
        return _shape(f, _optional(f, "spline", _spline))


def surface(shape: Shape | FileName) -> np.ndarray:
    """The surface points `x[v, u, xyz]` (length units) of a Shape or of the
    shape file at a path: row i at `v_i`, column j at `u_j` (stored, or
    computed from the sampled fields where the file stores none)."""
    if not isinstance(shape, Shape):
        shape = open_shape(shape)
    return shape.surface["x"].values


@dataclass(frozen=True)
class TransitionPath:
    """A path file (`pellicle neb`): the band between two minima.

    Units: energies in modulus × length, arclengths in the band's metric
    (length units for the L2 metric), forces in energy/length, times in s;
    the images' quantities as in Shape.

    attrs: the root attributes (`forward_barrier`, `backward_barrier`,
        `saddle_energy`, `saddle_arclength`, `climbing_image`, `converged`,
        `scene`, `format_version`, ...).
    path: `energy`, `tangential_force`, `perpendicular_force` on the integer
        coordinate `image` (0 the start, the last the end), with `arclength` a
        coordinate on `image` (`path.energy.plot(x="arclength")`).
    profile: the interpolated barrier `profile_energy` on `profile_s` (arclength).
    history: `max_force`, `max_energy`, `seconds` on the coordinate `iteration`.
    saddle: the saddle check (attributes `image`, `energy`, `is_first_order`,
        `refined`, ...; `eigenvalues` on `eigenvalue`, `unstable_mode` on
        `free_coefficient`, `refinement_gradient_norms` on `refinement_step`).
    chain: the band's segments (`saddle_images`, `forward_barriers`, ... on
        `segment`; `minimum_images`, `minimum_energies`, `minimum_origins` on
        `minimum`), or None.
    stiffening: the softened stages (`k_rod`, `k_con`, ... on `stage`), or None.
    spline: the knots all images share (as in Shape), or None.
    solvers: the endpoint finder's report of each minimum along the path
        (`method`, `status`, `converged`, `gradient_norm`, ... on `minimum`,
        as in a shape file's `solver` group; format 5), or None.
    stability: the check of the start, end and saddle against
        non-axisymmetric modes (as in Shape, `state` = start, end, saddle),
        or None.
    stacked: every image at once: `energy` and its terms, `is_endpoint`,
        `is_minimum`, `origin` on `image`; the sampled fields, derivatives,
        strains and `energy_density` on (`image`, `v`) (`stacked.tau` is τ of
        every image); `surface` on (`image`, `v`, `u`, `xyz`) where the file
        stores it. Coordinates `image`, `v`, `u`.
    coefficients: `r`, `psi`, `z` (reduced: `gamma`) on (`image`,
        `coefficient`); `fixed`: which of them the ends fix, on `coefficient`.
    images: every image as a Shape, in the order of `image`.
    around: a band of shapes without axial symmetry (Around, every image's
        2-D coefficients and samples on `image` first, and their finer
        rule's and turn's checks in `around.rules`), else None; `stacked` and
        `coefficients` then hold each image's `u`-average, the energies the
        2-D model's own.
    adapt: the bands of `neb --adapt` on a 2-D scene (`n`, `n_u`,
        `forward_barrier`, `turned_relative_difference`,
        `finer_rule_relative_difference`, `seconds`, `estimated`,
        `refined_u`, `refined_v` and, where every band has one, `estimate` on
        `level`; attributes `converged`, `reason`, `tolerance`), else None.
    """

    attrs: dict
    path: xr.Dataset
    profile: xr.Dataset
    history: xr.Dataset
    saddle: xr.Dataset | None
    chain: xr.Dataset | None
    stiffening: xr.Dataset | None
    spline: xr.Dataset | None
    solvers: xr.Dataset | None
    stability: xr.Dataset | None
    stacked: xr.Dataset
    coefficients: xr.Dataset
    fixed: xr.Dataset
    images: list[Shape]
    around: Around | None = None
    adapt: xr.Dataset | None = None


def _band(g: h5py.Group) -> xr.Dataset:
    """The `path` group: the images' datasets (`arclength` a coordinate) and the profile."""
    ds = _dataset(g, ("image",), coords=("image", "profile_s"), profile_energy=("profile_s",))
    return _index(ds.set_coords("arclength"), "image",
                  "index of the image along the band (endpoints first and last)")


STACKED_REQUIRED = ("image", "v", "u", "energy", "is_endpoint", "is_minimum", "origin", "r", "psi", "z")
STACKED_DIMS = {1: ("image",), 2: ("image", "v"), 4: ("image", "v", "u", "xyz")}


def _stacked(path: FileName, g: h5py.Group) -> tuple[xr.Dataset, xr.Dataset, xr.Dataset]:
    """The `images` group of a path file of format 5: (stacked, coefficients,
    fixed), each array checked against the lengths of `image`, `v`, `u` and
    `coefficient`; a missing array or one of the wrong shape is a ValueError
    naming it."""
    missing = [k for k in STACKED_REQUIRED if k not in g] + \
              [k for k in ("coefficients", "fixed") if not isinstance(g.get(k), h5py.Group)]
    if missing:
        raise ValueError(f"{path}: the group `images` lacks {', '.join(f'`{m}`' for m in missing)}")
    sizes = {d: g[d].shape[0] if g[d].ndim == 1 else -1 for d in ("image", "v", "u")}
    sizes["xyz"] = 3
    data, coords = {}, {}
    for name, ds in g.items():
        if not isinstance(ds, h5py.Dataset):
            continue
        if name in ("image", "v", "u", "xyz"):
            coords[name] = _variable(ds, (name,))
            continue
        if ds.is_scale:  # a dimension without values (`coefficient`)
            continue
        dims = STACKED_DIMS.get(ds.ndim)
        if dims is None or ds.shape != tuple(sizes[d] for d in dims):
            expected = " or ".join(str(tuple(sizes[d] for d in dd)) for dd in STACKED_DIMS.values())
            raise ValueError(f"{path}: `images/{name}` has the shape {ds.shape}, expected one of {expected} "
                             f"(image, v, u, xyz)")
        data[name] = _variable(ds, dims)
    n_image = sizes["image"]

    def fields(sub: str, dims: tuple[str, ...]) -> xr.Dataset:
        out = {}
        for name, ds in g[sub].items():
            if not isinstance(ds, h5py.Dataset) or ds.ndim != len(dims) or (len(dims) == 2 and ds.shape[0] != n_image):
                raise ValueError(f"{path}: `images/{sub}/{name}` has the shape {ds.shape}, expected {dims}"
                                 f" with {n_image} images")
            out[name] = _variable(ds, dims)
        try:
            return xr.Dataset(out)
        except ValueError as e:
            raise ValueError(f"{path}: the arrays of `images/{sub}` do not fit together: {e}") from e

    coefficients = fields("coefficients", ("image", "coefficient"))
    fixed = fields("fixed", ("coefficient",))
    if coefficients.sizes.get("coefficient") != fixed.sizes.get("coefficient"):
        raise ValueError(f"{path}: `images/coefficients` and `images/fixed` differ in their number of coefficients")
    stacked = xr.Dataset(data, coords, _attrs(g))
    return stacked, coefficients.assign_coords(image=stacked["image"]), fixed


def _solver_rows(chain: h5py.Group | None) -> dict[int, dict]:
    """The minima's solver reports of a path file of format 5 by image index
    (`chain/solver` on `minimum`), with counts as int and flags as 0/1."""
    if chain is None or "solver" not in chain:
        return {}
    images = chain["minimum_images"][()].astype(int)
    columns = {name: (ds.asstr()[()] if h5py.check_string_dtype(ds.dtype) else ds[()])
               for name, ds in chain["solver"].items() if not ds.is_scale}
    rows = {}
    for k, image in enumerate(images):
        row = {}
        for name, values in columns.items():
            v = values[k]
            row[name] = int(v) if name in ("iterations", "evaluations") or values.dtype == np.uint8 \
                else _value(v) if not isinstance(v, str) else v
        rows[int(image)] = row
    return rows


def _stacked_shapes(stacked: xr.Dataset, coefficients: xr.Dataset, fixed: xr.Dataset,
                    spline: xr.Dataset | None, solvers: dict[int, dict]) -> list[Shape]:
    """Each image of a format-5 path file as a Shape (views of the stacked arrays)."""
    terms = [t for t in TERMS if t in stacked]
    sample_names = [k for k, v in stacked.data_vars.items() if v.dims == ("image", "v")]
    samples_all = stacked[sample_names]
    grid = xr.Dataset(coords={"u": stacked["u"].variable})
    shapes = []
    for k in range(stacked.sizes["image"]):
        minimum = bool(stacked["is_minimum"].values[k])
        attrs = {"energy": float(stacked["energy"].values[k]),
                 "is_endpoint": int(stacked["is_endpoint"].values[k]), "is_minimum": int(minimum)}
        if minimum:
            attrs["origin"] = str(stacked["origin"].values[k])
        energy = {t: float(stacked[t].values[k]) for t in terms}
        energy["total"] = attrs["energy"]
        stored = None
        if "surface" in stacked:
            stored = xr.Dataset({"x": stacked["surface"].isel(image=k, drop=True)})
        shapes.append(Shape(
            attrs=attrs, energy=energy, solver=solvers.get(k, {}), spline=spline,
            coefficients=coefficients.isel(image=k, drop=True), fixed=fixed,
            samples=samples_all.isel(image=k, drop=True).drop_vars("u", errors="ignore"),
            grid=grid, stored_surface=stored, adapt=None))
    return shapes


def _grouped(images: list[Shape]) -> tuple[xr.Dataset, xr.Dataset, xr.Dataset]:
    """(stacked, coefficients, fixed) of the per-image groups of a path file of
    format 4 or before, stacked here as format 5 stores them."""
    index = xr.Variable(("image",), np.arange(len(images)), {"units": "1"})
    samples = xr.concat([s.samples for s in images], "image")
    flags = {
        "energy": ("image", [s.attrs["energy"] for s in images]),
        "is_endpoint": ("image", np.array([s.attrs.get("is_endpoint", 0) for s in images], dtype=np.uint8)),
        "is_minimum": ("image", np.array([s.attrs.get("is_minimum", 0) for s in images], dtype=np.uint8)),
        "origin": ("image", np.array([s.attrs.get("origin", "") for s in images], dtype=object)),
    }
    for t in TERMS:
        if t in images[0].energy:
            flags[t] = ("image", [s.energy[t] for s in images])
    stacked = samples.assign(flags).assign_coords(image=index, u=images[0].grid["u"])
    if all(s.stored_surface is not None for s in images):
        stacked["surface"] = xr.concat([s.stored_surface["x"] for s in images], "image")
    coefficients = xr.concat([s.coefficients for s in images], "image").assign_coords(image=index)
    return stacked, coefficients, images[0].fixed


TERMS = ("rod_stretch", "connector_stretch", "geodesic_bending", "normal_bending", "twist",
         "connector_bending")


def open_path(path: FileName) -> TransitionPath:
    """The path file at `path` (format `pellicle-path`, written by `pellicle
    neb`; every format version). Raises ValueError for a file of another kind
    or a format-5 file whose image arrays are missing or do not fit."""
    with _open(path, "pellicle-path") as f:
        band = _band(f["path"])
        spline = _optional(f, "spline", _spline)
        if int(_value(f.attrs.get("format_version", 0))) >= 5:
            stacked, coefficients, fixed = _stacked(path, f["images"])
            if stacked.sizes["image"] != band.sizes["image"]:
                raise ValueError(f"{path}: `images` holds {stacked.sizes['image']} images but `path` "
                                 f"{band.sizes['image']}")
            images = _stacked_shapes(stacked, coefficients, fixed, spline, _solver_rows(f.get("chain")))
        else:
            images = [_shape(f["images"][k], spline) for k in sorted(f["images"])]
            stacked, coefficients, fixed = _grouped(images)
        return TransitionPath(
            attrs=_attrs(f),
            path=band.drop_dims("profile_s"),
            profile=band.drop_dims("image"),
            history=_dataset(f["history"], ("iteration",), coords=("iteration",)),
            saddle=_optional(f, "saddle", lambda s: _dataset(
                s, ("eigenvalue",), unstable_mode=("free_coefficient",),
                refinement_gradient_norms=("refinement_step",))),
            chain=_optional(f, "chain", lambda c: _dataset(
                c, ("segment",), minimum_images=("minimum",), minimum_energies=("minimum",),
                minimum_origins=("minimum",))),
            stiffening=_optional(f, "stiffening", lambda s: _dataset(s, ("stage",))),
            spline=spline,
            solvers=_optional(f, "chain/solver", lambda s: _dataset(s, ("minimum",))),
            stability=_optional(f, "stability", _stability),
            stacked=stacked,
            coefficients=coefficients,
            fixed=fixed,
            images=images,
            around=_optional(f, "around", _around),
            adapt=_optional(f, "adapt", lambda a: _dataset(a, ("level",))),
        )


def profile(path: TransitionPath | FileName) -> xr.DataArray:
    """The barrier profile of a path file (or of a TransitionPath): the
    interpolated energy `profile_energy` (modulus × length) on the arclength
    coordinate `profile_s`."""
    if isinstance(path, TransitionPath):
        return path.profile["profile_energy"]
    with _open(path, "pellicle-path") as f:
        return _band(f["path"])["profile_energy"]


@dataclass(frozen=True)
class Branch:
    """One branch of a branch file, its points in order along it.

    Units: `parameter` in the scene's units of the continued key, energies in
    modulus × length, `end_rotation` in rad, eigenvalues in energy/length²;
    coefficients and samples as in Shape.

    name: the group's name (`000`, `001`, ...).
    attrs: `origin`, `stop` (why it ended), `points`.
    points: `parameter`, `energy`, `end_rotation`, `unstable`,
        `gradient_norm`, `corrector_iterations`, `step`, `slope` on the integer
        coordinate `point`; `lowest_eigenvalues` on (`point`, `eigenvalue`).
    terms: the energy terms on `point` (they sum to `points.energy`).
    coefficients: `r`, `psi`, `z` (reduced: `gamma`) on (`point`, `coefficient`).
    samples: `v`, `r`, `psi`, `z` on (`point`, `sample`).
    bifurcations: `point` (index into the points), `parameter`, `bracket`,
        `crossing`, `fold` (1 a fold, 0 a branch point) on `bifurcation`, or None.
    modes: the critical eigenvectors `r`, `psi`, `z` on (`bifurcation`,
        `coefficient`), or None.
    """

    name: str
    attrs: dict
    points: xr.Dataset
    terms: xr.Dataset
    coefficients: xr.Dataset
    samples: xr.Dataset
    bifurcations: xr.Dataset | None
    modes: xr.Dataset | None


@dataclass(frozen=True)
class Continuation:
    """A branch file (`pellicle continue`).

    attrs: the root attributes (`parameter` the dotted key, `from`, `to`,
        `scene`, `given_scene`, `model`, `format_version`, ...).
    branches: every branch, 000 (through the start shape) first.
    stacked: the points of every branch at once (format 3; built here for
        older files): `parameter`, `energy`, ... on `point`, with `branch_index`
        the branch of each point; the branches' `origin`, `stop`, `points`,
        `first_point` on `branch`.
    jumps: the snap-throughs (`branch`, `bifurcation` (its index among the
        branch's bifurcations), `fold`, `past`, `fold_energy`, `energy`,
        `fold_end_rotation`, `end_rotation` on `jump`), or None where no
        minimum disappears at a fold.
    jump_coefficients: the minima they fall to, `r`, `psi`, `z` on (`jump`,
        `coefficient`), or None.
    barriers: per jump, the barriers between the two minima (`parameter`,
        `forward`, `backward`, `first_order`, `iterations` on `band`; attribute
        `stop`); empty without jumps.
    modes: every point's check against the non-axisymmetric modes
        (`negative`, `lowest_eigenvalue` on (`point`, `mode`); attribute
        `max_mode`), or None where the scene asked for none.
    mode_bifurcations: the located changes of a mode's unstable directions
        (`branch_index`, `point_index`, `mode`, `negative_before`,
        `negative_after`, `parameter`, `bracket`, `steps`, `energy`,
        `eigenvalue` on `mode_bifurcation`; the critical point's `r`, `psi`,
        `z` and the crossing eigenvector's `a_r`, ..., `b_z` on
        (`mode_bifurcation`, `coefficient`)), or None where there are none.
    """

    attrs: dict
    branches: list[Branch]
    stacked: xr.Dataset
    jumps: xr.Dataset | None
    jump_coefficients: xr.Dataset | None
    barriers: list[xr.Dataset]
    modes: xr.Dataset | None = None
    mode_bifurcations: xr.Dataset | None = None
    around: Around | None = None


def _branch(name: str, b: h5py.Group) -> Branch:
    """A branch's group of a branch file of format 2 or before."""
    points = _index(_dataset(b, ("point",), coords=("point",), lowest_eigenvalues=("point", "eigenvalue")),
                    "point", "index of the point along the branch")
    point = points["point"]
    return Branch(
        name=name,
        attrs=_attrs(b),
        points=points,
        terms=_dataset(b["terms"], ("point",)).assign_coords(point=point),
        coefficients=_dataset(b["coefficients"], ("point", "coefficient")).assign_coords(point=point),
        samples=_dataset(b["samples"], ("point", "sample")).assign_coords(point=point),
        bifurcations=_optional(b, "bifurcations", lambda g: _dataset(g, ("bifurcation",))),
        modes=_optional(b, "bifurcations/mode", lambda g: _dataset(g, ("bifurcation", "coefficient"))),
    )


BRANCH_LEVEL = ("origin", "stop", "points", "first_point")


def _stacked_branches(path: FileName, g: h5py.Group) -> tuple[xr.Dataset, list[Branch]]:
    """The group `branches` of a branch file of format 3: the stacked points
    and each branch as a Branch of its own rows (points numbered from 0 along
    it, bifurcations at those numbers); arrays that do not fit are a
    ValueError naming them."""
    try:
        stacked = _dataset(g, ("point",), coords=("point", "branch"), lowest_eigenvalues=("point", "eigenvalue"),
                           **{k: ("branch",) for k in BRANCH_LEVEL})
        terms = _dataset(g["terms"], ("point",))
        coefficients = _dataset(g["coefficients"], ("point", "coefficient"))
        samples = _dataset(g["samples"], ("point", "sample"))
        bif = _optional(g, "bifurcations", lambda b: _dataset(b, ("bifurcation",)))
        modes = _optional(g, "bifurcations/mode", lambda b: _dataset(b, ("bifurcation", "coefficient")))
        for name, ds in (("terms", terms), ("coefficients", coefficients), ("samples", samples)):
            if ds.sizes.get("point", stacked.sizes["point"]) != stacked.sizes["point"]:
                raise ValueError(f"`branches/{name}` has {ds.sizes['point']} points, `branches/energy` "
                                 f"{stacked.sizes['point']}")
    except (KeyError, ValueError) as e:
        raise ValueError(f"{path}: the group `branches` is not a branch file's of format 3: {e}") from e
    first, counts = stacked["first_point"].values.astype(int), stacked["points"].values.astype(int)
    if np.any(first + counts > stacked.sizes["point"]) or np.any(first < 0):
        raise ValueError(f"{path}: `branches/first_point` and `branches/points` reach past the "
                         f"{stacked.sizes['point']} stacked points")
    branches = []
    for k in range(stacked.sizes["branch"]):
        rows = slice(int(first[k]), int(first[k] + counts[k]))
        local = np.arange(counts[k])
        point = xr.Variable(("point",), local, {"units": "1", "long_name": "index of the point along the branch"})

        def take(ds, point=point, rows=rows):
            return ds.isel(point=rows).assign_coords(point=point)

        points = take(stacked.drop_dims("branch").drop_vars("branch_index"))
        bifurcations = mode = None
        if bif is not None:
            mine = np.flatnonzero(bif["branch_index"].values.astype(int) == k)
            if len(mine):
                bifurcations = bif.isel(bifurcation=mine).drop_vars("branch_index")
                bifurcations = bifurcations.assign(
                    point=("bifurcation", bifurcations["point_index"].values - first[k],
                           {"units": "1", "long_name": "index of each bifurcation's point along its branch"}))
                bifurcations = bifurcations.drop_vars("point_index")
                mode = modes.isel(bifurcation=mine) if modes is not None else None
        branches.append(Branch(
            name=f"{k:03d}",
            attrs={"origin": str(stacked["origin"].values[k]), "stop": str(stacked["stop"].values[k]),
                   "points": int(counts[k])},
            points=points, terms=take(terms), coefficients=take(coefficients), samples=take(samples),
            bifurcations=bifurcations, modes=mode))
    return stacked, branches


def _concat_branches(branches: list[Branch]) -> xr.Dataset:
    """The stacked points of the branches of a file of format 2 or before."""
    counts = [b.points.sizes["point"] for b in branches]
    points = xr.concat([b.points.drop_vars("point") for b in branches], "point")
    of = np.concatenate([np.full(n, k, dtype=float) for k, n in enumerate(counts)])
    return points.assign(branch_index=("point", of),
                         origin=("branch", np.array([b.attrs["origin"] for b in branches], dtype=object)),
                         stop=("branch", np.array([b.attrs["stop"] for b in branches], dtype=object)),
                         points=("branch", np.array(counts, dtype=float)),
                         first_point=("branch", np.cumsum([0] + counts[:-1]).astype(float)))


def open_branch(path: FileName) -> Continuation:
    """The branch file at `path` (format `pellicle-branch`, written by
    `pellicle continue`; every format version). Raises ValueError for a file
    of another kind or a format-3 file whose arrays do not fit."""
    with _open(path, "pellicle-branch") as f:
        jumps = f.get("jumps")
        if int(_value(f.attrs.get("format_version", 0))) >= 3:
            stacked, branches = _stacked_branches(path, f["branches"])
            barriers = []
            if jumps is not None:
                rows = _dataset(jumps["barriers"], ("band",))
                of = rows["jump_index"].values.astype(int)
                stops = jumps["barriers_stop"].asstr()[()]
                for i in range(jumps["fold"].shape[0]):
                    one = rows.isel(band=np.flatnonzero(of == i)).drop_vars("jump_index")
                    barriers.append(one.assign_attrs(stop=str(stops[i])))
            jump_table = None if jumps is None else _dataset(jumps, ("jump",))
        else:
            branches = [_branch(k, f["branches"][k]) for k in sorted(f["branches"])]
            stacked = _concat_branches(branches)
            barriers = [] if jumps is None else \
                [_dataset(jumps["barriers"][k], ("band",)) for k in sorted(jumps["barriers"])]
            jump_table = None if jumps is None else _dataset(jumps, ("jump",))
        return Continuation(
            attrs=_attrs(f),
            branches=branches,
            stacked=stacked,
            jumps=jump_table,
            jump_coefficients=None if jumps is None else _dataset(jumps["coefficients"], ("jump", "coefficient")),
            barriers=barriers,
            modes=_optional(f, "branches/modes", lambda g: _dataset(g, ("point", "mode"), coords=("mode",))),
            mode_bifurcations=_optional(f, "branches/mode_bifurcations", _mode_bifurcations),
            around=_optional(f, "around", _branch_around),
        )


def _mode_bifurcations(g: h5py.Group) -> xr.Dataset:
    """A branch file's `branches/mode_bifurcations`, its `coefficients` and
    `vector` on (`mode_bifurcation`, `coefficient`) merged in."""
    ds = _dataset(g, ("mode_bifurcation",))
    for sub in ("coefficients", "vector"):
        ds = ds.assign(_dataset(g[sub], ("mode_bifurcation", "coefficient")).data_vars)
    return ds


@dataclass(frozen=True)
class Network:
    """A network file (`pellicle minima`): every minimum found, the bands
    between them and their disconnectivity tree. Energies in modulus ×
    length, `end_rotation` in rad.

    attrs: the root attributes (`scene`, `guesses`, `mirror_symmetric`,
        `symmetries`, ...).
    minima: `energy` (ascending), `class`, `end_rotation`, `folds_back` on
        `minimum`; attributes `count`, `found`. On a scene with
        `discretization.n_u` (shapes without axial symmetry): `energy`,
        `class`, `end_rotation` (averaged over u), `turned_copies`, the finer rule's and the turned checks
        (`finer_rule_energy`, `turned_relative_difference`, ...) on
        `minimum`, `knots_u` on `knot_u`, and the basis in `u` (`n_u`,
        `degree_u`, ...) as attributes.
    coefficients: the minima's `r`, `psi`, `z` (reduced: `gamma`) on
        (`minimum`, `coefficient`); on a 2-D scene on (`minimum`,
        `coefficient_v`, `coefficient_u`).
    saddles: `energy`, `unstable` on `saddle`; attribute `found`.
    edges: `from`, `to` (indices into the minima), `saddle_energy`, `forward`,
        `backward`, `first_order`, `iterations`, `mirrored` on `edge`; `band`
        (each band's images' free coefficients) on (`edge`, `image`,
        `free_coefficient`).
    tree: the disconnectivity tree (format 3): `energy`, `left`, `right`,
        `edge` on `join` (minima are the sets 0 … K−1, join j makes the set
        K + j), or None.
    search: what each part of the search added (format 3; empty before).
    stability: each minimum's check against non-axisymmetric modes (as in
        Shape, `state` = "minimum k"), or None.
    """

    attrs: dict
    minima: xr.Dataset
    coefficients: xr.Dataset
    saddles: xr.Dataset
    edges: xr.Dataset
    tree: xr.Dataset | None
    search: dict
    stability: xr.Dataset | None = None


def open_network(path: FileName) -> Network:
    """The network file at `path` (format `pellicle-network`, written by
    `pellicle minima`). Raises ValueError for a file of another kind."""
    with _open(path, "pellicle-network") as f:
        around = "n_u" in f["minima"].attrs
        return Network(
            attrs=_attrs(f),
            minima=_dataset(f["minima"], ("minimum",), knots_u=("knot_u",)),
            coefficients=_dataset(f["minima/coefficients"],
                                  ("minimum", "coefficient_v", "coefficient_u") if around
                                  else ("minimum", "coefficient")),
            saddles=_dataset(f["saddles"], ("saddle",)) if "saddles" in f else xr.Dataset(),
            edges=_dataset(f["edges"], ("edge",), band=("edge", "image", "free_coefficient"))
            if "edges" in f else xr.Dataset(),
            tree=_optional(f, "tree", lambda g: _dataset(g, ("join",))),
            search=_attrs(f["search"]) if "search" in f else {},
            stability=_optional(f, "minima/stability", _stability),
        )


def open_sweep(path: FileName) -> xr.Dataset:
    """The summary `OUTPUT/summary.h5` of `pellicle sweep` (format
    `pellicle-sweep`) as one Dataset on the integer coordinate `point` (equal
    to the points' `index`), with every axis `axes/KEY` a coordinate named KEY
    (e.g. `moduli.T`) and the root attributes (`job`, `sweep`, `points`).

    Its variables are the per-point datasets: `index`, `status`, `done`, `seconds`, the
    job's numbers (relax: `energy`, `iterations`; neb: `forward_barrier`,
    `backward_barrier`, `iterations`; continue: `branches`, `bifurcations`,
    `jumps`, `end_energy`; energies in modulus × length, 0 where not done) and
    the strings `file` (the result's name in the summary's folder) and `reason`.
    `open_sweep(path).to_dataframe()` is the table of the points (pandas), one
    row per point indexed by `point`, the axes and the variables as columns.
    Raises ValueError for a file of another kind."""
    with _open(path, "pellicle-sweep") as f:
        table = _index(_dataset(f, ("point",), coords=("point",)), "point", "the point's index in the sweep")
        return table.assign_coords(_dataset(f["axes"], ("point",)).data_vars)


@dataclass(frozen=True)
class Convergence:
    """A convergence study (`pellicle converge`). Energies in modulus × length,
    times in s.

    attrs: the root attributes (`scene`, `scene_name`).
    knobs: per refined knob (`n`, `n_u`, `p`, `q`, `tol`, `images`) its
        levels: `value`, `seconds`, `iterations`, `evaluations`, `quantity`,
        `error`, `noise`, `at_floor` on `level`, on a scene with
        `discretization.n_u` also `finer_rule_relative_difference` (absent in
        a study of an axisymmetric scene), with the attributes `reference`,
        `reference_kind` and (where observed) `observed_order`.
    """

    attrs: dict
    knobs: dict[str, xr.Dataset]


def open_convergence(path: FileName) -> Convergence:
    """The study `STEM.h5` at `path` (format `pellicle-convergence`, written by
    `pellicle converge`). Raises ValueError for a file of another kind."""
    with _open(path, "pellicle-convergence") as f:
        return Convergence(_attrs(f), {knob: _dataset(g, ("level",)) for knob, g in f.items()})
