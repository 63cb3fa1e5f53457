"""The readers: each opens one kind of file, checks its root attribute `format`
and reads it with h5py into xarray Datasets with named dimensions.

The dimension names are those of the files' HDF5 dimension scales (README, the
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
class Shape:
    """One shape: a shape file (`pellicle relax`) or one image of a path file.

    Units: lengths (v, u, r, z, x, knots) in the scene's length unit (that of R0
    and L0), angles (psi) in rad, stretches in 1, curvatures and twist in
    1/length, energies in modulus × length, the energy density w in
    energy/length² (each variable's `units` attribute says which).

    attrs: the root attributes of a shape file (`energy` the total, `scene` the
        scene's TOML text, `scene_name`, `model`, `guess`, `format_version`, ...),
        of an image its group's (`energy`, `is_endpoint`, `is_minimum`, `origin`).
    energy: the energy terms (`rod_stretch`, ..., `connector_bending`) and `total`.
    solver: the `solver` group's attributes (status, gradient norm, lowest
        eigenvalue, ...); empty for an image that is not a minimum.
    spline: `knots` on `knot`, attributes `degree`, `n`, `q` (an image: the
        path file's spline; None where the file has none).
    coefficients: the B-spline coefficients `r`, `psi`, `z` (reduced model:
        `gamma`) on `coefficient`, fixed ones included.
    fixed: 1 where the boundary conditions fix a coefficient, same names and dims.
    samples: the fields, their derivatives, the strains and `energy_density` on
        the coordinate `v` (evenly spaced in [0, L0]).
    surface: `x` on (`v`, `u`, `xyz`): the points (r cos θ, r sin θ, z), with the
        coordinates `v`, `u` (in [0, 2π R0], both ends) and `xyz` = x, y, z.
    adapt: the levels of `relax --adapt` (`n`, `energy`, `fine_energy`,
        `estimate`, `seconds` on `level`; `indicators` on `span`), else None.
    """

    attrs: dict
    energy: dict[str, float]
    solver: dict
    spline: xr.Dataset | None
    coefficients: xr.Dataset
    fixed: xr.Dataset
    samples: xr.Dataset
    surface: xr.Dataset
    adapt: xr.Dataset | None


def _spline(g: h5py.Group) -> xr.Dataset:
    return _dataset(g, ("knot",))


def _shape(g: h5py.Group, spline: xr.Dataset | None) -> Shape:
    surface = _coordinate(_dataset(g["surface"], ("v", "u", "xyz"), coords=("v", "u", "xyz")), "xyz",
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
        surface=surface,
        adapt=_optional(g, "adapt", lambda a: _dataset(a, ("level",), indicators=("span",))),
    )


def open_shape(path: FileName) -> Shape:
    """The shape file at `path` (format `pellicle-shape`, written by `pellicle
    relax`). Raises ValueError for a file of another kind."""
    with _open(path, "pellicle-shape") as f:
        return _shape(f, _optional(f, "spline", _spline))


def surface(shape: Shape | FileName) -> np.ndarray:
    """The surface points `x[v, u, xyz]` (length units) of a Shape or of the
    shape file at a path: row i at `v_i`, column j at `u_j`."""
    if not isinstance(shape, Shape):
        shape = open_shape(shape)
    return shape.surface["x"].values


@dataclass(frozen=True)
class TransitionPath:
    """A path file (`pellicle neb`): the band between two minima.

    Units: energies in modulus × length, arclengths in the band's metric
    (length units for the L2 metric), forces in energy/length, times in s.

    attrs: the root attributes (`forward_barrier`, `backward_barrier`,
        `saddle_energy`, `saddle_arclength`, `climbing_image`, `converged`,
        `scene`, ...).
    path: `energy`, `tangential_force`, `perpendicular_force` on the integer
        coordinate `image` (0 the start, the last the end), with `arclength` a
        coordinate on `image` (`path.energy.plot(x="arclength")`).
    profile: the interpolated barrier `profile_energy` on `profile_s` (arclength).
    history: `max_force`, `max_energy`, `seconds` on the coordinate `iteration`.
    saddle: the saddle check (attributes `image`, `energy`, `is_first_order`,
        `refined`, ...; `eigenvalues` on `eigenvalue`, `unstable_mode` on
        `free_coefficient`, `refinement_gradient_norms` on `refinement_step`).
    chain: the band's segments (`saddle_images`, `forward_barriers`, ... on
        `segment`; `minimum_images`, `minimum_energies` on `minimum`), or None.
    stiffening: the softened stages (`k_rod`, `k_con`, ... on `stage`), or None.
    spline: the knots all images share (as in Shape), or None.
    images: every image as a Shape, in the order of `image`.
    """

    attrs: dict
    path: xr.Dataset
    profile: xr.Dataset
    history: xr.Dataset
    saddle: xr.Dataset | None
    chain: xr.Dataset | None
    stiffening: xr.Dataset | None
    spline: xr.Dataset | None
    images: list[Shape]


def _band(g: h5py.Group) -> xr.Dataset:
    """The `path` group: the images' datasets (`arclength` a coordinate) and the profile."""
    ds = _dataset(g, ("image",), coords=("image", "profile_s"), profile_energy=("profile_s",))
    return _index(ds.set_coords("arclength"), "image",
                  "index of the image along the band (endpoints first and last)")


def open_path(path: FileName) -> TransitionPath:
    """The path file at `path` (format `pellicle-path`, written by `pellicle
    neb`). Raises ValueError for a file of another kind."""
    with _open(path, "pellicle-path") as f:
        band = _band(f["path"])
        spline = _optional(f, "spline", _spline)
        return TransitionPath(
            attrs=_attrs(f),
            path=band.drop_dims("profile_s"),
            profile=band.drop_dims("image"),
            history=_dataset(f["history"], ("iteration",), coords=("iteration",)),
            saddle=_optional(f, "saddle", lambda s: _dataset(
                s, ("eigenvalue",), unstable_mode=("free_coefficient",),
                refinement_gradient_norms=("refinement_step",))),
            chain=_optional(f, "chain", lambda c: _dataset(
                c, ("segment",), minimum_images=("minimum",), minimum_energies=("minimum",))),
            stiffening=_optional(f, "stiffening", lambda s: _dataset(s, ("stage",))),
            spline=spline,
            images=[_shape(f["images"][k], spline) for k in sorted(f["images"])],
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
        `scene`, `given_scene`, `model`, ...).
    branches: every branch, 000 (through the start shape) first.
    jumps: the snap-throughs (`branch`, `bifurcation`, `fold`, `past`,
        `fold_energy`, `energy`, `fold_end_rotation`, `end_rotation` on `jump`),
        or None where no minimum disappears at a fold.
    jump_coefficients: the minima they fall to, `r`, `psi`, `z` on (`jump`,
        `coefficient`), or None.
    barriers: per jump, the barriers between the two minima (`parameter`,
        `forward`, `backward`, `first_order`, `iterations` on `band`; attribute
        `stop`); empty without jumps.
    """

    attrs: dict
    branches: list[Branch]
    jumps: xr.Dataset | None
    jump_coefficients: xr.Dataset | None
    barriers: list[xr.Dataset]


def _branch(name: str, b: h5py.Group) -> Branch:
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


def open_branch(path: FileName) -> Continuation:
    """The branch file at `path` (format `pellicle-branch`, written by
    `pellicle continue`). Raises ValueError for a file of another kind."""
    with _open(path, "pellicle-branch") as f:
        jumps = f.get("jumps")
        return Continuation(
            attrs=_attrs(f),
            branches=[_branch(k, f["branches"][k]) for k in sorted(f["branches"])],
            jumps=None if jumps is None else _dataset(jumps, ("jump",)),
            jump_coefficients=None if jumps is None else
            _dataset(jumps["coefficients"], ("jump", "coefficient")),
            barriers=[] if jumps is None else
            [_dataset(jumps["barriers"][k], ("band",)) for k in sorted(jumps["barriers"])],
        )


@dataclass(frozen=True)
class Network:
    """A network file (`pellicle minima`): every minimum found and the bands
    between them. Energies in modulus × length, `end_rotation` in rad.

    attrs: the root attributes (`scene`, `guesses`, `mirror_symmetric`, ...).
    minima: `energy` (ascending), `class`, `end_rotation`, `folds_back` on
        `minimum`; attributes `count`, `found`.
    coefficients: the minima's `r`, `psi`, `z` (reduced: `gamma`) on
        (`minimum`, `coefficient`).
    saddles: `energy`, `unstable` on `saddle`; attribute `found`.
    edges: `from`, `to` (indices into the minima), `saddle_energy`, `forward`,
        `backward`, `first_order`, `iterations`, `mirrored` on `edge`.
    """

    attrs: dict
    minima: xr.Dataset
    coefficients: xr.Dataset
    saddles: xr.Dataset
    edges: xr.Dataset


def open_network(path: FileName) -> Network:
    """The network file at `path` (format `pellicle-network`, written by
    `pellicle minima`). Raises ValueError for a file of another kind."""
    with _open(path, "pellicle-network") as f:
        return Network(
            attrs=_attrs(f),
            minima=_dataset(f["minima"], ("minimum",)),
            coefficients=_dataset(f["minima/coefficients"], ("minimum", "coefficient")),
            saddles=_dataset(f["saddles"], ("saddle",)),
            edges=_dataset(f["edges"], ("edge",)),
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
    knobs: per refined knob (`n`, `p`, `q`, `tol`, `images`) its levels:
        `value`, `seconds`, `iterations`, `evaluations`, `quantity`, `error`,
        `noise`, `at_floor` on `level`, with the attributes `reference`,
        `reference_kind` and (where observed) `observed_order`.
    """

    attrs: dict
    knobs: dict[str, xr.Dataset]


def open_convergence(path: FileName) -> Convergence:
    """The study `STEM.h5` at `path` (format `pellicle-convergence`, written by
    `pellicle converge`). Raises ValueError for a file of another kind."""
    with _open(path, "pellicle-convergence") as f:
        return Convergence(_attrs(f), {knob: _dataset(g, ("level",)) for knob, g in f.items()})
